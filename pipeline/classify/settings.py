"""The settings of the classifiers: ``configs/classifiers.yaml`` → a validated `ClassifierSettings`."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping


from pipeline.package import config_path
from pipeline.errors import ConfigError, LrauvFddError
from pipeline.yaml_file import read_yaml_mapping, typed_section

TRANSFORMS = ("identity", "negate", "abs", "abs_from_median")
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
class ResidualSettings:
    """The residual simulation (``residuals:``)."""

    window_s: float
    restart_every_s: float
    initial_state_fit_s: float
    actuator_inputs: str
    saturation_margin_deg: float
    divergence_pitch_deg: float
    divergence_pitch_rate_deg_s: float
    divergence_heave_m_s: float
    divergence_pitch_residual_deg: float
    prediction_horizon_s: float


@dataclass(frozen=True)
class PooledFitSettings:
    """The pooled logistic fit (``fit:``)."""

    cluster_block_s: float
    max_iterations: int


@dataclass(frozen=True)
class EvaluationSettings:
    """Operating points and event scoring (``evaluation:``)."""

    fpr_limit: float
    detection_grace_s: float
    alarm_merge_s: float
    detection_lead_s: float
    bootstrap_replicates: int
    bootstrap_seed: int
    isolation_c: float
    isolation_min_window_s: float
    sigmoid_bins: int


@dataclass(frozen=True)
class MlflowSettings:
    """The tracking store, names and champion rule (``mlflow:``)."""

    experiment: str
    experiment_description: str
    input_example_rows: int
    model_name: str
    tracking_uri: str
    tracking_uri_env: str
    champion_alias: str
    challenger_tag: str
    auc_tolerance: float


@dataclass(frozen=True)
class ClassifierSettings:
    """The contents of ``configs/classifiers.yaml`` (see that file for each meaning and unit)."""

    residuals: ResidualSettings
    indicators: Mapping[str, IndicatorSpec]
    indicator_sets: Mapping[str, tuple[str, ...]]
    fit: PooledFitSettings
    evaluation: EvaluationSettings
    mlflow: MlflowSettings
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
        return self.mlflow.model_name.format(indicator_set=indicator_set)

    def tracking_uri(self) -> str:
        """The environment override if set, else the configured URI with ``{cwd}`` (the working directory)
        filled in."""
        override = os.environ.get(self.mlflow.tracking_uri_env)
        if override:
            return override
        return self.mlflow.tracking_uri.format(cwd=Path.cwd().as_posix())


def default_settings_path() -> Path:
    return config_path("classifiers.yaml")


def load_classifier_settings(path: str | Path | None = None) -> ClassifierSettings:
    """Read the classifier settings (default: the shipped ``configs/classifiers.yaml``).

    Raises
    ------
    ConfigError
        One line naming the file and the key: a missing, unknown or mistyped key, an unknown transform,
        or an indicator set naming an unknown indicator.
    """
    path = Path(path) if path is not None else default_settings_path()
    data = read_yaml_mapping(path)
    unknown = sorted(set(data) - {"residuals", "indicators", "indicator_sets", "fit", "evaluation", "mlflow"})
    if unknown:
        raise ConfigError(path, f"{unknown[0]}: unknown section")
    residuals = typed_section(data, "residuals", ResidualSettings, path)
    if residuals.actuator_inputs not in ACTUATOR_INPUTS:
        raise ConfigError(path, f"residuals.actuator_inputs: {residuals.actuator_inputs!r} is not one of "
                                f"{ACTUATOR_INPUTS}")
    if not 0 < residuals.restart_every_s <= residuals.window_s:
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
        fit=typed_section(data, "fit", PooledFitSettings, path),
        evaluation=typed_section(data, "evaluation", EvaluationSettings, path),
        mlflow=typed_section(data, "mlflow", MlflowSettings, path),
        source=path,
    )
