"""Classify stage: residuals of the calibrated model, pooled logistic fault classifiers, ROC and event
evaluation across missions, and their versions in an MLflow registry (the reference's §2.4–2.5, §3.3–3.4).

One path: tables → `mission_residuals` → `training_set` → `fit_classifier` / `evaluate_classifier` (and
`prospective_evaluation`; fault isolation of the detected episodes, `isolation_confusion`) → `log_classifier`; `score_frame` applies a registered model to one mission's residuals. The archive runner
(`pipeline.runner`) chains these stages with the others. Nothing here imports Dagster.
"""
from pipeline.classify.events import EpisodeOutcome, EventSummary, event_summary
from pipeline.classify.figures import mission_figures, roc_figure, sigmoid_figure
from pipeline.classify.indicators import indicator_frame, training_set
from pipeline.classify.pooled import (
    ClassifierEvaluation,
    ClassifierFit,
    OperatingPoint,
    evaluate_classifier,
    fit_classifier,
    prospective_evaluation,
)
from pipeline.classify.isolation import detected_signatures, isolation_confusion
from pipeline.classify.registry import ClassifierRun, load_model, log_classifier, ui_command
from pipeline.classify.residuals import RESIDUAL_COLUMNS, mission_residuals
from pipeline.classify.scoring import score_frame
from pipeline.classify.settings import ClassifierSettings, ClassifyError, load_classifier_settings

__all__ = [
    "RESIDUAL_COLUMNS", "ClassifierEvaluation", "ClassifierFit", "ClassifierRun", "ClassifierSettings",
    "ClassifyError", "EpisodeOutcome", "EventSummary", "OperatingPoint", "evaluate_classifier",
    "detected_signatures", "event_summary", "fit_classifier", "isolation_confusion", "indicator_frame", "load_classifier_settings", "load_model", "log_classifier",
    "mission_figures", "mission_residuals", "prospective_evaluation", "roc_figure", "score_frame", "sigmoid_figure", "training_set", "ui_command",
]
