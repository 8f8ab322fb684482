"""The installed package: its version and the settings files shipped with it (the ``configs`` package).

Every default path of the library comes from `config_path`, so a checkout, an editable install and a
wheel find the same files, and nothing points outside the installed package.
"""
from __future__ import annotations

import hashlib
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, version
from importlib.resources import files
from pathlib import Path


def package_version() -> str:
    """The installed lrauv-fdd version, ``unknown`` when run from a checkout that was never installed."""
    try:
        return version("lrauv-fdd")
    except PackageNotFoundError:
        return "unknown"


def source_digest(folder: Path | None = None) -> str:
    """SHA-256 (hex, 12 digits) of the Python sources under ``folder`` (default: the ``pipeline`` package),
    path and content of each ``.py`` file in sorted order; compiled caches do not count."""
    root = Path(folder) if folder is not None else Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:12]


@lru_cache(maxsize=1)
def code_version() -> str:
    """``<package version>+<source digest>``: what results computed by this code record and are cached under.
    The package version alone does not change between commits of a checkout, so a cached calibration or an
    "identical refit" of a classifier would outlive a change to the code that computed it."""
    return f"{package_version()}+{source_digest()}"


def configs_folder() -> Path:
    """The folder of the shipped ``configs`` package (installed as plain files, never zipped)."""
    return Path(str(files("configs")))


def config_path(*parts: str) -> Path:
    """A shipped settings file, e.g. ``config_path("vehicles", "tethys.yaml")``."""
    return configs_folder().joinpath(*parts)
