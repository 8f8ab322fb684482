"""Synthetic mission archives: settings, archive definitions, and the files of every mission.

One mission becomes, under the archive root,

* ``<vehicle>/missionlogs/<YYYY>/<YYYYMMDD_YYYYMMDD>/<YYYYMMDDTHHMMSS>/<start>_<end>.nc4`` — the log in the
  LRAUV NetCDF4 layout (``start``/``end`` as ``YYYYMMDDHHMM``; the deployment folder spans the dates of its
  missions), global attribute ``vehicle``;
* ``syslog`` beside it — INFO lines and CRITICAL lines for the faults the vehicle notices;
* a row per labelled fault in ``faults.csv`` at the root (``mission,start,end,kind,note``, ISO-8601 UTC),
  the mission id being ``<vehicle>_<log stem>``;
* ``truth/<mission>.json`` — what the pipeline must find and never reads: hidden effects, faults with exact
  times and values, the plan, the log's defects, the seed, and a ``replay`` block from which
  `replay_flight` flies the mission again bit for bit (with or without some of its faults).

An archive definition (``configs/demo_archive.yaml``) lists deployments of missions; every mission draws
from its own generator spawned from the archive seed, so missions do not depend on each other's draws.
"""
from __future__ import annotations

import csv
import io
import json
import math
import resource
import time
from dataclasses import asdict, dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np

from pipeline.archive.netcdf_log import write_lrauv_nc4
from pipeline.atomic import atomic_path
from pipeline.errors import ConfigError, SimulationError
from pipeline.yaml_file import read_yaml_mapping
from pipeline.synth.faults import (
    FAULT_KINDS,
    EffectPrior,
    EffectsRequest,
    Fault,
    FaultRange,
    FaultRequest,
    FaultSettings,
    LabelledFault,
    draw_hidden_effects,
    label_faults,
    schedule_faults,
)
from pipeline.synth.flight import (
    ContactModel,
    ControllerGains,
    FlightPlan,
    FlightRecord,
    FlightSettings,
    PlanSettings,
    SensorNoise,
    draw_flight_plan,
    fly,
)
from pipeline.synth.sensor_log import (
    CriticalMessage,
    LogSettings,
    SyslogSettings,
    draw_gaps,
    iso_utc,
    log_flight,
    syslog_lines,
    write_syslog,
)
from pipeline.vehicle.config import VehicleConfig, load_vehicle_config
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions

CATALOGUE_NAME = "faults.csv"
CATALOGUE_COLUMNS = ("mission", "start", "end", "kind", "note")
TRUTH_FOLDER = "truth"
SYSLOG_NAME = "syslog"
_FAULT_VALUE_UNITS = {"elevator_loss": "-", "collision": "N*m", "bottoming": "m"}


def default_settings_path() -> Path:
    """``configs/synth.yaml`` of this checkout."""
    return Path(__file__).resolve().parents[2] / "configs" / "synth.yaml"


def demo_definition_path() -> Path:
    """``configs/demo_archive.yaml`` of this checkout."""
    return Path(__file__).resolve().parents[2] / "configs" / "demo_archive.yaml"


# --- settings --------------------------------------------------------------------------------------------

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


def _mapping(data: Any, where: str, source: Path) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ConfigError(source, f"{where}: expected a mapping")
    return data


def _numbers(data: Any, names: Sequence[str], where: str, source: Path, *,
             optional: bool = False) -> dict[str, float]:
    """Numbers ``names`` of a mapping; a key ``<name>_deg`` gives the value in degrees (made radians).

    With ``optional`` a name that is absent is left out instead of being an error.
    """
    data = _mapping(data, where, source)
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


def _pair(data: Any, where: str, source: Path) -> tuple[float, float]:
    """A ``[low, high]`` range."""
    if (not isinstance(data, (list, tuple)) or len(data) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data) or data[0] > data[1]):
        raise ConfigError(source, f"{where}: expected [low, high], got {data!r}")
    return float(data[0]), float(data[1])


