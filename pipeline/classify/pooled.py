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
figures at the first operating point (`pipeline.classify.events`). The samples within ``detection_grace_s``
after a fault episode, the vehicle recovering from it, are scored but belong to neither class
(`sample_labels`): they enter no fit, no ROC and no threshold, as the event figures count no false alarm
among them.

Those operating points are chosen on the very out-of-fold scores they are reported on, so "FPR ≤ 0.001"
holds there by construction. The figures that cannot flatter themselves are ``in_fold``: every fold
chooses its threshold on its own training missions (the fold model's scores of them, highest TPR at FPR ≤
``fpr_limit``) and applies it to the mission it holds out; TPR, FPR, false alarms per 24 h, episodes
detected and fault isolation (`pipeline.classify.isolation`) are those of the held-out alarms. Intervals
(`mission_bootstrap`) draw whole missions with replacement (samples 0.4 s apart are not independent,
missions are) and recompute AUC, in-fold TPR and false alarms per 24 h from the out-of-fold scores; the
folds are not refitted, so the intervals hold the scoring's sampling error, not the fit's.
`prospective_evaluation` fits, per vehicle, on the missions that started before the median start of its
missions and scores its later ones, as the nightly schedule will use the classifier.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd
import statsmodels.api as sm
from scipy.linalg import qr
from sklearn.metrics import roc_auc_score, roc_curve

from pipeline.classify.events import EventSummary, event_summary, recovering_mask
from pipeline.classify.indicators import SIGNATURE_COLUMNS
from pipeline.classify.isolation import detected_signatures, isolation_confusion
from pipeline.classify.settings import ClassifierSettings, ClassifyError


def design_matrix(frame: pd.DataFrame, columns: tuple[str, ...] | list[str]) -> pd.DataFrame:
    """``const`` and the indicator ``columns`` of ``frame`` (the exogenous matrix of the logit)."""
    missing = [c for c in columns if c not in frame]
    if missing:
        raise ClassifyError("design matrix", f"no indicator column {missing[0]!r}")
    exog = frame[list(columns)].astype(float)
    exog.insert(0, "const", 1.0)
    return exog


def sample_labels(training: pd.DataFrame, settings: ClassifierSettings) -> np.ndarray:
    """The class of every row in the sample-level figures: 1 fault, 0 normal flight, −1 recovering (within
    ``detection_grace_s`` after a fault episode, `pipeline.classify.events.recovering_mask`).

    Recovering rows are normal by the catalogue, but the vehicle is still regaining its depth and trim, its
    elevator often saturated, with residuals of the fault's size. Counted as normal they would set the
    operating point at FPR ≤ ``fpr_limit`` on recovery transients while the event figures count no false
    alarm among them, and teach the fit that a fault-sized residual is normal.
    """
    labels = training["fault"].to_numpy(np.int64).copy()
    labels[recovering_mask(training, float(settings.evaluation.detection_grace_s))] = -1
    return labels


def labelled_rows(training: pd.DataFrame, settings: ClassifierSettings) -> pd.DataFrame:
    """The rows of ``training`` that are fault or normal flight (`sample_labels` not −1): those fitted."""
    return training[sample_labels(training, settings) >= 0]


def model_columns(results: Any) -> tuple[str, ...]:
    """Indicator columns of a fitted logit (its exogenous names without ``const``)."""
    return tuple(name for name in results.model.exog_names if name != "const")


def fault_probability(results: Any, frame: pd.DataFrame) -> np.ndarray:
    """Fault probability (Eq. 2.15) of every row of ``frame`` under a fitted logit, from the columns it was
    fitted on."""
    return np.asarray(results.predict(design_matrix(frame, model_columns(results))), dtype=float)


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


