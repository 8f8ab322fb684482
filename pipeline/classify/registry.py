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

A refit registers nothing when a version of the model was fitted on the same training set with the same
settings and code (`fit_digest`, tagged on every version): the existing version is returned as it is, with its
role. The search and the registration hold one lock per model (`registration_lock`), so two identical refits at
once register one version. Every run logs the training set as a dataset (its digest the content hash, `training_digest`), the model
with its signature and an input example under the registered name, the calibration versions of the missions
and the code version as parameters, and descriptions of the experiment, run, model and version; the experiment
is a classic machine-learning one (`EXPERIMENT_KIND`), not the UI's GenAI view.
"""
from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import math
import tempfile
import warnings
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterator, Mapping

import numpy as np
import pandas as pd
from sklearn.metrics import roc_auc_score

from pipeline.archive.store import METADATA_NAME
from pipeline.classify.figures import roc_figure, sigmoid_figure
from pipeline.classify.indicators import indicator_meaning
from pipeline.classify.pooled import (ClassifierEvaluation, ClassifierFit, design_matrix, labelled_rows,
                                      model_columns, out_of_fold_scores, sample_labels)
from pipeline.classify.settings import ClassifierSettings, ClassifyError, load_classifier_settings

DESCRIPTION_TAG = "mlflow.note.content"
"""The tag the MLflow UI shows as an experiment's or a run's description."""
EXPERIMENT_KIND = ("mlflow.experimentKind", "custom_model_development")
"""The experiment tag and value that open it in the UI's machine-learning view (runs, models, comparison);
without the tag MLflow 3 opens an experiment in its GenAI view (traces, prompts)."""
FIT_DIGEST, TRAINING_DIGEST = "fit_digest", "training_digest"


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
    reused: bool = False
    """No new version: this one was fitted on the same training set with the same settings and code."""

    def role_text(self) -> str:
        """``(champion)``, ``(challenger)`` or ``(challenger: lost the race to version N)``, and
        ``, identical refit: nothing registered`` inside the brackets for a reused version."""
        if self.champion:
            role = "champion"
        else:
            role = f"challenger: lost the race to version {self.lost_race_to}" if self.lost_race_to else "challenger"
        return f"({role}, identical refit: nothing registered)" if self.reused else f"({role})"

    def as_json(self) -> dict[str, Any]:
        return {"run_id": self.run_id, "experiment_id": self.experiment_id, "model_name": self.model_name,
                "version": self.version, "champion": self.champion, "auc": self.auc,
                "champion_auc_before": self.champion_auc_before,
                "champion_version_before": self.champion_version_before, "run_url_path": self.run_url_path,
                "model_uri": self.model_uri, "lost_race_to": self.lost_race_to, "reused": self.reused}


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


def promotion_lock(tracking_uri: str) -> AbstractContextManager[None]:
    """An exclusive lock on the registry's promotions (`store_lock`)."""
    return store_lock(tracking_uri, "promotion")


def registration_lock(tracking_uri: str, name: str) -> AbstractContextManager[None]:
    """An exclusive lock on registering versions of model ``name`` (`store_lock`): the search for an identical
    version and the registration are one step, so two identical refits never both register."""
    return store_lock(tracking_uri, f"{name}.registration")


@contextmanager
def store_lock(tracking_uri: str, purpose: str) -> Iterator[None]:
    """An exclusive lock ``<store>.<purpose>.lock`` beside a SQLite store, else a file in the temporary folder
    named after the URI and purpose (then it serialises the processes of one host only)."""
    if tracking_uri.startswith("sqlite:///"):
        path = Path(tracking_uri[len("sqlite:///"):] + f".{purpose}.lock")
    else:
        key = hashlib.sha256(f"{tracking_uri} {purpose}".encode()).hexdigest()[:16]
        path = Path(tempfile.gettempdir()) / f"lrauv-fdd-{key}.lock"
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
    labels = sample_labels(training, settings)
    return float(roc_auc_score(labels[labels >= 0], scores[labels >= 0]))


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


def training_digest(training: pd.DataFrame) -> str:
    """Content hash of a training set, its columns and its rows by mission and time (16 hex digits; the order
    in which the missions were pooled does not change what was trained on): the digest of the dataset
    logged with each run."""
    rows = training.sort_values(["mission", "time"], kind="stable")
    digest = hashlib.sha256(json.dumps([str(c) for c in training.columns]).encode())
    digest.update(pd.util.hash_pandas_object(rows, index=False).to_numpy().tobytes())
    return digest.hexdigest()[:16]


