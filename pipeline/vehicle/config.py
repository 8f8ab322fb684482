"""Vehicle configurations: YAML files in ``configs/vehicles`` → a frozen, validated `VehicleConfig`.

A file lists every coefficient as ``name: {value: ..., unit: ..., source: ...}``. A second vehicle or
configuration is a file with ``base: <other file>`` that overrides only some coefficients, either with the
same mapping or a bare number (the unit and source of the base are kept, the source notes the override).
A file whose coefficients were identified from logs may state their joint uncertainty,
``covariance: {names: [...], matrix: [[...]]}`` (SI units, the order of ``names``); only the file that states
it carries it, and a changed model (`VehicleConfig.replace`) no longer does. Such a file may also state the
flight envelope its coefficients were identified over, ``envelope: {speed: [low, high], fin_angle_of_attack: a,
source: ...}`` (m/s, rad; `FlightEnvelope`), carried the same way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from pipeline.package import config_path
from pipeline.errors import ConfigError
from pipeline.yaml_file import read_yaml_mapping
from pipeline.vehicle.coefficients import VehicleCoefficients

COEFFICIENT_NAMES: tuple[str, ...] = VehicleCoefficients._fields
_TOP_LEVEL_KEYS = {"name", "description", "base", "coefficients", "covariance", "envelope"}
_ENTRY_KEYS = {"value", "unit", "source", "appendix_a"}


@dataclass(frozen=True)
class VehicleConfig:
    """One vehicle configuration.

    Attributes
    ----------
    name : str
        Short name, e.g. ``"tethys"``.
    coefficients : VehicleCoefficients
        Every model coefficient in SI units, ready for the compiled kernels.
    units, sources : Mapping[str, str]
        Unit and provenance of each coefficient, as written in the YAML.
    files : tuple[Path, ...]
        The files this configuration was read from, base first.
    uncertainty : CoefficientUncertainty or None
        The joint uncertainty of identified coefficients that the top file states, if any.
    envelope : FlightEnvelope or None
        The flight envelope those coefficients were identified over, if the top file states it.
    """

    name: str
    description: str
    coefficients: VehicleCoefficients
    units: Mapping[str, str] = field(repr=False)
    sources: Mapping[str, str] = field(repr=False)
    files: tuple[Path, ...] = ()
    uncertainty: "CoefficientUncertainty | None" = field(default=None, repr=False, compare=False)
    envelope: "FlightEnvelope | None" = field(default=None, repr=False, compare=False)

    @property
    def key(self) -> tuple[str, tuple[str, ...]]:
        """Name and files: logs whose configurations share it are simulated with the same vehicle, and only
        they are identified together."""
        return self.name, tuple(str(f) for f in self.files)

    def replace(self, **changes: float) -> "VehicleConfig":
        """A copy with some coefficients changed (names as in `VehicleCoefficients`)."""
        unknown = set(changes) - set(COEFFICIENT_NAMES)
        if unknown:
            raise ConfigError(self.name, f"unknown coefficient(s) {sorted(unknown)}")
        return VehicleConfig(self.name, self.description, self.coefficients._replace(**changes),
                             self.units, self.sources, self.files, None if changes else self.uncertainty,
                             None if changes else self.envelope)


@dataclass(frozen=True, eq=False)
class CoefficientUncertainty:
    """Covariance [SI] of some coefficients of a vehicle file, as identified from logs: what a departure of a
    later log from that file must exceed before it is evidence of a change."""

    names: tuple[str, ...]
    covariance: np.ndarray

    def as_yaml(self) -> dict[str, Any]:
        return {"names": list(self.names), "matrix": [[float(v) for v in row] for row in self.covariance]}


def _uncertainty(path: Path, raw: Any) -> CoefficientUncertainty:
    if not isinstance(raw, dict) or set(raw) != {"names", "matrix"}:
        raise ConfigError(path, "covariance: expected a mapping with 'names' and 'matrix'")
    names = raw["names"]
    if not isinstance(names, list) or not names or any(n not in COEFFICIENT_NAMES for n in names) \
            or len(set(names)) != len(names):
        raise ConfigError(path, "covariance.names: expected distinct coefficient names")
    try:
        matrix = np.array(raw["matrix"], dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(path, "covariance.matrix: not a matrix of numbers") from None
    if matrix.shape != (len(names), len(names)) or not np.all(np.isfinite(matrix)):
        raise ConfigError(path, f"covariance.matrix: expected {len(names)}x{len(names)} finite numbers")
    # judged on the correlations: the coefficients' scales differ by many orders of magnitude
    sd = np.sqrt(np.clip(np.diag(matrix), 0.0, None))
    scale = np.where(sd > 0, sd, 1.0)
    correlation = matrix / np.outer(scale, scale)
    if np.diag(matrix).min() < 0 or np.abs(correlation - correlation.T).max() > 1e-9 \
            or np.linalg.eigvalsh(correlation).min() < -1e-9:
        raise ConfigError(path, "covariance.matrix: not symmetric positive semi-definite")
    return CoefficientUncertainty(tuple(str(n) for n in names), matrix)


@dataclass(frozen=True)
class FlightEnvelope:
    """Where the windows that identified a vehicle's coefficients flew: the range of their mean speeds
    [m/s] and the largest of their 95th percentiles of |fin angle of attack| [rad]
    (`pipeline.diagnose.envelope`). Outside it the coefficients are extrapolated: a stall angle, say, that no
    window reached is its prior."""

    speed_low: float
    speed_high: float
    fin_angle_of_attack: float
    source: str = ""

    def as_yaml(self) -> dict[str, Any]:
        return {"speed": [float(self.speed_low), float(self.speed_high)],
                "fin_angle_of_attack": float(self.fin_angle_of_attack), "source": self.source}


def _envelope(path: Path, raw: Any) -> FlightEnvelope:
    if not isinstance(raw, dict) or not {"speed", "fin_angle_of_attack"} <= set(raw) <= {"speed", "fin_angle_of_attack",
                                                                                          "source"}:
        raise ConfigError(path, "envelope: expected a mapping with 'speed', 'fin_angle_of_attack' and optionally "
                                "'source'")
    speed, angle = raw["speed"], raw["fin_angle_of_attack"]
    if not (isinstance(speed, list) and len(speed) == 2 and all(_is_number(v) for v in speed)
            and 0.0 <= speed[0] <= speed[1]):
        raise ConfigError(path, f"envelope.speed: expected [low, high] in m/s with 0 <= low <= high, got {speed!r}")
    if not (_is_number(angle) and 0.0 <= angle <= math.pi / 2):
        raise ConfigError(path, f"envelope.fin_angle_of_attack: expected an angle in rad within [0, pi/2], "
                                f"got {angle!r}")
    return FlightEnvelope(float(speed[0]), float(speed[1]), float(angle), str(raw.get("source", "")))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _read_yaml(path: Path) -> dict[str, Any]:
    data = read_yaml_mapping(path)
    unknown = set(data) - _TOP_LEVEL_KEYS
    if unknown:
        raise ConfigError(path, f"unknown top-level key(s) {sorted(unknown)}")
    return data


def _entry_value(path: Path, name: str, entry: Any) -> tuple[float, str | None, str | None]:
    """Value, unit and source of one coefficient entry (a mapping or a bare number)."""
    if isinstance(entry, dict):
        unknown = set(entry) - _ENTRY_KEYS
        if unknown:
            raise ConfigError(path, f"coefficients.{name}: unknown field(s) {sorted(unknown)}")
        if "value" not in entry:
            raise ConfigError(path, f"coefficients.{name}: no 'value'")
        raw, unit, source = entry["value"], entry.get("unit"), entry.get("source")
    else:
        raw, unit, source = entry, None, None
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ConfigError(path, f"coefficients.{name}: value {raw!r} is not a number")
    value = float(raw)
    if not math.isfinite(value):
        raise ConfigError(path, f"coefficients.{name}: value {raw!r} is not finite")
    return value, None if unit is None else str(unit), None if source is None else str(source)


def load_vehicle_config(path: str | Path) -> VehicleConfig:
    """Read a vehicle configuration, following ``base:`` links.

    Parameters
    ----------
    path : str or Path
        A YAML file in the layout of ``configs/vehicles/tethys.yaml``.

    Raises
    ------
    ConfigError
        One line naming the file and the key: missing file, bad YAML, unknown key, missing, non-numeric
        or non-finite coefficient, or a ``base`` cycle.
    """
    chain: list[tuple[Path, dict[str, Any]]] = []
    current = Path(path)
    while True:
        resolved = current.resolve()
        if any(resolved == p for p, _ in chain):
            raise ConfigError(path, f"'base' links form a cycle through {current}")
        data = _read_yaml(current)
        chain.append((resolved, data))
        if "base" not in data:
            break
        current = current.parent / str(data["base"])

    values: dict[str, float] = {}
    units: dict[str, str] = {}
    sources: dict[str, str] = {}
    for file, data in reversed(chain):
        entries = data.get("coefficients") or {}
        if not isinstance(entries, dict):
            raise ConfigError(file, "'coefficients' must be a mapping")
        for name, entry in entries.items():
            if name not in COEFFICIENT_NAMES:
                raise ConfigError(file, f"coefficients.{name}: unknown coefficient")
            value, unit, source = _entry_value(file, name, entry)
            values[name] = value
            if unit is not None:
                units[name] = unit
            sources[name] = source if source is not None else f"override in {file.name}"
    missing = [n for n in COEFFICIENT_NAMES if n not in values]
    if missing:
        raise ConfigError(chain[0][0], f"coefficients.{missing[0]}: missing"
                          + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
    top = chain[0][1]
    return VehicleConfig(
        name=str(top.get("name", chain[0][0].stem)),
        description=str(top.get("description", "")),
        coefficients=VehicleCoefficients(**values),
        units=MappingProxyType(units),
        sources=MappingProxyType(sources),
        files=tuple(p for p, _ in reversed(chain)),
        uncertainty=_uncertainty(chain[0][0], top["covariance"]) if "covariance" in top else None,
        envelope=_envelope(chain[0][0], top["envelope"]) if "envelope" in top else None,
    )


def default_vehicle_path() -> Path:
    """The shipped ``configs/vehicles/tethys.yaml`` (the project's baseline model)."""
    return config_path("vehicles", "tethys.yaml")


def vehicle_for(name: str | None, default: VehicleConfig) -> VehicleConfig:
    """The configuration ``<name>.yaml`` beside ``default``'s file when there is one (a log names its
    vehicle), else ``default``."""
    path = default.files[-1].parent / f"{name}.yaml" if name else None
    return load_vehicle_config(path) if path is not None and path.exists() else default


def shipped_vehicle(name: str | None) -> VehicleConfig:
    """The shipped ``configs/vehicles/<name>.yaml`` of the vehicle that flew a log, else the baseline Tethys."""
    return vehicle_for(name, load_vehicle_config(default_vehicle_path()))
