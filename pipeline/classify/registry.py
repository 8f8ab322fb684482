"""MLflow: one run per classifier fit, the model registered as ``lrauv-fault-<set>``, promotion by alias.

The tracking store is a SQLite file (no server); ``mlflow ui --backend-store-uri <uri>`` shows it. A new
version takes the ``@champion`` alias only if its leave-one-mission-out AUC is not worse (within
``auc_tolerance``) than the current champion's on the same samples: the champion's indicators are
re-scored leave-one-mission-out on the new training set, so both AUCs are out-of-fold AUCs of the same
missions (`rescore_auc`). Otherwise the version is tagged ``challenger``. The decision
and both AUCs are logged on the run and on the model version.

Promotion is one compare-and-set (`promotion_lock`): under an exclusive lock beside the SQLite store, the
alias is read again; when another run moved it since this run read it, the new champion is re-scored and
the decision taken against it, so two concurrent refits never both claim the champion. A version that
would have won against the champion it started from but lost against the one another run promoted meanwhile
says so: ``challenger: lost the race to version N``.
"""
from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterator, Mapping

import numpy as np
import pandas as pd
from sklearn.metrics import roc_auc_score

from pipeline.classify.figures import roc_figure, sigmoid_figure
from pipeline.classify.pooled import ClassifierEvaluation, ClassifierFit, model_columns, out_of_fold_scores
from pipeline.classify.settings import ClassifierSettings, ClassifyError, load_classifier_settings


@dataclass(frozen=True)
class ClassifierRun:
    """What `log_classifier` logged: the run, the registered version and the promotion decision."""

    run_id: str
    experiment_id: str
    model_name: str
    version: str
    champion: bool
    auc: float
    champion_auc_before: float | None
    champion_version_before: str | None
    run_url_path: str
    model_uri: str
    lost_race_to: str | None = None

    def role_text(self) -> str:
        """``(champion)``, ``(challenger)`` or ``(challenger: lost the race to version N)``."""
        if self.champion:
            return "(champion)"
        return f"(challenger: lost the race to version {self.lost_race_to})" if self.lost_race_to else "(challenger)"

    def as_json(self) -> dict[str, Any]:
        return {"run_id": self.run_id, "experiment_id": self.experiment_id, "model_name": self.model_name,
                "version": self.version, "champion": self.champion, "auc": self.auc,
                "champion_auc_before": self.champion_auc_before,
                "champion_version_before": self.champion_version_before, "run_url_path": self.run_url_path,
                "model_uri": self.model_uri, "lost_race_to": self.lost_race_to}


@contextmanager
def tracking(uri: str) -> Iterator[None]:
    """Point the mlflow fluent API at ``uri`` for the duration (restored afterwards)."""
    import mlflow

    if uri.startswith("sqlite:///"):
        Path(uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    before_tracking, before_registry = mlflow.get_tracking_uri(), mlflow.get_registry_uri()
    mlflow.set_tracking_uri(uri)
    mlflow.set_registry_uri(uri)
    try:
        yield
    finally:
        mlflow.set_tracking_uri(before_tracking)
        mlflow.set_registry_uri(before_registry)


@contextmanager
def promotion_lock(tracking_uri: str) -> Iterator[None]:
    """An exclusive lock on the registry's promotions: ``<store>.promotion.lock`` beside a SQLite store, else a
    file in the temporary folder named after the URI (then it serialises the promotions of one host only)."""
    if tracking_uri.startswith("sqlite:///"):
        path = Path(tracking_uri[len("sqlite:///"):] + ".promotion.lock")
    else:
        path = Path(tempfile.gettempdir()) / f"lrauv-fdd-{hashlib.sha256(tracking_uri.encode()).hexdigest()[:16]}.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _champion(client: Any, name: str, alias: str, training: pd.DataFrame | None,
              settings: ClassifierSettings) -> tuple[str | None, float | None]:
    """The version holding ``alias`` and its AUC re-scored on ``training`` (`rescore_auc`); Nones without one."""
    import mlflow
    from mlflow.exceptions import MlflowException

    try:
        current = client.get_model_version_by_alias(name, alias)
    except MlflowException:
        return None, None  # no registered model or no champion yet
    if training is None:
        return str(current.version), None
    return str(current.version), rescore_auc(mlflow.statsmodels.load_model(f"models:/{name}/{current.version}"),
                                             training, settings)


REGISTRY_SCHEMES = ("models:/", "runs:/")
"""Model URIs resolved through the tracking store; anything else is a local path or another store's URL."""


