"""Sensors: new and replaced logs in the archive become partitions and runs; new residuals trigger the pooled
refit."""

import json
import time
from collections.abc import Callable
from dataclasses import dataclass

import dagster as dg

from assets.jobs import mission_job, pooled_job
from assets.mission_assets import LOG_CHECKSUM
from assets.partitions import MISSIONS, missions
from assets.resources import ArchiveResource
from assets.run_health import dead_runs
from assets.settings import DagsterSettings
from pipeline.archive import LogEntry, check_mission_id, identify_log
from pipeline.errors import LrauvFddError

IN_PROGRESS = [dg.DagsterRunStatus.QUEUED, dg.DagsterRunStatus.NOT_STARTED, dg.DagsterRunStatus.STARTING,
               dg.DagsterRunStatus.STARTED, dg.DagsterRunStatus.CANCELING]
RAW_LOG = dg.AssetKey("raw_log")
PARTITIONS_A_QUERY, RECORDS_A_QUERY = 500, 1000  # SQLite before 3.32 takes at most 999 parameters a query
ARCHIVE_TAG = "lrauv/archive"
"""Run tag saying why the archive sensor asked for the run: ``new log`` or ``replaced log``."""


@dataclass(frozen=True)
class ArchiveCursor:
    """How far the archive sensor has looked: at every log whose inode changed (``st_ctime_ns``) before
    ``changed_ns``, and at those named in ``at_mark`` that changed at it.

    A high-water mark, not a checksum per log: Dagster writes the cursor into every tick it keeps (skipped
    ticks for a week, the others for ever), so a cursor that grew with the archive would cost its size
    every minute. The checksums are where Dagster already keeps them, in ``raw_log``'s materialisations. The
    change time, not the modification time: the kernel moves it forward on every write and every rename into
    place, even of a file whose modification time was kept (``cp -p``, ``rsync -t``); ``at_mark`` holds the
    logs of the last change time seen, since several logs can share one (the clock is coarser than ns).
    """

    changed_ns: int = -1
    at_mark: frozenset[str] = frozenset()

    @classmethod
    def parse(cls, text: str | None) -> "ArchiveCursor":
        """The cursor a tick wrote (`dump`); a missing one has looked at nothing.

        Raises
        ------
        ValueError
            If ``text`` is not a cursor `dump` wrote.
        """
        if not text:
            return cls()
        data = json.loads(text)
        if not isinstance(data, dict) or set(data) != {"changed_ns", "at_mark"}:
            raise ValueError("expected {\"changed_ns\": ..., \"at_mark\": [...]}")
        return cls(int(data["changed_ns"]), frozenset(str(m) for m in data["at_mark"]))

    def dump(self) -> str:
        return json.dumps({"changed_ns": self.changed_ns, "at_mark": sorted(self.at_mark)}, separators=(",", ":"))

    def covers(self, mission: str, changed_ns: int) -> bool:
        """True when the log of ``mission``, changed at ``changed_ns``, has been looked at."""
        return changed_ns < self.changed_ns or (changed_ns == self.changed_ns and mission in self.at_mark)

    def after(self, mission: str, changed_ns: int) -> "ArchiveCursor":
        """This cursor once the log of ``mission`` (changed at ``changed_ns``, not before the mark) is looked at."""
        if changed_ns > self.changed_ns:
            return ArchiveCursor(changed_ns, frozenset({mission}))
        return ArchiveCursor(self.changed_ns, self.at_mark | {mission})


def materialised_checksums(instance: dg.DagsterInstance, mission_ids: list[str]) -> dict[str, str]:
    """Mission → the SHA-256 of the log its latest ``raw_log`` read (also its data version), for the missions
    materialised; a few queries for any number of missions (a query each took 15 ms)."""
    found: dict[str, str] = {}
    for first in range(0, len(mission_ids), PARTITIONS_A_QUERY):
        chunk = mission_ids[first:first + PARTITIONS_A_QUERY]
        records_filter = dg.AssetRecordsFilter(RAW_LOG, asset_partitions=chunk)
        cursor = None
        while True:
            result = instance.fetch_materializations(records_filter, limit=RECORDS_A_QUERY, cursor=cursor)
            for record in result.records:  # newest first
                checksum = record.asset_materialization.metadata.get(LOG_CHECKSUM)
                if checksum is not None:
                    found.setdefault(record.partition_key, checksum.value)
            if not result.has_more:
                break
            cursor = result.cursor
    return found


