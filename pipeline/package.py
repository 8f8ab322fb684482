"""The installed package: its version and the settings files shipped with it (the ``configs`` package).

Every default path of the library comes from `config_path`, so a checkout, an editable install and a
wheel find the same files, and nothing points outside the installed package.
"""
from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from importlib.resources import files
from pathlib import Path


def package_version() -> str:
    """The installed lrauv-fdd version, ``unknown`` when run from a checkout that was never installed."""
    try:
        return version("lrauv-fdd")
    except PackageNotFoundError:
        return "unknown"


def configs_folder() -> Path:
    """The folder of the shipped ``configs`` package (installed as plain files, never zipped)."""
    return Path(str(files("configs")))


def config_path(*parts: str) -> Path:
    """A shipped settings file, e.g. ``config_path("vehicles", "tethys.yaml")``."""
    return configs_folder().joinpath(*parts)
