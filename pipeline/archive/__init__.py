"""Archive stage: LRAUV mission logs (``.nc4`` and ``unserialize`` CSV) to state/control tables.

``discover_logs`` finds logs and their mission ids, ``read_log`` reads one into SI series,
``build_tables`` resamples it onto a uniform grid with labels, ``write_tables``/``read_tables`` store
the pair as Parquet with metadata, and ``ingest_logs`` does all of it log by log.
``write_lrauv_nc4`` writes the LRAUV NetCDF4 layout (used by the mission synthesiser).
"""
from pipeline.archive.discover import (
    FaultInterval,
    LogEntry,
    MissionIdentity,
    SyslogEvent,
    SyslogLabels,
    discover_logs,
    find_fault_catalogue,
    load_fault_catalogue,
    mission_identity,
    read_syslog,
    syslog_for,
)
from pipeline.archive.ingest import IngestOutcome, ingest_logs, read_log, tabulate_log
from pipeline.archive.netcdf_log import write_lrauv_nc4
from pipeline.archive.tables import (
    CONTROL_UNITS,
    DEFAULT_GRID_S,
    DEFAULT_MAX_GAP_S,
    DEFAULT_SPEED_PER_PROP_RATE,
    DEFAULT_SYSLOG_WINDOW_S,
    METADATA_KEY,
    STATE_UNITS,
    MissionTables,
    RawLog,
    Series,
    build_tables,
    read_tables,
    write_tables,
)

__all__ = [
    "CONTROL_UNITS",
    "DEFAULT_GRID_S",
    "DEFAULT_MAX_GAP_S",
    "DEFAULT_SPEED_PER_PROP_RATE",
    "DEFAULT_SYSLOG_WINDOW_S",
    "METADATA_KEY",
    "STATE_UNITS",
    "FaultInterval",
    "IngestOutcome",
    "LogEntry",
    "MissionIdentity",
    "MissionTables",
    "RawLog",
    "Series",
    "SyslogEvent",
    "SyslogLabels",
    "build_tables",
    "discover_logs",
    "find_fault_catalogue",
    "ingest_logs",
    "load_fault_catalogue",
    "mission_identity",
    "read_log",
    "read_syslog",
    "read_tables",
    "syslog_for",
    "tabulate_log",
    "write_lrauv_nc4",
    "write_tables",
]
