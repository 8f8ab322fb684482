"""One synthesised mission: fly, log and write its files into an archive in MBARI's layout.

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
"""
from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np

from pipeline.archive.discover import FAULT_CATALOGUE_NAME, SYSLOG_NAME
from pipeline.archive.netcdf_log import write_lrauv_nc4
from pipeline.atomic import atomic_path
from pipeline.errors import ConfigError
from pipeline.synth.faults import (
    EffectsRequest,
    Fault,
    FaultRequest,
    LabelledFault,
    draw_hidden_effects,
    label_faults,
    schedule_faults,
)
from pipeline.synth.flight import FlightPlan, FlightRecord, draw_flight_plan, fly
from pipeline.synth.sensor_log import draw_gaps, iso_utc, log_flight, syslog_lines, write_syslog
from pipeline.synth.settings import SynthSettings, load_synth_settings
from pipeline.vehicle.config import VehicleConfig, load_vehicle_config
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions

CATALOGUE_COLUMNS = ("mission", "start", "end", "kind", "note")
TRUTH_FOLDER = "truth"
_FAULT_VALUE_UNITS = {"elevator_loss": "-", "collision": "N*m", "bottoming": "m"}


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
    plant : Path or None
        A second-plant file (``configs/plants/``): the mission is flown by `pipeline.synth.second_plant`
        instead of the vehicle model; its faults act in that plant's terms (no bottoming).
    commissioning : frozenset of str
        Commissioning schedules the plan flies (`pipeline.synth.flight.draw_flight_plan`): ``speed`` (every
        speed level for an equal share), ``buoyancy`` (every buoyancy-engine setting; a second plant only).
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
    plant: Path | None = None
    commissioning: frozenset[str] = frozenset()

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


def deployment_folder(start_s: float, end_s: float) -> str:
    """``YYYYMMDD_YYYYMMDD``: the folder of a deployment from ``start_s`` to ``end_s`` [s since the epoch]."""
    return f"{_utc(start_s):%Y%m%d}_{_utc(end_s):%Y%m%d}"


def log_path(root: str | Path, vehicle: str, start_s: float, end_s: float, deployment: str | None = None) -> Path:
    """``<root>/<vehicle>/missionlogs/<YYYY>/<deployment>/<YYYYMMDDTHHMMSS>/<start>_<end>.nc4``."""
    start, end = _utc(start_s), _utc(end_s)
    folder = deployment or deployment_folder(start_s, end_s)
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
    path = Path(root) / FAULT_CATALOGUE_NAME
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
        "hidden_effects": extensions.in_units(),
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
    return fly(load_vehicle_config(truth["vehicle_files"][-1]), plan, ModelExtensions.from_units(truth["hidden_effects"]),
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
    if spec.plant is not None:
        return _synthesise_on_second_plant(spec, out_dir, rng)
    root = Path(out_dir)
    seed = int(rng.integers(0, 2**63))
    local = np.random.default_rng(seed)
    settings = spec.settings
    plan = draw_flight_plan(spec.duration_s, settings.plan, local, speed_sweep="speed" in spec.commissioning,
                            buoyancy_sweep="buoyancy" in spec.commissioning)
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


def _synthesise_on_second_plant(spec: MissionSpec, out_dir: str | Path,
                                rng: np.random.Generator) -> SynthesisedMission:
    """A mission of ``spec.plant`` (see `pipeline.synth.second_plant_mission`)."""
    from pipeline.synth.second_plant import load_plant_config
    from pipeline.synth.second_plant_mission import synthesise_plant_mission

    plant = load_plant_config(spec.plant)
    if plant.vehicle != spec.vehicle.name:
        raise ConfigError(plant.file, f"a second-plant mission logs as {plant.vehicle!r}; the definition flies it "
                                      f"as {spec.vehicle.name!r}")
    return synthesise_plant_mission(plant, out_dir, rng, start_s=spec.start_s, duration_s=spec.duration_s,
                                    settings=spec.settings, hidden_effects=spec.hidden_effects, faults=spec.faults,
                                    name=spec.name, deployment=spec.deployment, provenance=spec.provenance,
                                    speed_sweep="speed" in spec.commissioning,
                                    buoyancy_sweep="buoyancy" in spec.commissioning)