def _flight_settings(data: Any, source: Path) -> FlightSettings:
    data = _mapping(data, "flight", source)
    nested = {"gains": ControllerGains, "noise": SensorNoise, "contact": ContactModel}
    top = _numbers({k: v for k, v in data.items() if k not in nested},
                   ("step_s", "fast_rate_hz", "slow_rate_hz", "initial_mass_position", "pitch_guard"), "flight", source)
    parts = {key: cls(**_numbers(data.get(key), cls._fields, f"flight.{key}", source)) for key, cls in nested.items()}
    try:
        return FlightSettings(**top, **parts)
    except SimulationError as error:
        raise ConfigError(source, f"flight: {error.problem}") from None


def _plan_settings(data: Any, source: Path) -> PlanSettings:
    data = _mapping(data, "plan", source)
    ranges = ("depth_min_range", "depth_max_range", "speed_range", "speed_interval_range_s",
              "heading_interval_range_s")
    unknown = sorted(set(data) - set(ranges) - {"speed_quantum"})
    if unknown:
        raise ConfigError(source, f"plan: unknown key(s) {unknown}")
    return PlanSettings(speed_quantum=_numbers({"speed_quantum": data.get("speed_quantum")}, ("speed_quantum",),
                                               "plan", source)["speed_quantum"],
                        **{name: _pair(data.get(name), f"plan.{name}", source) for name in ranges})


def _log_settings(data: Any, source: Path) -> LogSettings:
    data = dict(_mapping(data, "logging", source))
    rates = _mapping(data.pop("rates_hz", None), "logging.rates_hz", source)
    bad = _mapping(data.pop("bad_timestamps", None), "logging.bad_timestamps", source)
    pairs = {name: _pair(data.pop(name, None), f"logging.{name}", source)
             for name in ("back_step_range_s", "gap_range_s")}
    origin = _origin(data.pop("origin_deg", None), source)
    scalars = _numbers(data, ("jitter_s", "far_future_offset_s", "gaps_per_hour", "gap_fault_clearance_s",
                              "earth_radius", "buoyancy_neutral_cc"), "logging", source)
    try:
        return LogSettings(
            rates_hz=MappingProxyType(_numbers(rates, tuple(rates), "logging.rates_hz", source)),
            bad_timestamps=MappingProxyType({k: int(v) for k, v in bad.items()}),
            origin_deg=origin, **pairs, **scalars)
    except ConfigError as error:
        raise ConfigError(source, error.problem) from None


def _origin(data: Any, source: Path) -> tuple[float, float]:
    """``[latitude, longitude]`` [deg]."""
    if (not isinstance(data, list) or len(data) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data)):
        raise ConfigError(source, f"logging.origin_deg: expected [latitude, longitude], got {data!r}")
    return float(data[0]), float(data[1])


def _syslog_settings(data: Any, source: Path) -> SyslogSettings:
    data = _mapping(data, "syslog", source)
    unknown = sorted(set(data) - {"critical", "info_component"})
    if unknown:
        raise ConfigError(source, f"syslog: unknown key(s) {unknown}")
    critical: dict[str, CriticalMessage] = {}
    for kind, entry in _mapping(data.get("critical") or {}, "syslog.critical", source).items():
        if kind not in FAULT_KINDS:
            raise ConfigError(source, f"syslog.critical.{kind}: unknown fault kind")
        entry = _mapping(entry, f"syslog.critical.{kind}", source)
        delay = _numbers({"delay_s": entry.get("delay_s")}, ("delay_s",), f"syslog.critical.{kind}", source)
        if set(entry) != {"component", "text", "delay_s"}:
            raise ConfigError(source, f"syslog.critical.{kind}: needs exactly component, text, delay_s")
        critical[kind] = CriticalMessage(str(entry["component"]), str(entry["text"]), delay["delay_s"])
    if not isinstance(data.get("info_component"), str):
        raise ConfigError(source, "syslog.info_component: missing")
    return SyslogSettings(MappingProxyType(critical), data["info_component"])


