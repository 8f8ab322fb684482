"""Settings of the mission synthesiser: ``configs/synth.yaml`` → a validated, SI `SynthSettings`.

Keys ending in ``_deg`` hold degrees (rates in degrees per second, gains in degrees per metre) and are
made radians here, once; every error is one `ConfigError` line naming the file and the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

from pipeline.errors import ConfigError, SimulationError
from pipeline.package import config_path
from pipeline.synth.faults import FAULT_KINDS, EffectPrior, FaultRange, FaultSettings
from pipeline.synth.flight import ContactModel, ControllerGains, FlightSettings, PlanSettings, SensorNoise
from pipeline.synth.sensor_log import CriticalMessage, LogSettings, SyslogSettings
from pipeline.vehicle.extensions import CATALOGUE
from pipeline.yaml_file import read_yaml_mapping, typed_section


def default_settings_path() -> Path:
    """The shipped ``configs/synth.yaml``."""
    return config_path("synth.yaml")


@dataclass(frozen=True)
class SynthSettings:
    """Everything in ``configs/synth.yaml``, validated, SI."""

    flight: FlightSettings
    plan: PlanSettings
    logging: LogSettings
    syslog: SyslogSettings
    effect_priors: Mapping[str, EffectPrior]
    faults: FaultSettings
    source: Path


def require_mapping(data: Any, where: str, source: Path) -> dict[str, Any]:
    """``data`` if it is a mapping, else a `ConfigError` naming ``where``."""
    if not isinstance(data, dict):
        raise ConfigError(source, f"{where}: expected a mapping")
    return data


def read_numbers(data: Any, names: Sequence[str], where: str, source: Path, *,
                 optional: bool = False) -> dict[str, float]:
    """Numbers ``names`` of a mapping; a key ``<name>_deg`` gives the value in degrees (made radians).

    With ``optional`` a name that is absent is left out instead of being an error.
    """
    data = require_mapping(data, where, source)
    accepted = set(names) | {f"{n}_deg" for n in names}
    unknown = sorted(set(data) - accepted)
    if unknown:
        raise ConfigError(source, f"{where}: unknown key(s) {unknown}")
    out: dict[str, float] = {}
    for name in names:
        key = name if name in data else f"{name}_deg"
        if optional and key not in data:
            continue
        raw = data.get(key)
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
            raise ConfigError(source, f"{where}.{key}: missing or not a finite number ({raw!r})")
        out[name] = math.radians(raw) if key != name else float(raw)
    return out


def _is_number_pair(data: Any) -> bool:
    return (isinstance(data, (list, tuple)) and len(data) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data))


def read_range(data: Any, where: str, source: Path) -> tuple[float, float]:
    """A ``[low, high]`` range."""
    if not _is_number_pair(data) or data[0] > data[1]:
        raise ConfigError(source, f"{where}: expected [low, high], got {data!r}")
    return float(data[0]), float(data[1])


def _typed_entry(entry: Any, where: str, cls: type, source: Path) -> Any:
    """One entry of a section as the frozen dataclass ``cls`` (errors name ``<where>.<key>``)."""
    return typed_section({where: entry}, where, cls, source)


def _flight_settings(data: Any, source: Path) -> FlightSettings:
    data = require_mapping(data, "flight", source)
    nested = {"gains": ControllerGains, "noise": SensorNoise, "contact": ContactModel}
    top = read_numbers({k: v for k, v in data.items() if k not in nested},
                       ("step_s", "fast_rate_hz", "slow_rate_hz", "initial_mass_position", "pitch_guard"), "flight",
                       source)
    parts = {key: cls(**read_numbers(data.get(key), cls._fields, f"flight.{key}", source))
             for key, cls in nested.items()}
    try:
        return FlightSettings(**top, **parts)
    except SimulationError as error:
        raise ConfigError(source, f"flight: {error.problem}") from None


def _plan_settings(data: Any, source: Path) -> PlanSettings:
    data = require_mapping(data, "plan", source)
    ranges = ("depth_min_range", "depth_max_range", "speed_range", "speed_interval_range_s",
              "heading_interval_range_s")
    unknown = sorted(set(data) - set(ranges) - {"speed_quantum", "buoyancy_sweep_cc"})
    if unknown:
        raise ConfigError(source, f"plan: unknown key(s) {unknown}")
    sweep = data.get("buoyancy_sweep_cc")
    if (not isinstance(sweep, list) or len(sweep) < 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in sweep)):
        raise ConfigError(source, "plan.buoyancy_sweep_cc must be a list of at least two finite numbers [cc]")
    return PlanSettings(speed_quantum=read_numbers({"speed_quantum": data.get("speed_quantum")}, ("speed_quantum",),
                                                   "plan", source)["speed_quantum"],
                        buoyancy_sweep_cc=tuple(float(v) for v in sweep),
                        **{name: read_range(data.get(name), f"plan.{name}", source) for name in ranges})


def _log_settings(data: Any, source: Path) -> LogSettings:
    data = dict(require_mapping(data, "logging", source))
    rates = require_mapping(data.pop("rates_hz", None), "logging.rates_hz", source)
    bad = require_mapping(data.pop("bad_timestamps", None), "logging.bad_timestamps", source)
    pairs = {name: read_range(data.pop(name, None), f"logging.{name}", source)
             for name in ("back_step_range_s", "gap_range_s")}
    origin = _origin(data.pop("origin_deg", None), source)
    scalars = read_numbers(data, ("jitter_s", "far_future_offset_s", "gaps_per_hour", "gap_fault_clearance_s",
                                  "earth_radius", "buoyancy_neutral_cc"), "logging", source)
    try:
        return LogSettings(
            rates_hz=MappingProxyType(read_numbers(rates, tuple(rates), "logging.rates_hz", source)),
            bad_timestamps=MappingProxyType({k: int(v) for k, v in bad.items()}),
            origin_deg=origin, **pairs, **scalars)
    except ConfigError as error:
        raise ConfigError(source, error.problem) from None


def _origin(data: Any, source: Path) -> tuple[float, float]:
    """``[latitude, longitude]`` [deg]."""
    if not isinstance(data, list) or not _is_number_pair(data):
        raise ConfigError(source, f"logging.origin_deg: expected [latitude, longitude], got {data!r}")
    return float(data[0]), float(data[1])


def _syslog_settings(data: Any, source: Path) -> SyslogSettings:
    data = require_mapping(data, "syslog", source)
    unknown = sorted(set(data) - {"critical", "info_component"})
    if unknown:
        raise ConfigError(source, f"syslog: unknown key(s) {unknown}")
    critical: dict[str, CriticalMessage] = {}
    for kind, entry in require_mapping(data.get("critical") or {}, "syslog.critical", source).items():
        if kind not in FAULT_KINDS:
            raise ConfigError(source, f"syslog.critical.{kind}: unknown fault kind")
        critical[kind] = _typed_entry(entry, f"syslog.critical.{kind}", CriticalMessage, source)
    if not isinstance(data.get("info_component"), str):
        raise ConfigError(source, "syslog.info_component: missing")
    return SyslogSettings(MappingProxyType(critical), data["info_component"])


def _effect_priors(data: Any, source: Path) -> Mapping[str, EffectPrior]:
    data = require_mapping(data, "hidden_effects", source)
    names = [spec.name for spec in CATALOGUE]
    if set(data) != set(names):
        raise ConfigError(source, f"hidden_effects: needs exactly {names}")
    priors = {}
    for name in names:
        priors[name] = _typed_entry(data[name], f"hidden_effects.{name}", EffectPrior, source)
    return MappingProxyType(priors)


def _fault_settings(data: Any, source: Path) -> FaultSettings:
    data = dict(require_mapping(data, "faults", source))
    ranges: dict[str, FaultRange] = {}
    for kind in FAULT_KINDS:
        entry = require_mapping(data.pop(kind, None), f"faults.{kind}", source)
        unknown = sorted(set(entry) - {"duration_s", "value", "value_deg"})
        if unknown:
            raise ConfigError(source, f"faults.{kind}: unknown key(s) {unknown}")
        value = None
        for key, scale in (("value", 1.0), ("value_deg", math.pi / 180.0)):
            if key in entry:
                low, high = read_range(entry[key], f"faults.{kind}.{key}", source)
                value = (low * scale, high * scale)
        ranges[kind] = FaultRange(read_range(entry.get("duration_s"), f"faults.{kind}.duration_s", source), value)
    try:
        placement = read_numbers(data, ("edge_margin_s", "spacing_s", "battery_acting_m", "battery_merge_s"),
                                 "faults", source)
        return FaultSettings(MappingProxyType(ranges), **placement)
    except ConfigError as error:
        raise ConfigError(source, error.problem) from None


def load_synth_settings(path: str | Path | None = None) -> SynthSettings:
    """Read the synthesiser settings (default ``configs/synth.yaml``).

    Raises
    ------
    ConfigError
        One line naming the file and the key: missing, unknown or non-numeric entries, bad ranges, or
        rates that are not whole multiples of the step.
    """
    source = Path(path) if path is not None else default_settings_path()
    data = read_yaml_mapping(source)
    sections = ("flight", "plan", "logging", "syslog", "hidden_effects", "faults")
    unknown = sorted(set(data) - set(sections))
    if unknown:
        raise ConfigError(source, f"unknown top-level key(s) {unknown}")
    return SynthSettings(
        flight=_flight_settings(data.get("flight"), source),
        plan=_plan_settings(data.get("plan"), source),
        logging=_log_settings(data.get("logging"), source),
        syslog=_syslog_settings(data.get("syslog"), source),
        effect_priors=_effect_priors(data.get("hidden_effects"), source),
        faults=_fault_settings(data.get("faults"), source),
        source=source,
    )