def load_model(model_uri: str, tracking_uri: str, *, trust_local: bool = False) -> Any:
    """The statsmodels results of a logged or registered model (e.g. ``models:/lrauv-fault-simulated@champion``).

    Loading a model unpickles it, which can run any code: only registry URIs (:data:`REGISTRY_SCHEMES`) are
    loaded unless ``trust_local`` says the caller trusts a local path.

    Raises
    ------
    ClassifyError
        If the URI is not a registry URI and ``trust_local`` is false, or the model cannot be loaded.
    """
    import mlflow
    from mlflow.exceptions import MlflowException

    if not model_uri.startswith(REGISTRY_SCHEMES) and not trust_local:
        raise ClassifyError(model_uri, "not a registry URI (models:/... or runs:/...): loading a local model "
                                       "unpickles it, which can run any code; pass --trust-local-model if you "
                                       "trust it")

    with tracking(tracking_uri):
        try:
            return mlflow.statsmodels.load_model(model_uri)
        except (MlflowException, OSError) as exc:
            message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ClassifyError(model_uri, f"cannot load the model from {tracking_uri} ({message})") from None


def rescore_auc(results: Any, training: pd.DataFrame, settings: ClassifierSettings) -> float | None:
    """The leave-one-mission-out AUC, on ``training``, of a model of a registered logit's indicators.

    The registered model's own predictions would be in-sample on the missions it was trained on (and so
    flatter it against any out-of-fold AUC); its indicators are refitted fold by fold instead, exactly as
    the new version was evaluated. None when the training set lacks one of its indicators.
    """
    columns = model_columns(results)
    if any(c not in training for c in columns):
        return None
    probe = dataclasses.replace(settings, indicator_sets=MappingProxyType({"registered": columns}))
    scores, *_ = out_of_fold_scores(training, "registered", probe)
    return float(roc_auc_score(training["fault"].to_numpy(), scores))


def _metrics(evaluation: ClassifierEvaluation) -> dict[str, float]:
    ev = evaluation.events.as_json()
    metrics = {"lomo_auc": evaluation.auc, "tpr_at_fpr_limit": evaluation.at_fpr_limit.tpr,
               "fpr_at_fpr_limit": evaluation.at_fpr_limit.fpr, "threshold_at_fpr_limit": evaluation.at_fpr_limit.threshold,
               "youden_tpr": evaluation.youden.tpr, "youden_fpr": evaluation.youden.fpr,
               "youden_threshold": evaluation.youden.threshold, "false_alarms_per_24h": ev["false_alarms_per_24h"],
               "episodes": ev["episodes"], "episodes_detected": ev["detected"], "in_sample_folds": evaluation.in_sample_folds}
    if evaluation.in_fold:
        in_fold = evaluation.in_fold
        metrics.update({"in_fold_tpr": in_fold["tpr"], "in_fold_fpr": in_fold["fpr"],
                        "in_fold_false_alarms_per_24h": in_fold["events"]["false_alarms_per_24h"],
                        "in_fold_episodes_detected": in_fold["events"]["detected"]})
    for name in ("auc_ci95", "tpr_ci95", "false_alarms_per_24h_ci95"):
        if name in evaluation.intervals:
            metrics[f"{name}_low"], metrics[f"{name}_high"] = evaluation.intervals[name]
    if ev["fraction_detected"] is not None:
        metrics["fraction_episodes_detected"] = ev["fraction_detected"]
    if ev["median_delay_s"] is not None:
        metrics["median_detection_delay_s"] = ev["median_delay_s"]
    for kind, auc in evaluation.per_kind_auc.items():
        metrics[f"auc_{kind}"] = auc
    for kind, summary in ev["per_kind"].items():
        if summary["fraction_detected"] is not None:
            metrics[f"fraction_detected_{kind}"] = summary["fraction_detected"]
    return {k: float(v) for k, v in metrics.items() if v is not None and np.isfinite(v)}


