"""The whole archive: leave-one-mission-out figures, the registry, and a failing mission."""
from __future__ import annotations

import json
from pathlib import Path

from mlflow import MlflowClient

from pipeline.classify import load_classifier_settings


def test_simulated_classifier_lomo_auc(evaluated):
    simulated = evaluated["result"]["classifiers"]["simulated"]
    empirical = evaluated["result"]["classifiers"]["empirical"]
    print("\nLOMO AUC: " + json.dumps({name: {"auc": round(c["auc"], 4),
                                             "per_kind": {k: round(v, 4) for k, v in c["per_kind_auc"].items()}}
                                      for name, c in evaluated["result"]["classifiers"].items()}, indent=1))
    assert simulated["scheme"] == "leave-one-mission-out" and not simulated["in_sample"]
    assert simulated["missions"] == 12
    per_kind = simulated["per_kind_auc"]
    assert set(per_kind) == {"bottoming", "collision", "elevator_loss", "elevator_stuck", "battery_stuck"}
    assert simulated["auc"] >= 0.95
    assert simulated["auc"] > empirical["auc"] + 0.3


def test_simulated_beats_empirical_on_collisions(evaluated):
    classifiers = evaluated["result"]["classifiers"]
    assert classifiers["simulated"]["per_kind_auc"]["collision"] > classifiers["empirical"]["per_kind_auc"]["collision"] + 0.2
    per_kind = classifiers["simulated"]["events"]["per_kind"]["collision"]
    assert per_kind["episodes"] >= 4  # five catalogued; one may fall in a gap


def test_operating_points_are_consistent(evaluated):
    for summary in evaluated["result"]["classifiers"].values():
        assert summary["fpr"] <= summary["fpr_limit"]
        assert summary["youden"]["tpr"] - summary["youden"]["fpr"] >= summary["tpr"] - summary["fpr"] - 1e-12
        events = summary["events"]
        assert 0 <= events["detected"] <= events["episodes"]
        assert events["normal_hours"] > 5


def test_failing_mission_is_reported_and_others_complete(evaluated):
    result = evaluated["result"]
    assert len(result["failed"]) == 1
    failure = result["failed"][0]
    assert failure["stage"] == "ingest" and "201309130400_201309130500.nc4" in failure["error"]
    assert "\n" not in failure["error"]
    assert result["missions"] == 12
    for summary in result["classifiers"].values():
        assert summary["missions"] == 12


def test_each_vehicle_keeps_its_file_model_where_it_fits_the_logs(evaluated):
    # The first plant flies the vehicle files' own models: no structure is identified for either vehicle.
    structures = evaluated["result"]["vehicle_structures"]
    assert structures == {"tethys": {"missions": 6, "identified": None}, "daphne": {"missions": 6, "identified": None}}
    assert len(list(Path(evaluated["data"], "vehicles").glob("*/*/file-model-kept"))) == 2


def test_registry_holds_champions(evaluated):
    settings = load_classifier_settings()
    client = MlflowClient(tracking_uri=evaluated["tracking_uri"], registry_uri=evaluated["tracking_uri"])
    for name, summary in evaluated["result"]["classifiers"].items():
        version = client.get_model_version_by_alias(settings.model_name(name), "champion")
        assert str(version.version) == summary["run"]["version"] and summary["run"]["champion"]
        run = client.get_run(summary["run"]["run_id"])
        assert abs(run.data.metrics["lomo_auc"] - summary["auc"]) < 1e-12
        assert run.data.tags["promotion"] == "champion"
        artifacts = {a.path for a in client.list_artifacts(run.info.run_id, "figures")}
        assert {f"figures/roc_{name}.png", f"figures/sigmoid_{name}.png"} <= artifacts
