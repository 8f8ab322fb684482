"""Promotion by alias: a deliberately worse refit on the same missions does not take @champion; an identical
refit registers nothing."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from types import MappingProxyType

import pandas as pd
from mlflow import MlflowClient

from pipeline.classify import (evaluate_classifier, fit_classifier, load_classifier_settings, log_classifier,
                               training_set)
from pipeline.package import code_version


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
                         code_version=code_version(), params={"note": "deliberately worse"},
                         figures_dir=tmp_path, settings=worse)
    assert evaluation.auc < before["auc"]
    assert not run.champion and run.champion_version_before == before["run"]["version"]
    assert abs(run.champion_auc_before - before["auc"]) < 1e-9  # the champion re-scored on the same samples
    client = MlflowClient(tracking_uri=store_copy, registry_uri=store_copy)
    name = settings.model_name("simulated")
    assert client.get_model_version_by_alias(name, "champion").version == int(before["run"]["version"])
    assert client.get_model_version(name, run.version).tags["role"] == "challenger"
    tags = client.get_run(run.run_id).data
    assert tags.tags["promotion"] == "challenger" and tags.metrics["promoted"] == 0.0


def test_an_identical_refit_registers_nothing_new_and_a_new_code_version_does(evaluated, store_copy, tmp_path):
    """The refit `evaluate` made, repeated on the same residuals, settings and code: nothing is logged or
    registered; the same data refitted by other code is a new version, as good, so it takes the alias."""
    settings = load_classifier_settings()
    frames = [pd.read_parquet(p) for p in sorted(Path(evaluated["data"], "residuals").glob("*.parquet"))]
    training = training_set(frames, settings)
    before = evaluated["result"]["classifiers"]["simulated"]["run"]
    client = MlflowClient(tracking_uri=store_copy, registry_uri=store_copy)
    name = settings.model_name("simulated")
    versions = len(client.search_model_versions(f"name = '{name}'"))
    runs = len(client.search_runs([before["experiment_id"]]))

    def refit(version: str):
        return log_classifier(fit_classifier(training, "simulated", settings),
                              evaluate_classifier(training, "simulated", settings), tracking_uri=store_copy,
                              experiment="lrauv-fault-detection", code_version=version, params={},
                              figures_dir=tmp_path, settings=settings)

    same = refit(code_version())  # the code version evaluate recorded
    assert same.reused and same.champion and same.version == before["version"] and same.run_id == before["run_id"]
    assert "identical refit: nothing registered" in same.role_text()
    assert len(client.search_model_versions(f"name = '{name}'")) == versions
    assert len(client.search_runs([before["experiment_id"]])) == runs
    other = refit(code_version() + "+changed")
    assert not other.reused and other.champion and int(other.version) == versions + 1
    assert other.run_url_path.endswith(other.run_id) and other.model_uri == f"models:/{name}/{other.version}"
    assert client.get_run(other.run_id).data.params["training_digest"] == client.get_run(
        before["run_id"]).data.params["training_digest"]  # the same training set, logged as the same dataset
