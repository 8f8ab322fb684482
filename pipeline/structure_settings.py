"""The settings of structural identification and of the adequacy verdict: ``configs/structure.yaml`` → a
validated `StructureSettings`.

Every section is a frozen dataclass whose fields are the file's keys (see that file for each meaning, unit
and source); a missing or unknown key, or a value of the wrong type, is a one-line `ConfigError` naming the
file and the key. Structural coefficients are keys of the vehicle YAML in their SI unit; the per-log
effects' prior spreads are written in the catalogue's units (degrees for elevator angles) and held in SI,
like every extension value inside the library.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from pipeline.errors import ConfigError
from pipeline.package import config_path
from pipeline.vehicle.config import COEFFICIENT_NAMES
from pipeline.vehicle.extensions import EXTENSION_NAMES, SPECS
from pipeline.yaml_file import read_yaml_mapping, typed_section

_SECTIONS = ("coefficients", "effect_prior_sd", "fit", "identifiability", "separating_data", "adequacy")


@dataclass(frozen=True)
class CoefficientSettings:
    """One structural coefficient (``coefficients.<name>:``), SI: prior spread, bounds, Jacobian step."""

    prior_sd: float
    bounds: tuple[float, ...]
    step: float
    source: str


@dataclass(frozen=True)
class StructureFitSettings:
    """The joint MAP fit (``fit:``).

    ``max_windows_per_log``: at most this many of a log's fitted windows, evenly spread, enter the
    structural fit (the catalogue afterwards uses them all), and at most ``max_windows_per_vehicle`` of all the
    logs given together, shared evenly among them; ``max_logs_per_vehicle``: at most this many of an
    archive's logs of one vehicle, evenly spread in time, identify its structure
    (`pipeline.diagnose.vehicle_structure`); ``max_nfev``: evaluations of the joint fit;
    ``xtol``: its step tolerance relative to the size of the parameter vector; ``max_restarts``: the fit
    starts again from where it stopped, at most this many times, each restart kept only where it lowers the cost
    by more than the fraction ``restart_gain``; ``split_windows``: further starts, each from a fit on the windows cut into
    this many pieces (`pipeline.diagnose.structure.identify_structure`); ``prior_draws``: further starts drawn
    (Sobol, fixed) within ``prior_draw_spread`` prior standard deviations of the vehicle file's structure, each
    fitted on the windows cut into the first of ``split_windows`` pieces; ``refined_starts``: of those split-window
    fits, this many with the lowest MAP cost on the full windows are then fitted on the full windows;
    ``stalled_starts_max_logs``: the starts with the fins stalled among the windows
    (`pipeline.diagnose.structure.stalled_fin_start`) run where at most this many logs are fitted together;
    ``window_cost_cap``: a window whose cost at that fit exceeds this many times the median window's is weighted
    down to it and the fit continued (`pipeline.diagnose.structure.window_weights`).
    """

    max_windows_per_log: int
    max_windows_per_vehicle: int
    max_logs_per_vehicle: int
    max_nfev: int
    xtol: float
    max_restarts: int
    restart_gain: float
    split_windows: tuple[int, ...]
    prior_draws: int
    prior_draw_spread: float
    refined_starts: int
    stalled_starts_max_logs: int
    window_cost_cap: float


@dataclass(frozen=True)
class IdentifiabilitySettings:
    """Which scaled directions the data determine, and which parameters form a class (``identifiability:``)."""

    determined_ratio: float
    equivalence_correlation: float
    explained_effect_members: int


@dataclass(frozen=True)
class AdequacySettings:
    """Thresholds of the adequacy verdict (``adequacy:``), calibrated on first-plant missions."""

    ljung_box_lags: int
    max_ljung_box_q_per_lag: float
    max_rmse_to_floor_with_speed: float
    max_cv_to_in_sample: float
    decisive_rmse_to_noise: float
    screen_starts: int
    speed_floor_draws: int
    envelope_speed_margin_m_s: float
    envelope_angle_margin_deg: float


@dataclass(frozen=True)
class CoefficientPrior:
    """One structural coefficient as the fit uses it: name, step and bounds [SI], prior spread, source."""

    name: str
    step: float
    lower: float
    upper: float
    prior_sd: float
    source: str


@dataclass(frozen=True)
class StructureSettings:
    """The contents of ``configs/structure.yaml``; ``effect_prior_sd`` in SI."""

    coefficients: tuple[CoefficientPrior, ...]
    effect_prior_sd: Mapping[str, float]
    fit: StructureFitSettings
    identifiability: IdentifiabilitySettings
    separating_data: Mapping[str, str]
    adequacy: AdequacySettings
    source: Path | None = None


def default_structure_path() -> Path:
    return config_path("structure.yaml")


def _positive(path: Path, where: str, value: float) -> float:
    if not value > 0:
        raise ConfigError(path, f"{where}: expected a positive number, got {value!r}")
    return value


def load_structure_settings(path: str | Path | None = None) -> StructureSettings:
    """Read the structural catalogue and the adequacy thresholds (default: the shipped file).

    Raises
    ------
    ConfigError
        One line naming the file and the key: a missing, unknown or mistyped key, a coefficient that is not a
        vehicle coefficient, bounds that are not ``[low, high]`` with low < high, a spread or step that is not
        positive, an extension without a prior spread.
    """
    path = Path(path) if path is not None else default_structure_path()
    data = read_yaml_mapping(path)
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ConfigError(path, f"{unknown[0]}: unknown section; sections are {list(_SECTIONS)}")
    entries = data.get("coefficients")
    if not isinstance(entries, dict) or not entries:
        raise ConfigError(path, "coefficients: missing section")
    priors = []
    for name, entry in entries.items():
        where = f"coefficients.{name}"
        if name not in COEFFICIENT_NAMES:
            raise ConfigError(path, f"{where}: not a vehicle coefficient")
        spec = typed_section({where: entry}, where, CoefficientSettings, path)
        if not (len(spec.bounds) == 2 and spec.bounds[0] < spec.bounds[1]):
            raise ConfigError(path, f"{where}.bounds: expected [low, high] with low < high")
        priors.append(CoefficientPrior(name, _positive(path, f"{where}.step", spec.step), spec.bounds[0],
                                       spec.bounds[1], _positive(path, f"{where}.prior_sd", spec.prior_sd),
                                       spec.source))
    effects = data.get("effect_prior_sd")
    if not isinstance(effects, dict):
        raise ConfigError(path, "effect_prior_sd: missing section")
    extra = sorted(set(effects) - set(EXTENSION_NAMES))
    if extra:
        raise ConfigError(path, f"effect_prior_sd.{extra[0]}: not a model extension; extensions are "
                                f"{list(EXTENSION_NAMES)}")
    effect_sd = {}
    for name in EXTENSION_NAMES:
        value = effects.get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(path, f"effect_prior_sd.{name}: missing or not a number")
        effect_sd[name] = SPECS[name].to_si(_positive(path, f"effect_prior_sd.{name}", float(value)))
    separating = data.get("separating_data") or {}
    if not isinstance(separating, dict):
        raise ConfigError(path, "separating_data: expected a mapping")
    fit = typed_section(data, "fit", StructureFitSettings, path)
    _positive(path, "fit.max_windows_per_log", fit.max_windows_per_log)
    _positive(path, "fit.max_windows_per_vehicle", fit.max_windows_per_vehicle)
    _positive(path, "fit.max_logs_per_vehicle", fit.max_logs_per_vehicle)
    _positive(path, "fit.max_nfev", fit.max_nfev)
    _positive(path, "fit.restart_gain", fit.restart_gain)
    _positive(path, "fit.prior_draw_spread", fit.prior_draw_spread)
    _positive(path, "fit.refined_starts", fit.refined_starts)
    if not fit.window_cost_cap > 1.0:
        raise ConfigError(path, f"fit.window_cost_cap: {fit.window_cost_cap}: expected more than 1 "
                                "(times the median window's cost)")
    if fit.prior_draws < 0:
        raise ConfigError(path, f"fit.prior_draws: {fit.prior_draws}: expected 0 or more")
    if fit.stalled_starts_max_logs < 0:
        raise ConfigError(path, f"fit.stalled_starts_max_logs: {fit.stalled_starts_max_logs}: expected 0 or more")
    if any(pieces < 2 for pieces in fit.split_windows):
        raise ConfigError(path, f"fit.split_windows: {list(fit.split_windows)}: every entry cuts a window in 2 or more")
    adequacy = typed_section(data, "adequacy", AdequacySettings, path)
    _positive(path, "adequacy.ljung_box_lags", adequacy.ljung_box_lags)
    _positive(path, "adequacy.screen_starts", adequacy.screen_starts)
    _positive(path, "adequacy.speed_floor_draws", adequacy.speed_floor_draws)
    _positive(path, "adequacy.envelope_speed_margin_m_s", adequacy.envelope_speed_margin_m_s)
    _positive(path, "adequacy.envelope_angle_margin_deg", adequacy.envelope_angle_margin_deg)
    return StructureSettings(
        coefficients=tuple(priors),
        effect_prior_sd=MappingProxyType(effect_sd),
        fit=fit,
        identifiability=typed_section(data, "identifiability", IdentifiabilitySettings, path),
        separating_data=MappingProxyType({str(k): str(v) for k, v in separating.items()}),
        adequacy=adequacy,
        source=path,
    )


__all__ = ["AdequacySettings", "CoefficientPrior", "CoefficientSettings", "IdentifiabilitySettings",
           "StructureFitSettings", "StructureSettings", "default_structure_path", "load_structure_settings"]
