"""The main job until the Dagster pipeline exists.

First a check of the vehicle model a vehicle engineer makes first: that it trims where the reference's
own simulator trims, how fast a long mission simulates, and how strongly each named model extension moves
the pitch. Then the archive: the bundled demo archive is synthesised on first run, every mission ingested
and diagnosed (each step reused when its output exists), and a summary printed per mission.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from pipeline.manoeuvres import constant_manoeuvre, yoyo_manoeuvre
from pipeline.simulate import DEFAULT_FORCED_STATES, simulate, simulate_windows
from pipeline.vehicle.config import VehicleConfig, vehicle_for
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions
from pipeline.vehicle.model import STATE_INDEX

THETA = STATE_INDEX["theta"]
REFERENCE_TRIM_DEG = {"battery 0 (drop weight aft)": 16.31, "x_G = 0": 8.85}
"""Pitch at 600 s of the reference's MATLAB simulator, elevator -1 deg, u = 1 m/s
(shared/notes/diagnosis-methods.md)."""
TYPICAL_SIZE = {"elevator_offset": 1.0, "elevator_backlash": 1.0, "elevator_lag": 1.0, "buoyancy_offset": 0.5,
                "cg_x_offset": 0.002, "pitch_damping_scale": 2.0, "lift_slope_scale": 0.6}


def _trim_deg(vehicle: VehicleConfig) -> float:
    m = constant_manoeuvre(vehicle.coefficients, 600.0, 0.4, elevator_deg=-1.0, speed=1.0)
    states = simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=DEFAULT_FORCED_STATES)
    return math.degrees(states[-1, THETA])


def run_demo(vehicle: VehicleConfig) -> None:
    print(f"vehicle: {vehicle.name} ({', '.join(str(f) for f in vehicle.files)})\n")
    print("1. Trim against the reference's simulator (elevator -1 deg, u forced to 1 m/s, 600 s)")
    for label, cfg in (("battery 0 (drop weight aft)", vehicle), ("x_G = 0", vehicle.replace(drop_weight_mass=0.0))):
        ours = _trim_deg(cfg)
        ref = REFERENCE_TRIM_DEG[label]
        print(f"   {label:30s} ours {ours:7.3f} deg   reference {ref:6.2f} deg   difference {ours - ref:+.3f} deg")

    print("\n2. A 6 h open-loop yo-yo, u/p/phi forced, 240 s windows (multiple shooting)")
    m = yoyo_manoeuvre(vehicle.coefficients, 6 * 3600.0, 0.4)
    start = time.perf_counter()
    truth = simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=DEFAULT_FORCED_STATES)
    elapsed = time.perf_counter() - start
    theta = np.degrees(truth[:, THETA])
    print(f"   {m.controls.n - 1} RK4 steps in {elapsed:.3f} s ({(m.controls.n - 1) / elapsed:,.0f} steps/s); "
          f"pitch {theta.min():+.1f} .. {theta.max():+.1f} deg")

    print("\n3. What each model extension does to pitch on that yo-yo (windowed, vs the baseline model)")
    sets = [ModelExtensions()] + [ModelExtensions(**{spec.name: TYPICAL_SIZE[spec.name]}) for spec in CATALOGUE]
    start = time.perf_counter()
    runs = simulate_windows(vehicle, m.controls, truth, extensions=sets).states
    elapsed = time.perf_counter() - start
    base = np.degrees(runs[0, :, THETA])
    for spec, run in zip(CATALOGUE, runs[1:]):
        diff = np.degrees(run[:, THETA]) - base
        print(f"   {spec.name:20s} {TYPICAL_SIZE[spec.name]:>6g} {spec.unit:3s}  pitch RMS change "
              f"{np.sqrt(np.mean(diff ** 2)):6.2f} deg, max {np.max(np.abs(diff)):6.2f} deg")
    print(f"   ({len(sets)} parameter sets over the 6 h record in one batched call: {elapsed:.3f} s)")


def run_archive_demo(vehicle: VehicleConfig, data_dir: Path) -> None:
    """Synthesise (if absent), ingest and diagnose the demo archive under ``data_dir``; print a summary."""
    from pipeline.archive import discover_logs, ingest_logs, read_tables
    from pipeline.archive.tables import table_paths
    from pipeline.calibrate import load_calibration_settings
    from pipeline.diagnose import diagnose_mission, write_calibrated_model
    from pipeline.diagnose.report import write_report
    from pipeline.errors import LrauvFddError
    from pipeline.synth import demo_definition_path, synthesise_archive

    archive, tables_dir, reports = data_dir / "demo_archive", data_dir / "tables", data_dir / "diagnosis"
    if not (archive / "faults.csv").exists():
        print(f"\n4. Synthesising the demo archive into {archive} ...", flush=True)
        synthesise_archive(demo_definition_path(), archive)
    else:
        print(f"\n4. Demo archive: {archive} (already synthesised)")
    entries = discover_logs(archive)
    missing = [e.path for e in entries if not table_paths(tables_dir, e.mission_id)[1].exists()]
    if missing:
        failed = [o for o in ingest_logs(missing, tables_dir, faults_csv=archive / "faults.csv") if not o.ok]
        for outcome in failed:
            print(f"   ingest failed: {outcome.error}")
    settings = load_calibration_settings()
    print(f"\n5. Diagnosis of {len(entries)} missions (reports in {reports})")
    print(f"   {'mission':40s} {'vehicle':8s} {'windows':>7s}  {'pitch RMSE before -> after':>26s}  causes named")
    for entry in entries:
        summary_path = reports / f"{entry.mission_id}.json"
        if not summary_path.exists():
            try:
                tables = read_tables(*table_paths(tables_dir, entry.mission_id))
                mission_vehicle = vehicle_for(entry.vehicle, vehicle)
                diagnosis = diagnose_mission(tables, mission_vehicle, settings)
            except LrauvFddError as exc:
                print(f"   {entry.mission_id:40s} error: {exc}")
                continue
            write_report(diagnosis, reports)
            write_calibrated_model(diagnosis, reports, code_version="demo")
            summary_path.write_text(json.dumps(diagnosis.as_json(), indent=1))
        d = json.loads(summary_path.read_text())
        held = d["heldout"]
        causes = ", ".join(f"{c['name']} {c['estimate']:.3g} {c['unit']}" for c in d["causes"]) or "none"
        classes = "".join(f" [cannot tell apart: {' ~ '.join(c)}]" for c in d["equivalence_classes"])
        print(f"   {d['mission']:40s} {entry.vehicle or '?':8s} {d['windows_used']:7d}  "
              f"{held['pitch_rmse_deg_before']:10.2f} -> {held['pitch_rmse_deg_after']:5.2f} deg       {causes}{classes}",
              flush=True)
    print(f"\n   The hidden truth of each mission is in {archive / 'truth'} (never read by the pipeline).")