def independent_columns(exog: pd.DataFrame) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(the indicators kept, those left out) of a `design_matrix`: in order, an indicator is kept when it adds
    a direction to the intercept and the indicators kept before it. One that is constant or a linear combination
    of the others in these rows (e.g. a `diverged` flag that never fires in one mission) carries no information
    there and makes the design singular.

    One QR factorisation of the column-scaled design decides it (a rank test per column cost an SVD of every
    row each): column j adds a direction when |R_jj|, its distance from the span of the columns before it,
    exceeds the rank tolerance of `numpy.linalg.matrix_rank`, σ_max · max(rows, columns) · ε (σ_max = ‖R‖₂)."""
    columns = tuple(exog.columns[1:])
    scaled = exog.to_numpy(float)
    scaled = scaled / np.maximum(np.abs(scaled).max(axis=0), 1e-300)
    r = qr(scaled, mode="r")[0]
    sigma = max(float(np.linalg.norm(r, 2)), 1e-300)
    tolerance = sigma * max(scaled.shape) * np.finfo(float).eps
    used = tuple(columns[j - 1] for j in range(1, scaled.shape[1]) if abs(r[j, j]) > tolerance)
    return used, tuple(c for c in columns if c not in used)


def _logit(training: pd.DataFrame, columns: tuple[str, ...], settings: ClassifierSettings,
           groups: np.ndarray | None, start: Any = None) -> tuple[Any, tuple[str, ...]]:
    """Fitted statsmodels Logit results and the warnings it raised (e.g. perfect separation). Newton's method
    starts from the coefficients of ``start`` (fitted results on much the same rows: a fold from the full
    fit) where it has them, else from zero."""
    y = training["fault"].to_numpy(float)
    if np.unique(y).size < 2:
        raise ClassifyError("logistic fit", f"{'fault' if y.any() else 'normal'} samples only: need both classes")
    exog = design_matrix(training, columns)
    used, redundant = independent_columns(exog)
    if not used:
        raise ClassifyError("logistic fit", f"singular design: every indicator of {list(columns)} is constant in the "
                                            "training rows")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if redundant:
            warnings.warn(f"left out, constant or collinear in the training rows: {', '.join(redundant)}",
                          stacklevel=1)
        # the rank is `independent_columns`' to check, once
        model = sm.Logit(y, exog[["const", *used]], check_rank=False)
        kwargs: dict[str, Any] = {"disp": 0, "maxiter": int(settings.fit.max_iterations)}
        if start is not None:
            known = start.params
            kwargs["start_params"] = np.array([float(known.get(name, 0.0)) for name in model.exog_names])
        if groups is not None:
            kwargs.update(cov_type="cluster", cov_kwds={"groups": groups})
        try:
            results = model.fit(**kwargs)
        except np.linalg.LinAlgError as exc:
            # a singular Hessian on (quasi-)separated data stops Newton's method, not a quasi-Newton search
            warnings.warn(f"Newton's method stopped ({exc}): refitted by L-BFGS", stacklevel=1)
            results = None
        try:
            if results is None or not np.all(np.isfinite(results.params)):
                # Newton's steps can blow up on (quasi-)separated data; a quasi-Newton search stays finite
                results = model.fit(method="lbfgs", **kwargs)
        except np.linalg.LinAlgError as exc:
            raise ClassifyError("logistic fit", f"singular design ({exc}) of {list(used)}") from None
        if not np.all(np.isfinite(results.params)):
            raise ClassifyError("logistic fit", f"coefficients not finite for {list(used)}")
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
        return fault_probability(self.results, frame)


def fit_classifier(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings) -> ClassifierFit:
    """Fit logit(y) ~ β0 + β·x on the fault and normal rows of ``training`` (`training_set`, `labelled_rows`),
    cluster-robust errors."""
    columns = settings.indicator_columns(indicator_set)
    training = labelled_rows(training, settings)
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
    labels: np.ndarray = field(repr=False)  # `sample_labels`: 1 fault, 0 normal, -1 recovering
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
    thresholds: np.ndarray = field(repr=False, default=None)  # per row: its fold's in-fold threshold
    in_fold: Mapping[str, Any] = field(default_factory=dict)
    intervals: Mapping[str, Any] = field(default_factory=dict)
    isolation: Mapping[str, Any] | None = None
    lost_samples: int = 0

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
                "samples": int(self.labels.size), "fault_samples": int((self.labels == 1).sum()),
                "recovering_samples": int((self.labels < 0).sum()),
                "in_fold": dict(self.in_fold), **self.intervals, "isolation": self.isolation,
                "lost_samples": self.lost_samples}


def per_kind_auc(labels: np.ndarray, kinds: np.ndarray, scores: np.ndarray) -> dict[str, float]:
    """AUC of each fault kind: its fault samples against every normal sample."""
    normal = labels == 0
    out = {}
    for kind in sorted({str(k) for k in kinds[labels == 1]}):
        chosen = normal | ((labels == 1) & (kinds == kind))
        out[kind] = float(roc_auc_score(labels[chosen], scores[chosen]))
    return out


def in_sample_threshold(model: Any, rows: pd.DataFrame, fpr_limit: float) -> float:
    """The threshold a fold chooses on its own training ``rows`` (`labelled_rows`): highest TPR at FPR ≤
    ``fpr_limit`` of the fold model's scores of them (`operating_points`)."""
    y = rows["fault"].to_numpy()
    scores = fault_probability(model, rows)
    return operating_points(y, scores, fpr_limit)[0].threshold


