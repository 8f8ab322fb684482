"""Runs whose worker process died (``kill -9``, an out-of-memory kill, a power cut) are failed and their pool
slots freed, so that they never hold a ``calibration`` slot or block the pooled refit for ever.

A run's worker is the process that emitted its ``RUN_START`` event (every Dagster event records its pid).
`LocalRunLauncher` lets the daemon's run monitoring ask whether that process is alive (the default launcher
cannot say, so a killed run stayed STARTED); `fail_dead_runs` does the same where no daemon runs (the main
job). Process ids are local: this is for the single-host instance of ``configs/dagster/dagster.yaml``; on a
cluster the Kubernetes launcher checks its Jobs itself.
"""
from __future__ import annotations

import dagster as dg
from dagster._core.launcher import CheckRunHealthResult, WorkerStatus  # the launcher API has no public alias

from pipeline.atomic import process_alive


def run_worker_pid(instance: dg.DagsterInstance, run_id: str) -> int | None:
    """The pid of the process that started the run; None before it started."""
    records = instance.get_records_for_run(run_id, of_type=dg.DagsterEventType.RUN_START, limit=1).records
    event = records[0].event_log_entry.dagster_event if records else None
    return event.pid if event is not None else None


def worker_alive(instance: dg.DagsterInstance, run_id: str) -> bool | None:
    """Whether the run's worker process is alive; None when the run has not started."""
    pid = run_worker_pid(instance, run_id)
    return None if pid is None else process_alive(pid)


def dead_runs(instance: dg.DagsterInstance, job_name: str | None = None) -> list[dg.DagsterRun]:
    """STARTED runs (of ``job_name``, or of any job) whose worker process is gone."""
    started = instance.get_runs(dg.RunsFilter(job_name=job_name, statuses=[dg.DagsterRunStatus.STARTED]))
    return [run for run in started if worker_alive(instance, run.run_id) is False]


def fail_dead_runs(instance: dg.DagsterInstance) -> list[str]:
    """Mark every dead run failed and free its concurrency (pool) slots; the ids of the runs failed."""
    failed = []
    for run in dead_runs(instance):
        instance.report_run_failed(run, f"run worker (pid {run_worker_pid(instance, run.run_id)}) is gone: killed?")
        instance.event_log_storage.free_concurrency_slots_for_run(run.run_id)
        failed.append(run.run_id)
    return failed


class LocalRunLauncher(dg.DefaultRunLauncher):
    """The default launcher, whose run workers' health the daemon's run monitoring can check."""

    @property
    def supports_check_run_worker_health(self) -> bool:
        return True

    def check_run_worker_health(self, run: dg.DagsterRun) -> CheckRunHealthResult:
        alive = worker_alive(self._instance, run.run_id)
        if alive is None:
            return CheckRunHealthResult(WorkerStatus.UNKNOWN, "the run has not started")
        if alive:
            return CheckRunHealthResult(WorkerStatus.RUNNING)
        return CheckRunHealthResult(WorkerStatus.FAILED, f"run worker pid {run_worker_pid(self._instance, run.run_id)} "
                                                         "is gone")
