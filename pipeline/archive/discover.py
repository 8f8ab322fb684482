"""Archive layout, mission identity, the fault catalogue and syslog CRITICAL labels.

MBARI stores LRAUV logs as
``<vehicle>/missionlogs/<YYYY>/<YYYYMMDD_YYYYMMDD>/<YYYYMMDDTHHMMSS>/<start>_<end>.nc4`` with a text
``syslog`` beside each log; a flat folder of ``.nc4`` and ``.csv`` logs works too. Every log becomes
one mission whose id, ``<vehicle>_<log stem>``, is a valid Dagster partition key.

Fault catalogue
    ``faults.csv`` in the archive root (or any path given explicitly), columns
    ``mission,start,end,kind,note``: the mission id, ISO-8601 start and end times (UTC; a time without
    an offset is taken as UTC), a fault kind and a free note.

Syslog CRITICAL lines
    A line counts when it contains ``[CRITICAL]`` or ``(CRITICAL)`` and starts with an ISO-8601 time,
    e.g. ``2013-09-12T20:15:03.123Z,<component> [CRITICAL]: <text>`` or the vehicle's own
    ``2020-03-06T00:10:13.771Z,1583453413.771 [CBIT](CRITICAL): <text>``. The component is the last
    ``[...]`` before the marker (else the text between the time and the marker); the text follows the
    marker. CRITICAL lines without a leading time are counted as unparsed, not guessed.
"""
from __future__ import annotations

import csv
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

import netCDF4

from pipeline.archive.units import parse_utc
from pipeline.errors import ArchiveError

LOG_SUFFIXES = (".nc4", ".csv")
FAULT_CATALOGUE_NAME = "faults.csv"
SYSLOG_NAME = "syslog"
UNKNOWN_VEHICLE = "unknown"
_CATALOGUE_COLUMNS = ("mission", "start", "end", "kind", "note")
# A log's parents are <log folder>, <deployment>, <YYYY>, missionlogs, <vehicle>: the vehicle is parents[4].
_MISSIONLOGS_LEVEL = 4


@dataclass(frozen=True)
class MissionIdentity:
    """Who flew a log and the mission id derived from it.

    Attributes
    ----------
    mission_id
        ``<vehicle>_<log stem>``, only ``[A-Za-z0-9_-]``; ``unknown_<stem>`` when the vehicle is unknown.
    vehicle
        Lower-case vehicle name, or None when unknown.
    vehicle_source
        ``"archive path"``, ``"global attribute"``, ``"argument"`` or None.
    """

    mission_id: str
    vehicle: str | None
    vehicle_source: str | None

    @property
    def vehicle_known(self) -> bool:
        """False when the mission id had to use ``unknown``."""
        return self.vehicle is not None


@dataclass(frozen=True)
class LogEntry:
    """One log found in an archive."""

    path: Path
    mission_id: str
    vehicle: str | None
    syslog: Path | None

    @property
    def vehicle_known(self) -> bool:
        """False when the mission id had to use ``unknown``."""
        return self.vehicle is not None


@dataclass(frozen=True)
class LogIdentity:
    """A log resolved once and passed on from stage to stage: where it is, its checksum and size, who flew
    it and its mission id (`identify_log`)."""

    path: Path
    mission_id: str
    vehicle: str | None
    syslog: Path | None
    sha256: str
    size_bytes: int


@dataclass(frozen=True)
class FaultInterval:
    """One catalogued fault: ``[start_s, end_s]`` [s since 1970-01-01T00:00:00Z] of one mission."""

    mission: str
    start_s: float
    end_s: float
    kind: str
    note: str


@dataclass(frozen=True)
class SyslogEvent:
    """One syslog CRITICAL line at ``time_s`` [s since 1970-01-01T00:00:00Z]."""

    time_s: float
    component: str
    text: str


@dataclass(frozen=True)
class SyslogLabels:
    """The CRITICAL lines of one syslog file and how many could not be parsed."""

    source: str
    events: tuple[SyslogEvent, ...]
    unparsed_lines: int


