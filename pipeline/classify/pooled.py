"""Pooled logistic classifiers (§2.4, Eq. 2.14–2.15, Table 3.3) and their honest evaluation (§2.5, §3.4).

A classifier is logit p(fault) = β0 + β1·x1 + … over one indicator set, fitted by maximum likelihood with
statsmodels on the usable samples of every mission. Samples 0.4 s apart are not independent: the standard
errors are cluster-robust, clustered by mission (or, with one mission, by fault episode and blocks of
normal flight, `cluster_groups`), not the naive per-sample ones.

Evaluation is leave-one-mission-out: every mission is scored by a model fitted without it (with one
mission: leave one cluster block out; a fold whose training data lack a class is scored in-sample and
counted as such). The pooled out-of-fold scores give the ROC (scikit-learn's ``roc_curve`` and
``roc_auc_score``; TPR = TP / (TP + FN), FPR = FP / (FP + TN), the standard definitions, not §2.5's), the
AUC, the operating points (the highest TPR at FPR ≤ ``fpr_limit``, and Youden's J = TPR − FPR at its
maximum), the AUC of each fault kind (its fault samples against all normal samples), and event-level
figures at the first operating point (`pipeline.classify.events`).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd
import statsmodels.api as sm
from sklearn.metrics import roc_auc_score, roc_curve

from pipeline.classify.events import EventSummary, event_summary
from pipeline.classify.settings import ClassifierSettings, ClassifyError


def design_matrix(frame: pd.DataFrame, columns: tuple[str, ...] | list[str]) -> pd.DataFrame:
    """``const`` and the indicator ``columns`` of ``frame`` (the exogenous matrix of the logit)."""
    missing = [c for c in columns if c not in frame]
    if missing:
        raise ClassifyError("design matrix", f"no indicator column {missing[0]!r}")
    exog = frame[list(columns)].astype(float)
    exog.insert(0, "const", 1.0)
    return exog


def cluster_groups(training: pd.DataFrame, block_s: float) -> tuple[np.ndarray, str]:
    """Cluster labels of the rows and what they are.

    With samples of two or more missions the clusters are the missions. With one mission they are its
    fault episodes (each one cluster) and blocks of ``block_s`` [s] of normal flight.
    """
    missions = training["mission"].to_numpy()
    if np.unique(missions).size >= 2:
        return pd.factorize(missions)[0], "mission"
    episode = training["episode"].to_numpy()
    time = training["time"].to_numpy(float)
    block = np.floor((time - time.min()) / block_s).astype(np.int64)
    label = np.where(episode >= 0, episode, episode.max(initial=-1) + 1 + block)
    return pd.factorize(label)[0], "fault episode or normal block"


def _logit(training: pd.DataFrame, columns: tuple[str, ...], settings: ClassifierSettings,
           groups: np.ndarray | None) -> tuple[Any, tuple[str, ...]]:
    """Fitted statsmodels Logit results and the warnings it raised (e.g. perfect separation)."""
    y = training["fault"].to_numpy(float)
    if np.unique(y).size < 2:
        raise ClassifyError("logistic fit", f"{'fault' if y.any() else 'normal'} samples only: need both classes")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = sm.Logit(y, design_matrix(training, columns))
        kwargs: dict[str, Any] = {"disp": 0, "maxiter": int(settings.fit.max_iterations)}
        if groups is not None:
            kwargs.update(cov_type="cluster", cov_kwds={"groups": groups})
        try:
            results = model.fit(**kwargs)
            if not np.all(np.isfinite(results.params)):
                # Newton's steps can blow up on (quasi-)separated data; a quasi-Newton search stays finite
                results = model.fit(method="lbfgs", **kwargs)
        except np.linalg.LinAlgError as exc:
            raise ClassifyError("logistic fit", f"singular design ({exc}); is an indicator constant?") from None
        if not np.all(np.isfinite(results.params)):
            raise ClassifyError("logistic fit", f"coefficients not finite for {list(columns)}")
    return results, tuple(sorted({f"{w.category.__name__}: {w.message}" for w in caught}))


@dataclass(frozen=True)
class ClassifierFit:
    """A pooled logistic classifier of one indicator set (Table 3.3).

    Attributes
    ----------
    indicator_set : str
    columns : tuple of str
        Its indicators.
    results : statsmodels LogitResults
        Cluster-robust covariance (see `cluster_groups`).
    coefficients : pandas.DataFrame
        One row per term (``const`` = β0): estimate, cluster-robust standard error, z, p, 95 % interval.
    cluster : str
        What the clusters are; ``clusters`` how many.
    """

    indicator_set: str
    columns: tuple[str, ...]
    results: Any
    coefficients: pd.DataFrame
    cluster: str
    clusters: int
    samples: int
    faults: int
    missions: tuple[str, ...]
    warnings: tuple[str, ...] = ()

    def predict(self, frame: pd.DataFrame) -> np.ndarray:
        """Fault probability (Eq. 2.15) of every row of a frame with the indicator columns."""
        return np.asarray(self.results.predict(design_matrix(frame, self.columns)), dtype=float)


def fit_classifier(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings) -> ClassifierFit:
    """Fit logit(y) ~ β0 + β·x on every row of ``training`` (`training_set`), cluster-robust errors."""
    columns = settings.indicator_columns(indicator_set)
    groups, cluster = cluster_groups(training, float(settings.fit.cluster_block_s))
    results, caught = _logit(training, columns, settings, groups)
    ci = np.asarray(results.conf_int())
    coefficients = pd.DataFrame({
        "term": list(results.params.index), "estimate": np.asarray(results.params, float),
        "std_error": np.asarray(results.bse, float), "z": np.asarray(results.tvalues, float),
        "p_value": np.asarray(results.pvalues, float), "ci95_low": ci[:, 0], "ci95_high": ci[:, 1]})
    return ClassifierFit(indicator_set, columns, results, coefficients, cluster, int(np.unique(groups).size),
                         int(len(training)), int(training["fault"].sum()),
                         tuple(sorted(training["mission"].astype(str).unique())), caught)


@dataclass(frozen=True)
class OperatingPoint:
    """A threshold on the fault probability and its TPR and FPR."""

    threshold: float
    tpr: float
    fpr: float

    def as_json(self) -> dict[str, float]:
        return {"threshold": self.threshold, "tpr": self.tpr, "fpr": self.fpr}


def operating_points(y: np.ndarray, scores: np.ndarray, fpr_limit: float) -> tuple[OperatingPoint, OperatingPoint,
                                                                                   np.ndarray, np.ndarray]:
    """(highest TPR at FPR ≤ ``fpr_limit``, Youden's J maximum, fpr curve, tpr curve) from ``roc_curve``.

    The first ``roc_curve`` point (threshold +∞, nothing flagged) is never chosen unless nothing else
    meets the limit; its threshold is then reported as the largest score plus one (no alarm).
    """
    fpr, tpr, thresholds = roc_curve(y, scores)
    thresholds = np.where(np.isfinite(thresholds), thresholds, np.max(scores) + 1.0)
    allowed = np.flatnonzero(fpr <= fpr_limit)
    best = allowed[np.argmax(tpr[allowed])]  # roc_curve orders by threshold: argmax takes the highest threshold of ties
    j = int(np.argmax(tpr - fpr))
    return (OperatingPoint(float(thresholds[best]), float(tpr[best]), float(fpr[best])),
            OperatingPoint(float(thresholds[j]), float(tpr[j]), float(fpr[j])), fpr, tpr)


@dataclass(frozen=True)
class ClassifierEvaluation:
    """Out-of-fold evaluation of one indicator set (see the module docstring; `as_json` for the contract)."""

    indicator_set: str
    scheme: str
    folds: int
    in_sample_folds: int
    missions: tuple[str, ...]
    scores: np.ndarray = field(repr=False)
    labels: np.ndarray = field(repr=False)
    kinds: np.ndarray = field(repr=False)
    auc: float
    at_fpr_limit: OperatingPoint
    youden: OperatingPoint
    fpr_limit: float
    roc_fpr: np.ndarray = field(repr=False)
    roc_tpr: np.ndarray = field(repr=False)
    per_kind_auc: Mapping[str, float]
    events: EventSummary
    training: pd.DataFrame = field(repr=False, default=None)  # the rows scored (a champion is re-scored on them)

    @property
    def in_sample(self) -> bool:
        """True when any fold was scored by a model that saw it."""
        return self.in_sample_folds > 0

    def as_json(self) -> dict[str, Any]:
        return {"indicator_set": self.indicator_set, "auc": self.auc, "tpr": self.at_fpr_limit.tpr,
                "fpr": self.at_fpr_limit.fpr, "threshold": self.at_fpr_limit.threshold, "fpr_limit": self.fpr_limit,
                "per_kind_auc": dict(self.per_kind_auc), "youden": self.youden.as_json(),
                "events": self.events.as_json(), "missions": len(self.missions), "scheme": self.scheme,
                "folds": self.folds, "in_sample": self.in_sample, "in_sample_folds": self.in_sample_folds,
                "samples": int(self.labels.size), "fault_samples": int(self.labels.sum())}


def per_kind_auc(labels: np.ndarray, kinds: np.ndarray, scores: np.ndarray) -> dict[str, float]:
    """AUC of each fault kind: its fault samples against every normal sample."""
    normal = labels == 0
    out = {}
    for kind in sorted({str(k) for k in kinds[labels == 1]}):
        chosen = normal | ((labels == 1) & (kinds == kind))
        out[kind] = float(roc_auc_score(labels[chosen], scores[chosen]))
    return out


def out_of_fold_scores(training: pd.DataFrame, indicator_set: str,
                       settings: ClassifierSettings) -> tuple[np.ndarray, str, int, int]:
    """Scores of every row by a model fitted without its fold: (scores, scheme, folds, in-sample folds)."""
    columns = settings.indicator_columns(indicator_set)
    groups, cluster = cluster_groups(training, float(settings.fit.cluster_block_s))
    scheme = "leave-one-mission-out" if cluster == "mission" else "leave-one-block-out (one mission)"
    scores = np.full(len(training), np.nan)
    y = training["fault"].to_numpy()
    full = None
    in_sample = 0
    for g in np.unique(groups):
        held = groups == g
        train = training[~held]
        if np.unique(y[~held]).size < 2:
            if full is None:
                full, _ = _logit(training, columns, settings, None)
            model, in_sample = full, in_sample + 1
        else:
            model, _ = _logit(train, columns, settings, None)
        scores[held] = np.asarray(model.predict(design_matrix(training[held], columns)), float)
    return scores, scheme, int(np.unique(groups).size), in_sample


def evaluate_scores(training: pd.DataFrame, scores: np.ndarray, indicator_set: str, settings: ClassifierSettings, *,
                    scheme: str, folds: int, in_sample_folds: int) -> ClassifierEvaluation:
    """ROC, AUC, operating points, per-kind AUC and event figures of given scores of ``training``'s rows."""
    y = training["fault"].to_numpy(np.int64)
    if np.unique(y).size < 2:
        raise ClassifyError(f"classifier {indicator_set}", "evaluation needs both fault and normal samples")
    kinds = training["fault_kind"].to_numpy(str)
    limit = float(settings.evaluation.fpr_limit)
    strict, youden, fpr, tpr = operating_points(y, scores, limit)
    ev = settings.evaluation
    events = event_summary(training, scores, strict.threshold, grace_s=ev.detection_grace_s,
                           merge_s=ev.alarm_merge_s)
    return ClassifierEvaluation(indicator_set, scheme, folds, in_sample_folds,
                                tuple(sorted(training["mission"].astype(str).unique())), scores, y, kinds,
                                float(roc_auc_score(y, scores)), strict, youden, limit, fpr, tpr,
                                per_kind_auc(y, kinds, scores), events, training)


def evaluate_classifier(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings) -> ClassifierEvaluation:
    """Leave-one-mission-out evaluation of an indicator set's pooled classifier (see the module docstring)."""
    scores, scheme, folds, in_sample = out_of_fold_scores(training, indicator_set, settings)
    return evaluate_scores(training, scores, indicator_set, settings, scheme=scheme, folds=folds,
                           in_sample_folds=in_sample)
