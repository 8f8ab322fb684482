"""Orchestration of the archive stage: read any log, build its tables, write them, log by log."""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from pipeline.archive.csv_log import HEADER_START, read_csv_log
from pipeline.archive.discover import (
    FaultInterval,
    load_fault_catalogue,
    mission_identity,
    read_syslog,
    syslog_for,
)
from pipeline.archive.netcdf_log import is_netcdf, read_nc4
from pipeline.archive.grid import (
    DEFAULT_GRID_S,
    DEFAULT_MAX_GAP_S,
    build_tables,
    check_grid_settings,
)
from pipeline.archive.raw_log import RawLog
from pipeline.archive.store import stored_metadata, table_paths, write_tables
from pipeline.errors import ArchiveError

_CSV_SIGNATURE = ",".join(HEADER_START).encode()


@dataclass(frozen=True)
class IngestOutcome:
    """What happened to one log.

    Attributes
    ----------
    path
        Log file.
    mission_id
        Mission id (from the path and ``vehicle`` alone when the log could not be read).
    ok
        Whether both tables were written.
    error
        One-line ``<file>: <problem>`` when not ok, else None.
    outputs
        ``(state_path, control_path)`` when ok, else None.
    """

    path: Path
    mission_id: str
    ok: bool
    error: str | None
    outputs: tuple[Path, Path] | None


def read_log(path: str | Path, *, vehicle: str | None = None, sha256: str | None = None) -> RawLog:
    """Read an LRAUV log, NetCDF4 or ``unserialize`` CSV, recognised by its first bytes.

    Parameters
    ----------
    path
        Log file (``.nc4`` or ``.csv``; the content decides, not the suffix).
    vehicle
        Vehicle name used only when neither the archive path nor the log names one.
    sha256
        The file's checksum when the caller has it already (else the reader computes it).

    Raises
    ------
    ArchiveError
        If the file is missing, empty, neither NetCDF nor an ``unserialize`` CSV, or unreadable as
        such (see :func:`~pipeline.archive.netcdf_log.read_nc4` and
        :func:`~pipeline.archive.csv_log.read_csv_log`).
    """
    path = Path(path)
    if path.is_dir():
        raise ArchiveError(path, "is a folder, not a log file")
    if not path.is_file():
        raise ArchiveError(path, "file not found")
    try:
        with path.open("rb") as handle:
            head = handle.read(len(_CSV_SIGNATURE))
    except OSError as error:
        raise ArchiveError(path, f"cannot read: {error.strerror or error}") from None
    if not head:
        raise ArchiveError(path, "empty file")
    if is_netcdf(head):
        return read_nc4(path, vehicle=vehicle, sha256=sha256)
    if head == _CSV_SIGNATURE:
        return read_csv_log(path, vehicle=vehicle, sha256=sha256)
    raise ArchiveError(
        path,
        "not an LRAUV NetCDF4 or unserialize CSV log"
        f" ({path.suffix or 'no suffix'} file starting {head!r})",
    )


def refuse_second_source(path: Path, sha256: str, mission_id: str, out_dir: Path) -> None:
    """Refuse to overwrite tables of ``mission_id`` in ``out_dir`` that another log produced.

    The stored tables record their source's path and checksum: the same file (or the same content moved)
    may replace them, another file with the same mission id may not.

    Raises
    ------
    ArchiveError
        Naming both logs.
    """
    existing = stored_metadata(table_paths(out_dir, mission_id)[0])
    source = (existing or {}).get("source", {})
    if not source or source.get("sha256") == sha256 or Path(source["path"]).resolve() == path.resolve():
        return
    raise ArchiveError(path, f"mission id {mission_id} already ingested into {out_dir} from {source['path']}: "
                             "a second source for the same mission is refused")