def out_of_fold_scores(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings,
                       full: Any = None) -> tuple[np.ndarray, str, int, int, np.ndarray]:
    """Scores of every row by a model fitted without its fold, and the fold's own threshold.

    ``full``: the indicator set's logit already fitted on every row of ``training`` (`fit_classifier`'s
    results; its coefficients do not depend on the covariance type), else fitted here. Folds start from it.

    Returns
    -------
    scores, scheme, folds, in_sample_folds, thresholds
        ``thresholds`` per row: the threshold its fold chose on its training rows (`in_sample_threshold`).
    """
    columns = settings.indicator_columns(indicator_set)
    groups, cluster = cluster_groups(training, float(settings.fit.cluster_block_s))
    scheme = "leave-one-mission-out" if cluster == "mission" else "leave-one-block-out (one mission)"
    limit = float(settings.evaluation.fpr_limit)
    scores = np.full(len(training), np.nan)
    thresholds = np.full(len(training), np.nan)
    y = sample_labels(training, settings)
    fitted = y >= 0
    if full is None:
        full, _ = _logit(training[fitted], columns, settings, None)
    in_sample = 0
    for g in np.unique(groups):
        held = groups == g
        train = training[~held & fitted]
        if np.unique(y[~held & fitted]).size < 2:
            model, train, in_sample = full, training[fitted], in_sample + 1
        else:
            model, _ = _logit(train, columns, settings, None, start=full)
        scores[held] = fault_probability(model, training[held])
        thresholds[held] = in_sample_threshold(model, train, limit)
    return scores, scheme, int(np.unique(groups).size), in_sample, thresholds


def _auc_pairs(labels: np.ndarray, scores: np.ndarray, groups: np.ndarray, count: int) -> np.ndarray:
    """C[a, b] = Σ over faults of mission a and normals of mission b of [s_fault > s_normal] + ½[=]."""
    positives = [np.sort(scores[(groups == a) & (labels == 1)]) for a in range(count)]
    negatives = [np.sort(scores[(groups == b) & (labels == 0)]) for b in range(count)]
    pairs = np.zeros((count, count))
    for a, pos in enumerate(positives):
        for b, neg in enumerate(negatives):
            if pos.size and neg.size:
                below = np.searchsorted(neg, pos, side="left")
                tied = np.searchsorted(neg, pos, side="right") - below
                pairs[a, b] = float(below.sum() + 0.5 * tied.sum())
    return pairs