def _effect_priors(data: Any, source: Path) -> Mapping[str, EffectPrior]:
    data = _mapping(data, "hidden_effects", source)
    names = [spec.name for spec in CATALOGUE]
    if set(data) != set(names):
        raise ConfigError(source, f"hidden_effects: needs exactly {names}")
    priors = {}
    for name in names:
        entry = dict(_mapping(data[name], f"hidden_effects.{name}", source))
        signed = entry.pop("signed", None)
        if not isinstance(signed, bool):
            raise ConfigError(source, f"hidden_effects.{name}.signed: expected true or false")
        priors[name] = EffectPrior(signed=signed, **_numbers(entry, ("probability", "low", "high"),
                                                             f"hidden_effects.{name}", source))
    return MappingProxyType(priors)


def _fault_settings(data: Any, source: Path) -> FaultSettings:
    data = dict(_mapping(data, "faults", source))
    ranges: dict[str, FaultRange] = {}
    for kind in FAULT_KINDS:
        entry = _mapping(data.pop(kind, None), f"faults.{kind}", source)
        unknown = sorted(set(entry) - {"duration_s", "value", "value_deg"})
        if unknown:
            raise ConfigError(source, f"faults.{kind}: unknown key(s) {unknown}")
        value = None
        for key, scale in (("value", 1.0), ("value_deg", math.pi / 180.0)):
            if key in entry:
                low, high = _pair(entry[key], f"faults.{kind}.{key}", source)
                value = (low * scale, high * scale)
        ranges[kind] = FaultRange(_pair(entry.get("duration_s"), f"faults.{kind}.duration_s", source), value)
    try:
        return FaultSettings(MappingProxyType(ranges), **_numbers(data, ("edge_margin_s", "spacing_s", "battery_acting_m", "battery_merge_s"), "faults",
                                                                  source))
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


# --- missions --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MissionSpec:
    """One mission to synthesise.

    Attributes
    ----------
    vehicle : VehicleConfig
        The true vehicle; its name names the archive folder and the log's ``vehicle`` attribute.
    start_s : float
        Start [s since 1970-01-01T00:00:00Z].
    duration_s : float
        Length [s].
    settings : SynthSettings
    hidden_effects : EffectsRequest
    faults : tuple of FaultRequest
    name : str
        Mission (script) name written in the syslog.
    deployment : str or None
        Deployment folder ``YYYYMMDD_YYYYMMDD``; by default the mission's own start and end dates.
    provenance : Mapping
        Copied into the truth file (e.g. the archive and its seed).
    """

    vehicle: VehicleConfig
    start_s: float
    duration_s: float
    settings: SynthSettings
    hidden_effects: EffectsRequest = EffectsRequest()
    faults: tuple[FaultRequest, ...] = ()
    name: str = "yoyo"
    deployment: str | None = None
    provenance: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class SynthesisedMission:
    """What `synthesise_mission` wrote.

    Attributes
    ----------
    mission_id : str
        ``<vehicle>_<log stem>``.
    vehicle : str
    log_path, syslog_path, truth_path : Path
    start_s, end_s : float
        [s since 1970-01-01T00:00:00Z].
    seed : int
        Everything of the mission was drawn from ``numpy.random.default_rng(seed)``.
    extensions : ModelExtensions
        The hidden effects.
    faults : tuple of LabelledFault
        The catalogued faults (times relative to ``start_s``).
    """

    mission_id: str
    vehicle: str
    log_path: Path
    syslog_path: Path
    truth_path: Path
    start_s: float
    end_s: float
    seed: int
    extensions: ModelExtensions
    faults: tuple[LabelledFault, ...]


def _utc(time_s: float) -> datetime:
    return datetime.fromtimestamp(time_s, tz=timezone.utc)


def log_path(root: str | Path, vehicle: str, start_s: float, end_s: float, deployment: str | None = None) -> Path:
    """``<root>/<vehicle>/missionlogs/<YYYY>/<deployment>/<YYYYMMDDTHHMMSS>/<start>_<end>.nc4``."""
    start, end = _utc(start_s), _utc(end_s)
    folder = deployment or f"{start:%Y%m%d}_{end:%Y%m%d}"
    return (Path(root) / vehicle / "missionlogs" / f"{start:%Y}" / folder / f"{start:%Y%m%dT%H%M%S}"
            / f"{start:%Y%m%d%H%M}_{end:%Y%m%d%H%M}.nc4")


