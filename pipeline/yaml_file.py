"""Reading the project's YAML files: a mapping at the top level, or one line naming the file and the problem."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import ConfigError


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """The top-level mapping of a YAML file.

    Raises
    ------
    ConfigError
        The file cannot be read, is not valid YAML (with the line where known), or holds no mapping.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, f"cannot read file ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(path, f"not valid YAML{where}") from None
    if not isinstance(data, dict):
        raise ConfigError(path, "expected a mapping at the top level")
    return data
