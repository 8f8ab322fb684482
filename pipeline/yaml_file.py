"""Reading the project's YAML files: a mapping at the top level, sections as validated dataclasses, or one line
naming the file and the problem."""
from __future__ import annotations

import math
from collections import abc
from dataclasses import MISSING, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, TypeVar, get_args, get_origin, get_type_hints

import yaml

from pipeline.errors import ConfigError

T = TypeVar("T")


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
    except UnicodeDecodeError:
        raise ConfigError(path, "not a text (UTF-8) YAML file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(path, f"not valid YAML{where}") from None
    if not isinstance(data, dict):
        raise ConfigError(path, "expected a mapping at the top level")
    return data


def typed_section(data: Mapping[str, Any], name: str, cls: type[T], path: str | Path) -> T:
    """The mapping ``data[name]`` as the frozen dataclass ``cls``, validated field by field.

    Every field without a default is required, a key that is not a field is refused (a typo must not be
    ignored), and each value must have its field's type: ``float`` and ``int`` (no booleans, finite),
    ``str``, ``bool``, ``tuple[str, ...]`` from a list, ``Mapping[str, float]`` from a mapping.

    Raises
    ------
    ConfigError
        One line naming the file and the key, ``<section>.<key>: ...``.
    """
    section = data.get(name)
    if not isinstance(section, dict):
        raise ConfigError(path, f"{name}: missing section")
    hints = get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(map(str, section)) - set(known))
    if unknown:
        raise ConfigError(path, f"{name}.{unknown[0]}: unknown key; known keys are {sorted(known)}")
    values = {}
    for key, spec in known.items():
        if key not in section:
            if spec.default is MISSING and spec.default_factory is MISSING:
                raise ConfigError(path, f"{name}.{key}: missing")
            continue
        values[key] = _typed_value(section[key], hints[key], f"{name}.{key}", path)
    return cls(**values)


def _typed_value(value: Any, kind: Any, where: str, path: str | Path) -> Any:
    origin, args = get_origin(kind), get_args(kind)
    if kind is float or kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(path, f"{where}: {value!r} is not a number")
        if kind is int and value != int(value):
            raise ConfigError(path, f"{where}: {value!r} is not a whole number")
        return kind(value)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(path, f"{where}: {value!r} is not text")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, f"{where}: expected true or false, got {value!r}")
        return value
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        if not isinstance(value, list):
            raise ConfigError(path, f"{where}: expected a list")
        return tuple(_typed_value(item, args[0], where, path) for item in value)
    if origin in (Mapping, dict, abc.Mapping):
        if not isinstance(value, dict):
            raise ConfigError(path, f"{where}: expected a mapping")
        return MappingProxyType({str(k): _typed_value(v, args[1], f"{where}.{k}", path) for k, v in value.items()})
    raise TypeError(f"typed_section: unsupported field type {kind!r} at {where}")
