"""One exception type per stage of the pipeline.

Every error names the file (or configuration) it concerns and the problem in one line, so that the
command line can print ``str(error)`` and exit with status 2 instead of a traceback.
"""
from __future__ import annotations

from pathlib import Path


class LrauvFddError(Exception):
    """Base class: ``<source>: <problem>`` on one line."""

    def __init__(self, source: str | Path, problem: str) -> None:
        self.source = str(source)
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{self.source}: {self.problem}")


class ConfigError(LrauvFddError):
    """A vehicle or run configuration file is missing, malformed or has a bad entry."""


class ArchiveError(LrauvFddError):
    """A mission log or archive entry cannot be read or turned into tables."""


class SimulationError(LrauvFddError):
    """Inputs to the simulator are inconsistent (shapes, time base, non-finite values)."""


class CalibrationError(LrauvFddError):
    """A mission cannot be calibrated (no usable windows, inconsistent tables)."""
