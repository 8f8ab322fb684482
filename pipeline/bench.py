"""Benchmarks: ``python -m pipeline.bench simulate|ingest|diagnose|identify|seeds|disturbances``.

Prints figures and ratios measured in one run; the last line is one JSON object so that runs can be
compared. Timings are wall-clock on whatever core the process gets; nothing here is a pass/fail test.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.simulate import DEFAULT_FORCED_STATES, simulate, simulate_windows
from pipeline.vehicle.config import default_vehicle_path, load_vehicle_config
from pipeline.vehicle.extensions import ModelExtensions
from pipeline.manoeuvres import yoyo_manoeuvre

STEP_S = 0.4


def _yoyo(duration_s: float):
    vc = load_vehicle_config(default_vehicle_path()).coefficients
    return yoyo_manoeuvre(vc, duration_s, STEP_S)


def _partial_run_seconds(duration_s: float) -> tuple[float, int]:
    """Wall time of one partial simulation (u, p, φ forced) of ``duration_s`` and its step count."""
    vehicle = load_vehicle_config(default_vehicle_path())
    m = _yoyo(duration_s)
    start = time.perf_counter()
    simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=DEFAULT_FORCED_STATES)
    return time.perf_counter() - start, m.controls.n - 1


def _child(*args: str, env: dict[str, str] | None = None) -> Any:
    """Run ``python -m pipeline.bench <args>`` in a fresh process (its own peak memory); its last line."""
    out = subprocess.run([sys.executable, "-m", "pipeline.bench", *args], capture_output=True, text=True, check=True,
                         env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _plain_python_steps_per_s(duration_s: float) -> float:
    """Steps per second of the same equations run by the interpreter (numba disabled in a child)."""
    seconds, steps = _child("_plain", str(duration_s), env=dict(os.environ, NUMBA_DISABLE_JIT="1"))
    return steps / seconds


def bench_simulate() -> dict[str, float]:
    vehicle = load_vehicle_config(default_vehicle_path())
    _partial_run_seconds(60.0)  # compile (or load the cache) outside the timings

    one_hour, steps_1h = min(_partial_run_seconds(3600.0) for _ in range(3))
    compiled = steps_1h / one_hour
    print(f"compiled RK4, 1 h yo-yo, u/p/phi forced : {steps_1h} steps in {one_hour:.4f} s "
          f"= {compiled:,.0f} steps/s (target >= 1,000,000)")

    python = _plain_python_steps_per_s(60.0)
    print(f"plain Python, same functions (NUMBA_DISABLE_JIT) : {python:,.0f} steps/s")
    print(f"ratio compiled / plain Python : {compiled / python:,.0f}x")

    mission_24h, steps_24h = _partial_run_seconds(24 * 3600.0)
    print(f"24 h mission at {STEP_S} s ({steps_24h} steps) : {mission_24h:.3f} s (target < 0.5 s)")

    m = _yoyo(3600.0)
    rng = np.random.default_rng(0)
    batch = [ModelExtensions.from_units({"elevator_offset": rng.uniform(-3, 3), "elevator_lag": rng.uniform(0, 1.5),
                                         "cg_x_offset": rng.uniform(-0.004, 0.004),
                                         "pitch_damping_scale": rng.uniform(0.5, 2.0)})
             for _ in range(64)]
    simulate_windows(vehicle, m.controls, m.measured, extensions=batch[:2])
    start = time.perf_counter()
    simulate_windows(vehicle, m.controls, m.measured, extensions=batch)
    batch64 = time.perf_counter() - start
    print(f"batch of 64 parameter sets x 1 h, 240 s windows : {batch64:.3f} s (target < 2 s), "
          f"{64 * steps_1h / batch64:,.0f} steps/s")
    return {"steps_per_s_compiled": round(compiled), "steps_per_s_python": round(python),
            "ratio": round(compiled / python, 1), "mission_24h_s": round(mission_24h, 4),
            "batch64_1h_s": round(batch64, 4)}


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports kilobytes


def _synthesise(hours: float, out: str, effects: str) -> dict:
    from pipeline.synth import EffectsRequest, MissionSpec, load_synth_settings, synthesise_mission

    fixed = json.loads(effects)
    spec = MissionSpec(load_vehicle_config(default_vehicle_path()), 1.7e9, hours * 3600.0, load_synth_settings(),
                       EffectsRequest(fixed=fixed))
    start = time.perf_counter()
    mission = synthesise_mission(spec, out, np.random.default_rng(1))
    return {"log": str(mission.log_path), "seconds": time.perf_counter() - start, "peak_rss": _peak_rss_bytes()}


def _ingest(log: str, out: str) -> dict:
    from pipeline.archive import build_tables, read_log, write_tables

    start = time.perf_counter()
    tables = build_tables(read_log(log))
    write_tables(tables, out)
    return {"seconds": time.perf_counter() - start, "peak_rss": _peak_rss_bytes(), "rows": len(tables.state)}


def _read_only(log: str) -> dict:
    """The floor under ingestion: every variable of the file loaded into memory with netCDF4, nothing else."""
    import netCDF4

    start = time.perf_counter()
    with netCDF4.Dataset(log) as dataset:
        groups = [dataset, *dataset.groups.values()]
        samples = sum(var[:].size for group in groups for var in group.variables.values())
    return {"seconds": time.perf_counter() - start, "peak_rss": _peak_rss_bytes(), "samples": samples}


def bench_ingest(days: float = 21.0) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        synth = _child("_synth", str(days * 24), tmp, "{}")
        size = os.path.getsize(synth["log"])
        print(f"synthesised a {days:g}-day mission (attitude 10 Hz, the rest 2.5 Hz): {size / 2**30:.2f} GiB .nc4 "
              f"in {synth['seconds']:.1f} s")
        read = _child("_read", synth["log"])
        ingest = _child("_ingest", synth["log"], tmp)
    gib = 2**30
    print(f"baseline, netCDF4 load of every variable : {read['seconds']:.1f} s, peak RSS {read['peak_rss'] / gib:.2f} GiB "
          f"({read['samples']:,} samples)")
    print(f"ingest to Parquet state/control tables  : {ingest['seconds']:.1f} s (target < 60 s), peak RSS "
          f"{ingest['peak_rss'] / gib:.2f} GiB (target < 3 GiB), {ingest['rows']:,} rows at 0.4 s")
    print(f"ratio ingest / load : time {ingest['seconds'] / read['seconds']:.1f}x, memory "
          f"{ingest['peak_rss'] / read['peak_rss']:.1f}x")
    return {"ingest_s": round(ingest["seconds"], 2), "ingest_peak_rss_gib": round(ingest["peak_rss"] / gib, 3),
            "read_s": round(read["seconds"], 2), "read_peak_rss_gib": round(read["peak_rss"] / gib, 3)}


def bench_diagnose(hours: float = 6.0, offset_deg: float = -1.9) -> dict[str, float]:
    from pipeline.archive import build_tables, read_log
    from pipeline.calibrate import WindowProblem, select_windows
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_mission
    from pipeline.diagnose.selection import Cause
    from pipeline.mission_data import mission_data

    vehicle = load_vehicle_config(default_vehicle_path())
    settings = load_calibration_settings()
    with tempfile.TemporaryDirectory() as tmp:
        synth = _child("_synth", str(hours), tmp, json.dumps({"elevator_offset": offset_deg}))
        tables = build_tables(read_log(synth["log"]))
    start = time.perf_counter()
    diagnosis = diagnose_mission(tables, vehicle, settings)
    ours = time.perf_counter() - start
    named = ", ".join(f"{c['name']} {c['estimate']:.3f} {c['unit']}" for c in map(Cause.as_json, diagnosis.causes)) or "nothing"
    print(f"{hours:g} h mission, hidden elevator offset {offset_deg} deg")
    print(f"calibrate + diagnose (all 7 extensions, selection, intervals): {ours:.1f} s (target < 60 s); named {named}")

    # The reference's method (Appendix C): elevator offset alone, one simulation per grid point.
    data = mission_data(tables, vehicle, settings)
    windows = select_windows(data, settings)
    problem = WindowProblem(vehicle, data, windows.fit_starts, windows.length, ["elevator_offset"], settings)
    grid_deg = np.arange(-5.0, 5.0 + 1e-9, 0.025)
    start = time.perf_counter()
    costs = [float(r @ r) for r in (problem.residual(np.radians([value])) for value in grid_deg)]
    grid_s = time.perf_counter() - start
    best = float(grid_deg[int(np.argmin(costs))])
    print(f"reference method, grid search of elevator offset at 0.025 deg ({grid_deg.size} simulations): {grid_s:.1f} s, "
          f"offset {best:.3f} deg")
    print(f"ratio grid search / full diagnosis : {grid_s / ours:.2f}x")
    return {"diagnose_s": round(ours, 2), "grid_search_s": round(grid_s, 2), "ratio": round(grid_s / ours, 2)}


def _synthesise_second_plant(hours: float, out: str, seed: str) -> dict:
    from pipeline.synth.second_plant_mission import synthesise_second_plant_mission

    start = time.perf_counter()
    mission = synthesise_second_plant_mission(out, duration_s=hours * 3600.0, seed=int(seed))
    return {"log": str(mission.log_path), "seconds": time.perf_counter() - start}


def _log_tables(path: str):
    """A log file's vehicle configuration and tables, as `diagnose` builds them."""
    from pipeline.archive import identify_log, log_entry
    from pipeline.runner import mission_vehicle, tabulate

    log = identify_log(log_entry(path))
    vehicle = mission_vehicle(log.vehicle)
    return vehicle, tabulate(log, vehicle)


