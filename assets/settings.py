"""The settings of the code location: ``configs/dagster/settings.yaml`` with environment overrides.

Read when a resource or the main job needs them, never at import time, so that a test (or a cluster) can
set ``LRAUV_FDD_*`` variables before the first run without reloading modules.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from pipeline.package import config_path, configs_folder
from pipeline.errors import ConfigError
from pipeline.yaml_file import read_yaml_mapping

SETTINGS_ENV = "LRAUV_FDD_DAGSTER_SETTINGS"
LAYOUTS = ("mbari", "flat")
EXECUTORS = ("in_process", "multiprocess", "dask")


@dataclass(frozen=True)
class DagsterSettings:
    """The resolved settings: every path absolute, every override applied (see the YAML for meanings)."""

    data_folder: Path
    archive_root: Path
    archive_layout: str
    store_root: str
    vehicles_folder: Path
    default_vehicle: str
    mlflow_tracking_uri: str
    mlflow_experiment: str
    mlflow_ui_port: int
    dagster_home: Path
    instance_config: Path
    sensor_interval_s: int
    sensor_hash_budget_s: float
    nightly_cron: str
    timezone: str
    pooled_interval_s: int
    automation_running: bool
    owners: tuple[str, ...]
    asset_tags: Mapping[str, str]
    float_digits: int
    dagster_ui_port: int
    code_version: str
    reference_table: Mapping[str, Mapping[str, float]]
    heldout_gain_tolerance_deg: float
    executor: str
    """How a run's steps are executed: ``in_process`` (one after the other in the run's process), ``multiprocess`` (a process per step) or ``dask``."""
    dask_scheduler_address: str
    """With ``dask``: the scheduler the steps go to (``tcp://host:8786``); empty, a LocalCluster per run."""
    source: Path
    environment: Mapping[str, str]
    """Setting name → the environment variable that set it, for the settings the environment overrides
    with a value used as it stands (absolute paths, URLs, names), which resources then take as ``dg.EnvVar``."""


def default_settings_path() -> Path:
    return config_path("dagster", "settings.yaml")


def _section(data: Mapping[str, Any], name: str, keys: tuple[str, ...], path: Path) -> Mapping[str, Any]:
    section = data.get(name)
    if not isinstance(section, dict):
        raise ConfigError(path, f"{name}: missing section")
    for key in keys:
        if key not in section:
            raise ConfigError(path, f"{name}.{key}: missing")
    return section


def _override(section: Mapping[str, Any], key: str, env_key: str = "env") -> Any:
    """The environment variable named by ``section[env_key]`` if set and not empty, else ``section[key]``."""
    name = section.get(env_key)
    value = os.environ.get(str(name)) if name else None
    return value if value else section[key]


def _path(text: str, data_folder: Path | None = None) -> Path:
    """A path relative to the working directory unless absolute, with ``{configs}`` (the shipped settings
    folder) and ``{data}`` filled in."""
    fields = {"configs": configs_folder().as_posix()}
    if data_folder is not None:
        fields["data"] = data_folder.as_posix()
    path = Path(str(text).format(**fields)).expanduser()
    return path if path.is_absolute() else Path.cwd() / path


def load_dagster_settings(path: str | Path | None = None) -> DagsterSettings:
    """Read the settings (``LRAUV_FDD_DAGSTER_SETTINGS`` or ``configs/dagster/settings.yaml``).

    Raises
    ------
    ConfigError
        One line naming the file and the key that is missing or bad.
    """
    path = Path(path or os.environ.get(SETTINGS_ENV) or default_settings_path())
    data = read_yaml_mapping(path)
    data_section = _section(data, "data", ("folder",), path)
    archive = _section(data, "archive", ("root", "layout"), path)
    store = _section(data, "store", ("root",), path)
    vehicles = _section(data, "vehicles", ("folder", "default"), path)
    mlflow = _section(data, "mlflow", ("tracking_uri", "experiment", "ui_port"), path)
    home = _section(data, "dagster_home", ("folder", "instance_config"), path)
    automation = _section(data, "automation", ("sensor_interval_s", "sensor_hash_budget_s", "nightly_cron",
                                               "timezone", "pooled_interval_s", "default_status"), path)
    checks = _section(data, "checks", ("heldout_gain_tolerance_deg",), path)
    catalogue = _section(data, "catalogue", ("owners", "tags", "float_digits", "dagster_ui_port"), path)
    if not isinstance(catalogue["owners"], list) or not all(isinstance(o, str) for o in catalogue["owners"]):
        raise ConfigError(path, "catalogue.owners: expected a list of team:<name> or e-mail addresses")
    if not isinstance(catalogue["tags"], dict):
        raise ConfigError(path, "catalogue.tags: expected a mapping of tag names to values")
    executor = _section(data, "executor", ("kind", "dask_scheduler"), path)
    executor_kind = str(_override(executor, "kind", "kind_env"))
    if executor_kind not in EXECUTORS:
        raise ConfigError(path, f"executor.kind: {executor_kind!r} is not one of {EXECUTORS}")
    if automation["default_status"] not in ("stopped", "running"):
        raise ConfigError(path, "automation.default_status: expected stopped or running")
    reference = data.get("reference_table_3_4")
    if not isinstance(reference, dict):
        raise ConfigError(path, "reference_table_3_4: missing section")
    environment = {name: str(section[key]) for name, section, key in (
        ("archive_root", archive, "env"), ("archive_layout", archive, "layout_env"), ("store_root", store, "env"),
        ("vehicles_folder", vehicles, "env")) if section.get(key) and os.environ.get(str(section[key]))}
    data_folder = _path(_override(data_section, "folder"))
    layout = str(_override(archive, "layout", "layout_env"))
    if layout not in LAYOUTS:
        raise ConfigError(path, f"archive.layout: {layout!r} is not one of {LAYOUTS}")
    store_root = str(_override(store, "root")).format(data=data_folder.as_posix())
    if "://" not in store_root:
        store_root = str(_path(store_root))
    try:
        ui_port = int(_override(mlflow, "ui_port", "ui_port_env"))
        intervals = int(automation["sensor_interval_s"]), int(automation["pooled_interval_s"])
        hash_budget_s = float(automation["sensor_hash_budget_s"])
        tolerance = float(checks["heldout_gain_tolerance_deg"])
        float_digits, dagster_ui_port = int(catalogue["float_digits"]), int(catalogue["dagster_ui_port"])
    except (TypeError, ValueError) as exc:
        raise ConfigError(path, f"expected a number ({exc})") from None
    resolved = {"archive_root": str(_path(_override(archive, "root"), data_folder)), "archive_layout": layout,
                "store_root": store_root, "vehicles_folder": str(_path(_override(vehicles, "folder")))}
    environment = {name: env for name, env in environment.items() if os.environ[env] == resolved[name]}
    return DagsterSettings(
        data_folder=data_folder,
        archive_root=_path(_override(archive, "root"), data_folder),
        archive_layout=layout,
        store_root=store_root,
        vehicles_folder=_path(_override(vehicles, "folder")),
        default_vehicle=str(vehicles["default"]),
        mlflow_tracking_uri=str(mlflow["tracking_uri"] or ""),
        mlflow_experiment=str(mlflow["experiment"] or ""),
        mlflow_ui_port=ui_port,
        dagster_home=_path(home["folder"], data_folder),
        instance_config=_path(home["instance_config"]),
        sensor_interval_s=intervals[0],
        sensor_hash_budget_s=hash_budget_s,
        nightly_cron=str(automation["nightly_cron"]),
        timezone=str(automation["timezone"]),
        pooled_interval_s=intervals[1],
        automation_running=automation["default_status"] == "running",
        owners=tuple(catalogue["owners"]),
        asset_tags=MappingProxyType({str(k): str(v) for k, v in catalogue["tags"].items()}),
        float_digits=float_digits,
        dagster_ui_port=dagster_ui_port,
        code_version=str(data.get("code_version", "")),
        reference_table=MappingProxyType({k: MappingProxyType(dict(v)) for k, v in reference.items()}),
        heldout_gain_tolerance_deg=tolerance,
        executor=executor_kind,
        dask_scheduler_address=str(_override(executor, "dask_scheduler", "dask_scheduler_env") or ""),
        source=path,
        environment=MappingProxyType(environment),
    )
