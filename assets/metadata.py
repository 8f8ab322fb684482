"""What the UI shows: figures as Markdown images, tables, time spans, links; and one-line failures.

Figures are embedded as ``data:`` URIs so that the UI shows them wherever the store lives.
"""
from __future__ import annotations

import base64
import math
import re
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import dagster as dg

from assets.settings import load_dagster_settings
from pipeline.errors import LrauvFddError

_MARKDOWN_IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)]+\.png)\)")


@contextmanager
def one_line_errors(source: str) -> Iterator[None]:
    """Turn a pipeline error (or any bug) into a `dagster.Failure` whose message is one line naming the file.

    ``source`` names what the step was working on (a mission id), for errors that do not name a file.
    """
    try:
        yield
    except LrauvFddError as error:
        raise dg.Failure(description=str(error), allow_retries=False) from None
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as error:
        problem = " ".join(str(error).split())
        raise dg.Failure(description=f"{source}: unexpected {type(error).__name__}: {problem}") from error


def encode_png(path: str | Path) -> str:
    return base64.b64encode(Path(path).read_bytes()).decode()


def png_markdown(name: str, encoded: str) -> str:
    return f"![{name}](data:image/png;base64,{encoded})"


def figures_markdown(figures: Mapping[str, str]) -> dg.MetadataValue:
    """``{name: base64 PNG}`` as one Markdown value, one image per figure."""
    return dg.MetadataValue.md("\n\n".join(f"**{name}**\n\n{png_markdown(name, data)}" for name, data in figures.items()))


def embed_figures(markdown: str, figures: Mapping[str, str]) -> str:
    """Replace ``![alt](file.png)`` links of a report by the embedded figure of that file name."""
    def replace(match: re.Match[str]) -> str:
        data = figures.get(Path(match.group(2)).name)
        return png_markdown(match.group(1), data) if data else match.group(0)

    return _MARKDOWN_IMAGE.sub(replace, markdown)


def utc(time_s: float) -> str:
    return datetime.fromtimestamp(float(time_s), tz=timezone.utc).isoformat(timespec="seconds")


def time_span(times_s: Sequence[float]) -> dict[str, dg.MetadataValue]:
    """Start, end and hours of a time column [s since 1970]."""
    if len(times_s) == 0:
        return {"time span": dg.MetadataValue.text("empty")}
    start, end = float(times_s[0]), float(times_s[-1])
    return {"start (UTC)": dg.MetadataValue.text(utc(start)), "end (UTC)": dg.MetadataValue.text(utc(end)),
            "duration [h]": dg.MetadataValue.float((end - start) / 3600.0)}


_UNIT_TYPES = {"bool": "bool", "text": "string", "0/1": "int64", "index": "int64"}
"""The column type a unit implies, for a schema declared before the table exists; other units are floats."""


def column_schema(units: Mapping[str, str], meanings: Mapping[str, str],
                  dtypes: Mapping[str, object] | None = None) -> dg.TableSchema:
    """A table's columns with their meanings and units (as the UI shows ``dagster/column_schema``), of the
    types in ``dtypes`` (a materialised table's), else as declared (types from the units)."""
    dtypes = dtypes or {}
    return dg.TableSchema(columns=[
        dg.TableColumn(name, str(dtypes[name]) if name in dtypes else _UNIT_TYPES.get(unit, "float64"),
                       description=f"{meanings[name]} [{unit}]")
        for name, unit in units.items()])


def shown(metadata: Mapping[str, Any], digits: int | None = None) -> dict[str, Any]:
    """``metadata`` as the UI should show it: every float (plain, ``MetadataValue.float`` or inside a JSON
    value) to ``digits`` significant digits (default ``catalogue.float_digits`` of the settings); the UI
    shows floats as they are, and 17 digits of a held-out RMSE say nothing."""
    digits = load_dagster_settings().float_digits if digits is None else digits

    def value(item: Any) -> Any:
        if isinstance(item, float):
            return float(f"{item:.{digits}g}") if math.isfinite(item) else item
        if isinstance(item, dict):
            return {k: value(v) for k, v in item.items()}
        if isinstance(item, list):
            return [value(v) for v in item]
        if isinstance(item, dg.FloatMetadataValue) and item.value is not None:
            return dg.MetadataValue.float(value(float(item.value)))
        if isinstance(item, dg.JsonMetadataValue):
            return dg.MetadataValue.json(value(item.data))
        return item

    return {key: value(item) for key, item in metadata.items()}


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)