def mission_bootstrap(training: pd.DataFrame, scores: np.ndarray, thresholds: np.ndarray,
                      settings: ClassifierSettings) -> dict[str, list[float] | int]:
    """95 % percentile intervals of AUC, in-fold TPR and false alarms per 24 h by drawing missions.

    Each replicate draws as many missions as there are, with replacement (a mission drawn twice counts
    twice), from the out-of-fold ``scores`` and per-row ``thresholds``; the AUC of a replicate is exact
    (Mann–Whitney over its faults and normals, from per-mission-pair counts). Replicates without faults or
    without normal samples are left out and counted.

    Returns
    -------
    dict
        ``auc_ci95``, ``tpr_ci95``, ``false_alarms_per_24h_ci95`` ([low, high]), ``bootstrap_replicates``
        (used) and ``bootstrap_left_out``.
    """
    ev = settings.evaluation
    labels = sample_labels(training, settings)
    groups, names = pd.factorize(training["mission"].to_numpy())
    m = len(names)
    alarm = scores >= thresholds
    positives = np.bincount(groups, weights=(labels == 1).astype(float), minlength=m)
    negatives = np.bincount(groups, weights=(labels == 0).astype(float), minlength=m)
    hits = np.bincount(groups, weights=(alarm & (labels == 1)).astype(float), minlength=m)
    false_alarms, hours = np.zeros(m), np.zeros(m)
    for k, name in enumerate(names):
        rows = training[groups == k]
        summary = event_summary(rows, scores[groups == k], thresholds[groups == k], grace_s=ev.detection_grace_s,
                                merge_s=ev.alarm_merge_s, lead_s=ev.detection_lead_s)
        false_alarms[k], hours[k] = summary.false_alarms, summary.normal_hours
    pairs = _auc_pairs(labels, scores, groups, m)
    rng = np.random.default_rng(int(ev.bootstrap_seed))
    auc, tpr, rate = [], [], []
    for _ in range(int(ev.bootstrap_replicates)):
        w = np.bincount(rng.integers(0, m, m), minlength=m).astype(float)
        p, n = w @ positives, w @ negatives
        if p == 0 or n == 0:
            continue
        auc.append(w @ pairs @ w / (p * n))
        tpr.append(w @ hits / p)
        rate.append(24.0 * (w @ false_alarms) / (w @ hours) if w @ hours > 0 else np.nan)

    def interval(values: list[float]) -> list[float]:
        values = np.asarray(values, float)
        values = values[np.isfinite(values)]
        return [float(v) for v in np.percentile(values, [2.5, 97.5])] if values.size else [float("nan")] * 2

    return {"auc_ci95": interval(auc), "tpr_ci95": interval(tpr), "false_alarms_per_24h_ci95": interval(rate),
            "bootstrap_replicates": len(auc), "bootstrap_left_out": int(ev.bootstrap_replicates) - len(auc)}