def archive_requests(instance: dg.DagsterInstance, archive: ArchiveResource, log: Callable[[str], None] = print, *,
                     cursor: str | None = None, hash_budget_s: float | None = None) -> dg.SensorResult:
    """Look at the logs that changed since ``cursor`` (`ArchiveCursor`): add a partition and request a run for
    every log not registered yet, and request a run for every registered log whose checksum is not the one
    its latest ``raw_log`` read (a replaced log); an unchanged log is not even read.

    A registered log never materialised is left to its pending run or the nightly schedule. Each run key
    names the log's change time: Dagster never reruns a run key, and a log replaced, then put back, must run
    again. Logs are looked at in the order they changed, so checksumming stops after ``hash_budget_s`` and the
    next tick goes on from there. A log whose mission id another log already has, or that cannot be read, is
    reported through ``log`` (one line naming the file) and the other logs go on; so is a cursor that is not
    one, after which every log is looked at again.
    """
    try:
        scan = archive.scan()
    except LrauvFddError as error:
        return dg.SensorResult(skip_reason=str(error), cursor=cursor)
    try:
        last = ArchiveCursor.parse(cursor)
    except (ValueError, TypeError) as error:
        log(f"archive sensor cursor {cursor!r} is not one ({error}): every log is looked at again")
        last = ArchiveCursor()
    for conflict in scan.conflicts:
        log(str(conflict))
    known = set(instance.get_dynamic_partitions(MISSIONS))
    changed = _changed_logs(scan.entries, last, log)
    checksums = materialised_checksums(instance, [e.mission_id for _, e in changed if e.mission_id in known])
    deadline = None if hash_budget_s is None else time.monotonic() + hash_budget_s
    mark, new, replaced, hashed = last, [], [], False
    for changed_ns, entry in changed:
        mission = entry.mission_id
        if mission not in known:
            new.append(dg.RunRequest(partition_key=check_mission_id(mission), run_key=f"{mission}@{changed_ns}",
                                     tags={ARCHIVE_TAG: "new log"}))
        elif mission in checksums:
            if hashed and deadline is not None and time.monotonic() > deadline:  # one log a tick at least
                log(f"checksums took longer than {hash_budget_s:g} s: the other changed logs are looked at on "
                    "the next tick")
                break
            hashed = True
            if _checksum(entry, log) not in (None, checksums[mission]):
                replaced.append(dg.RunRequest(partition_key=mission, run_key=f"{mission}@{changed_ns}",
                                              tags={ARCHIVE_TAG: "replaced log"}))
        mark = mark.after(mission, changed_ns)
    if not new and not replaced:
        return dg.SensorResult(cursor=mark.dump(), skip_reason=(
            f"no new logs and none replaced in {archive.root_path()} ({len(scan.entries)} logs"
            + (f"; {len(scan.conflicts)} left out for a clashing mission id)" if scan.conflicts else ")")))
    return dg.SensorResult(run_requests=new + replaced, cursor=mark.dump(), dynamic_partitions_requests=(
        [missions.build_add_request([r.partition_key for r in new])] if new else []))


def _changed_logs(entries: tuple[LogEntry, ...], last: ArchiveCursor,
                  log: Callable[[str], None]) -> list[tuple[int, LogEntry]]:
    """The logs ``last`` does not cover, with their change times, oldest change first."""
    changed = []
    for entry in entries:
        try:
            changed_ns = entry.path.stat().st_ctime_ns
        except OSError as error:  # gone since the scan listed it
            log(f"{entry.path}: cannot read log: {error.strerror or error}")
            continue
        if not last.covers(entry.mission_id, changed_ns):
            changed.append((changed_ns, entry))
    return sorted(changed, key=lambda pair: (pair[0], pair[1].mission_id))


def _checksum(entry: LogEntry, log: Callable[[str], None]) -> str | None:
    """The log's SHA-256; None, reported through ``log``, when it cannot be read."""
    try:
        return identify_log(entry).sha256
    except LrauvFddError as error:
        log(str(error))
        return None


def latest_storage_id(instance: dg.DagsterInstance, asset: str) -> int | None:
    """The storage id of an asset's latest materialisation (of any partition), None before any."""
    records = instance.fetch_materializations(dg.AssetKey(asset), limit=1).records
    return records[0].storage_id if records else None


def pooled_is_stale(instance: dg.DagsterInstance) -> bool:
    """True when residuals were materialised after the last classifier evaluation (or it never ran), whoever
    ran it: the main job, the UI or `pooled_refit_sensor`."""
    residuals, evaluation = latest_storage_id(instance, "residuals"), latest_storage_id(instance, "classifier_evaluation")
    return residuals is not None and (evaluation is None or evaluation < residuals)


def pooled_requests(instance: dg.DagsterInstance, cursor: str | None) -> dg.SensorResult | dg.SkipReason:
    """Request the pooled refit once residuals were materialised after the last refit (`pooled_is_stale`) and
    after the last refit this sensor asked for (``cursor``), and no mission run is pending."""
    latest = latest_storage_id(instance, "residuals")
    if latest is None:
        return dg.SkipReason("no residuals materialised yet")
    if (cursor is not None and int(cursor) >= latest) or not pooled_is_stale(instance):
        return dg.SkipReason("no new residuals since the last refit")
    pending = instance.get_runs(dg.RunsFilter(job_name=mission_job.name, statuses=IN_PROGRESS))
    dead = {run.run_id for run in dead_runs(instance, mission_job.name)}  # killed: they will never finish
    if any(run.run_id not in dead for run in pending):
        return dg.SkipReason("mission runs still in progress: the refit waits for them")
    return dg.SensorResult(run_requests=[dg.RunRequest(run_key=f"pooled-{latest}")], cursor=str(latest))


def build_sensors(settings: DagsterSettings) -> list[dg.SensorDefinition]:
    status = dg.DefaultSensorStatus.RUNNING if settings.automation_running else dg.DefaultSensorStatus.STOPPED

    @dg.sensor(job=mission_job, minimum_interval_seconds=settings.sensor_interval_s, default_status=status,
               description="Watches the archive: a new log becomes a mission partition and a run, a replaced log a run.")
    def archive_sensor(context: dg.SensorEvaluationContext, archive: ArchiveResource):
        return archive_requests(context.instance, archive, context.log.warning, cursor=context.cursor,
                                hash_budget_s=settings.sensor_hash_budget_s)

    @dg.sensor(job=pooled_job, minimum_interval_seconds=settings.pooled_interval_s, default_status=status,
               description="Refits the pooled classifiers after new residuals (e.g. after the nightly runs).")
    def pooled_refit_sensor(context: dg.SensorEvaluationContext):
        return pooled_requests(context.instance, context.cursor)

    return [archive_sensor, pooled_refit_sensor]