MISSION_ID = re.compile(r"[A-Za-z0-9_-]+_[A-Za-z0-9_-]*")
"""Every mission id (``<vehicle>_<stem>``, both `partition_safe`) matches this, and nothing else is one: no
``/``, ``.`` or other character that could make a path of it."""


def check_mission_id(key: str) -> str:
    """``key`` when it is a mission id (:data:`MISSION_ID`).

    Raises
    ------
    ArchiveError
        Naming the key, when it is not.
    """
    if not MISSION_ID.fullmatch(key):
        raise ArchiveError(repr(key), "not a mission id: <vehicle>_<log stem> with only A-Z, a-z, 0-9, _ and -")
    return key


def partition_safe(text: str) -> str:
    """Replace every run of characters outside ``[A-Za-z0-9_-]`` by ``-``."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-")


def vehicle_from_archive_path(path: str | Path) -> str | None:
    """Vehicle name when ``path`` sits in MBARI's ``<vehicle>/missionlogs/...`` layout, else None."""
    parents = Path(path).absolute().parents
    if len(parents) > _MISSIONLOGS_LEVEL and parents[_MISSIONLOGS_LEVEL - 1].name == "missionlogs":
        return parents[_MISSIONLOGS_LEVEL].name
    return None


def mission_identity(
    path: str | Path, attribute_vehicle: str | None = None, vehicle: str | None = None
) -> MissionIdentity:
    """Mission id of a log: vehicle from the archive path, else the log's attribute, else ``vehicle``.

    Parameters
    ----------
    path
        Log file.
    attribute_vehicle
        The log's ``vehicle`` global attribute, if any.
    vehicle
        Vehicle named by the caller, used only when neither the path nor the log names one.
    """
    candidates = (
        (vehicle_from_archive_path(path), "archive path"),
        (attribute_vehicle, "global attribute"),
        (vehicle, "argument"),
    )
    stem = partition_safe(Path(path).stem)
    for name, source in candidates:
        safe = partition_safe(name.strip().lower()) if name else ""
        if safe:
            return MissionIdentity(f"{safe}_{stem}", safe, source)
    return MissionIdentity(f"{UNKNOWN_VEHICLE}_{stem}", None, None)


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 checksum of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def log_entry(path: str | Path, *, vehicle: str | None = None) -> LogEntry:
    """The archive entry of one log file: its mission id (`mission_identity`) and syslog."""
    path = Path(path)
    identity = _identity_of(path, vehicle)
    return LogEntry(path, identity.mission_id, identity.vehicle, syslog_for(path))


def identify_log(entry: LogEntry) -> LogIdentity:
    """The entry with its checksum and size: the one place a log is hashed.

    Raises
    ------
    ArchiveError
        If the file cannot be read.
    """
    try:
        return LogIdentity(entry.path, entry.mission_id, entry.vehicle, entry.syslog, sha256_of(entry.path),
                           entry.path.stat().st_size)
    except OSError as error:
        raise ArchiveError(entry.path, f"cannot read log: {error.strerror or error}") from None


def find_log(root: str | Path, mission_id: str, *, mbari_layout: bool) -> LogEntry:
    """The log of one mission, looked up by its id instead of walking the archive.

    A mission id is ``<vehicle>_<log stem>``; in MBARI's layout the log is
    ``<root>/<vehicle>/missionlogs/<YYYY>/<deployment>/<mission>/<stem>.nc4``, so only that vehicle's
    folders of that depth are listed. In a flat folder the files named ``<stem>.*`` are searched. Where the
    stem was changed to make the id (characters outside ``[A-Za-z0-9_-]``), the whole archive is walked.

    Raises
    ------
    ArchiveError
        If ``mission_id`` is not a mission id (`check_mission_id`: no path may be made of it) or the archive
        holds no log of that mission.
    """
    root = Path(root)
    check_mission_id(mission_id)
    for cut in range(1, len(mission_id)):
        if mission_id[cut] != "_":
            continue
        vehicle, stem = mission_id[:cut], mission_id[cut + 1:]
        if mbari_layout:
            candidates = (root / vehicle / "missionlogs").glob(f"*/*/*/{stem}.*")
        else:
            candidates = root.rglob(f"{stem}.*")
        for path in sorted(candidates):
            if path.suffix.lower() in LOG_SUFFIXES and path.is_file():
                entry = log_entry(path)
                if entry.mission_id == mission_id:
                    return entry
    for entry in scan_archive(root).entries:
        if entry.mission_id == mission_id:
            return entry
    raise ArchiveError(root, f"no log of mission {mission_id} in the archive")