def fit_digest(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings, code_version: str) -> str:
    """Hash of everything a registered version depends on: the training set (`training_digest`), the set's
    indicators, the fit and evaluation settings and the code version (16 hex digits)."""
    content = {TRAINING_DIGEST: training_digest(training), "code_version": code_version,
               "indicators": [dataclasses.asdict(settings.indicators[name])
                              for name in settings.indicator_columns(indicator_set)],
               "fit": dataclasses.asdict(settings.fit), "evaluation": dataclasses.asdict(settings.evaluation)}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


def _parameters(values: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(run parameters, values too long for one): strings and numbers as they are, the rest JSON-encoded; a
    value longer than MLflow's parameter limit (a thousand missions' calibration versions) becomes a note that
    names the artifact holding it."""
    from mlflow.utils.validation import MAX_PARAM_VAL_LENGTH

    params, long_values = {}, {}
    for key, value in values.items():
        text = value if isinstance(value, (str, int, float)) else json.dumps(value, default=str, sort_keys=True)
        if len(str(text)) > MAX_PARAM_VAL_LENGTH:
            long_values[key] = value
            text = f"sha256 {hashlib.sha256(str(text).encode()).hexdigest()[:16]}: see params/{key}.json"
        params[key] = text
    return params, long_values


def _experiment(client: Any, name: str, tracking_uri: str, description: str) -> None:
    """Create the experiment as a classic machine-learning one with its description, or give an existing one
    the kind and description it lacks (a description edited in the UI is kept)."""
    tags = {EXPERIMENT_KIND[0]: EXPERIMENT_KIND[1], DESCRIPTION_TAG: description}
    experiment = client.get_experiment_by_name(name)
    if experiment is None:
        client.create_experiment(name, artifact_location=artifact_location(tracking_uri), tags=tags)
        return
    for key, value in tags.items():
        if key not in experiment.tags:
            client.set_experiment_tag(experiment.experiment_id, key, value)


def _identical_version(client: Any, name: str, digest: str) -> Any | None:
    """The newest registered version of ``name`` whose ``fit_digest`` tag is ``digest``, else None."""
    found = client.search_model_versions(f"name = '{name}' and tags.{FIT_DIGEST} = '{digest}'")
    return max(found, key=lambda v: int(v.version)) if found else None


def _reused_run(client: Any, tracking_uri: str, name: str, alias: str, version: Any, auc: float) -> ClassifierRun:
    """A version registered before from the same training set, settings and code, with its role now and the
    champion AUC its promotion decision was taken against."""
    from mlflow.exceptions import MlflowException

    with promotion_lock(tracking_uri):  # after a promotion decision still being taken on that version
        try:
            champion = str(client.get_model_version_by_alias(name, alias).version)
        except MlflowException:
            champion = None
    experiment_id = client.get_run(version.run_id).info.experiment_id
    decided_against = version.tags.get("champion_auc_before", "none")
    return ClassifierRun(version.run_id, experiment_id, name, str(version.version), champion == str(version.version),
                         auc, None if decided_against == "none" else float(decided_against), champion,
                         f"#/experiments/{experiment_id}/runs/{version.run_id}", f"models:/{name}/{version.version}",
                         reused=True)


@contextmanager
def _integer_labels_never_missing() -> Iterator[None]:
    """Quiet MLflow's hint, each time it infers a dataset's schema, that integer columns cannot hold missing
    values: the training set's integer columns are its labels (``fault``, ``episode``), never missing."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Hint: Inferred schema contains integer column", UserWarning)
        yield


