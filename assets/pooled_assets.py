"""Pooled assets over every materialised mission: the training set, one classifier per indicator set
(logged and registered in MLflow), and their evaluation with the champion decisions.

Missions registered but not materialised yet are skipped (``allow_missing_partitions``), so a pooled run
works with one mission, with some missing, and with many.
"""

import tempfile
from pathlib import Path
from typing import Any

import dagster as dg
import pandas as pd

from assets.checks import classifier_check_result, classifier_check_spec
from assets.jobs import POOLED_GROUP
from assets.metadata import column_schema, encode_png, figures_markdown, markdown_table, one_line_errors, shown
from assets.mission_assets import DOCUMENTS
from assets.resources import MlflowResource
from assets.settings import load_dagster_settings


def classifier_asset_name(indicator_set: str) -> str:
    return f"classifier_{indicator_set}"


@dg.asset(group_name=POOLED_GROUP, kinds={"parquet"}, tags={"stage": "classification"},
          ins={"residuals": dg.AssetIn(metadata={"allow_missing_partitions": True})},
          description="Indicators and labels of every materialised mission, pooled.")
def training_set(context: dg.AssetExecutionContext, residuals: dict[str, pd.DataFrame] | None) -> dg.Output[pd.DataFrame]:
    from pipeline.classify import load_classifier_settings, training_set as pooled_training_set
    from pipeline.classify.indicators import training_set_columns

    frames = residuals or {}
    if not frames:
        raise dg.Failure(description="training_set: no mission has residuals yet; materialise mission_job first")
    settings = load_classifier_settings()
    with one_line_errors("training_set"):
        training = pooled_training_set([frames[k] for k in sorted(frames)], settings)
    units, meanings = training_set_columns(settings)
    return dg.Output(training, metadata=shown({
        "missions": len(frames), "mission ids": ", ".join(sorted(frames)),
        "fault rows": int(training["fault"].sum()), "fault kinds": ", ".join(
            sorted(str(k) for k in training.loc[training["fault"].astype(bool), "fault_kind"].unique())),
        "dagster/column_schema": column_schema({c: units[c] for c in training.columns}, meanings,
                                               training.dtypes.to_dict())}))


def _classifier_outs(indicator_sets: list[str]) -> dict[str, dg.AssetOut]:
    return {classifier_asset_name(s): dg.AssetOut(io_manager_key=DOCUMENTS, kinds={"mlflow", "statsmodels"},
                                                  tags={"stage": "classification"},
                                                  description=f"Pooled logistic classifier on the {s} indicators.")
            for s in indicator_sets}


def build_classifiers(indicator_sets: list[str]) -> dg.AssetsDefinition:
    """One asset per indicator set, fitted in one step so that registry writes to MLflow never overlap."""

    @dg.multi_asset(group_name=POOLED_GROUP, outs=_classifier_outs(indicator_sets), can_subset=True,
                    check_specs=[classifier_check_spec(classifier_asset_name(s)) for s in indicator_sets])
    def classifiers(context: dg.AssetExecutionContext, training_set: pd.DataFrame, mlflow: MlflowResource):
        """Fit, evaluate leave-one-mission-out, log and register each classifier; the champion alias moves
        to a new version whose AUC is not below the champion's."""
        from pipeline.classify import load_classifier_settings
        from pipeline.runner import pooled_classifier

        settings = load_classifier_settings()
        dagster_settings = load_dagster_settings()
        tolerance = float(settings.mlflow.auc_tolerance)
        missions = sorted(training_set["mission"].unique())
        run_id = context.run.run_id
        dagster_run = {"dagster_run_id": run_id,
                       "dagster_run_url": f"http://127.0.0.1:{dagster_settings.dagster_ui_port}/runs/{run_id}"}
        for indicator_set in indicator_sets:
            name = classifier_asset_name(indicator_set)
            if name not in context.op_execution_context.selected_output_names:
                continue
            with one_line_errors(name), tempfile.TemporaryDirectory() as tmp:
                pooled = pooled_classifier(training_set, indicator_set, settings, tracking_uri=mlflow.tracking_uri,
                                           experiment=mlflow.experiment, code_version=dagster_settings.code_version,
                                           figures_dir=Path(tmp), tags=dagster_run)
                evaluation, run = pooled.evaluation, pooled.run
                figures = {p.name: encode_png(p) for p in sorted(Path(tmp).glob("*.png"))}
            scores = evaluation.as_json()
            document = {"indicator_set": indicator_set, "evaluation": scores, "figures": figures,
                        "missions": missions, "run": {
                            "run_id": run.run_id, "version": run.version, "champion": bool(run.champion),
                            "champion_auc_before": run.champion_auc_before, "model_uri": run.model_uri,
                            "run_url": mlflow.run_url(run.run_url_path), "reused": run.reused}}
            yield dg.Output(document, output_name=name, metadata=shown({
                "AUC (leave-one-mission-out)": float(scores["auc"]), "TPR": float(scores["tpr"]),
                "FPR": float(scores["fpr"]), "threshold": float(scores["threshold"]),
                "missions": len(missions), "model version": str(run.version),
                "champion": bool(run.champion), "model uri": run.model_uri,
                "registry": (f"identical refit: version {run.version} reused, nothing registered" if run.reused
                             else f"new version {run.version}"),
                "MLflow run": dg.MetadataValue.url(mlflow.run_url(run.run_url_path)),
                "figures": figures_markdown(figures)}))
            yield classifier_check_result(name, float(scores["auc"]), run.champion_auc_before, tolerance)

    return classifiers


def build_evaluation(indicator_sets: list[str]) -> dg.AssetsDefinition:
    """``classifier_evaluation``: every classifier next to the reference's Table 3.4, champions, ROC figures."""

    @dg.asset(group_name=POOLED_GROUP, io_manager_key=DOCUMENTS, kinds={"markdown"}, tags={"stage": "classification"},
              ins={classifier_asset_name(s): dg.AssetIn() for s in indicator_sets},
              description="ROC, AUC, operating points and champion decisions of every classifier.")
    def classifier_evaluation(context: dg.AssetExecutionContext, **classifiers: dict[str, Any]) -> dg.Output[dict]:
        reference = load_dagster_settings().reference_table
        rows, figures, summary = [], {}, {}
        for indicator_set in indicator_sets:
            document = classifiers[classifier_asset_name(indicator_set)]
            scores, run = document["evaluation"], document["run"]
            ref = reference.get(indicator_set, {})
            summary[indicator_set] = {"auc": scores["auc"], "tpr": scores["tpr"], "fpr": scores["fpr"],
                                      "threshold": scores["threshold"], "per_kind_auc": scores.get("per_kind_auc"),
                                      "reference_auc": ref.get("auc"), **run}
            rows.append([indicator_set, f"{scores['auc']:.4f}", f"{ref['auc']:.4f}" if ref else "—",
                         f"{scores['tpr']:.4f}", f"{scores['fpr']:.4f}", f"{scores['threshold']:.4g}",
                         f"v{run['version']}", "yes" if run["champion"] else "no", f"[run]({run['run_url']})"])
            figures.update({f"{indicator_set}: {k}": v for k, v in document["figures"].items()})
        table = markdown_table(["indicator set", "AUC", "Table 3.4 AUC", "TPR", "FPR", "threshold", "version",
                                "champion", "MLflow"], rows)
        return dg.Output({"classifiers": summary, "table_markdown": table}, metadata=shown({
            "classifiers": dg.MetadataValue.md(table), "figures": figures_markdown(figures),
            **{f"AUC {s}": float(summary[s]["auc"]) for s in indicator_sets}}))

    return classifier_evaluation