def catalogue_rows(mission_id: str, start_s: float, faults: Sequence[LabelledFault]) -> list[dict[str, str]]:
    """Fault catalogue rows of one mission (ISO-8601 UTC times)."""
    return [{"mission": mission_id, "start": iso_utc(start_s + f.label_start_s),
             "end": iso_utc(start_s + f.label_end_s), "kind": f.fault.kind, "note": f.note} for f in faults]


def write_fault_catalogue(root: str | Path, rows: Sequence[Mapping[str, str]], *,
                          replace_missions: Sequence[str] | None = None) -> Path:
    """Write ``<root>/faults.csv`` atomically.

    With ``replace_missions`` the existing rows of other missions are kept and those of the named missions
    replaced; without it the catalogue holds exactly ``rows``.
    """
    path = Path(root) / CATALOGUE_NAME
    kept: list[dict[str, str]] = []
    if replace_missions is not None and path.is_file():
        with path.open(newline="", encoding="utf-8") as handle:
            kept = [row for row in csv.DictReader(handle) if row.get("mission") not in set(replace_missions)]
    ordered = sorted([*kept, *rows], key=lambda r: (r["mission"], r["start"], r["kind"]))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CATALOGUE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({c: row[c] for c in CATALOGUE_COLUMNS} for row in ordered)
    with atomic_path(path) as temporary:
        temporary.write_text(buffer.getvalue(), encoding="utf-8")
    return path


def _truth(spec: MissionSpec, mission_id: str, log: Path, root: Path, seed: int, noise_seed: int, plan: FlightPlan,
           extensions: ModelExtensions, faults: Sequence[Fault], labelled: Sequence[LabelledFault],
           gaps_s: Sequence[tuple[float, float]], bad_timestamps: Mapping[str, Any]) -> dict[str, Any]:
    """The truth record of a mission (see the module docstring); ``replay`` holds what `replay_flight`
    needs, times relative to the start so that the flight is reproduced bit for bit."""
    labels: dict[int, list[LabelledFault]] = {}
    for item in labelled:
        labels.setdefault(id(item.fault), []).append(item)
    t0 = spec.start_s

    def fault_entry(fault: Any) -> dict[str, Any]:
        items = labels.get(id(fault), [])
        return {"kind": fault.kind, "start": iso_utc(t0 + fault.start_s), "end": iso_utc(t0 + fault.end_s),
                "start_s": t0 + fault.start_s, "end_s": t0 + fault.end_s, "value": fault.value,
                "value_unit": _FAULT_VALUE_UNITS.get(fault.kind), "labelled": bool(items),
                "label_start_s": t0 + items[0].label_start_s if items else None,
                "label_end_s": t0 + items[-1].label_end_s if items else None,
                "labels": [{"start_s": t0 + i.label_start_s, "end_s": t0 + i.label_end_s} for i in items],
                "note": items[0].note if items else None}

    return {
        "mission": mission_id,
        "vehicle": spec.vehicle.name,
        "vehicle_files": [str(p) for p in spec.vehicle.files],
        "settings_file": str(spec.settings.source),
        "log": str(log.relative_to(root)),
        "seed": seed,
        "provenance": dict(spec.provenance),
        "start": iso_utc(spec.start_s), "end": iso_utc(spec.end_s),
        "start_s": spec.start_s, "end_s": spec.end_s,
        "hidden_effects": extensions.as_dict(),
        "hidden_effect_units": {s.name: s.unit for s in CATALOGUE},
        "faults": [fault_entry(f) for f in faults],
        "plan": {"depth_min_m": plan.depth_min, "depth_max_m": plan.depth_max,
                 "speed_commands": [[t0 + t, v] for t, v in
                                    zip(plan.speed_change_s.tolist(), plan.speed_values.tolist())],
                 "heading_commands_rad": [[t0 + t, v] for t, v in
                                          zip(plan.heading_change_s.tolist(), plan.heading_values.tolist())]},
        "log_defects": {"gaps_s": [[t0 + a, t0 + b] for a, b in gaps_s], "bad_timestamps": bad_timestamps},
        "buoyancy_neutral_cc": spec.settings.logging.buoyancy_neutral_cc,
        "replay": {
            "noise_seed": noise_seed,
            "plan": {"duration_s": plan.duration_s, "depth_min": plan.depth_min, "depth_max": plan.depth_max,
                     "speed_change_s": plan.speed_change_s.tolist(), "speed_values": plan.speed_values.tolist(),
                     "heading_change_s": plan.heading_change_s.tolist(),
                     "heading_values": plan.heading_values.tolist()},
            "faults": [asdict(f) for f in faults],
        },
    }


