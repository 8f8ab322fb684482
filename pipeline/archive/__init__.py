"""Archive stage: LRAUV mission logs (``.nc4`` and ``unserialize`` CSV) to state/control tables.

``discover_logs`` finds logs and their mission ids, ``read_log`` reads one into SI series,
``build_tables`` resamples it onto a uniform grid with labels (`grid`), ``write_tables``/``read_tables``
store the pair as Parquet with metadata (`store`), and ``ingest_logs`` does all of it log by log.
``write_lrauv_nc4`` writes the LRAUV NetCDF4 layout (used by the mission synthesiser).
"""
from pipeline.archive.discover import (
    ArchiveScan,
    FaultInterval,
    LogEntry,
    LogIdentity,
    MissionIdentity,
    SyslogEvent,
    SyslogLabels,
    check_mission_id,
    discover_logs,
    find_fault_catalogue,
    find_log,
    identify_log,
    load_fault_catalogue,
    log_entry,
    mission_identity,
    read_syslog,
    scan_archive,
    syslog_for,
)
from pipeline.archive.ingest import IngestOutcome, ingest_logs, read_log
from pipeline.archive.netcdf_log import write_lrauv_nc4
from pipeline.archive.grid import (
    COLUMN_MEANINGS,
    CONTROL_UNITS,
    DEFAULT_GRID_S,
    DEFAULT_MAX_GAP_S,
    DEFAULT_SYSLOG_WINDOW_S,
    STATE_UNITS,
    MissionTables,
    build_tables,
)
from pipeline.archive.raw_log import RawLog, Series
from pipeline.archive.store import METADATA_KEY, METADATA_NAME, read_frame, read_tables, tables_of, write_frame, write_tables

__all__ = [
    "COLUMN_MEANINGS",
    "CONTROL_UNITS",
    "DEFAULT_GRID_S",
    "DEFAULT_MAX_GAP_S",
    "DEFAULT_SYSLOG_WINDOW_S",
    "METADATA_KEY",
    "METADATA_NAME",
    "STATE_UNITS",
    "ArchiveScan",
    "FaultInterval",
    "IngestOutcome",
    "LogEntry",
    "LogIdentity",
    "MissionIdentity",
    "MissionTables",
    "RawLog",
    "Series",
    "SyslogEvent",
    "SyslogLabels",
    "build_tables",
    "check_mission_id",
    "discover_logs",
    "find_fault_catalogue",
    "find_log",
    "identify_log",
    "ingest_logs",
    "load_fault_catalogue",
    "log_entry",
    "mission_identity",
    "read_log",
    "read_frame",
    "read_syslog",
    "read_tables",
    "scan_archive",
    "syslog_for",
    "tables_of",
    "write_frame",
    "write_lrauv_nc4",
    "write_tables",
]
