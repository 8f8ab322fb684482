"""The Parquet store of the tables: one convention for the command line and the Dagster IO manager.

A table's metadata (the mission's provenance, units, labels) travels as JSON in the Parquet schema under
:data:`METADATA_KEY`; in memory a DataFrame carries it in ``frame.attrs[METADATA_NAME]``. `write_frame`
and `read_frame` are the one pair that writes and reads that convention.

The two tables of a mission are committed as one: the control table is written first, then the state table,
which records the control file's SHA-256 under :data:`PAIR_KEY`. A writer killed between the two renames
leaves a state table that does not vouch for the control table beside it, and `read_tables` refuses the pair
(ingest the log again), so no reader ever takes one mission's tables from two writes.
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.archive.discover import sha256_of
from pipeline.archive.grid import MissionTables
from pipeline.atomic import atomic_path
from pipeline.errors import ArchiveError

METADATA_KEY = b"lrauv_fdd"
METADATA_NAME = METADATA_KEY.decode()
"""The ``DataFrame.attrs`` key of the same metadata."""
PAIR_KEY = b"lrauv_fdd_pair"
"""Schema key of the state table holding ``{"control_sha256": ...}``: the commit record of the pair."""


def table_paths(out_dir: str | Path, mission_id: str) -> tuple[Path, Path]:
    """``<out_dir>/<mission>.state.parquet`` and ``<out_dir>/<mission>.control.parquet``."""
    out_dir = Path(out_dir)
    return out_dir / f"{mission_id}.state.parquet", out_dir / f"{mission_id}.control.parquet"


def write_frame(frame: pd.DataFrame, target: str | Path | Any, metadata: Mapping[str, Any] | None = None, *,
                pair: Mapping[str, str] | None = None) -> None:
    """Write a table to a path or binary file, its metadata (``metadata``, else ``frame.attrs[METADATA_NAME]``,
    if any) as JSON under :data:`METADATA_KEY`, and the pair's commit record, if any, under :data:`PAIR_KEY`."""
    metadata = metadata if metadata is not None else frame.attrs.get(METADATA_NAME)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    schema_metadata = dict(table.schema.metadata or {})
    schema_metadata.pop(b"PANDAS_ATTRS", None)  # the attrs travel under our own key, once
    if metadata is not None:
        schema_metadata[METADATA_KEY] = json.dumps(metadata).encode()
    if pair is not None:
        schema_metadata[PAIR_KEY] = json.dumps(dict(pair)).encode()
    pq.write_table(table.replace_schema_metadata(schema_metadata), target)


def read_frame(source: str | Path | Any, name: str | Path) -> pd.DataFrame:
    """A table written by `write_frame`, its metadata (if any) in ``attrs[METADATA_NAME]``; an unreadable
    file is an `ArchiveError` naming ``name``."""
    try:
        table = pq.read_table(source)
    except (OSError, pa.ArrowException) as error:
        raise ArchiveError(name, f"cannot read Parquet table: {error}") from None
    encoded = (table.schema.metadata or {}).get(METADATA_KEY)
    frame = table.to_pandas()
    if encoded is not None:
        frame.attrs[METADATA_NAME] = json.loads(encoded)
    return frame


def write_tables(tables: MissionTables, out_dir: str | Path) -> tuple[Path, Path]:
    """Write both tables of a mission atomically.

    Parameters
    ----------
    tables
        Tables from :func:`pipeline.archive.grid.build_tables`.
    out_dir
        Output folder, created if needed.

    Returns
    -------
    state_path, control_path
        ``<out_dir>/<mission>.state.parquet`` and ``<out_dir>/<mission>.control.parquet``.
    """
    state_path, control_path = table_paths(out_dir, tables.metadata["mission_id"])
    with atomic_path(state_path) as state_tmp:  # renamed second: the commit of the pair
        with atomic_path(control_path) as control_tmp:
            write_frame(tables.control, control_tmp, tables.metadata)
            write_frame(tables.state, state_tmp, tables.metadata, pair={"control_sha256": sha256_of(control_tmp)})
    return state_path, control_path


def stored_metadata(state_path: str | Path) -> dict[str, Any] | None:
    """The metadata of a stored state table, read from its schema alone; None when there is no readable one."""
    try:
        encoded = (pq.read_schema(state_path).metadata or {}).get(METADATA_KEY)
    except (OSError, pa.ArrowException):
        return None
    return json.loads(encoded) if encoded is not None else None


def _check_pair(state_path: Path, control_path: Path) -> None:
    """Refuse a control table that is not the one the state table was committed with."""
    try:
        encoded = (pq.read_schema(state_path).metadata or {}).get(PAIR_KEY)
    except (OSError, pa.ArrowException) as error:
        raise ArchiveError(state_path, f"cannot read Parquet table: {error}") from None
    if encoded is None:
        return  # a pair written before commit records, or tables not written by write_tables
    if json.loads(encoded).get("control_sha256") != sha256_of(control_path):
        raise ArchiveError(control_path, f"not the control table committed with {state_path} (an interrupted "
                                         "write?): ingest the log again")


def _metadata(frame: pd.DataFrame, path: Path) -> dict[str, Any]:
    if METADATA_NAME not in frame.attrs:
        raise ArchiveError(path, f"no {METADATA_NAME} metadata: not written by write_tables")
    return frame.attrs[METADATA_NAME]


def tables_of(state: pd.DataFrame, control: pd.DataFrame, name: str | Path = "tables") -> MissionTables:
    """The `MissionTables` of a state and a control table that carry their metadata in ``attrs``.

    Raises
    ------
    ArchiveError
        If a table lacks the metadata or the two describe different missions.
    """
    state_meta, control_meta = _metadata(state, Path(name)), _metadata(control, Path(name))
    if state_meta != control_meta:
        raise ArchiveError(name, "state and control metadata differ: not the same mission")
    return MissionTables(state, control, state_meta)


def read_tables(state_path: str | Path, control_path: str | Path) -> MissionTables:
    """Read the tables written by :func:`write_tables`, metadata included.

    Raises
    ------
    ArchiveError
        If a file cannot be read, lacks the metadata, the two files describe different missions, or the
        control table is not the one committed with the state table.
    """
    state = read_frame(state_path, state_path)
    control = read_frame(control_path, control_path)
    state_meta, control_meta = _metadata(state, Path(state_path)), _metadata(control, Path(control_path))
    if state_meta.get("mission_id") == control_meta.get("mission_id"):
        _check_pair(Path(state_path), Path(control_path))  # one mission's tables from two writes
    if state_meta != control_meta:
        raise ArchiveError(control_path, f"metadata differ from {state_path}: not the same mission")
    return MissionTables(state, control, state_meta)