def in_fold_summary(training: pd.DataFrame, scores: np.ndarray, thresholds: np.ndarray,
                    settings: ClassifierSettings) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The held-out figures at each fold's own threshold, and the isolation of the episodes they detect.

    Returns
    -------
    in_fold : dict
        ``tpr``, ``fpr`` (samples), ``threshold_median``, ``events`` (`EventSummary.as_json`).
    isolation : dict or None
        `pipeline.classify.isolation.isolation_confusion` of the detected episodes; None when the training
        set lacks the residual columns the signatures read.
    """
    ev = settings.evaluation
    y = sample_labels(training, settings)
    alarm = scores >= thresholds
    events = event_summary(training, scores, thresholds, grace_s=ev.detection_grace_s, merge_s=ev.alarm_merge_s,
                           lead_s=ev.detection_lead_s)
    summary = {"tpr": float(alarm[y == 1].mean()), "fpr": float(alarm[y == 0].mean()),
               "threshold_median": float(np.median(thresholds)), "events": events.as_json()}
    if not all(c in training for c in SIGNATURE_COLUMNS):
        return summary, None
    signatures = detected_signatures(training, scores, thresholds, lead_s=ev.detection_lead_s,
                                     grace_s=ev.detection_grace_s, merge_s=ev.alarm_merge_s,
                                     min_window_s=ev.isolation_min_window_s)
    return summary, isolation_confusion(signatures, float(ev.isolation_c))


def evaluate_scores(training: pd.DataFrame, scores: np.ndarray, thresholds: np.ndarray, indicator_set: str,
                    settings: ClassifierSettings, *, scheme: str, folds: int, in_sample_folds: int,
                    lost_samples: int = 0) -> ClassifierEvaluation:
    """ROC, AUC, operating points, per-kind AUC, event figures, in-fold figures, bootstrap intervals and
    isolation of given scores of ``training``'s rows, with each row's in-fold ``thresholds``."""
    y = sample_labels(training, settings)
    labelled = y >= 0
    if np.unique(y[labelled]).size < 2:
        raise ClassifyError(f"classifier {indicator_set}", "evaluation needs both fault and normal samples")
    kinds = training["fault_kind"].to_numpy(str)
    limit = float(settings.evaluation.fpr_limit)
    strict, youden, fpr, tpr = operating_points(y[labelled], scores[labelled], limit)
    ev = settings.evaluation
    events = event_summary(training, scores, strict.threshold, grace_s=ev.detection_grace_s,
                           merge_s=ev.alarm_merge_s, lead_s=ev.detection_lead_s)
    in_fold, isolation = in_fold_summary(training, scores, thresholds, settings)
    return ClassifierEvaluation(indicator_set, scheme, folds, in_sample_folds,
                                tuple(sorted(training["mission"].astype(str).unique())), scores, y, kinds,
                                float(roc_auc_score(y[labelled], scores[labelled])), strict, youden, limit, fpr, tpr,
                                per_kind_auc(y, kinds, scores), events, training, thresholds, in_fold,
                                mission_bootstrap(training, scores, thresholds, settings), isolation, lost_samples)


def evaluate_classifier(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings, *,
                        lost_samples: int = 0, fitted: ClassifierFit | None = None) -> ClassifierEvaluation:
    """Leave-one-mission-out evaluation of an indicator set's pooled classifier (see the module docstring).

    ``lost_samples`` is the number of usable samples of the missions that did not reach ``training``
    (reported; `pipeline.classify.indicators.training_set` itself loses none). ``fitted``: `fit_classifier`'s
    result on the same ``training``, whose coefficients start the folds instead of a second full fit.
    """
    if fitted is not None and (fitted.indicator_set != indicator_set
                               or fitted.samples != int((sample_labels(training, settings) >= 0).sum())):
        raise ClassifyError(f"classifier {indicator_set}", "the given fit is of other training rows")
    scores, scheme, folds, in_sample, thresholds = out_of_fold_scores(
        training, indicator_set, settings, None if fitted is None else fitted.results)
    return evaluate_scores(training, scores, thresholds, indicator_set, settings, scheme=scheme, folds=folds,
                           in_sample_folds=in_sample, lost_samples=lost_samples)


def prospective_split(training: pd.DataFrame, vehicles: Mapping[str, str]) -> dict[str, dict[str, Any]]:
    """Per vehicle: the median start of its missions, its missions from then on (scored) and every mission
    of any vehicle that started before (fitted).

    Parameters
    ----------
    training : pandas.DataFrame
        `training_set` rows.
    vehicles : Mapping[str, str]
        Vehicle of each mission id.
    """
    starts = training.groupby("mission")["time"].min()
    out = {}
    for vehicle in sorted({vehicles[m] for m in starts.index}):
        own = starts[[vehicles[m] == vehicle for m in starts.index]]
        split = float(np.median(own.to_numpy()))
        out[vehicle] = {"split_s": split, "scored": sorted(own.index[own.to_numpy() >= split]),
                        "fitted": sorted(starts.index[starts.to_numpy() < split])}
    return out


def prospective_evaluation(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings,
                           vehicles: Mapping[str, str]) -> tuple[ClassifierEvaluation, dict[str, Any]]:
    """Fit on the past, score the future (`prospective_split`); the same figures as `evaluate_classifier`.

    A vehicle whose past holds one class only is not scored (listed under ``skipped``).

    Returns
    -------
    evaluation : ClassifierEvaluation
        Of the pooled scored missions, each at the threshold chosen on its own fit's training rows.
    splits : dict
        ``splits``: per vehicle ``split_s`` [s since 1970], ``fitted`` and ``scored`` missions; and
        ``skipped`` vehicles with the reason.
    """
    columns = settings.indicator_columns(indicator_set)
    limit = float(settings.evaluation.fpr_limit)
    splits = prospective_split(training, vehicles)
    parts, scores, thresholds, skipped = [], [], [], {}
    for vehicle, split in splits.items():
        past = labelled_rows(training[training["mission"].isin(split["fitted"])], settings)
        future = training[training["mission"].isin(split["scored"])]
        if past["fault"].nunique() < 2 or future.empty:
            skipped[vehicle] = "the missions before the split hold one class only" if not future.empty else "none after"
            continue
        model, _ = _logit(past, columns, settings, None)
        parts.append(future)
        scores.append(fault_probability(model, future))
        thresholds.append(np.full(len(future), in_sample_threshold(model, past, limit)))
    if not parts:
        raise ClassifyError(f"classifier {indicator_set}", "prospective: no vehicle has a past with both classes")
    scored = pd.concat(parts, ignore_index=True)
    evaluation = evaluate_scores(scored, np.concatenate(scores), np.concatenate(thresholds), indicator_set, settings,
                                 scheme="prospective (per vehicle: fit before its median mission start)",
                                 folds=len(parts), in_sample_folds=0)
    return evaluation, {"splits": splits, "skipped": skipped}