def bench_identify(hours: float = 6.0, seed: int = 2026) -> dict[str, Any]:
    """Identification + diagnosis of a second-plant mission (`pipeline.synth.second_plant`: a Gazebo-like
    Tethys written apart from the fitted model), beside the current diagnosis of the same log in the same
    run: the catalogue on the vehicle file's model, which is what ``diagnose`` did before adequacy and
    structure."""
    from pipeline.calibrate import WindowProblem
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_prepared, prepare_log
    from pipeline.diagnose.analysis import window_residuals
    from pipeline.diagnose.selection import forward_selection

    settings = load_calibration_settings()
    with tempfile.TemporaryDirectory() as tmp:
        synth = _child("_synth2", str(hours), tmp, str(seed))
        vehicle, tables = _log_tables(synth["log"])
    print(f"{hours:g} h second-plant mission (configs/plants/gazebo_tethys.yaml, seed {seed}, no hidden effect), "
          f"synthesised in {synth['seconds']:.0f} s; diagnosed from {vehicle.files[-1].name}")
    prepared = prepare_log(tables, vehicle, settings)
    windows = prepared.windows
    print(f"windows: {windows.fit_starts.size} fitted, {windows.heldout_starts.size} held out, "
          f"{windows.length * prepared.data.controls.dt:.0f} s each")
    start, cpu = time.perf_counter(), time.process_time()
    selection = forward_selection(vehicle, prepared.data, windows.fit_starts, windows.length, settings)
    current, current_cpu = time.perf_counter() - start, time.process_time() - cpu
    problem = WindowProblem(vehicle, prepared.data, windows.heldout_starts, windows.length, selection.final.fit.names,
                            settings)
    baseline = window_residuals(problem, problem.neutral).pitch_rmse_deg
    current_rmse = window_residuals(problem, selection.final.fit.values).pitch_rmse_deg
    named = ", ".join(f"{c.name} {c.as_json()['estimate']:.3g} {c.unit}" for c in selection.causes) or "nothing"
    print(f"current diagnosis (catalogue on the file's model): {current:.1f} s wall, {current_cpu:.1f} s CPU; "
          f"held-out pitch RMSE "
          f"{baseline:.2f} -> {current_rmse:.2f} deg; named {named}; at a bound: "
          f"{[c.name for c in selection.at_bound] or 'none'}")
    start, cpu = time.perf_counter(), time.process_time()
    (diagnosis,) = diagnose_prepared([prepared], vehicle, settings)
    ours, ours_cpu = time.perf_counter() - start, time.process_time() - cpu
    d = diagnosis.as_json()
    named = ", ".join(f"{c['name']} {c['estimate']:.3g} {c['unit']}" for c in d["causes"]) or "nothing"
    held = d["heldout"]
    after = held.get("pitch_rmse_deg_after", math.nan)
    print(f"adequacy + structure identification + diagnosis: {ours:.1f} s wall, {ours_cpu:.1f} s CPU (target < 60 s "
          f"on one core); verdict "
          f"{d['adequacy']['verdict']}; held-out pitch RMSE {held.get('pitch_rmse_deg_before', math.nan):.2f} -> "
          f"{after:.2f} deg (pitch noise floor {d['adequacy']['evidence']['noise_floor_deg']:.3f} deg, with the speed's "
          f"noise {d['adequacy']['evidence']['noise_floor_with_speed_deg']:.3f} deg); named {named}")
    for e in d["structure"]:
        print(f"  {e['name']:>16} {e['prior']['centre']:>10.4g} -> {e['estimate']:>10.4g} {e['unit']:<8} "
              f"95 % [{e['ci95'][0]:.4g}, {e['ci95'][1]:.4g}]{' at a bound' if e['at_bound'] else ''}")
    print(f"  basis of the file-model evidence: {d['adequacy'].get('before_structure_basis', 'n/a')}")
    return {"hours": hours, "current_s": round(current, 2), "current_cpu_s": round(current_cpu, 2),
            "identify_s": round(ours, 2), "identify_cpu_s": round(ours_cpu, 2),
            "current_rmse_deg": round(current_rmse, 3), "identified_rmse_deg": round(after, 3),
            "noise_floor_deg": round(d["adequacy"]["evidence"]["noise_floor_deg"], 4),
            "noise_floor_with_speed_deg": round(d["adequacy"]["evidence"]["noise_floor_with_speed_deg"], 4),
            "verdict": d["adequacy"]["verdict"], "target_s": 60, "met_cpu": bool(ours_cpu < 60)}


