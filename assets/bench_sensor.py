"""Archive-sensor benchmark: N real logs registered and looked at by `archive_sensor`, as the daemon ticks it.

    python -m assets.bench_sensor                 # 1,000 logs
    python -m assets.bench_sensor --logs 200 --seconds 60

One short mission is synthesised and its log copied N times into an MBARI-layout archive, one hour apart
(the mission id is ``<vehicle>_<log stem>``, from the path, so every copy is a mission of its own). On a
fresh persistent instance (a temporary DAGSTER_HOME with the project's dagster.yaml) it times the ticks of
the code location's own sensor: the first (N new logs: N runs requested), registering the partitions it asks
for, a second with nothing changed (with the first tick's cursor), one with no cursor (the sensor switched
on after the main job registered the logs), and one after a log whose raw_log is materialised was replaced by a
corrected copy (one run). The runs themselves are not launched. The last line is JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HOUR_S = 3600.0
TARGET_S = 10.0
"""Issue 14: registering 1,000 logs and one sensor tick over them in under 10 s."""


def synthesise_copies(root: Path, count: int, seconds: float, seed: int) -> list[Path]:
    """One short mission synthesised beside the archive, its log copied ``count`` times into it."""
    from assets.settings import load_dagster_settings
    from pipeline.synth import EffectsRequest, MissionSpec, load_synth_settings, synthesise_mission
    from pipeline.synth.mission import log_path
    from pipeline.vehicle.config import load_vehicle_config

    vehicle = load_vehicle_config(load_dagster_settings().vehicles_folder / "tethys.yaml")
    start_s = 1.7e9
    spec = MissionSpec(vehicle, start_s, seconds, load_synth_settings(), EffectsRequest(), ())
    source = synthesise_mission(spec, root.parent / "source", np.random.default_rng(seed)).log_path
    copies = []
    for i in range(count):
        target = log_path(root, vehicle.name, start_s + i * HOUR_S, start_s + i * HOUR_S + seconds)
        target.parent.mkdir(parents=True, exist_ok=True)
        copies.append(Path(shutil.copyfile(source, target)))
    return copies


def corrected(log: Path) -> None:
    """Rename a copy of the log with one more global attribute over it, as an archive sync delivers a fix."""
    import netCDF4

    copy = log.with_name(f".{log.name}")
    shutil.copyfile(log, copy)
    with netCDF4.Dataset(copy, "a") as dataset:
        dataset.setncattr("history", "corrected")
    os.replace(copy, log)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m assets.bench_sensor", description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=int, default=1000)
    parser.add_argument("--seconds", type=float, default=120.0, help="length of the synthesised mission [s]")
    parser.add_argument("--seed", type=int, default=20261216)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="lrauv-bench-sensor-") as tmp:
        work = Path(tmp)
        os.environ.update(DAGSTER_HOME=str(work / "dagster_home"), LRAUV_FDD_ARCHIVE=str(work / "archive"),
                          LRAUV_FDD_STORE=str(work / "store"), LRAUV_FDD_MLFLOW_URI=f"sqlite:///{work / 'mlflow.db'}")
        import dagster as dg

        from assets.definitions import defs
        from assets.main_job import prepare_home
        from assets.settings import load_dagster_settings
        from pipeline.archive import log_entry

        prepare_home(load_dagster_settings())
        started = time.perf_counter()
        logs = synthesise_copies(work / "archive", args.logs, args.seconds, args.seed)
        print(f"archive: {len(logs)} copies of a {args.seconds:g} s mission ({logs[0].stat().st_size / 1e3:.0f} kB) "
              f"in {time.perf_counter() - started:.0f} s", flush=True)
        definitions = defs()
        sensor = definitions.resolve_sensor_def("archive_sensor")
        figures: dict[str, float] = {}

        def tick(key: str, label: str, instance: dg.DagsterInstance, cursor: str | None) -> dg.SensorResult:
            context = dg.build_sensor_context(instance=instance, cursor=cursor, resources=definitions.resources,
                                              definitions=definitions)
            started = time.perf_counter()
            result = sensor(context)
            figures[key] = round(time.perf_counter() - started, 3)
            figures[key.replace("_s", "_runs")] = len(result.run_requests or [])
            print(f"   {label:26s} {figures[key]:7.3f} s   {len(result.run_requests or [])} run(s) requested", flush=True)
            return result

        with dg.DagsterInstance.get() as instance:
            first = tick("first_tick_s", "first tick", instance, None)
            started = time.perf_counter()
            for request in first.dynamic_partitions_requests:
                instance.add_dynamic_partitions(request.partitions_def_name, list(request.partition_keys))
            figures["register_s"] = round(time.perf_counter() - started, 3)
            print(f"   {'registering':26s} {figures['register_s']:7.3f} s   "
                  f"{len(instance.get_dynamic_partitions('missions'))} partitions", flush=True)
            unchanged = tick("unchanged_tick_s", "tick, nothing changed", instance, first.cursor)
            tick("no_cursor_tick_s", "tick with no cursor", instance, None)
            dg.materialize(definitions.assets, instance=instance, resources=definitions.resources,
                           partition_key=log_entry(logs[0]).mission_id, selection=dg.AssetSelection.assets("raw_log"))
            corrected(logs[0])
            tick("replaced_tick_s", "tick, one log replaced", instance, unchanged.cursor)
        together = round(figures["first_tick_s"] + figures["register_s"], 3)
        summary = {"logs": len(logs), **figures, "register_and_first_tick_s": together,
                   "cursor_bytes": len(unchanged.cursor or ""), "target_s": TARGET_S}
        print(f"registering {len(logs)} logs and the first tick over them: {together:.2f} s (target < {TARGET_S:g} s); "
              f"cursor {summary['cursor_bytes']} bytes", flush=True)
        print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