def replay_flight(truth_path: str | Path, *, without: Sequence[int] = ()) -> FlightRecord:
    """Fly a synthesised mission again from its truth file, bit for bit the flight that was logged.

    Parameters
    ----------
    truth_path : str or Path
        ``<archive>/truth/<mission>.json``.
    without : sequence of int
        Indices (into the truth's ``faults``) of faults to leave out: the same mission without them,
        identical up to the first fault left out.
    """
    truth = json.loads(Path(truth_path).read_text(encoding="utf-8"))
    replay = truth["replay"]
    plan = FlightPlan(**{k: np.asarray(v, dtype=np.float64) if isinstance(v, list) else v
                         for k, v in replay["plan"].items()})
    faults = [Fault(**f) for i, f in enumerate(replay["faults"]) if i not in set(without)]
    return fly(load_vehicle_config(truth["vehicle_files"][-1]), plan, ModelExtensions(**truth["hidden_effects"]),
               faults, load_synth_settings(truth["settings_file"]).flight, replay["noise_seed"])


def synthesise_mission(spec: MissionSpec, out_dir: str | Path, rng: np.random.Generator) -> SynthesisedMission:
    """Fly, log and write one mission into the archive at ``out_dir`` (layout in the module docstring).

    Parameters
    ----------
    spec : MissionSpec
    out_dir : str or Path
        Archive root; ``faults.csv`` there gets this mission's rows (other missions' rows are kept).
    rng : numpy.random.Generator
        Source of the mission's seed; the same generator state gives the same files.

    Raises
    ------
    ConfigError
        If the faults do not fit the mission.
    SimulationError
        If the flight leaves the model's domain.
    """
    root = Path(out_dir)
    seed = int(rng.integers(0, 2**63))
    local = np.random.default_rng(seed)
    settings = spec.settings
    plan = draw_flight_plan(spec.duration_s, settings.plan, local)
    extensions = draw_hidden_effects(spec.hidden_effects, settings.effect_priors, local)
    faults = schedule_faults(spec.faults, spec.duration_s, plan.depth_max, settings.faults, local)
    noise_seed = int(local.integers(0, 2**32))
    record = fly(spec.vehicle, plan, extensions, faults, settings.flight, noise_seed)
    labelled = label_faults(faults, record, settings.faults)
    gaps = draw_gaps(spec.duration_s, settings.logging, labelled, local)
    log = log_flight(record, spec.start_s, settings.flight, settings.logging, gaps, local)
    del record  # a long mission's streams are gigabytes; the file writer needs only the log

    path = log_path(root, spec.vehicle.name, spec.start_s, spec.end_s, spec.deployment)
    mission_id = f"{spec.vehicle.name}_{path.stem}"
    write_lrauv_nc4(path, log.variables, attrs={"vehicle": spec.vehicle.name})
    syslog = path.parent / SYSLOG_NAME
    write_syslog(syslog, syslog_lines(spec.name, spec.start_s, plan, labelled, settings.syslog))
    truth = root / TRUTH_FOLDER / f"{mission_id}.json"
    record_json = _truth(spec, mission_id, path, root, seed, noise_seed, plan, extensions, faults, labelled,
                         log.gaps_s, log.bad_timestamps)
    with atomic_path(truth) as temporary:
        temporary.write_text(json.dumps(record_json, indent=1) + "\n", encoding="utf-8")
    write_fault_catalogue(root, catalogue_rows(mission_id, spec.start_s, labelled), replace_missions=[mission_id])
    return SynthesisedMission(mission_id, spec.vehicle.name, path, syslog, truth, spec.start_s, spec.end_s, seed,
                              extensions, labelled)