def _reference_vehicle(references: int, hours: float, seed: int, folder: Path, sweep: bool, buoyancy_sweep: bool):
    """The vehicle as ``lrauv-fdd diagnose --report`` identifies it from ``references`` effect-free second-plant
    missions given together (`pipeline.diagnose.structure.write_identified_vehicle`, in ``folder``), read back as
    ``diagnose --vehicle`` reads it; the file's model where it is adequate on them."""
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_missions
    from pipeline.diagnose.structure import write_identified_vehicle
    from pipeline.synth import load_synth_settings
    from pipeline.synth.second_plant import load_plant_config
    from pipeline.synth.second_plant_mission import synthesise_plant_mission

    plant, synth, rng, tables = load_plant_config(), load_synth_settings(), np.random.default_rng(seed), []
    for k in range(references):
        mission = synthesise_plant_mission(plant, folder / f"reference{k}", np.random.default_rng(int(rng.integers(2**32))),
                                           start_s=1.6e9 + k * 86400.0, duration_s=hours * 3600.0, settings=synth,
                                           speed_sweep=sweep, buoyancy_sweep=buoyancy_sweep)
        vehicle, log_tables = _log_tables(str(mission.log_path))
        tables.append(log_tables)
    diagnoses = diagnose_missions(tables, vehicle, load_calibration_settings())
    for d in (diagnosis.as_json() for diagnosis in diagnoses):
        print(f"reference {d['mission']}: verdict {d['adequacy']['verdict']}, held-out "
              f"{d['adequacy']['evidence']['rmse_to_floor_with_speed']:.2f}x the floor with the speed's noise", flush=True)
    identified = diagnoses[0].structure
    if identified is None:
        return vehicle
    return load_vehicle_config(write_identified_vehicle(identified, vehicle, folder / f"{vehicle.name}.identified.yaml"))


