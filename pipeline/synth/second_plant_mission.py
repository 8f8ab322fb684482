"""Missions of the second plant written as real LRAUV archives.

The flight is `pipeline.synth.second_plant.fly_second_plant`; everything after it is the synthesiser's
sensor and file layer, shared with the first plant because it is not the fitted model: `log_flight`
(rates, jitter, gaps, bad stamps), `write_lrauv_nc4`, the syslog, the fault catalogue and a truth file beside the archive, which the
pipeline never reads. The layout is that of `pipeline.synth.mission`. Faults are scheduled and labelled by
the synthesiser's rules (`pipeline.synth.faults.schedule_faults`, `label_faults`) and act in this plant's
own terms (`pipeline.synth.second_plant._fly_kernel`).

The truth file ``truth/<mission>.json`` holds the plant file, the hidden effect, the drawn disturbances
(current, internal waves, pitch bias), the faults with their labelled intervals, the plan and the log's
defects.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from pipeline.archive.netcdf_log import write_lrauv_nc4
from pipeline.atomic import atomic_path
from pipeline.archive.discover import SYSLOG_NAME
from pipeline.synth.mission import TRUTH_FOLDER, SynthesisedMission, catalogue_rows, log_path, write_fault_catalogue
from pipeline.synth.settings import SynthSettings, load_synth_settings
from pipeline.synth.faults import EffectsRequest, FaultRequest, draw_hidden_effects, label_faults, schedule_faults
from pipeline.synth.flight import FlightRecord, draw_flight_plan
from pipeline.synth.second_plant import (PlantConfig, WaterColumn, ctd_readings, draw_water_column, fly_second_plant,
                                         load_plant_config)
from pipeline.synth.sensor_log import draw_gaps, iso_utc, log_flight, syslog_lines, write_syslog
from pipeline.vehicle.extensions import CATALOGUE

DEFAULT_START_S = 1.7e9
"""Start of a mission when none is given [s since 1970-01-01T00:00:00Z] (2023-11-14T22:13:20Z)."""


def _water_truth(water: WaterColumn) -> dict[str, Any]:
    return {"current_north_m_s": water.current_north, "current_east_m_s": water.current_east,
            "internal_wave_amplitudes_m_s": water.wave_amplitude.tolist(),
            "internal_wave_periods_s": (2.0 * math.pi / water.wave_frequency).tolist(),
            "internal_wave_phases_rad": water.wave_phase.tolist(), "internal_wave_mode_depth_m": water.mode_depth,
            "pitch_bias_deg": math.degrees(water.pitch_bias)}


def ctd_variables(plant: PlantConfig, record: FlightRecord, start_s: float,
                  stamps: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
    """The science CTD's log (``CTD_Seabird``), sampled with the depth sensor at ``stamps`` [s since 1970]: the
    water at the vehicle's true depth (`ctd_readings`)."""
    flown = start_s + record.slow_step_s * np.arange(record.slow.shape[1])
    temperature, salinity = ctd_readings(plant.coefficients, np.interp(stamps, flown, record.slow_column("z")))
    return {"CTD_Seabird/sea_water_temperature": (stamps, temperature, "degC"),
            "CTD_Seabird/sea_water_salinity": (stamps, salinity, "1e-3")}


