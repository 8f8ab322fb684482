"""Reader of the CSV that LRAUV's ``unserialize`` writes.

Format: header ``Timestamp,EpochSeconds,<var>,<Group.var>,...``; one row per log cycle; each cell a
number and its unit (``0.5 m``, ``4.9 arcdeg``, ``31.4 rad/s``, ``499.99 cc``), or ``nan`` when the
variable was not updated that cycle (such cells are not samples, so they are not counted as dropped).
Times come from ``EpochSeconds``; ``Timestamp`` repeats them in ISO-8601 and is not read. Column names
are the NetCDF paths with ``.`` for ``/``; universal ``platform_*`` variables appear without their
component (``platform_elevator_angle`` for ``ElevatorServo/platform_elevator_angle``).
"""
from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.archive.discover import mission_identity
from pipeline.archive.raw_log import LoggedSeries, RawLog, assemble_raw_log
from pipeline.archive.units import VARIABLES, VariableSpec
from pipeline.errors import ArchiveError

HEADER_START = ("Timestamp", "EpochSeconds")


def column_names(spec: VariableSpec) -> tuple[str, ...]:
    """CSV column names of a canonical variable, preferred first."""
    names: list[str] = []
    for path in spec.paths:
        names.append(path.replace("/", "."))
        leaf = path.rsplit("/", 1)[-1]
        if leaf != path and leaf.startswith("platform_"):
            names.append(leaf)
    return tuple(names)


def _read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and data rows; every row must be complete and have as many fields as the header."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ArchiveError(path, "not a text CSV file") from None
    except OSError as error:
        raise ArchiveError(path, f"cannot read: {error}") from None
    rows = [row for row in csv.reader(io.StringIO(text)) if row]
    if not rows:
        raise ArchiveError(path, "empty file")
    # unserialize ends every row with a newline; without one the last row may be cut inside a cell.
    if not text.endswith("\n"):
        raise ArchiveError(path, "last row does not end with a newline (truncated file?)")
    header, body = rows[0], rows[1:]
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        raise ArchiveError(path, f"column name(s) {', '.join(repeated)} repeated in the header")
    if tuple(header[: len(HEADER_START)]) != HEADER_START:
        raise ArchiveError(
            path, "not an LRAUV unserialize CSV: header must start with Timestamp,EpochSeconds"
        )
    for number, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ArchiveError(
                path, f"row {number} has {len(row)} fields, the header {len(header)} (truncated file?)"
            )
    return header, body


def _parse_cells(path: Path, column: str, cells: pd.Series) -> tuple[np.ndarray, str]:
    """Values of a column (NaN where not updated) and its single unit (``""`` if it has no values)."""
    parts = cells.str.strip().str.partition(" ")
    number, unit = parts[0], parts[2].str.strip()
    missing = number.str.lower().isin(("nan", ""))
    values = pd.to_numeric(number.where(~missing), errors="coerce")
    unparsed = ~missing & values.isna()
    if unparsed.any():
        row = int(np.flatnonzero(unparsed.to_numpy())[0])
        raise ArchiveError(path, f"column {column} row {row + 2}: cannot parse {cells.iloc[row]!r}")
    units = sorted(set(unit[~missing]))
    if len(units) > 1:
        raise ArchiveError(path, f"column {column} mixes units {', '.join(map(repr, units))}")
    return values.to_numpy(dtype=float), units[0] if units else ""


def read_csv_log(path: str | Path, *, vehicle: str | None = None, sha256: str | None = None) -> RawLog:
    """Read an LRAUV ``unserialize`` CSV log.

    Parameters
    ----------
    path
        Log file.
    vehicle
        Vehicle name used when the archive path names none (CSV logs carry no attributes).
    sha256
        The file's checksum when the caller has it already (else it is computed).

    Returns
    -------
    RawLog
        Canonical series in SI with dropped-sample counts; ``provenance["unused_columns"]`` lists the
        columns that map to no canonical variable.

    Raises
    ------
    ArchiveError
        If the file is empty, not text, lacks the ``Timestamp,EpochSeconds`` header, has a short
        (truncated) row, a cell that is not ``<number> <unit>``, mixed or unknown units, or a required
        variable is missing or unusable.
    """
    path = Path(path)
    header, body = _read_rows(path)
    table = pd.DataFrame(body, columns=header, dtype=object)
    time_s = pd.to_numeric(table["EpochSeconds"].str.strip(), errors="coerce").to_numpy(dtype=float)
    logged: dict[str, LoggedSeries] = {}
    used = set(HEADER_START)
    for spec in VARIABLES:
        column = next((name for name in column_names(spec) if name in table.columns), None)
        if column is None:
            continue
        values, unit = _parse_cells(path, column, table[column])
        present = ~np.isnan(values)
        logged[spec.name] = LoggedSeries(column, unit, time_s[present], values[present])
        used.add(column)
    mission = mission_identity(path, None, vehicle)
    unused = [name for name in header if name not in used]
    return assemble_raw_log(
        path, "csv", logged, attrs={}, mission=mission, extra_provenance={"unused_columns": unused}, sha256=sha256
    )
