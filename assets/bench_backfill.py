"""Backfill benchmark: N synthesised missions of H hours through every asset, as the main job runs them.

    python -m assets.bench_backfill                      # 24 missions of 6 h (the backfill benchmark)
    python -m assets.bench_backfill --missions 4 --hours 1

Everything lives in a temporary folder (archive, DAGSTER_HOME with the project's dagster.yaml, store, MLflow
SQLite); missions alternate between the configured vehicles, with hidden effects drawn from their priors and
two faults each. Prints the wall time of the backfill (mission runs, ``--workers`` at a time, each run's
steps in its worker process) and of the pooled run, the per-mission run time, the compute inside it (the
diagnosis and residual steps) and the rest (overhead: run start, IO, the short steps), and the peak
resident memory. The last line is one JSON object.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


COMPUTE_STEPS = ("calibration_and_diagnosis", "simulated_pitch_and_residuals")
"""The steps whose time is the work of a mission run; the rest of a run's wall time is overhead."""


def synthesise_missions(root: Path, count: int, hours: float, seed: int) -> list[str]:
    from assets.settings import load_dagster_settings
    from pipeline.synth import EffectsRequest, FaultRequest, MissionSpec, load_synth_settings, synthesise_mission
    from pipeline.vehicle.config import load_vehicle_config

    folder = load_dagster_settings().vehicles_folder
    vehicles = [load_vehicle_config(path) for path in sorted(folder.glob("*.yaml"))]
    settings = load_synth_settings()
    streams = np.random.SeedSequence(seed).spawn(count)
    start_s, gap_s = 1.7e9, 1800.0
    ids = []
    for i, stream in enumerate(streams):
        spec = MissionSpec(vehicles[i % len(vehicles)], start_s, hours * 3600.0, settings,
                           EffectsRequest(draw_others=True), (FaultRequest("collision"), FaultRequest("elevator_stuck")),
                           name="Science/benchmark")
        ids.append(synthesise_mission(spec, root, np.random.default_rng(stream)).mission_id)
        start_s = spec.end_s + gap_s
    return ids


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m assets.bench_backfill", description=__doc__.splitlines()[0])
    parser.add_argument("--missions", type=int, default=24)
    parser.add_argument("--hours", type=float, default=6.0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="mission runs at once")
    parser.add_argument("--seed", type=int, default=20261213)
    parser.add_argument("--keep", type=Path, help="work in this folder (kept) instead of a temporary one")
    parser.add_argument("--engine", choices=("local", "dask"), default="local",
                        help="steps in each run's process (local) or on a Dask LocalCluster of --workers workers")
    parser.add_argument("--storage", choices=("sqlite", "postgres"), default="sqlite",
                        help="instance and MLflow in SQLite files, or in a PostgreSQL server (MLflow behind a server)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="lrauv-bench-") as tmp, contextlib.ExitStack() as services:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        home = work / "dagster_home"
        os.environ.update(DAGSTER_HOME=str(home), LRAUV_FDD_ARCHIVE=str(work / "archive"),
                          LRAUV_FDD_STORE=str(work / "store"), LRAUV_FDD_MLFLOW_URI=f"sqlite:///{work / 'mlflow.db'}")
        from assets.local_services import cluster_services  # assets/local_services.py: the servers, stopped on exit
        print(services.enter_context(cluster_services(work, args.engine, args.storage, args.workers)).describe())
        import dagster as dg

        from assets.main_job import materialise, materialise_pooled, prepare_home, register_missions
        from assets.settings import load_dagster_settings

        settings = load_dagster_settings()
        prepare_home(settings)
        started = time.perf_counter()
        ids = synthesise_missions(work / "archive", args.missions, args.hours, args.seed)
        synthesis_s = time.perf_counter() - started
        print(f"synthesised {len(ids)} missions of {args.hours:g} h in {synthesis_s:.0f} s", flush=True)
        with dg.DagsterInstance.get() as instance:
            register_missions(instance, settings)
            started = time.perf_counter()
            failed = materialise(ids, args.workers)
            backfill_s = time.perf_counter() - started
            started = time.perf_counter()
            pooled_ok = materialise_pooled()
            pooled_s = time.perf_counter() - started
            runs = instance.get_runs(dg.RunsFilter(job_name="mission_job"))
            durations = [r.end_time - r.start_time for r in (instance.get_run_record_by_id(run.run_id) for run in runs)
                         if r.start_time and r.end_time]
            compute_s = sum(step.end_time - step.start_time for run in runs
                            for step in instance.get_run_step_stats(run.run_id)
                            if step.step_key in COMPUTE_STEPS and step.start_time and step.end_time)
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # Linux: kilobytes
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    print(f"\nbackfill of {len(ids)} missions x {args.hours:g} h, {args.workers} runs at a time: {backfill_s:.0f} s wall "
          f"({backfill_s / len(ids):.1f} s per mission); failed: {len(failed)}")
    if durations:
        print(f"per-mission run: median {statistics.median(durations):.1f} s, max {max(durations):.1f} s")
    print(f"pooled run: {pooled_s:.0f} s ({'ok' if pooled_ok else 'FAILED'})")
    print(f"peak memory: this process {own:.2f} GiB, largest child process (a run) {child:.2f} GiB")
    overhead = 1.0 - compute_s / (backfill_s * min(args.workers, os.cpu_count() or 1))
    print(f"compute (diagnosis and residual steps): {compute_s:.0f} s; overhead: {overhead:.1%} of "
          f"{backfill_s:.0f} s x {min(args.workers, os.cpu_count() or 1)} cores")
    print(json.dumps({"missions": len(ids), "materialised": len(ids) - len(failed), "failed": len(failed),
                      "wall_s": round(backfill_s, 1), "compute_s": round(compute_s, 1),
                      "overhead_fraction": round(overhead, 3), "pooled_s": round(pooled_s, 1),
                      "engine": args.engine, "storage": args.storage, "peak_rss_gib": round(max(own, child), 2)}))
    return 0 if pooled_ok and not failed else 1


if __name__ == "__main__":
    sys.exit(main())
