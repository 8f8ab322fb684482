"""Promotion by alias: a deliberately worse refit on the same missions does not take @champion."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from types import MappingProxyType

import pandas as pd
from mlflow import MlflowClient

from pipeline.classify import (evaluate_classifier, fit_classifier, load_classifier_settings, log_classifier,
                               training_set)


def test_worse_refit_stays_challenger(evaluated, store_copy, tmp_path):
    settings = load_classifier_settings()
    # the "simulated" set refitted on the elevator-saturation flag alone: the same missions, a worse model
    worse = dataclasses.replace(settings, indicator_sets=MappingProxyType(
        {**settings.indicator_sets, "simulated": ("elevator_saturated",)}))
    frames = [pd.read_parquet(p) for p in sorted(Path(evaluated["data"], "residuals").glob("*.parquet"))]
    training = training_set(frames, worse)
    fit = fit_classifier(training, "simulated", worse)
    evaluation = evaluate_classifier(training, "simulated", worse)
    before = evaluated["result"]["classifiers"]["simulated"]
    run = log_classifier(fit, evaluation, tracking_uri=store_copy, experiment="lrauv-fault-detection",
                         params={"note": "deliberately worse"}, figures_dir=tmp_path, settings=worse)
    assert evaluation.auc < before["auc"]
    assert not run.champion and run.champion_version_before == before["run"]["version"]
    assert abs(run.champion_auc_before - before["auc"]) < 1e-9  # the champion re-scored on the same samples
    client = MlflowClient(tracking_uri=store_copy, registry_uri=store_copy)
    name = settings.model_name("simulated")
    assert client.get_model_version_by_alias(name, "champion").version == int(before["run"]["version"])
    assert client.get_model_version(name, run.version).tags["role"] == "challenger"
    tags = client.get_run(run.run_id).data
    assert tags.tags["promotion"] == "challenger" and tags.metrics["promoted"] == 0.0


def test_equal_refit_takes_the_alias(evaluated, store_copy, tmp_path):
    settings = load_classifier_settings()
    frames = [pd.read_parquet(p) for p in sorted(Path(evaluated["data"], "residuals").glob("*.parquet"))]
    training = training_set(frames, settings)
    run = log_classifier(fit_classifier(training, "simulated", settings),
                         evaluate_classifier(training, "simulated", settings), tracking_uri=store_copy,
                         experiment="lrauv-fault-detection", params={}, figures_dir=tmp_path, settings=settings)
    assert run.champion and run.version != evaluated["result"]["classifiers"]["simulated"]["run"]["version"]
    assert run.run_url_path.endswith(run.run_id) and run.model_uri == f"models:/lrauv-fault-simulated/{run.version}"
