"""One IO manager for every per-mission and pooled asset: files under a UPath root (a folder or an object store).

Layout ``<root>/<asset>/<mission>.parquet`` for partitioned assets and ``<root>/<asset>.parquet`` for pooled
ones; documents (the log identity, the calibration, the diagnosis, the classifiers) are ``.json`` beside them.
DataFrames keep their mission metadata as the command line's tables do (`pipeline.archive.store`); a typed
document (`pipeline.calibration.Calibration`, `pipeline.archive.LogIdentity`) is written in its document form
and read back as the type the consuming asset's argument names.
Local writes go through `pipeline.atomic.atomic_path`; an object store's single PUT is atomic by itself.
"""
from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path
from typing import Any

import dagster as dg
import pandas as pd
from upath import UPath

from pipeline.archive import LogIdentity, check_mission_id, read_frame, write_frame
from pipeline.archive.discover import MISSION_ID
from pipeline.atomic import atomic_path
from pipeline.calibration import Calibration
from pipeline.errors import ArchiveError

LOCAL_PROTOCOLS = ("", "file", "local")
FORMATS = {"parquet": ".parquet", "json": ".json"}


class MissionStore(dg.UPathIOManager):
    """Parquet for DataFrames, JSON for documents; every partition is its own file."""

    def __init__(self, base_path: UPath, fmt: str) -> None:
        self.extension = FORMATS[fmt]
        self.format = fmt
        super().__init__(base_path=base_path)

    def dump_to_path(self, context: dg.OutputContext, obj: Any, path: UPath) -> None:
        buffer = io.BytesIO()
        if self.format == "parquet":
            if not isinstance(obj, pd.DataFrame):
                raise TypeError(f"{context.asset_key.to_user_string()}: the Parquet store takes DataFrames, "
                                f"not {type(obj).__name__}")
            write_frame(obj, buffer)
        else:
            buffer.write(json.dumps(_document(obj), indent=1, default=_jsonable).encode())
        _write_bytes(path, buffer.getvalue())

    def load_from_path(self, context: dg.InputContext, path: UPath) -> Any:
        with path.open("rb") as handle:
            data = handle.read()
        if self.format == "parquet":
            return read_frame(io.BytesIO(data), str(path))
        document = json.loads(data)
        kind = context.dagster_type.typing_type
        if kind is Calibration:
            return Calibration.from_dict(document, str(path))
        if kind is LogIdentity:
            return _log_identity(document)
        return document

    def load_partitions(self, context: dg.InputContext) -> Any:
        """A per-mission input gets its own mission's object; a pooled input always ``{mission: object}``
        (also for one mission), without the unmaterialised missions when the input allows missing ones.

        (The base class hands back the bare object when exactly one partition is loaded, dagster #28942.)
        """
        if context.has_partition_key:
            return super().load_partitions(context)
        allow_missing = bool((context.definition_metadata or {}).get("allow_missing_partitions", False))
        asset_dir = self._base_path.joinpath(*context.asset_key.path)
        loaded = {}
        for key in context.asset_partition_keys:
            if not MISSION_ID.fullmatch(key):
                context.log.warning(f"{context.asset_key.to_user_string()}: partition {key!r} is not a mission id: "
                                    "left out")
                continue
            path = self.get_path_for_partition(context, asset_dir, key)
            path = path.with_name(path.name + self.extension)
            try:
                loaded[key] = self.load_from_path(context, path)
            except FileNotFoundError:
                if not allow_missing:
                    raise
                context.log.info(f"{context.asset_key.to_user_string()} of {key} not materialised yet: skipped")
        return loaded

    def get_path_for_partition(self, context: dg.InputContext | dg.OutputContext, path: UPath,
                               partition: str) -> UPath:
        """``<asset dir>/<mission>``, only for a mission id (`pipeline.archive.check_mission_id`) and only under
        the store's root: a partition key such as ``../../x/evil`` or ``/etc/x`` never becomes a path.

        Raises
        ------
        ArchiveError
            Naming the key.
        """
        target = super().get_path_for_partition(context, path, check_mission_id(partition))
        if target.protocol in LOCAL_PROTOCOLS and not Path(target.path).resolve().is_relative_to(
                Path(self._base_path.path).resolve()):
            raise ArchiveError(repr(partition), f"resolves outside the store {self._base_path}")
        return target

    def get_metadata(self, context: dg.OutputContext, obj: Any) -> dict[str, Any]:
        if isinstance(obj, pd.DataFrame):
            return {"dagster/row_count": len(obj)}
        return {}


def _write_bytes(path: UPath, data: bytes) -> None:
    if path.protocol in LOCAL_PROTOCOLS:
        with atomic_path(path.path) as tmp:
            tmp.write_bytes(data)
    else:
        path.write_bytes(data)


def _document(obj: Any) -> Any:
    """The JSON form of a typed document; plain documents as they are."""
    if isinstance(obj, Calibration):
        return obj.to_dict()
    if isinstance(obj, LogIdentity):
        return {**dataclasses.asdict(obj), "path": str(obj.path), "syslog": str(obj.syslog) if obj.syslog else None}
    return obj


def _log_identity(document: dict[str, Any]) -> LogIdentity:
    return LogIdentity(**{**document, "path": Path(document["path"]),
                          "syslog": Path(document["syslog"]) if document["syslog"] else None})


def _jsonable(value: Any) -> Any:
    """numpy scalars and arrays, paths: what the pipeline's documents may hold besides plain types."""
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


class MissionStoreIOManager(dg.ConfigurableIOManagerFactory):
    """The store, rooted at ``root`` (a UPath URL or folder)."""

    root: str
    format: str = "parquet"

    def create_io_manager(self, context: dg.InitResourceContext) -> MissionStore:
        if self.format not in FORMATS:
            raise dg.Failure(f"MissionStoreIOManager.format: {self.format!r} is not one of {sorted(FORMATS)}")
        return MissionStore(UPath(self.root), self.format)