# --- archive definitions ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class ArchiveDefinition:
    """An archive to synthesise: its name, seed and missions (in order)."""

    name: str
    seed: int
    missions: tuple[MissionSpec, ...]
    source: Path


def _parse_time(text: Any, where: str, source: Path) -> float:
    try:
        stamp = text if isinstance(text, datetime) else datetime.fromisoformat(str(text).replace("Z", "+00:00"))
    except ValueError:
        raise ConfigError(source, f"{where}: {text!r} is not an ISO-8601 time") from None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=timezone.utc)
    return stamp.timestamp()


def _effects_request(data: Any, where: str, source: Path) -> EffectsRequest:
    """``draw`` (every effect by its prior), ``none``, or a mapping of effect → value or ``draw``."""
    if data in (None, "none"):
        return EffectsRequest()
    if data == "draw":
        return EffectsRequest(draw_others=True)
    data = _mapping(data, where, source)
    fixed = {k: v for k, v in data.items() if v != "draw"}
    try:
        return EffectsRequest(MappingProxyType(_numbers(fixed, tuple(fixed), where, source)),
                              frozenset(k for k, v in data.items() if v == "draw"))
    except ConfigError as error:
        raise ConfigError(source, f"{where}: {error.problem}") from None


def _fault_request(data: Any, where: str, source: Path) -> FaultRequest:
    """``kind`` with optional ``start_h`` [h after the mission start], ``duration_s`` and ``value`` (or
    ``value_deg``)."""
    data = dict(_mapping(data, where, source))
    kind = data.pop("kind", None)
    if kind not in FAULT_KINDS:
        raise ConfigError(source, f"{where}.kind: {kind!r} is not one of {FAULT_KINDS}")
    given = _numbers(data, ("start_h", "duration_s", "value"), where, source, optional=True)
    start_h = given.get("start_h")
    return FaultRequest(kind, None if start_h is None else start_h * 3600.0, given.get("duration_s"),
                        given.get("value"))


def load_archive_definition(path: str | Path) -> ArchiveDefinition:
    """Read an archive definition (layout: ``configs/demo_archive.yaml``); paths in it are relative to it.

    Raises
    ------
    ConfigError
        For a missing or malformed entry, an unknown vehicle, or two missions with the same log name.
    """
    source = Path(path)
    data = read_yaml_mapping(source)
    unknown = sorted(set(data) - {"name", "seed", "settings", "vehicles", "mission_gap_s", "deployments"})
    if unknown:
        raise ConfigError(source, f"unknown top-level key(s) {unknown}")
    if not isinstance(data.get("seed"), int) or isinstance(data.get("seed"), bool):
        raise ConfigError(source, "seed: expected an integer")
    settings = load_synth_settings(source.parent / str(data.get("settings", "synth.yaml")))
    vehicles = {name: load_vehicle_config(source.parent / str(file))
                for name, file in _mapping(data.get("vehicles"), "vehicles", source).items()}
    gap = _numbers({"mission_gap_s": data.get("mission_gap_s")}, ("mission_gap_s",), "", source)["mission_gap_s"]
    missions: list[MissionSpec] = []
    deployments = data.get("deployments")
    if not isinstance(deployments, list) or not deployments:
        raise ConfigError(source, "deployments: expected a non-empty list")
    for d, deployment in enumerate(deployments):
        where = f"deployments[{d}]"
        deployment = _mapping(deployment, where, source)
        vehicle = vehicles.get(deployment.get("vehicle"))
        if vehicle is None:
            raise ConfigError(source, f"{where}.vehicle: {deployment.get('vehicle')!r} is not in vehicles")
        entries = deployment.get("missions")
        if not isinstance(entries, list) or not entries:
            raise ConfigError(source, f"{where}.missions: expected a non-empty list")
        clock = _parse_time(deployment.get("start"), f"{where}.start", source)
        planned: list[tuple[float, float, dict[str, Any], str]] = []
        for m, entry in enumerate(entries):
            mwhere = f"{where}.missions[{m}]"
            entry = _mapping(entry, mwhere, source)
            duration = _numbers({"duration_h": entry.get("duration_h")}, ("duration_h",), mwhere, source)["duration_h"]
            if duration <= 0:
                raise ConfigError(source, f"{mwhere}.duration_h: must be positive, got {duration}")
            planned.append((clock, duration * 3600.0, entry, mwhere))
            clock += duration * 3600.0 + gap
        folder = f"{_utc(planned[0][0]):%Y%m%d}_{_utc(planned[-1][0] + planned[-1][1]):%Y%m%d}"
        for start, duration, entry, mwhere in planned:
            unknown = sorted(set(entry) - {"duration_h", "name", "hidden_effects", "faults"})
            if unknown:
                raise ConfigError(source, f"{mwhere}: unknown key(s) {unknown}")
            faults = entry.get("faults") or []
            if not isinstance(faults, list):
                raise ConfigError(source, f"{mwhere}.faults: expected a list")
            missions.append(MissionSpec(
                vehicle=vehicle, start_s=start, duration_s=duration, settings=settings,
                hidden_effects=_effects_request(entry.get("hidden_effects"), f"{mwhere}.hidden_effects", source),
                faults=tuple(_fault_request(f, f"{mwhere}.faults[{i}]", source) for i, f in enumerate(faults)),
                name=str(entry.get("name", "yoyo")), deployment=folder,
                provenance=MappingProxyType({"definition": str(source), "archive": str(data.get("name", "")),
                                             "archive_seed": data["seed"], "mission_index": len(missions)})))
    names = [log_path("", m.vehicle.name, m.start_s, m.end_s, m.deployment) for m in missions]
    if len(set(names)) != len(names):
        raise ConfigError(source, "two missions would write the same log file")
    return ArchiveDefinition(str(data.get("name", source.stem)), int(data["seed"]), tuple(missions), source)