def check_out_dir(out_dir: Path) -> None:
    """Refuse an output folder that exists as something else than a folder.

    Raises
    ------
    ArchiveError
        Naming the path.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise ArchiveError(out_dir, "output folder exists and is not a folder")


def _ingest_one(
    path: Path,
    out_dir: Path,
    *,
    vehicle: str | None,
    grid_s: float,
    max_gap_s: float,
    faults: list[FaultInterval],
    speed_per_prop_rate: float | None,
    produced: dict[str, Path],
) -> IngestOutcome:
    """Read, tabulate and write one log; every failure becomes an outcome, never partial output."""
    mission_id = mission_identity(path, None, vehicle).mission_id
    try:
        raw = read_log(path, vehicle=vehicle)
        mission_id = raw.mission.mission_id
        if mission_id in produced:
            raise ArchiveError(path, f"mission id {mission_id} already produced from {produced[mission_id]}")
        refuse_second_source(path, raw.provenance["sha256"], mission_id, out_dir)
        syslog = syslog_for(path)
        tables = build_tables(
            raw,
            grid_s=grid_s,
            max_gap_s=max_gap_s,
            faults=faults,
            syslog_labels=read_syslog(syslog) if syslog else None,
            speed_per_prop_rate=speed_per_prop_rate,
        )
        del raw  # a three-week log's raw series are gigabytes; the tables are all that is written
        outputs = write_tables(tables, out_dir)
    except ArchiveError as error:
        return IngestOutcome(path, mission_id, False, str(error), None)
    except Exception as error:  # noqa: BLE001 - a bug met on one log must not stop the others
        problem = f"{path}: unexpected {type(error).__name__}: {error}"
        return IngestOutcome(path, mission_id, False, problem, None)
    produced[mission_id] = path
    return IngestOutcome(path, mission_id, True, None, outputs)


def ingest_logs(
    paths: Iterable[str | Path],
    out_dir: str | Path,
    *,
    vehicle: str | None = None,
    grid_s: float = DEFAULT_GRID_S,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    faults_csv: str | Path | None = None,
    speed_per_prop_rate: float | None = None,
) -> list[IngestOutcome]:
    """Turn every log into ``<out_dir>/<mission>.state.parquet`` and ``.control.parquet``.

    Each log is processed on its own: a bad log yields an outcome with its error and no files, and
    the others go on. A log's syslog (see :func:`~pipeline.archive.discover.syslog_for`) adds
    ``syslog_critical`` labels.

    Parameters
    ----------
    paths
        Log files.
    out_dir
        Output folder.
    vehicle
        Vehicle for logs whose path and attributes name none.
    grid_s
        Grid step [s].
    max_gap_s
        Longest gap interpolated across [s].
    faults_csv
        Fault catalogue (``mission,start,end,kind,note``) whose intervals label the ``fault`` columns.
    speed_per_prop_rate
        Propeller advance ratio for logs without speed or speed command [m/s per rad/s]; default each
        log's vehicle's (`pipeline.archive.grid.vehicle_speed_per_prop_rate`).

    Returns
    -------
    list of IngestOutcome
        One per path, in order. A later log with an already produced mission id fails, as does a log whose
        mission's tables in ``out_dir`` came from another log (`refuse_second_source`).

    Raises
    ------
    ArchiveError
        If the fault catalogue is unreadable (it would mislabel every mission), or ``out_dir`` exists and
        is not a folder.
    ValueError
        If ``grid_s`` or ``max_gap_s`` is not positive.
    """
    check_grid_settings(grid_s, max_gap_s)
    check_out_dir(Path(out_dir))
    faults = load_fault_catalogue(faults_csv) if faults_csv is not None else []
    produced: dict[str, Path] = {}
    return [
        _ingest_one(
            Path(path),
            Path(out_dir),
            vehicle=vehicle,
            grid_s=grid_s,
            max_gap_s=max_gap_s,
            faults=faults,
            speed_per_prop_rate=speed_per_prop_rate,
            produced=produced,
        )
        for path in paths
    ]
