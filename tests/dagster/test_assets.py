"""Per-mission assets of two synthesised missions and the pooled assets after them, through real
`dagster.materialize` runs, Parquet and JSON files, and a real MLflow SQLite store; one mission alone with
another registered but not materialised; a corrupt log failing alone with a one-line error; the diagnosis
and residual checks on real values, broken on purpose; an identical pooled refit registering nothing."""
import dataclasses
import json
import shutil

import dagster as dg
import mlflow
import numpy as np
import pandas as pd
import pytest
from mlflow import MlflowClient

from assets.checks import diagnosis_check_results, residual_check_results
from assets.settings import load_dagster_settings
from conftest import VEHICLES, all_assets, make_resources, materialise_mission
from pipeline.archive import CONTROL_UNITS, STATE_UNITS, read_frame, tables_of
from pipeline.calibration_settings import load_calibration_settings
from pipeline.classify import load_classifier_settings
from pipeline.classify.registry import EXPERIMENT_KIND, tracking
from pipeline.diagnose.adequacy import INADEQUATE
from pipeline.runner import calibrate
from pipeline.vehicle.config import load_vehicle_config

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
        assert diagnosis["beyond the identified envelope"].startswith("no envelope")  # tethys.yaml states none
        assert "data:image/png;base64," in metadata(result, "residuals")["figures"]
        for value in (diagnosis["pitch RMSE before [deg]"], metadata(result, "raw_log")["size [MiB]"]):
            assert value == float(f"{value:.{load_dagster_settings().float_digits}g}")  # rounded for the UI
        residual_schema = metadata(result, "residuals")["dagster/column_schema"]
        assert {c.name: c.type for c in residual_schema.columns}["usable"] == "bool"
        assert {c.name: c.description for c in residual_schema.columns}["pitch_residual_deg"].startswith("observed minus")
        checks = {(c.asset_key.to_user_string(), c.check_name): c.passed for c in result.get_asset_check_evaluations()}
        assert {("diagnosis", "model_adequate"), ("diagnosis", "causes_within_bounds"),
                ("residuals", "usable_samples_finite"), ("residuals", "no_runaway_values")} <= set(checks)
        assert all(checks.values()), checks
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


def test_pooled_runs_log_dataset_signature_parameters_descriptions_and_the_dagster_run(
        pooled, materialised, mlflow_uri, mission_ids):
    """What a user compares in MLflow, read back through its client."""
    settings = load_classifier_settings()
    client = MlflowClient(tracking_uri=mlflow_uri, registry_uri=mlflow_uri)
    calibrations = {m: metadata(materialised[m], "calibration")["version"] for m in mission_ids}
    for indicator_set in ("empirical", "simulated", "combined"):
        meta = metadata(pooled, f"classifier_{indicator_set}")
        name = settings.model_name(indicator_set)
        version = client.get_model_version(name, meta["model version"])
        run = client.get_run(version.run_id)
        params = run.data.params
        assert json.loads(params["calibration_versions"]) == calibrations
        assert params["code_version"] == load_dagster_settings().code_version
        assert run.data.tags["dagster_run_url"].endswith(f"/runs/{pooled.run_id}")
        assert indicator_set in run.info.run_name and params["training_digest"][:8] in run.info.run_name
        assert run.data.tags["mlflow.note.content"].startswith(f"The {indicator_set} classifier fitted on 2 missions")
        (dataset,) = run.inputs.dataset_inputs
        assert dataset.dataset.digest == params["training_digest"] == version.tags["training_digest"]
        assert json.loads(dataset.dataset.schema)["mlflow_colspec"]
        with tracking(mlflow_uri):
            info = mlflow.models.get_model_info(f"models:/{name}/{version.version}")
            example = mlflow.models.Model.load(info.model_uri).load_input_example()
        assert info.name == name
        assert info.signature.inputs.input_names() == list(example.columns) and example.columns[0] == "const"
        assert set(example.columns[1:]) <= set(settings.indicator_columns(indicator_set))
        assert version.description.startswith("Leave-one-mission-out AUC")
        assert settings.indicator_columns(indicator_set)[0] in client.get_registered_model(name).description
    experiment = client.get_experiment(run.info.experiment_id)
    assert experiment.tags[EXPERIMENT_KIND[0]] == EXPERIMENT_KIND[1] and experiment.tags["mlflow.note.content"]


