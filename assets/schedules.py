"""The nightly schedule: every registered mission without residuals yet gets its run.

The pooled classifiers are refitted after those runs by `pooled_refit_sensor` (a schedule cannot wait).
"""

import dagster as dg

from assets.jobs import mission_job
from assets.partitions import MISSIONS
from assets.settings import DagsterSettings

LAST_MISSION_ASSET = dg.AssetKey("residuals")


def unmaterialised_missions(instance: dg.DagsterInstance) -> list[str]:
    """Registered missions whose last per-mission asset has never been materialised, in registration order."""
    done = instance.get_materialized_partitions(LAST_MISSION_ASSET)
    return [key for key in instance.get_dynamic_partitions(MISSIONS) if key not in done]


def nightly_requests(instance: dg.DagsterInstance, night: str) -> list[dg.RunRequest] | dg.SkipReason:
    keys = unmaterialised_missions(instance)
    if not keys:
        return dg.SkipReason("every registered mission is materialised")
    return [dg.RunRequest(partition_key=key, run_key=f"nightly-{night}-{key}", tags={"lrauv/nightly": night})
            for key in keys]


def build_schedule(settings: DagsterSettings) -> dg.ScheduleDefinition:
    status = dg.DefaultScheduleStatus.RUNNING if settings.automation_running else dg.DefaultScheduleStatus.STOPPED

    @dg.schedule(job=mission_job, cron_schedule=settings.nightly_cron, execution_timezone=settings.timezone,
                 default_status=status, description="Materialises every registered mission that has none yet.")
    def nightly_schedule(context: dg.ScheduleEvaluationContext):
        return nightly_requests(context.instance, context.scheduled_execution_time.strftime("%Y-%m-%d"))

    return nightly_schedule
