"""The settings of calibration and diagnosis: ``configs/calibration.yaml`` → a validated `CalibrationSettings`.

Every section is a frozen dataclass whose fields are the file's keys (see that file for each meaning and
unit); a missing or unknown key, or a value of the wrong type, is a one-line `ConfigError` naming the file
and the key. The extensions' bounds and Jacobian steps are written in the catalogue's units (degrees for
elevator angles) and held in SI, like every extension value inside the library.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from pipeline.errors import ConfigError
from pipeline.package import config_path
from pipeline.vehicle.extensions import EXTENSION_NAMES, SPECS
from pipeline.yaml_file import read_yaml_mapping, typed_section


@dataclass(frozen=True)
class WindowSettings:
    """Which samples are normal flight, and how windows tile them (``windows:``)."""

    length_s: float
    min_length_s: float
    min_windows: int
    burn_in_s: float
    min_depth_m: float
    min_speed_m_s: float
    max_abs_pitch_deg: float
    heldout_every: int
    max_fit_s: float


@dataclass(frozen=True)
class TrimmingSettings:
    """Which windows are left out by their own residual, without the fault catalogue (``trimming:``)."""

    coverage: float
    max_fit_windows: int
    max_rounds: int
    limit_mads: float


@dataclass(frozen=True)
class InputSettings:
    """Smoothing of the forced speed and of the initial states (``inputs:``)."""

    speed_smoothing_s: float
    initial_state_smoothing_s: float


@dataclass(frozen=True)
class NoiseFloor:
    """Lower bounds on the estimated measurement noise (``noise_floor:``)."""

    pitch_deg: float
    depth_rate_m_s: float


@dataclass(frozen=True)
class FitSettings:
    """The output-error fit (``fit:``); ``jacobian_step`` in SI once loaded."""

    loss: str
    f_scale: float
    starts: int
    free_initial_states: tuple[str, ...]
    initial_state_step: Mapping[str, float]
    max_nfev: int
    xtol: float
    projection_refresh_tolerance: float
    diverged_residual: float
    jacobian_step: Mapping[str, float]


@dataclass(frozen=True)
class SelectionSettings:
    """Forward selection, intervals and equivalence classes (``selection:``)."""

    min_t: float
    min_relative_gain: float
    refit_top: int
    refit_top_pairs: int
    max_causes: int
    timing_resolution_s: float
    pitch_sensor_sd_deg: float
    model_form_fraction: float
    equivalence_correlation: float
    equivalence_gain_fraction: float


@dataclass(frozen=True)
class CalibrationSettings:
    """The contents of ``configs/calibration.yaml``; ``bounds`` and ``fit.jacobian_step`` in SI."""

    windows: WindowSettings
    trimming: TrimmingSettings
    inputs: InputSettings
    noise_floor: NoiseFloor
    fit: FitSettings
    bounds: Mapping[str, tuple[float, float]]
    selection: SelectionSettings
    separating_data: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    source: Path | None = None

    def bound(self, name: str) -> tuple[float, float]:
        """(low, high) of an extension [SI]."""
        return self.bounds[name]


def default_settings_path() -> Path:
    return config_path("calibration.yaml")


def load_calibration_settings(path: str | Path | None = None) -> CalibrationSettings:
    """Read the calibration settings (default: the shipped ``configs/calibration.yaml``).

    Raises
    ------
    ConfigError
        One line naming the file and the key: a missing, unknown or mistyped key, a bound that is not
        ``[low, high]`` with low < high, an extension without a Jacobian step, an unknown free initial state.
    """
    path = Path(path) if path is not None else default_settings_path()
    data = read_yaml_mapping(path)
    unknown = sorted(set(data) - {"windows", "trimming", "inputs", "noise_floor", "fit", "bounds", "selection",
                                  "separating_data"})
    if unknown:
        raise ConfigError(path, f"{unknown[0]}: unknown section")
    raw_bounds = data.get("bounds")
    if not isinstance(raw_bounds, dict):
        raise ConfigError(path, "bounds: missing section")
    extra = sorted(set(raw_bounds) - set(EXTENSION_NAMES))
    if extra:
        raise ConfigError(path, f"bounds.{extra[0]}: not a model extension; extensions are {list(EXTENSION_NAMES)}")
    bounds, steps = {}, {}
    for name in EXTENSION_NAMES:
        pair = raw_bounds.get(name)
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(v, (int, float)) for v in pair)
                and pair[0] < pair[1]):
            raise ConfigError(path, f"bounds.{name}: expected [low, high] with low < high")
        bounds[name] = (SPECS[name].to_si(pair[0]), SPECS[name].to_si(pair[1]))
    fit = typed_section(data, "fit", FitSettings, path)
    for name in EXTENSION_NAMES:
        if name not in fit.jacobian_step:
            raise ConfigError(path, f"fit.jacobian_step.{name}: missing")
        steps[name] = SPECS[name].to_si(fit.jacobian_step[name])
    for name in fit.free_initial_states:
        if name not in fit.initial_state_step:
            raise ConfigError(path, f"fit.initial_state_step.{name}: missing")
    trimming = typed_section(data, "trimming", TrimmingSettings, path)
    if not 0.0 < trimming.coverage <= 1.0:
        raise ConfigError(path, f"trimming.coverage: {trimming.coverage} is not in (0, 1]")
    separating = data.get("separating_data") or {}
    if not isinstance(separating, dict):
        raise ConfigError(path, "separating_data: expected a mapping")
    return CalibrationSettings(
        windows=typed_section(data, "windows", WindowSettings, path),
        trimming=trimming,
        inputs=typed_section(data, "inputs", InputSettings, path),
        noise_floor=typed_section(data, "noise_floor", NoiseFloor, path),
        fit=FitSettings(**{**fit.__dict__, "jacobian_step": MappingProxyType(steps)}),
        bounds=MappingProxyType(bounds),
        selection=typed_section(data, "selection", SelectionSettings, path),
        separating_data=MappingProxyType({str(k): str(v) for k, v in separating.items()}),
        source=path,
    )