def _input_example(fit: ClassifierFit, training: pd.DataFrame, rows: int) -> pd.DataFrame:
    """The model's input (``const`` and its indicators) on ``rows`` training rows, fault and normal ones
    alike, so that the example shows both ends of the probability."""
    faults = training.index[training["fault"].to_numpy(bool)]
    normal = training.index[~training["fault"].to_numpy(bool)]
    chosen = list(faults[: rows // 2]) + list(normal[: rows - min(rows // 2, len(faults))])
    return design_matrix(training.loc[chosen], model_columns(fit.results)).reset_index(drop=True)


def model_description(indicator_set: str, settings: ClassifierSettings) -> str:
    """The registered model's description: what it predicts from which indicators."""
    indicators = "; ".join(f"`{name}`: {indicator_meaning(settings.indicators[name])}"
                           for name in settings.indicator_columns(indicator_set))
    return (f"Fault probability of every usable sample of a mission (pooled logit, Table 3.3 of the reference) from "
            f"the {indicator_set} indicators: {indicators}. Input: `const` = 1 and the indicators, as the signature "
            f"says; `@{settings.mlflow.champion_alias}` is the version to use.")


def _run_description(fit: ClassifierFit, evaluation: ClassifierEvaluation, digest: str) -> str:
    low, high = evaluation.intervals.get("auc_ci95", (math.nan, math.nan))
    return (f"The {fit.indicator_set} classifier fitted on {len(fit.missions)} missions ({fit.samples} usable "
            f"samples, {fit.faults} of faults; training set {digest}): leave-one-mission-out AUC "
            f"{evaluation.auc:.4f} [{low:.3f}, {high:.3f}]. Missions: {', '.join(fit.missions)}.")


def _version_description(evaluation: ClassifierEvaluation, promote: bool, champion_before: str | None,
                         champion_auc: float | None, lost_race_to: str | None) -> str:
    decision = "took the champion alias" if promote else "stays a challenger"
    if champion_before is None:
        against = "(no champion before)"
    elif champion_auc is None:
        against = f"(version {champion_before} could not be re-scored on these samples)"
    else:
        against = f"against version {champion_before}, re-scored on the same missions: AUC {champion_auc:.4f}"
    race = f"; lost the race to version {lost_race_to}" if lost_race_to else ""
    return (f"Leave-one-mission-out AUC {evaluation.auc:.4f} on {len(evaluation.missions)} missions; "
            f"{decision} {against}{race}.")


_DATASETS: dict[tuple[str, str], Any] = {}


def _training_dataset(training: pd.DataFrame, name: str, digest: str) -> Any:
    """The MLflow dataset of a training set, made once per content digest (`training_digest`) and name in this
    process: MLflow infers its schema value by value in Python (5 s for 100,000 rows of the residual columns),
    and every classifier of one evaluation logs the same training set. Only the last one is kept."""
    import mlflow

    key = (digest, name)
    if key not in _DATASETS:
        _DATASETS.clear()
        _DATASETS[key] = mlflow.data.from_pandas(training, name=name, targets="fault", digest=digest)
    return _DATASETS[key]


def log_classifier(fit: ClassifierFit, evaluation: ClassifierEvaluation, *, tracking_uri: str, experiment: str,
                   code_version: str, params: Mapping[str, Any], figures_dir: str | Path,
                   tags: Mapping[str, str] | None = None, settings: ClassifierSettings | None = None) -> ClassifierRun:
    """Log one fit as an MLflow run, register it, and decide the ``@champion`` alias; or, when a version was
    fitted on the same training set with the same settings and code (`fit_digest`), return that version.

    Parameters
    ----------
    fit, evaluation : ClassifierFit, ClassifierEvaluation
        The pooled model and its leave-one-mission-out evaluation, of the same indicator set.
    tracking_uri : str
        e.g. ``sqlite:///data/mlflow/mlflow.db``.
    experiment : str
        Experiment name (created if absent).
    code_version : str
        The code that fitted it: a parameter, and part of `fit_digest`.
    params : mapping
        Logged as run parameters beside the indicator set, columns, missions, code version and the
        calibration versions the training set records; values that are not strings are JSON-encoded.
    figures_dir : str or Path
        Where the ROC and sigmoid figures are written before they are logged.
    tags : mapping, optional
        Run tags (e.g. the orchestrator's run id and its URL).
    settings : ClassifierSettings, optional
        Model name pattern, alias and tolerance (default ``configs/classifiers.yaml``).
    """
    import mlflow
    from mlflow import MlflowClient
    from mlflow.models import infer_signature

    if fit.indicator_set != evaluation.indicator_set:
        raise ClassifyError("log_classifier", f"fit of {fit.indicator_set!r} but evaluation of {evaluation.indicator_set!r}")
    training = evaluation.training  # the champion is re-scored on the rows the evaluation scored
    if training is None:
        raise ClassifyError("log_classifier", f"the evaluation of {fit.indicator_set!r} holds no training rows")
    settings = settings or load_classifier_settings()
    cfg = settings.mlflow
    name = settings.model_name(fit.indicator_set)
    alias = str(cfg.champion_alias)
    figures_dir = Path(figures_dir)
    roc_path = roc_figure([evaluation], figures_dir / f"roc_{fit.indicator_set}.png")
    sigmoid_path = sigmoid_figure(fit, labelled_rows(training, settings), figures_dir / f"sigmoid_{fit.indicator_set}.png",
                                  bins=int(settings.evaluation.sigmoid_bins))
    data_digest = training_digest(training)
    version_key = fit_digest(training, fit.indicator_set, settings, code_version)
    with tracking(tracking_uri):
        client = MlflowClient(tracking_uri=tracking_uri, registry_uri=tracking_uri)
        _experiment(client, experiment, tracking_uri, str(cfg.experiment_description))
        with registration_lock(tracking_uri, name):  # one step: the search for an identical version, the registration
            identical = _identical_version(client, name, version_key)
            if identical is not None:
                return _reused_run(client, tracking_uri, name, alias, identical, evaluation.auc)
            champion_before, champion_auc = _champion(client, name, alias, training, settings)
            exp = mlflow.set_experiment(experiment)
            with mlflow.start_run(run_name=f"{fit.indicator_set} · {len(fit.missions)} missions · {data_digest[:8]}",
                                  description=_run_description(fit, evaluation, data_digest), tags=dict(tags or {})) as run:
                calibrations = training.attrs.get(METADATA_NAME, {}).get("calibration_versions", {})
                logged, long_values = _parameters({
                    "indicator_set": fit.indicator_set, "indicators": ",".join(fit.columns),
                    "missions_used": len(fit.missions), "cluster": fit.cluster, "clusters": fit.clusters,
                    "evaluation_scheme": evaluation.scheme, "fpr_limit": evaluation.fpr_limit,
                    "code_version": code_version, "calibration_versions": calibrations,
                    TRAINING_DIGEST: data_digest, FIT_DIGEST: version_key, **params})
                mlflow.log_params(logged)
                for key, value in long_values.items():
                    mlflow.log_dict(value, f"params/{key}.json")
                dataset = _training_dataset(training, f"training set ({len(fit.missions)} missions)", data_digest)
                with _integer_labels_never_missing():
                    mlflow.log_input(dataset, context="training")
                mlflow.log_dict({"missions": list(fit.missions)}, "missions.json")
                mlflow.log_dict(evaluation.as_json(), "evaluation.json")
                mlflow.log_table(fit.coefficients, "coefficients.json")
                with tempfile.TemporaryDirectory() as tmp:
                    table = Path(tmp) / "coefficients.csv"
                    fit.coefficients.to_csv(table, index=False)
                    mlflow.log_artifact(str(table))
                mlflow.log_artifact(str(roc_path), "figures")
                mlflow.log_artifact(str(sigmoid_path), "figures")
                example = _input_example(fit, training, int(cfg.input_example_rows))
                info = mlflow.statsmodels.log_model(
                    fit.results, name=name, registered_model_name=name, remove_data=True, input_example=example,
                    signature=infer_signature(example, pd.Series(np.asarray(fit.results.predict(example), dtype=float),
                                                                name="fault_probability")))
                with _integer_labels_never_missing():
                    mlflow.log_metrics(_metrics(evaluation), model_id=info.model_id, dataset=dataset)
                version = str(info.registered_model_version)
                client.set_model_version_tag(name, version, FIT_DIGEST, version_key)  # found from here on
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
        client.update_registered_model(name, description=model_description(fit.indicator_set, settings))
        client.update_model_version(name, version, description=_version_description(
            evaluation, promote, champion_before, champion_auc, lost_race_to))
        for key, value in {"lomo_auc": f"{evaluation.auc:.6f}", "role": decision,
                           "champion_auc_before": "none" if champion_auc is None else f"{champion_auc:.6f}",
                           FIT_DIGEST: version_key, TRAINING_DIGEST: data_digest, "code_version": code_version,
                           "missions": str(len(fit.missions))}.items():
            client.set_model_version_tag(name, version, key, value)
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


def ui_command(tracking_uri: str, *, executable: str = "mlflow") -> str:
    """The shell command that shows the store: one web worker and no job runner. By default ``mlflow ui``
    starts four workers and a job runner with eight consumers for GenAI evaluations, which nothing here uses:
    16 processes, 3.5 GiB resident on two cores; so, two processes and 0.5 GiB."""
    return (f"MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false {executable} ui --backend-store-uri {tracking_uri} "
            f"--workers 1")