def syslog_for(log_path: str | Path) -> Path | None:
    """The syslog of a log: ``<stem>.syslog`` beside it, else ``syslog`` in its folder, else None.

    A ``syslog`` shared by several logs of a flat folder is harmless: labels are matched by time.
    """
    log_path = Path(log_path)
    for candidate in (log_path.with_suffix(".syslog"), log_path.parent / SYSLOG_NAME):
        if candidate.is_file():
            return candidate
    return None


def _identity_of(path: Path, vehicle: str | None) -> MissionIdentity:
    """`mission_identity` of a log file, opened only when its archive path names no vehicle: the path wins
    anyway, and opening every NetCDF log made each scan of a large archive slow."""
    attribute = None if vehicle_from_archive_path(path) else _vehicle_attribute(path)
    return mission_identity(path, attribute, vehicle)


def _vehicle_attribute(path: Path) -> str | None:
    """The ``vehicle`` global attribute of a NetCDF log; None if absent or unreadable.

    Discovery only peeks: an unreadable log is reported when it is ingested.
    """
    if path.suffix.lower() != ".nc4":
        return None
    try:
        with netCDF4.Dataset(path) as dataset:
            return str(dataset.getncattr("vehicle")) if "vehicle" in dataset.ncattrs() else None
    except OSError:
        return None


@dataclass(frozen=True)
class LogConflict:
    """A log left out of an archive because an earlier log (by path) has its mission id."""

    mission_id: str
    first: Path
    second: Path

    def __str__(self) -> str:
        return f"mission id {self.mission_id} given to both {self.first} and {self.second}: {self.second} skipped"


@dataclass(frozen=True)
class ArchiveScan:
    """The logs of an archive, and the logs left out because another log has their mission id.

    Attributes
    ----------
    entries
        One log per mission id, sorted by path.
    conflicts
        The logs left out; each reads ``mission id <id> given to both <first> and <second>: <second> skipped``.
    """

    entries: tuple[LogEntry, ...]
    conflicts: tuple[LogConflict, ...]


def scan_archive(root: str | Path, *, vehicle: str | None = None) -> ArchiveScan:
    """Find every ``.nc4`` and ``.csv`` log under ``root`` (MBARI layout or a flat folder); a log whose
    mission id an earlier log (by path) already has is left out and reported, and the others go on.

    Parameters
    ----------
    root
        Archive folder.
    vehicle
        Vehicle for logs whose path and attributes name none.

    Raises
    ------
    ArchiveError
        If ``root`` is not a folder.
    """
    root = Path(root)
    if not root.is_dir():
        raise ArchiveError(root, "archive folder not found")
    entries: list[LogEntry] = []
    conflicts: list[LogConflict] = []
    owners: dict[str, Path] = {}
    for path in sorted(root.rglob("*")):
        if (
            not path.is_file()
            or path.suffix.lower() not in LOG_SUFFIXES
            or path.name == FAULT_CATALOGUE_NAME
            or path.name.startswith(".")
        ):
            continue
        identity = _identity_of(path, vehicle)
        if identity.mission_id in owners:
            conflicts.append(LogConflict(identity.mission_id, owners[identity.mission_id], path))
            continue
        owners[identity.mission_id] = path
        entries.append(LogEntry(path, identity.mission_id, identity.vehicle, syslog_for(path)))
    return ArchiveScan(tuple(entries), tuple(conflicts))


