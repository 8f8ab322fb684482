"""The main job (README command one): the demo archive through every asset, with a summary.

    python -m assets.main_job          # what `python3 tasks.py demo` runs

Sets up the persistent instance (``DAGSTER_HOME``, default ``data/dagster_home``), synthesises the bundled
demo archive when the archive folder holds no logs, registers every log as a ``missions`` partition,
materialises each mission that has no residuals yet (one run per mission, two at a time, each with the
steps in its process), then the pooled classifiers when any mission changed, and prints per mission the
named causes and pitch RMSE before/after, per classifier its leave-one-mission-out AUC beside the
reference's Table 3.4, and the commands that open the Dagster and MLflow UIs. A second run finds everything
materialised and only prints the summary.

One failing mission never stops the others: its failure is printed as one line and the pooled assets use
the missions that succeeded.
"""
from __future__ import annotations

import argparse
import ctypes
import multiprocessing
import os
import shutil
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Sequence

import dagster as dg

from assets.run_health import fail_dead_runs
from assets.settings import DagsterSettings, load_dagster_settings
from pipeline.errors import LrauvFddError

SUMMARY_WIDTH = 44


def mission_job_definition() -> dg.JobDefinition:
    """The per-mission job, reconstructable in a run's process (and by a multiprocess or Dask executor's)."""
    from assets.definitions import defs

    return defs().resolve_job_def("mission_job")


def pooled_job_definition() -> dg.JobDefinition:
    from assets.definitions import defs

    return defs().resolve_job_def("pooled_job")


def prepare_home(settings: DagsterSettings) -> Path:
    """``DAGSTER_HOME`` (the environment's, else the settings'), with the project's ``dagster.yaml`` in it."""
    home = Path(os.environ.get("DAGSTER_HOME") or settings.dagster_home)
    home.mkdir(parents=True, exist_ok=True)
    if not (home / "dagster.yaml").exists():
        shutil.copyfile(settings.instance_config, home / "dagster.yaml")
    os.environ["DAGSTER_HOME"] = str(home)
    return home


def ensure_archive(settings: DagsterSettings) -> None:
    from pipeline.archive import discover_logs
    from pipeline.synth import demo_definition_path, synthesise_archive

    root = settings.archive_root
    if root.is_dir() and discover_logs(root):
        print(f"archive: {root}", flush=True)
        return
    print(f"archive: synthesising the demo archive into {root} (about a minute) ...", flush=True)
    synthesise_archive(demo_definition_path(), root)


def configured(settings: DagsterSettings, name: str) -> dg.ConfigurableResource:
    """One resource of the code location with its configuration resolved, for use outside a run."""
    from assets.definitions import build_resources

    return build_resources(settings)[name].process_config_and_initialize()


def register_missions(instance: dg.DagsterInstance, settings: DagsterSettings) -> tuple[list[str], list[str]]:
    """Add a partition for every log not registered yet (what the archive sensor does on its tick); returns
    the registered missions and those the sensor would run (new logs, and logs replaced since their run)."""
    from assets.sensors import archive_requests

    result = archive_requests(instance, configured(settings, "archive"))
    for request in result.dynamic_partitions_requests or []:
        instance.add_dynamic_partitions(request.partitions_def_name, list(request.partition_keys))
    missions = list(instance.get_dynamic_partitions("missions"))
    print(f"missions registered: {len(missions)}", flush=True)
    return missions, [request.partition_key for request in result.run_requests or []]


def failure_line(result: dg.JobExecutionResult) -> str:
    """The first step failure of a run as one line (our failures already name the file and the problem)."""
    for event in result.all_events:
        if event.is_step_failure:
            error = event.step_failure_data.error
            while error.cause is not None and "Failure" not in error.cls_name:
                error = error.cause
            return " ".join(error.message.split()).removeprefix("dagster._core.definitions.events.Failure: ")
    return "run failed (see the Dagster UI)"


def run_job(job: str, partition: str | None = None) -> tuple[str, bool, str, float]:
    """One run of ``mission_job`` (for one partition) or ``pooled_job`` on the instance of ``DAGSTER_HOME``.

    Meant for a process of its own: the console output of its runs (every event, also kept in the UI) is
    appended to ``<DAGSTER_HOME>/main_job.log`` so that the main job prints only its summary.
    """
    log = Path(os.environ["DAGSTER_HOME"]) / "main_job.log"
    with log.open("a") as handle:
        os.dup2(handle.fileno(), sys.stdout.fileno())
        os.dup2(handle.fileno(), sys.stderr.fileno())
    tags = {"lrauv/main_job": "demo", **({"dagster/partition": partition} if partition else {})}
    definition = mission_job_definition if job == "mission_job" else pooled_job_definition
    started = time.perf_counter()
    with dg.DagsterInstance.get() as instance:
        result = dg.execute_job(dg.reconstructable(definition), instance, tags=tags)
        problem = "" if result.success else failure_line(result)
    return partition or job, result.success, problem, time.perf_counter() - started


PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal the kernel sends a process when its parent dies (Linux)."""


def die_with_parent(parent_pid: int) -> None:
    """Pool worker initializer: the worker, and the step processes of its run, end when the main job dies.

    The worker leads a process group of its own (its run's step processes are spawned into it); the kernel
    sends it SIGTERM when its parent dies (``PR_SET_PDEATHSIG``, Linux), and it then kills its whole group, so
    killing only the main job (even with SIGKILL) leaves no orphan step process.
    """
    os.setpgrp()
    signal.signal(signal.SIGTERM, lambda *_: os.killpg(0, signal.SIGKILL))
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os.killpg(0, signal.SIGKILL)


def _pool(workers: int) -> ProcessPoolExecutor:
    # each run in a process of its own: concurrent runs from threads of one process deadlock in the executor
    return ProcessPoolExecutor(max_workers=max(1, workers), mp_context=multiprocessing.get_context("spawn"),
                               initializer=die_with_parent, initargs=(os.getpid(),))


def materialise(missions: Sequence[str], workers: int) -> list[str]:
    """One run per mission, ``workers`` at a time; prints one line per mission; returns those that failed."""
    failed = []
    with _pool(workers) as pool:
        futures = [pool.submit(run_job, "mission_job", mission) for mission in missions]
        for future in as_completed(futures):
            mission, ok, problem, seconds = future.result()
            print(f"   {mission:{SUMMARY_WIDTH}s} {'done' if ok else 'FAILED'} in {seconds:5.1f} s"
                  + (f": {problem}" if problem else ""), flush=True)
            if not ok:
                failed.append(mission)
    return failed


def materialise_pooled() -> bool:
    with _pool(1) as pool:
        _, ok, problem, seconds = pool.submit(run_job, "pooled_job").result()
    print(f"   pooled classifiers {'done' if ok else 'FAILED'} in {seconds:.1f} s" + (f": {problem}" if problem else ""),
          flush=True)
    return ok


def latest_metadata(instance: dg.DagsterInstance, asset: str, partition: str | None = None) -> dict | None:
    """The metadata of an asset's (or one partition's) latest materialisation, as the UI shows it."""
    records_filter = dg.AssetRecordsFilter(dg.AssetKey(asset), asset_partitions=[partition] if partition else None)
    records = instance.fetch_materializations(records_filter, limit=1).records
    if not records:
        return None
    materialisation = records[0].event_log_entry.asset_materialization
    return {key: value.value for key, value in materialisation.metadata.items()}


def print_summary(instance: dg.DagsterInstance, missions: Sequence[str], settings: DagsterSettings) -> None:
    from assets.pooled_assets import classifier_asset_name
    from pipeline.classify import load_classifier_settings, ui_command

    print("\nPer mission (diagnosis; held-out pitch RMSE before -> after):")
    for mission in missions:
        meta = latest_metadata(instance, "diagnosis", mission)
        if meta is None:
            print(f"   {mission:{SUMMARY_WIDTH}s} not materialised")
            continue
        classes = meta["cannot tell apart"]
        print(f"   {mission:{SUMMARY_WIDTH}s} {meta['pitch RMSE before [deg]']:6.2f} -> "
              f"{meta['pitch RMSE after [deg]']:5.2f} deg   {meta['named causes']}"
              + ("" if classes == "none" else f" [cannot tell apart: {classes}]"))
    print("\nPer classifier (leave-one-mission-out; reference: Raanan et al. 2014, Table 3.4):")
    print(f"   {'indicator set':14s} {'AUC':>7s} {'Table 3.4':>9s} {'TPR':>7s} {'FPR':>7s} {'version':>8s}  champion")
    for indicator_set in load_classifier_settings().indicator_sets:
        meta = latest_metadata(instance, classifier_asset_name(indicator_set))
        if meta is None:
            print(f"   {indicator_set:14s} not materialised")
            continue
        reference = settings.reference_table.get(indicator_set, {}).get("auc")
        print(f"   {indicator_set:14s} {meta['AUC (leave-one-mission-out)']:7.4f} "
              f"{'—' if reference is None else f'{reference:.4f}':>9s} {meta['TPR']:7.4f} {meta['FPR']:7.4f} "
              f"{'v' + str(meta['model version']):>8s}  {'yes' if meta['champion'] else 'no'}")
    mlflow = configured(settings, "mlflow")
    print("\nOpen the UIs:")
    print(f"   Dagster: DAGSTER_HOME={os.environ['DAGSTER_HOME']} .venv/bin/dg dev -w workspace.yaml "
          f"-p {settings.dagster_ui_port}")
    print(f"   MLflow:  {ui_command(mlflow.tracking_uri, executable='.venv/bin/mlflow')} --port {settings.mlflow_ui_port}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m assets.main_job", description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="mission runs at once (default: one per core)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    try:
        settings = load_dagster_settings()
        home = prepare_home(settings)
        print(f"DAGSTER_HOME: {home}", flush=True)
        ensure_archive(settings)
        with dg.DagsterInstance.get() as instance:
            for run_id in fail_dead_runs(instance):  # no daemon here: the runs of a killed main job
                print(f"run {run_id}: its worker is gone (killed?): marked failed, its pool slots freed", flush=True)
            missions, requested = register_missions(instance, settings)
            from assets.schedules import unmaterialised_missions
            from assets.sensors import pooled_is_stale

            todo = unmaterialised_missions(instance)
            todo += [mission for mission in requested if mission not in todo]  # replaced logs
            if todo:
                print(f"materialising {len(todo)} mission(s), {args.workers} at a time ...", flush=True)
                materialise(todo, args.workers)
            else:
                print("every mission is materialised: reusing it", flush=True)
            if pooled_is_stale(instance):
                print("materialising the pooled classifiers ...", flush=True)
                materialise_pooled()
            print_summary(instance, missions, settings)
    except LrauvFddError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"\n(main job: {time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