def synthesise_plant_mission(plant: PlantConfig, out_dir: str | Path, rng: np.random.Generator, *,
                             start_s: float, duration_s: float, settings: SynthSettings,
                             hidden_effects: EffectsRequest = EffectsRequest(),
                             faults: Sequence[FaultRequest] = (), name: str = "yoyo",
                             deployment: str | None = None,
                             provenance: Mapping[str, Any] | None = None,
                             speed_sweep: bool = False, buoyancy_sweep: bool = False) -> SynthesisedMission:
    """Fly, log and write one second-plant mission into the archive at ``out_dir``.

    Parameters
    ----------
    plant : PlantConfig
    out_dir : str or Path
        Archive root; ``faults.csv`` there gets this mission's (empty) rows, other missions' are kept.
    rng : numpy.random.Generator
        Source of the mission's seed; the same generator state gives the same files.
    start_s, duration_s : float
        Start [s since 1970-01-01T00:00:00Z] and length [s].
    settings : SynthSettings
        Controller, sensors, plan ranges, logging and syslog (``configs/synth.yaml``).
    hidden_effects : EffectsRequest
        At most one catalogue effect (see `pipeline.synth.second_plant.effect_terms`).
    faults : sequence of FaultRequest
        Faults to fly (no bottoming: this plant has no seafloor); what a request leaves open is drawn
        from ``settings.faults``.
    name, deployment, provenance
        Mission (script) name for the syslog, deployment folder (default: the mission's dates), and what
        the truth file records of where the mission came from.
    speed_sweep : bool
        Fly a commissioning speed schedule: every speed level for an equal share of the mission
        (`pipeline.synth.flight.draw_flight_plan`).
    buoyancy_sweep : bool
        Fly a commissioning buoyancy sweep: every setting of ``settings.plan.buoyancy_sweep_cc`` for an
        equal share of the mission, the engine pumping at the plant's ``engine_rate``; logged, as on a vehicle.

    Raises
    ------
    SimulationError
        If the flight leaves the plant's domain or more than one effect is hidden.
    """
    root = Path(out_dir)
    seed = int(rng.integers(0, 2**63))
    local = np.random.default_rng(seed)
    plan = draw_flight_plan(duration_s, settings.plan, local, speed_sweep=speed_sweep, buoyancy_sweep=buoyancy_sweep)
    effect = draw_hidden_effects(hidden_effects, settings.effect_priors, local)
    water = draw_water_column(plant.disturbances, local)
    flown = schedule_faults(faults, duration_s, plan.depth_max, settings.faults, local)  # no draw without faults
    noise_seed = int(local.integers(0, 2**32))
    record = fly_second_plant(plant, plan, water, effect, settings.flight, noise_seed, flown)
    labelled = label_faults(flown, record, settings.faults)
    gaps = draw_gaps(duration_s, settings.logging, labelled, local)
    log = log_flight(record, start_s, settings.flight, settings.logging, gaps, local)
    variables = {**log.variables, **ctd_variables(plant, record, start_s, log.variables["depth"][0])}
    del record

    end_s = start_s + duration_s
    path = log_path(root, plant.vehicle, start_s, end_s, deployment)
    mission_id = f"{plant.vehicle}_{path.stem}"
    write_lrauv_nc4(path, variables, attrs={"vehicle": plant.vehicle})
    syslog = path.parent / SYSLOG_NAME
    write_syslog(syslog, syslog_lines(name, start_s, plan, labelled, settings.syslog))
    truth = root / TRUTH_FOLDER / f"{mission_id}.json"
    content = {
        "mission": mission_id, "vehicle": plant.vehicle, "plant": plant.name, "plant_file": str(plant.file),
        "settings_file": str(settings.source), "log": str(path.relative_to(root)), "seed": seed,
        "noise_seed": noise_seed, "provenance": dict(provenance or {}),
        "start": iso_utc(start_s), "end": iso_utc(end_s), "start_s": start_s, "end_s": end_s,
        "hidden_effects": effect.in_units(), "hidden_effect_units": {s.name: s.unit for s in CATALOGUE},
        "faults": [{"kind": f.fault.kind, "value": f.fault.value, "start_s": start_s + f.fault.start_s,
                    "end_s": start_s + f.fault.end_s, "label_start_s": start_s + f.label_start_s,
                    "label_end_s": start_s + f.label_end_s, "note": f.note} for f in labelled],
        "disturbances": _water_truth(water),
        "plan": {"depth_min_m": plan.depth_min, "depth_max_m": plan.depth_max,
                 "speed_commands": [[start_s + t, v] for t, v in
                                    zip(plan.speed_change_s.tolist(), plan.speed_values.tolist())],
                 "heading_commands_rad": [[start_s + t, v] for t, v in
                                          zip(plan.heading_change_s.tolist(), plan.heading_values.tolist())],
                 "buoyancy_commands_cc_from_neutral": [[start_s + t, round(1e6 * v, 9)] for t, v in
                                          zip(plan.buoyancy_change_s.tolist(), plan.buoyancy_values.tolist())]},
        "log_defects": {"gaps_s": [[start_s + a, start_s + b] for a, b in log.gaps_s],
                        "bad_timestamps": log.bad_timestamps},
        "buoyancy_neutral_cc": settings.logging.buoyancy_neutral_cc,
    }
    with atomic_path(truth) as temporary:
        temporary.write_text(json.dumps(content, indent=1) + "\n", encoding="utf-8")
    write_fault_catalogue(root, catalogue_rows(mission_id, start_s, labelled), replace_missions=[mission_id])
    return SynthesisedMission(mission_id, plant.vehicle, path, syslog, truth, start_s, end_s, seed, effect, labelled)


def synthesise_second_plant_mission(out_dir: str | Path, *, duration_s: float, seed: int,
                                    effect: tuple[str, float] | None = None, plant_file: str | Path | None = None,
                                    start_s: float = DEFAULT_START_S,
                                    settings: SynthSettings | None = None) -> SynthesisedMission:
    """One second-plant mission with no effect or one hidden ``effect`` = (catalogue name, value in its unit).

    Returns the `SynthesisedMission`: ``log_path`` is the ``.nc4``, ``truth_path`` the truth JSON.
    ``plant_file`` defaults to ``configs/plants/gazebo_tethys.yaml``, ``settings`` to ``configs/synth.yaml``.
    """
    request = EffectsRequest() if effect is None else EffectsRequest(fixed={effect[0]: float(effect[1])})
    return synthesise_plant_mission(load_plant_config(plant_file), out_dir, np.random.default_rng(seed),
                                    start_s=start_s, duration_s=duration_s,
                                    settings=settings or load_synth_settings(), hidden_effects=request,
                                    provenance={"function": "synthesise_second_plant_mission", "seed": seed})