def discover_logs(root: str | Path, *, vehicle: str | None = None) -> list[LogEntry]:
    """Every log of an archive (`scan_archive`), refusing an archive where two logs share a mission id.

    Returns
    -------
    list of LogEntry
        Sorted by path. The fault catalogue and hidden (temporary) files are not logs.

    Raises
    ------
    ArchiveError
        If ``root`` is not a folder or two logs would get the same mission id.
    """
    scan = scan_archive(root, vehicle=vehicle)
    if scan.conflicts:
        raise ArchiveError(root, str(scan.conflicts[0]))
    return list(scan.entries)


def find_fault_catalogue(root: str | Path) -> Path | None:
    """``<root>/faults.csv`` if it exists."""
    path = Path(root) / FAULT_CATALOGUE_NAME
    return path if path.is_file() else None


def load_fault_catalogue(path: str | Path) -> list[FaultInterval]:
    """Read a fault catalogue (``mission,start,end,kind,note``; see the module docstring).

    Raises
    ------
    ArchiveError
        If the file is missing, lacks a column, or a row has an empty mission or kind, a time that is
        not ISO-8601, or ends before it starts.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in _CATALOGUE_COLUMNS if c not in (reader.fieldnames or ())]
            if missing:
                raise ArchiveError(path, f"fault catalogue lacks column(s) {', '.join(missing)}")
            return [_fault_row(path, reader.line_num, row) for row in reader]
    except (OSError, UnicodeDecodeError) as error:
        raise ArchiveError(path, f"cannot read fault catalogue: {error}") from None


def _fault_row(path: Path, line: int, row: dict[str, str | None]) -> FaultInterval:
    """One catalogue row; ``line`` is its line number for the error message."""
    mission, kind = (row["mission"] or "").strip(), (row["kind"] or "").strip()
    if not mission or not kind:
        raise ArchiveError(path, f"line {line}: empty mission or kind")
    try:
        start, end = parse_utc(row["start"] or ""), parse_utc(row["end"] or "")
    except ValueError:
        raise ArchiveError(
            path, f"line {line}: start/end not ISO-8601: {row['start']!r}, {row['end']!r}"
        ) from None
    if end < start:
        raise ArchiveError(path, f"line {line}: fault ends before it starts")
    return FaultInterval(mission, start, end, kind, (row["note"] or "").strip())


_SYSLOG_TIME = re.compile(
    r"^(?P<time>\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(?:\.\d+)?(?:Z|[+-]\d{2}:?\d{2})?)(?P<rest>.*)$"
)
_CRITICAL = re.compile(r"[\[(]CRITICAL[\])]")
_BRACKETED = re.compile(r"\[([^\]]*)\]\s*$")


def read_syslog(path: str | Path) -> SyslogLabels:
    """Collect the CRITICAL lines of a syslog (format in the module docstring).

    Raises
    ------
    ArchiveError
        If the file cannot be read.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as error:
        raise ArchiveError(path, f"cannot read syslog: {error}") from None
    events: list[SyslogEvent] = []
    unparsed = 0
    for line in lines:
        marker = _CRITICAL.search(line)
        if marker is None:
            continue
        event = _syslog_event(line, marker)
        if event is None:
            unparsed += 1
        else:
            events.append(event)
    return SyslogLabels(str(path), tuple(events), unparsed)


def _syslog_event(line: str, marker: re.Match[str]) -> SyslogEvent | None:
    """Parse one CRITICAL line; None when it does not start with an ISO-8601 time."""
    stamp = _SYSLOG_TIME.match(line)
    if stamp is None or stamp.end("time") > marker.start():
        return None
    try:
        time_s = parse_utc(stamp.group("time"))
    except ValueError:
        return None
    before = line[stamp.end("time") : marker.start()].lstrip(", ")
    bracketed = _BRACKETED.search(before)
    component = bracketed.group(1) if bracketed else before
    return SyslogEvent(time_s, component.strip(), line[marker.end() :].lstrip(": ").strip())
