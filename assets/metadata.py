"""What the UI shows: figures as Markdown images, tables, time spans, links; and one-line failures.

Figures are embedded as ``data:`` URIs so that the UI shows them wherever the store lives.
"""
from __future__ import annotations

import base64
import re
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import dagster as dg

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
            "duration [h]": dg.MetadataValue.float(round((end - start) / 3600.0, 3))}


def column_schema(units: Mapping[str, str], dtypes: Mapping[str, object]) -> dg.TableSchema:
    """A table's columns with their units (as the UI shows ``dagster/column_schema``)."""
    return dg.TableSchema(columns=[dg.TableColumn(name, str(dtypes.get(name, "?")), description=f"[{unit}]")
                                   for name, unit in units.items()])


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)
