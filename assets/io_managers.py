"""One IO manager for every per-mission and pooled asset: files under a UPath root (a folder or an object store).

Layout ``<root>/<asset>/<mission>.parquet`` for partitioned assets and ``<root>/<asset>.parquet`` for pooled
ones; documents (dicts: the log reference, the calibration, the diagnosis, the classifiers) are ``.json``
beside them. DataFrames keep their ``attrs`` (the mission metadata of the tables) in the Parquet schema.
Local writes go through `pipeline.atomic.atomic_path`; an object store's single PUT is atomic by itself.
"""
from __future__ import annotations

import io
import json
from typing import Any

import dagster as dg
import pandas as pd
from upath import UPath

from assets.settings import load_dagster_settings
from pipeline.atomic import atomic_path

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
            obj.to_parquet(buffer, index=False)
        else:
            buffer.write(json.dumps(obj, indent=1, default=_jsonable).encode())
        _write_bytes(path, buffer.getvalue())

    def load_from_path(self, context: dg.InputContext, path: UPath) -> Any:
        with path.open("rb") as handle:
            data = handle.read()
        if self.format == "parquet":
            return pd.read_parquet(io.BytesIO(data))
        return json.loads(data)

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
            path = self.get_path_for_partition(context, asset_dir, key)
            path = path.with_name(path.name + self.extension)
            try:
                loaded[key] = self.load_from_path(context, path)
            except FileNotFoundError:
                if not allow_missing:
                    raise
                context.log.info(f"{context.asset_key.to_user_string()} of {key} not materialised yet: skipped")
        return loaded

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


def _jsonable(value: Any) -> Any:
    """numpy scalars and arrays, paths: what the pipeline's documents may hold besides plain types."""
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


class MissionStoreIOManager(dg.ConfigurableIOManagerFactory):
    """The store, rooted at ``root`` (a UPath URL or folder; empty: ``store.root`` of the settings)."""

    root: str = ""
    format: str = "parquet"

    def create_io_manager(self, context: dg.InitResourceContext) -> MissionStore:
        if self.format not in FORMATS:
            raise dg.Failure(f"MissionStoreIOManager.format: {self.format!r} is not one of {sorted(FORMATS)}")
        return MissionStore(UPath(self.root or load_dagster_settings().store_root), self.format)