def test_an_identical_pooled_refit_registers_nothing_new(pooled, instance, resources, mlflow_uri):
    settings = load_classifier_settings()
    client = MlflowClient(tracking_uri=mlflow_uri, registry_uri=mlflow_uri)
    names = [settings.model_name(s) for s in ("empirical", "simulated", "combined")]
    versions = {n: len(client.search_model_versions(f"name = '{n}'")) for n in names}
    experiment = client.get_experiment_by_name("lrauv-fdd-tests").experiment_id
    runs = len(client.search_runs([experiment]))
    again = dg.materialize(all_assets(), instance=instance, resources=resources,
                           selection=dg.AssetSelection.groups("pooled"))
    assert again.success
    for indicator_set, name in zip(("empirical", "simulated", "combined"), names):
        before, after = metadata(pooled, f"classifier_{indicator_set}"), metadata(again, f"classifier_{indicator_set}")
        assert after["model version"] == before["model version"] and after["champion"] == before["champion"]
        assert after["registry"].startswith("identical refit")
        assert len(client.search_model_versions(f"name = '{name}'")) == versions[name]
    assert len(client.search_runs([experiment])) == runs


def stored_residuals(store, mission: str) -> pd.DataFrame:
    return read_frame(store / "residuals" / f"{mission}.parquet", "residuals")


def test_residual_checks_fail_on_a_nan_or_a_runaway_in_a_usable_sample(materialised, store, mission_ids):
    settings = load_classifier_settings()
    frame = stored_residuals(store, mission_ids[0])
    assert [r.passed for r in residual_check_results(frame, settings)] == [True, True]
    usable, unusable = frame.index[frame["usable"]], frame.index[~frame["usable"]]
    nan = frame.copy()
    nan.loc[usable[10], "pitch_prediction_error_deg"] = np.nan
    finite, bounded = residual_check_results(nan, settings)
    assert not finite.passed and finite.metadata["not finite"].value == "pitch_prediction_error_deg (1)"
    assert bounded.passed
    runaway = frame.copy()
    runaway.loc[usable[10], "pitch_residual_deg"] = 2 * settings.residuals.divergence_pitch_residual_deg
    finite, bounded = residual_check_results(runaway, settings)
    assert finite.passed and not bounded.passed and "pitch_residual_deg" in bounded.metadata["beyond the limits"].value
    if len(unusable):  # an unusable sample is no classifier's input: NaN there is expected
        ignored = frame.copy()
        ignored.loc[unusable[0], ["pitch_residual_deg", "pitch_sim_deg"]] = [np.nan, 1e6]
        assert [r.passed for r in residual_check_results(ignored, settings)] == [True, True]


def test_diagnosis_checks_warn_on_an_inadequate_model_and_fail_on_a_cause_outside_its_bounds(materialised, store,
                                                                                                mission_ids):
    mission = next(m for m in mission_ids if m.startswith("tethys"))
    tables = tables_of(read_frame(store / "state_table" / f"{mission}.parquet", "state"),
                       read_frame(store / "control_table" / f"{mission}.parquet", "control"), mission)
    settings = load_calibration_settings()
    diagnosis, _ = calibrate(tables, load_vehicle_config(VEHICLES / "tethys.yaml"), settings, code_version="test")
    assert [r.passed for r in diagnosis_check_results(diagnosis, settings)] == [True, True]
    cause = next(c for c in diagnosis.causes if c.name == "elevator_offset")
    low, high = settings.bound(cause.name)
    for broken in (dataclasses.replace(cause, estimate=high, ci95=(cause.ci95[0], high)),
                   dataclasses.replace(cause, ci95=(low - (high - low), cause.ci95[1])),
                   dataclasses.replace(cause, estimate=float("nan"))):
        verdict, bounds = diagnosis_check_results(dataclasses.replace(diagnosis, causes=(broken,)), settings)
        assert verdict.passed and not bounds.passed and cause.name in bounds.metadata["problems"].value
    inadequate = dataclasses.replace(diagnosis, adequacy=dataclasses.replace(diagnosis.adequacy, verdict=INADEQUATE))
    verdict, bounds = diagnosis_check_results(inadequate, settings)
    assert not verdict.passed and verdict.severity == dg.AssetCheckSeverity.WARN and bounds.passed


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
