"""The settings of the classifiers: ``configs/classifiers.yaml`` → a validated `ClassifierSettings`."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping


from pipeline.errors import ConfigError, LrauvFddError
from pipeline.yaml_file import read_yaml_mapping

TRANSFORMS = ("identity", "negate", "abs")
ACTUATOR_INPUTS = ("command", "measured")


class ClassifyError(LrauvFddError):
    """Residuals or classifiers cannot be computed (no usable samples, one class only, bad model URI)."""


@dataclass(frozen=True)
class IndicatorSpec:
    """One indicator: ``transform`` of a column of the residual frame (see `pipeline.classify.indicators`)."""

    name: str
    column: str
    transform: str


@dataclass(frozen=True)
class ClassifierSettings:
    """The contents of ``configs/classifiers.yaml`` (see that file for each meaning and unit)."""

    residuals: Mapping[str, float]
    indicators: Mapping[str, IndicatorSpec]
    indicator_sets: Mapping[str, tuple[str, ...]]
    fit: Mapping[str, float]
    evaluation: Mapping[str, float]
    mlflow: Mapping[str, Any]
    source: Path

    def indicator_columns(self, indicator_set: str) -> tuple[str, ...]:
        """The indicator names of a set; an unknown set is a `ConfigError`."""
        try:
            return self.indicator_sets[indicator_set]
        except KeyError:
            raise ConfigError(self.source, f"indicator_sets.{indicator_set}: no such indicator set; sets are "
                                           f"{sorted(self.indicator_sets)}") from None

    def model_name(self, indicator_set: str) -> str:
        """Registered model name of a set, e.g. ``lrauv-fault-simulated``."""
        return str(self.mlflow["model_name"]).format(indicator_set=indicator_set)

    def tracking_uri(self) -> str:
        """The environment override if set, else the configured URI with ``{project}`` filled in."""
        override = os.environ.get(str(self.mlflow["tracking_uri_env"]))
        if override:
            return override
        project = Path(__file__).resolve().parents[2]
        return str(self.mlflow["tracking_uri"]).format(project=project.as_posix())


def default_settings_path() -> Path:
    return Path(__file__).resolve().parents[2] / "configs" / "classifiers.yaml"


def _section(data: Mapping[str, Any], name: str, keys: tuple[str, ...], path: Path) -> Mapping[str, Any]:
    section = data.get(name)
    if not isinstance(section, dict):
        raise ConfigError(path, f"{name}: missing section")
    missing = [k for k in keys if k not in section]
    if missing:
        raise ConfigError(path, f"{name}.{missing[0]}: missing")
    return MappingProxyType(dict(section))


def load_classifier_settings(path: str | Path | None = None) -> ClassifierSettings:
    """Read the classifier settings (default ``configs/classifiers.yaml``).

    Raises
    ------
    ConfigError
        One line naming the file and the key: a missing section or key, an unknown transform, or an
        indicator set naming an unknown indicator.
    """
    path = Path(path) if path is not None else default_settings_path()
    data = read_yaml_mapping(path)
    residuals = _section(data, "residuals", ("window_s", "restart_every_s", "initial_state_fit_s", "actuator_inputs",
                                             "elevator_rate_deg_s", "mass_position_rate_m_s",
                                             "elevator_limit_deg", "saturation_margin_deg"), path)
    if residuals["actuator_inputs"] not in ACTUATOR_INPUTS:
        raise ConfigError(path, f"residuals.actuator_inputs: {residuals['actuator_inputs']!r} is not one of "
                                f"{ACTUATOR_INPUTS}")
    if not 0 < residuals["restart_every_s"] <= residuals["window_s"]:
        raise ConfigError(path, "residuals: need 0 < restart_every_s <= window_s")
    indicators = {}
    for name, entry in (data.get("indicators") or {}).items():
        if not isinstance(entry, dict) or "column" not in entry:
            raise ConfigError(path, f"indicators.{name}: expected {{column: ..., transform: ...}}")
        transform = entry.get("transform", "identity")
        if transform not in TRANSFORMS:
            raise ConfigError(path, f"indicators.{name}.transform: {transform!r} is not one of {TRANSFORMS}")
        indicators[name] = IndicatorSpec(str(name), str(entry["column"]), transform)
    if not indicators:
        raise ConfigError(path, "indicators: missing section")
    sets = {}
    for name, members in (data.get("indicator_sets") or {}).items():
        if not isinstance(members, list) or not members:
            raise ConfigError(path, f"indicator_sets.{name}: expected a non-empty list")
        unknown = [m for m in members if m not in indicators]
        if unknown:
            raise ConfigError(path, f"indicator_sets.{name}: unknown indicator {unknown[0]!r}")
        sets[str(name)] = tuple(members)
    if not sets:
        raise ConfigError(path, "indicator_sets: missing section")
    return ClassifierSettings(
        residuals=residuals,
        indicators=MappingProxyType(indicators),
        indicator_sets=MappingProxyType(sets),
        fit=_section(data, "fit", ("cluster_block_s", "max_iterations"), path),
        evaluation=_section(data, "evaluation", ("fpr_limit", "detection_grace_s", "alarm_merge_s",
                                                 "sigmoid_bins"), path),
        mlflow=_section(data, "mlflow", ("experiment", "model_name", "tracking_uri", "tracking_uri_env",
                                         "champion_alias", "challenger_tag", "auc_tolerance"), path),
        source=path,
    )