def bench_seeds(hours: float = 2.0, count: int = 10, seed: int = 2027, references: int = 0,
                sweep: bool = False, buoyancy_sweep: bool = False) -> dict[str, Any]:
    """Issue 11's criteria on second-plant missions, from the default tethys.yaml: ``count`` missions with one
    catalogue effect hidden (kind uniform over the catalogue, size from ``configs/synth.yaml``'s prior), the
    effect named within 25 %; ``count`` with none, no catalogue cause named; every one's held-out pitch RMSE
    against 1.5 times its noise floor, the pitch noise's and the one with the logged speed's noise too
    (`pipeline.diagnose.adequacy.floor_with_speed`). The truth stays here: the diagnosis sees the tables only.

    With ``references`` > 0 the same missions are diagnosed from the vehicle file identified from that many
    further effect-free missions of the plant (their own generator, `_reference_vehicle`): a vehicle engineer's
    commissioning logs, then ``diagnose --vehicle`` on each deployment; with ``sweep`` those fly every speed level
    for an equal share (`pipeline.synth.flight.draw_flight_plan`), with ``buoyancy_sweep`` every buoyancy-engine
    setting of ``plan.buoyancy_sweep_cc``. Each mission's held-out windows beyond the
    envelope the structure was identified over (`pipeline.diagnose.envelope`) are counted apart, and so is a hidden
    effect not named but reported as not told apart from the structure (``confounded_with_structure``,
    ``absorbed_by_structure``): from its own log alone that is the honest answer, and it is not a miss without a
    word."""
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_missions
    from pipeline.synth import EffectsRequest, load_synth_settings
    from pipeline.synth.second_plant import load_plant_config
    from pipeline.synth.second_plant_mission import synthesise_plant_mission
    from pipeline.vehicle.extensions import CATALOGUE

    settings, synth, plant = load_calibration_settings(), load_synth_settings(), load_plant_config()
    rng = np.random.default_rng(seed)
    named = in_class = quiet = near_floor = near_speed_floor = 0
    far_and_outside = []  # per mission beyond 1.5x the floor: whether any held-out window flew beyond the envelope
    start = time.perf_counter()
    keep = tempfile.TemporaryDirectory()
    reference = (_reference_vehicle(references, hours, seed + 1, Path(keep.name), sweep, buoyancy_sweep)
                 if references else None)
    for index in range(2 * count):
        kind = str(rng.choice([spec.name for spec in CATALOGUE])) if index < count else None
        request = EffectsRequest(drawn=frozenset({kind})) if kind else EffectsRequest()
        with tempfile.TemporaryDirectory() as tmp:
            mission = synthesise_plant_mission(plant, tmp, np.random.default_rng(int(rng.integers(2**32))),
                                               start_s=1.7e9, duration_s=hours * 3600.0, settings=synth,
                                               hidden_effects=request)
            vehicle, tables = _log_tables(str(mission.log_path))
        (diagnosis,) = diagnose_missions([tables], reference or vehicle, settings)
        d = diagnosis.as_json()
        causes = {c["name"]: c["estimate"] for c in d["causes"]}
        twins = {c["name"]: c for c in d["confounded_with_structure"]}
        confounded = ", ".join(f"{n} {c['estimate']:.3g} ~ {' ~ '.join(c['class'])}" for n, c in twins.items())
        absorbed = [a["name"] for a in d["absorbed_by_structure"]]
        untested = f"; untested, taken in by the structure identified with this log: {', '.join(absorbed)}" if absorbed else ""
        uncertain = ", ".join(f"{c['name']} {c['estimate']:.3g} [{c['ci95'][0]:.3g}, {c['ci95'][1]:.3g}]"
                              for c in d["within_uncertainty"])
        truth = mission.extensions.in_units().get(kind) if kind else None
        if kind:
            hit = kind in causes and abs(causes[kind] - truth) <= 0.25 * abs(truth)
            named += hit
            in_class += kind in twins or kind in absorbed
        else:
            hit = not causes
            quiet += hit
        evidence = d["adequacy"]["evidence"]
        ratio, speed_ratio = evidence["rmse_to_noise"], evidence["rmse_to_floor_with_speed"]
        near_floor += ratio <= 1.5
        near_speed_floor += speed_ratio <= 1.5
        envelope = d["envelope"]
        outside = envelope["heldout_windows_outside"] if envelope else 0
        if speed_ratio > 1.5:
            far_and_outside.append(outside > 0)
        beyond = (f"; {outside} of {envelope['heldout_windows']} held-out windows beyond the identified envelope "
                  f"({envelope['pitch_rmse_deg_outside']:.3f} deg there, {envelope['pitch_rmse_deg_inside'] or math.nan:.3f} "
                  "inside)" if outside else "")
        hidden = f"{kind} {truth:.3g}" if kind else "nothing"
        print(f"hidden {hidden}: named {', '.join(f'{n} {v:.3g}' for n, v in causes.items()) or 'nothing'} "
              f"({'right' if hit else 'wrong'}){f'; not told apart from the structure: {confounded}' if confounded else ''}"
              f"{untested}"
              f"{f'; within the uncertainty: {uncertain}' if uncertain else ''}; verdict {d['adequacy']['verdict']}; held-out RMSE "
              f"{d['heldout'].get('pitch_rmse_deg_after', math.nan):.3f} deg, {ratio:.1f}x the pitch noise, "
              f"{speed_ratio:.2f}x the floor with the speed's noise{beyond}", flush=True)
    keep.cleanup()
    source = f" from the vehicle identified from {references} reference missions" if references else ""
    print(f"{hours:g} h second-plant missions{source}: effect named within 25 % on {named}/{count} (issue 11: >= 8), reported "
          f"as not told apart from the structure on {in_class}, missed without a word on {count - named - in_class}; "
          f"no cause on {quiet}/{count} without one (>= 9), held-out "
          f"RMSE within 1.5x the pitch noise on {near_floor}/{2 * count}, within 1.5x the floor with the speed's noise on "
          f"{near_speed_floor}/{2 * count}"
          + (f"; of the {len(far_and_outside)} beyond it, {sum(far_and_outside)} flew held-out windows beyond the "
             "envelope the structure was identified over" if references and far_and_outside else ""))
    return {"hours": hours, "seed": seed, "references": references, "sweep": sweep,
            "buoyancy_sweep": buoyancy_sweep, "named_within_25pct": named,
            "effect_in_a_structure_class": in_class, "effect_missed_unreported": count - named - in_class,
            "no_cause_without_effect": quiet,
            "rmse_within_1p5_noise": near_floor, "rmse_within_1p5_floor_with_speed": near_speed_floor,
            "beyond_1p5_floor_with_windows_outside_envelope": sum(far_and_outside), "missions": 2 * count, "seconds": round(time.perf_counter() - start, 1)}


