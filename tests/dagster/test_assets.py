"""Per-mission assets of two synthesised missions and the pooled assets after them, through real
`dagster.materialize` runs, Parquet and JSON files, and a real MLflow SQLite store; one mission alone with
another registered but not materialised; a corrupt log failing alone with a one-line error."""
import shutil

import dagster as dg
import pandas as pd
import pytest
from mlflow import MlflowClient

from conftest import all_assets, make_resources, materialise_mission
from pipeline.archive import CONTROL_UNITS, STATE_UNITS, read_tables

MISSION_ASSETS = ("raw_log", "state_table", "control_table", "calibration", "diagnosis", "simulated_pitch", "residuals")


def metadata(result: dg.ExecuteInProcessResult, asset: str) -> dict:
    (event,) = [e for e in result.get_asset_materialization_events() if e.asset_key == dg.AssetKey(asset)]
    return {k: v.value for k, v in event.materialization.metadata.items()}


def test_every_mission_asset_is_materialised_with_its_metadata(materialised, store, mission_ids):
    for mission, result in materialised.items():
        assert result.success
        assert {e.asset_key.to_user_string() for e in result.get_asset_materialization_events()} == set(MISSION_ASSETS)
        for asset in ("state_table", "control_table", "simulated_pitch", "residuals"):
            assert (store / asset / f"{mission}.parquet").is_file()
        for asset in ("raw_log", "calibration", "diagnosis"):
            assert (store / asset / f"{mission}.json").is_file()
        raw = metadata(result, "raw_log")
        assert len(raw["sha256"]) == 64 and raw["size [MiB]"] > 0
        state = metadata(result, "state_table")
        assert 4400 <= state["dagster/row_count"] <= 4500  # 30 min at 0.4 s
        assert state["duration [h]"] == pytest.approx(0.5, abs=0.01) and state["fault rows"] > 0
        diagnosis = metadata(result, "diagnosis")
        assert diagnosis["pitch RMSE after [deg]"] <= diagnosis["pitch RMSE before [deg]"]  # the check's promise
        assert "data:image/png;base64," in diagnosis["report"]
        assert "data:image/png;base64," in metadata(result, "residuals")["figures"]
        assert all(check.passed for check in result.get_asset_check_evaluations())
    # a 1.5 deg elevator offset is named by any working diagnosis (the diagnosis' own tests cover the rest)
    tethys = next(m for m in mission_ids if m.startswith("tethys"))
    assert "elevator_offset" in metadata(materialised[tethys], "diagnosis")["named causes"]


def test_stored_tables_keep_units_and_mission_metadata(materialised, store, mission_ids):
    mission = mission_ids[0]
    state = pd.read_parquet(store / "state_table" / f"{mission}.parquet")
    assert list(state.columns) == list(STATE_UNITS)
    assert state.attrs["lrauv_fdd"]["mission_id"] == mission
    control = pd.read_parquet(store / "control_table" / f"{mission}.parquet")
    assert list(control.columns) == list(CONTROL_UNITS)
    residuals = pd.read_parquet(store / "residuals" / f"{mission}.parquet")
    assert set(residuals["mission"]) == {mission} and len(residuals) == len(state)


def test_calibration_is_the_extension_document(materialised, instance, resources, mission_ids):
    calibration = dg.Definitions(assets=all_assets(), resources=resources).load_asset_value(
        "calibration", partition_key=next(m for m in mission_ids if m.startswith("tethys")), instance=instance)
    assert len(calibration["version"]) == 12
    assert calibration["extensions"]["elevator_offset"]["unit"] == "deg"
    assert calibration["extensions"]["elevator_offset"]["value"] == pytest.approx(-1.5, abs=0.2)


def test_pooled_assets_over_two_missions_register_classifiers_in_mlflow(pooled, mlflow_uri, mission_ids):
    assert pooled.success
    assert metadata(pooled, "training_set")["missions"] == 2
    client = MlflowClient(tracking_uri=mlflow_uri, registry_uri=mlflow_uri)
    for indicator_set in ("empirical", "simulated", "combined"):
        meta = metadata(pooled, f"classifier_{indicator_set}")
        assert 0.0 <= meta["AUC (leave-one-mission-out)"] <= 1.0
        assert meta["MLflow run"].startswith("http") and meta["model uri"].startswith("models:/")
        model = client.get_registered_model(f"lrauv-fault-{indicator_set}")
        assert str(model.aliases.get("champion")) == meta["model version"]  # the first version is the champion
    evaluation = metadata(pooled, "classifier_evaluation")
    assert "Table 3.4 AUC" in evaluation["classifiers"] and "0.9908" in evaluation["classifiers"]
    checks = {(c.asset_key.to_user_string(), c.check_name): c.passed for c in pooled.get_asset_check_evaluations()}
    assert checks[("classifier_simulated", "auc_not_below_champion")]


def test_one_mission_with_another_registered_but_not_materialised(materialised, store, archive_root, mlflow_uri,
                                                                  mission_ids, tmp_path):
    """A pooled run with exactly one mission (not a bare object: dagster #28942) and one partition missing."""
    alone = tmp_path / "store"
    for asset_dir in store.iterdir():
        if asset_dir.is_dir():
            for path in asset_dir.glob(f"{mission_ids[0]}.*"):
                (alone / asset_dir.name).mkdir(parents=True, exist_ok=True)
                shutil.copy(path, alone / asset_dir.name / path.name)
    with dg.instance_for_test() as instance:
        instance.add_dynamic_partitions("missions", [mission_ids[0], "tethys_registered_only"])
        result = dg.materialize(all_assets(), instance=instance, resources=make_resources(archive_root, str(alone), mlflow_uri),
                                selection=dg.AssetSelection.assets("training_set"))
    assert result.success
    meta = metadata(result, "training_set")
    assert meta["missions"] == 1 and meta["mission ids"] == mission_ids[0]


def test_pooled_run_with_no_mission_materialised_fails_with_one_line(archive_root, mlflow_uri, tmp_path):
    with dg.instance_for_test() as instance:
        instance.add_dynamic_partitions("missions", ["tethys_registered_only"])
        result = dg.materialize(all_assets(), instance=instance, raise_on_error=False,
                                resources=make_resources(archive_root, str(tmp_path), mlflow_uri),
                                selection=dg.AssetSelection.assets("training_set"))
    assert not result.success
    (failure,) = [e for e in result.all_events if e.is_step_failure]
    assert "no mission has residuals yet" in failure.step_failure_data.error.message


def test_a_corrupt_log_fails_alone_with_one_line_naming_the_file(archive_root, mission_ids, mlflow_uri, tmp_path):
    archive = tmp_path / "archive"
    shutil.copytree(archive_root, archive)
    bad = archive / "tethys" / "missionlogs" / "2025" / "20250101_20250101" / "20250101T000000" / "202501010000_202501010100.nc4"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(b"not a NetCDF file at all")
    resources = make_resources(archive, str(tmp_path / "store"), mlflow_uri)
    bad_mission = "tethys_202501010000_202501010100"
    with dg.instance_for_test() as instance:
        instance.add_dynamic_partitions("missions", [bad_mission])
        result = dg.materialize(all_assets(), instance=instance, resources=resources, partition_key=bad_mission,
                                raise_on_error=False, selection=dg.AssetSelection.assets("raw_log", "state_table", "control_table"))
    assert not result.success
    (failure,) = [e for e in result.all_events if e.is_step_failure]
    message = failure.step_failure_data.error.message.strip().splitlines()
    assert len(message) == 1 and str(bad) in message[0], message
