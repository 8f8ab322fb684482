"""Sensors: new logs in the archive become partitions and runs; new residuals trigger the pooled refit."""

from collections.abc import Callable

import dagster as dg

from assets.jobs import mission_job, pooled_job
from assets.partitions import MISSIONS, missions
from assets.resources import ArchiveResource
from assets.run_health import dead_runs
from assets.settings import DagsterSettings
from pipeline.archive import check_mission_id
from pipeline.errors import LrauvFddError

IN_PROGRESS = [dg.DagsterRunStatus.QUEUED, dg.DagsterRunStatus.NOT_STARTED, dg.DagsterRunStatus.STARTING,
               dg.DagsterRunStatus.STARTED, dg.DagsterRunStatus.CANCELING]


def archive_requests(instance: dg.DagsterInstance, archive: ArchiveResource,
                     log: Callable[[str], None] = print) -> dg.SensorResult | dg.SkipReason:
    """Add a partition and request one run (run key = mission id) for every log not registered yet.

    A log whose mission id another log already has is left out and reported through ``log`` (one line naming
    both); the other logs go on. Only mission ids (`pipeline.archive.check_mission_id`) become partitions.
    """
    try:
        scan = archive.scan()
    except LrauvFddError as error:
        return dg.SkipReason(str(error))
    for conflict in scan.conflicts:
        log(str(conflict))
    known = set(instance.get_dynamic_partitions(MISSIONS))
    new = [check_mission_id(e.mission_id) for e in scan.entries if e.mission_id not in known]
    if not new:
        return dg.SkipReason(f"no new logs in {archive.root_path()} ({len(scan.entries)} registered"
                             + (f"; {len(scan.conflicts)} left out for a clashing mission id)" if scan.conflicts else ")"))
    return dg.SensorResult(run_requests=[dg.RunRequest(partition_key=key, run_key=key) for key in new],
                           dynamic_partitions_requests=[missions.build_add_request(new)])


def pooled_requests(instance: dg.DagsterInstance, cursor: str | None) -> dg.SensorResult | dg.SkipReason:
    """Request the pooled refit once the residuals changed since the last refit and no mission run is pending."""
    records = instance.fetch_materializations(dg.AssetKey("residuals"), limit=1).records
    if not records:
        return dg.SkipReason("no residuals materialised yet")
    latest = records[0].storage_id
    if cursor is not None and int(cursor) >= latest:
        return dg.SkipReason("no new residuals since the last refit")
    pending = instance.get_runs(dg.RunsFilter(job_name=mission_job.name, statuses=IN_PROGRESS))
    dead = {run.run_id for run in dead_runs(instance, mission_job.name)}  # killed: they will never finish
    if any(run.run_id not in dead for run in pending):
        return dg.SkipReason("mission runs still in progress: the refit waits for them")
    return dg.SensorResult(run_requests=[dg.RunRequest(run_key=f"pooled-{latest}")], cursor=str(latest))


def build_sensors(settings: DagsterSettings) -> list[dg.SensorDefinition]:
    status = dg.DefaultSensorStatus.RUNNING if settings.automation_running else dg.DefaultSensorStatus.STOPPED

    @dg.sensor(job=mission_job, minimum_interval_seconds=settings.sensor_interval_s, default_status=status,
               description="Watches the archive: each new log becomes a mission partition and one run.")
    def archive_sensor(context: dg.SensorEvaluationContext, archive: ArchiveResource):
        return archive_requests(context.instance, archive, context.log.warning)

    @dg.sensor(job=pooled_job, minimum_interval_seconds=settings.pooled_interval_s, default_status=status,
               description="Refits the pooled classifiers after new residuals (e.g. after the nightly runs).")
    def pooled_refit_sensor(context: dg.SensorEvaluationContext):
        return pooled_requests(context.instance, context.cursor)

    return [archive_sensor, pooled_refit_sensor]