def synthesise_archive(definition_path: str | Path, out_root: str | Path, *,
                       seed: int | None = None) -> list[SynthesisedMission]:
    """Synthesise every mission of an archive definition into ``out_root``.

    Parameters
    ----------
    definition_path : str or Path
        Archive definition (e.g. `demo_definition_path`).
    out_root : str or Path
        Archive root; its ``faults.csv`` is rewritten to hold exactly this archive's faults. Logs of
        other missions already there are left alone (write into an empty folder for a clean archive).
    seed : int, optional
        Replaces the definition's seed.

    Returns
    -------
    list of SynthesisedMission
        In definition order.
    """
    definition = load_archive_definition(definition_path)
    root = Path(out_root)
    write_fault_catalogue(root, [])
    archive_seed = definition.seed if seed is None else int(seed)
    streams = np.random.SeedSequence(archive_seed).spawn(len(definition.missions))
    missions = []
    for spec, stream in zip(definition.missions, streams):
        spec = replace(spec, provenance=MappingProxyType({**spec.provenance, "archive_seed": archive_seed}))
        missions.append(synthesise_mission(spec, root, np.random.default_rng(stream)))
    return missions


# --- benchmark -------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MissionBenchmark:
    """Wall time [s] and the process's peak resident memory [bytes] after one `synthesise_mission` call."""

    seconds: float
    peak_rss_bytes: int
    fine_steps: int
    mission: SynthesisedMission


def benchmark_mission(out_dir: str | Path, *, duration_s: float, vehicle: VehicleConfig, seed: int,
                      start_s: float, settings: SynthSettings | None = None) -> MissionBenchmark:
    """Time one long mission with every fault kind (e.g. three weeks, the brief's benchmark).

    ``peak_rss_bytes`` is ``resource.getrusage`` of this process (Linux reports kilobytes), so it includes
    whatever the process held before the call.
    """
    settings = settings or load_synth_settings()
    spec = MissionSpec(vehicle, start_s, duration_s, settings, EffectsRequest(draw_others=True),
                       tuple(FaultRequest(kind) for kind in FAULT_KINDS), name="benchmark")
    started = time.perf_counter()
    mission = synthesise_mission(spec, out_dir, np.random.default_rng(seed))
    seconds = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return MissionBenchmark(seconds, peak, int(round(duration_s / settings.flight.step_s)), mission)