def log_classifier(fit: ClassifierFit, evaluation: ClassifierEvaluation, *, tracking_uri: str, experiment: str,
                   params: Mapping[str, Any], figures_dir: str | Path,
                   settings: ClassifierSettings | None = None) -> ClassifierRun:
    """Log one fit as an MLflow run, register it, and decide the ``@champion`` alias.

    Parameters
    ----------
    fit, evaluation : ClassifierFit, ClassifierEvaluation
        The pooled model and its leave-one-mission-out evaluation, of the same indicator set.
    tracking_uri : str
        e.g. ``sqlite:///data/mlflow/mlflow.db``.
    experiment : str
        Experiment name (created if absent).
    params : mapping
        Logged as run parameters beside the indicator set, columns and missions (e.g. calibration
        versions, code version); values that are not strings are JSON-encoded.
    figures_dir : str or Path
        Where the ROC and sigmoid figures are written before they are logged.
    settings : ClassifierSettings, optional
        Model name pattern, alias and tolerance (default ``configs/classifiers.yaml``).
    """
    import mlflow
    from mlflow import MlflowClient

    if fit.indicator_set != evaluation.indicator_set:
        raise ClassifyError("log_classifier", f"fit of {fit.indicator_set!r} but evaluation of {evaluation.indicator_set!r}")
    settings = settings or load_classifier_settings()
    training = evaluation.training  # the champion is re-scored on the rows the evaluation scored
    cfg = settings.mlflow
    name = settings.model_name(fit.indicator_set)
    alias = str(cfg.champion_alias)
    figures_dir = Path(figures_dir)
    roc_path = roc_figure([evaluation], figures_dir / f"roc_{fit.indicator_set}.png")
    sigmoid_path = sigmoid_figure(fit, training, figures_dir / f"sigmoid_{fit.indicator_set}.png",
                                  bins=int(settings.evaluation.sigmoid_bins)) if training is not None else None
    with tracking(tracking_uri):
        client = MlflowClient(tracking_uri=tracking_uri, registry_uri=tracking_uri)
        champion_before, champion_auc = _champion(client, name, alias, training, settings)
        if client.get_experiment_by_name(experiment) is None:
            client.create_experiment(experiment, artifact_location=artifact_location(tracking_uri))
        exp = mlflow.set_experiment(experiment)
        with mlflow.start_run(run_name=f"{fit.indicator_set} ({len(fit.missions)} missions)") as run:
            logged = {"indicator_set": fit.indicator_set, "indicators": ",".join(fit.columns),
                      "missions_used": len(fit.missions), "cluster": fit.cluster, "clusters": fit.clusters,
                      "evaluation_scheme": evaluation.scheme, "fpr_limit": evaluation.fpr_limit, **params}
            mlflow.log_params({k: v if isinstance(v, (str, int, float)) else json.dumps(v, default=str)
                               for k, v in logged.items()})
            mlflow.log_dict({"missions": list(fit.missions)}, "missions.json")
            mlflow.log_metrics(_metrics(evaluation))
            mlflow.log_dict(evaluation.as_json(), "evaluation.json")
            mlflow.log_table(fit.coefficients, "coefficients.json")
            with tempfile.TemporaryDirectory() as tmp:
                table = Path(tmp) / "coefficients.csv"
                fit.coefficients.to_csv(table, index=False)
                mlflow.log_artifact(str(table))
            mlflow.log_artifact(str(roc_path), "figures")
            if sigmoid_path is not None:
                mlflow.log_artifact(str(sigmoid_path), "figures")
            info = mlflow.statsmodels.log_model(fit.results, name="model", registered_model_name=name,
                                                remove_data=True)
            version = str(info.registered_model_version)
        tolerance = float(cfg.auc_tolerance)
        lost_race_to = None
        with promotion_lock(tracking_uri):  # compare-and-set: decide against the champion as it is now
            champion_now, auc_now = _champion(client, name, alias, None, settings)
            if champion_now != champion_before:  # another run promoted since this one read the champion
                would_have_won = _wins(evaluation.auc, champion_before, champion_auc, tolerance)
                champion_now, auc_now = _champion(client, name, alias, training, settings)
                promote = _wins(evaluation.auc, champion_now, auc_now, tolerance)
                lost_race_to = champion_now if would_have_won and not promote else None
                champion_before, champion_auc = champion_now, auc_now
            else:
                promote = _wins(evaluation.auc, champion_before, champion_auc, tolerance)
            if promote:
                client.set_registered_model_alias(name, alias, version)
        decision = "champion" if promote else str(cfg.challenger_tag)
        client.set_tag(run.info.run_id, "promotion", decision)
        client.set_tag(run.info.run_id, "champion_version_before", champion_before or "none")
        if lost_race_to is not None:
            client.set_tag(run.info.run_id, "lost_race_to", lost_race_to)
        if champion_auc is not None:
            client.log_metric(run.info.run_id, "champion_auc_before", champion_auc)
        client.log_metric(run.info.run_id, "promoted", 1.0 if promote else 0.0)
        client.set_model_version_tag(name, version, "lomo_auc", f"{evaluation.auc:.6f}")
        client.set_model_version_tag(name, version, "role", decision)
        client.set_model_version_tag(name, version, "champion_auc_before",
                                     "none" if champion_auc is None else f"{champion_auc:.6f}")
    return ClassifierRun(run.info.run_id, exp.experiment_id, name, version, promote, evaluation.auc, champion_auc,
                         champion_before, f"#/experiments/{exp.experiment_id}/runs/{run.info.run_id}",
                         f"models:/{name}/{version}", lost_race_to)


def _wins(auc: float, champion: str | None, champion_auc: float | None, tolerance: float) -> bool:
    """Whether a version of LOMO ``auc`` takes the alias from ``champion`` (re-scored ``champion_auc``):
    always without a champion, never when the champion could not be re-scored on the same samples."""
    return champion is None or (champion_auc is not None and auc >= champion_auc - tolerance)


def artifact_location(tracking_uri: str) -> str | None:
    """``<folder of the SQLite file>/artifacts`` as a file URI (else None: the server's default), so that
    artifacts never land in the working directory."""
    if not tracking_uri.startswith("sqlite:///"):
        return None
    return (Path(tracking_uri[len("sqlite:///"):]).resolve().parent / "artifacts").as_uri()


def ui_command(tracking_uri: str) -> str:
    """The shell command that shows the store: ``mlflow ui --backend-store-uri <uri>``."""
    return f"mlflow ui --backend-store-uri {tracking_uri}"