def bench_disturbances(hours: float = 2.0, count: int = 2, seed: int = 2029) -> dict[str, Any]:
    """What keeps an identified second-plant model above its floor: effect-free missions with the plant's
    disturbances switched on one at a time, all together, and the pycnocline with and without the log's CTD
    (the CTD columns of the same tables emptied). Held-out pitch RMSE against the floor with the logged speed's
    noise, per mission."""
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_missions
    from pipeline.synth.second_plant import DISTURBANCES, write_plant_with
    from pipeline.synth.second_plant_mission import synthesise_second_plant_mission

    settings = load_calibration_settings()
    seeds = [int(s) for s in np.random.default_rng(seed).integers(0, 2**31, size=count)]
    cases = [("still water", frozenset(), True)] + [(f"{d} alone", frozenset({d}), True) for d in DISTURBANCES]
    cases += [("pycnocline alone, CTD emptied", frozenset({"pycnocline"}), False),
              ("all", frozenset(DISTURBANCES), True), ("all, CTD emptied", frozenset(DISTURBANCES), False)]
    out: dict[str, list[float]] = {}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for case, (label, disturbances, ctd) in enumerate(cases):
            ratios = []
            folder = os.path.join(tmp, f"case{case}")
            plant = write_plant_with(disturbances, os.path.join(tmp, f"plant{case}.yaml"))
            for k, mission_seed in enumerate(seeds):
                mission = synthesise_second_plant_mission(folder, duration_s=hours * 3600.0, seed=mission_seed,
                                                          start_s=1.7e9 + 86400.0 * k, plant_file=plant)
                vehicle, tables = _log_tables(str(mission.log_path))
                if not ctd:
                    tables.state["temperature"] = tables.state["salinity"] = math.nan
                (diagnosis,) = diagnose_missions([tables], vehicle, settings)
                evidence = diagnosis.as_json()["adequacy"]["evidence"]
                ratios.append(round(evidence["rmse_to_floor_with_speed"], 3))
                print(f"{label}: seed {mission_seed}, held-out {evidence['heldout_pitch_rmse_deg']:.3f} deg, "
                      f"{evidence['rmse_to_floor_with_speed']:.2f}x the floor with the speed's noise "
                      f"({evidence['noise_floor_with_speed_deg']:.3f} deg)", flush=True)
            out[label] = ratios
    for label, ratios in out.items():
        print(f"{label:>32}: {', '.join(f'{r:.2f}' for r in ratios)}x the floor")
    return {"hours": hours, "seeds": seeds, "rmse_to_floor_with_speed": out,
            "seconds": round(time.perf_counter() - start, 1)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.bench")
    parser.add_argument("which", choices=["simulate", "ingest", "diagnose", "identify", "seeds", "disturbances", "_plain",
                                          "_synth", "_synth2", "_ingest", "_read"])
    parser.add_argument("args", nargs="*")
    parser.add_argument("--references", type=int, default=0,
                        help="seeds: diagnose from the vehicle identified from this many effect-free missions")
    parser.add_argument("--seed", type=int, default=2027, help="seeds: the generator of the missions' draws")
    parser.add_argument("--sweep", action="store_true",
                        help="seeds: the reference missions fly every speed level (a commissioning speed sweep)")
    parser.add_argument("--buoyancy-sweep", action="store_true",
                        help="seeds: the reference missions fly every buoyancy-engine setting of "
                             "plan.buoyancy_sweep_cc (a commissioning buoyancy sweep)")
    args = parser.parse_args(argv)
    internal = {"_plain": lambda a: _partial_run_seconds(float(a[0])), "_synth": lambda a: _synthesise(float(a[0]), a[1], a[2]),
                "_synth2": lambda a: _synthesise_second_plant(float(a[0]), a[1], a[2]),
                "_ingest": lambda a: _ingest(a[0], a[1]), "_read": lambda a: _read_only(a[0])}
    public = {"simulate": bench_simulate, "ingest": bench_ingest, "diagnose": bench_diagnose, "identify": bench_identify,
              "seeds": lambda: bench_seeds(seed=args.seed, references=args.references, sweep=args.sweep,
                                             buoyancy_sweep=args.buoyancy_sweep), "disturbances": bench_disturbances}
    result = internal[args.which](args.args) if args.which in internal else public[args.which]()
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
