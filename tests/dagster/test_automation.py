"""The archive sensor, the pooled-refit sensor and the nightly schedule, evaluated against real instances: new
logs become partitions and runs, a replaced log one run, an unchanged one (even copied over itself) none;
raw_log's data version is the log's checksum, so the UI shows the downstream assets stale after a replaced
log only."""
import os
import shutil
from datetime import datetime, timezone
from pathlib import Path

import dagster as dg
import netCDF4
import pytest
from dagster_graphql.test.utils import define_out_of_process_workspace, execute_dagster_graphql

from assets.definitions import defs as load_defs
from assets.resources import ArchiveResource
from assets.sensors import ARCHIVE_TAG, archive_requests
from conftest import PROJECT, START_S, make_resources, materialise_mission, synthesise
from pipeline.archive import discover_logs
from pipeline.archive.discover import sha256_of
from pipeline.synth import FaultRequest


@pytest.fixture(scope="module")
def one_log(tmp_path_factory) -> Path:
    """An archive of one short synthesised mission, copied by each test that changes it."""
    archive = tmp_path_factory.mktemp("one-log")
    synthesise(archive, "tethys", {}, FaultRequest("collision", start_s=600.0, duration_s=3.0, value=-20.0),
               START_S + 1e6, seed=7, duration_s=1200.0)
    return archive


def archive_copy(one_log: Path, tmp_path: Path) -> tuple[Path, str, Path]:
    """A copy of the one-log archive: its folder, the mission id and the log."""
    archive = shutil.copytree(one_log, tmp_path / "archive")
    (entry,) = discover_logs(archive)
    return archive, entry.mission_id, entry.path


def replace_log(log: Path, changed: bool) -> None:
    """Rename a copy of the log over it, as an archive sync does; a changed copy has one more global attribute."""
    copy = log.with_name(f".{log.name}")  # hidden: not a log of the archive meanwhile
    shutil.copy2(log, copy)  # keeps the modification time: only the change time tells
    if changed:
        with netCDF4.Dataset(copy, "a") as dataset:
            dataset.setncattr("history", f"corrected {os.urandom(8).hex()}")
    os.replace(copy, log)


def tick(sensor_name: str, instance: dg.DagsterInstance, resources: dict | None = None, cursor: str | None = None):
    sensor = load_defs().resolve_sensor_def(sensor_name)
    context = dg.build_sensor_context(instance=instance, cursor=cursor, resources=resources,
                                      definitions=load_defs())
    # invoked directly: evaluate_tick would reject run requests for the partitions this very tick adds
    # (the daemon adds them first); a SkipReason comes back as a SensorResult without requests
    result = sensor(context)
    return result if isinstance(result, dg.SensorResult) else dg.SensorResult(skip_reason=result)


def apply(instance: dg.DagsterInstance, data) -> None:
    """What the daemon does with a tick's partition requests."""
    for request in data.dynamic_partitions_requests or []:
        instance.add_dynamic_partitions(request.partitions_def_name, list(request.partition_keys))


def test_a_new_log_adds_its_partition_and_one_run_then_nothing(one_log, tmp_path):
    archive, mission, _ = archive_copy(one_log, tmp_path)
    resources = {"archive": ArchiveResource(root=str(archive), layout="mbari")}
    with dg.instance_for_test() as instance:
        first = tick("archive_sensor", instance, resources)
        (add,) = first.dynamic_partitions_requests
        assert add.partitions_def_name == "missions" and list(add.partition_keys) == [mission]
        (request,) = first.run_requests
        assert request.partition_key == mission and request.run_key.startswith(f"{mission}@")
        assert request.tags[ARCHIVE_TAG] == "new log"
        apply(instance, first)
        for cursor in (first.cursor, None):  # the daemon's next tick, or a first tick after the main job registered it
            again = tick("archive_sensor", instance, resources, cursor)
            assert not again.run_requests and not again.dynamic_partitions_requests
            assert "no new logs" in again.skip_reason.skip_message


def test_a_replaced_log_runs_once_and_an_unchanged_one_never(one_log, tmp_path, mlflow_uri):
    archive, mission, log = archive_copy(one_log, tmp_path)
    first_version = shutil.copy2(log, tmp_path / "first.nc4")
    resources = make_resources(archive, str(tmp_path / "store"), mlflow_uri)
    with dg.instance_for_test() as instance:
        first = tick("archive_sensor", instance, resources)
        apply(instance, first)
        materialise_mission(instance, resources, mission, dg.AssetSelection.assets("raw_log"))
        replace_log(log, changed=False)
        same = tick("archive_sensor", instance, resources, first.cursor)
        assert not same.run_requests and "none replaced" in same.skip_reason.skip_message
        assert same.cursor != first.cursor  # the copy was looked at (and is not looked at again)
        assert not tick("archive_sensor", instance, resources).run_requests  # nor with no cursor: nothing changed
        replace_log(log, changed=True)
        changed = tick("archive_sensor", instance, resources, same.cursor)
        (request,) = changed.run_requests
        assert request.partition_key == mission and request.tags[ARCHIVE_TAG] == "replaced log"
        assert not changed.dynamic_partitions_requests and request.run_key != first.run_requests[0].run_key
        assert not tick("archive_sensor", instance, resources, changed.cursor).run_requests  # asked once
        materialise_mission(instance, resources, mission, dg.AssetSelection.assets("raw_log"))  # that run
        os.replace(first_version, log)  # the first log back: a run key of its own, though its checksum ran before
        back = tick("archive_sensor", instance, resources, changed.cursor)
        (again,) = back.run_requests
        assert again.run_key not in {first.run_requests[0].run_key, request.run_key}


def test_a_tick_out_of_checksum_budget_goes_on_at_the_next(one_log, tmp_path, mlflow_uri):
    archive, mission, log = archive_copy(one_log, tmp_path)
    twin = shutil.copy2(log, log.with_name(f"{log.stem}0{log.suffix}"))  # a second mission, <stem>0
    missions = [mission, f"{mission}0"]
    resources = make_resources(archive, str(tmp_path / "store"), mlflow_uri)
    with dg.instance_for_test() as instance:
        first = tick("archive_sensor", instance, resources)
        assert sorted(r.partition_key for r in first.run_requests) == missions  # new logs are not checksummed
        apply(instance, first)
        for key in missions:
            materialise_mission(instance, resources, key, dg.AssetSelection.assets("raw_log"))
        for path in (log, twin):
            replace_log(path, changed=True)
        warnings: list[str] = []
        cursor, seen = first.cursor, []
        for _ in missions:
            result = archive_requests(instance, resources["archive"], warnings.append, cursor=cursor, hash_budget_s=0.0)
            seen += [r.partition_key for r in result.run_requests]
            cursor = result.cursor
        assert sorted(seen) == missions and "looked at on the next tick" in warnings[0]
        assert not archive_requests(instance, resources["archive"], warnings.append, cursor=cursor).run_requests


def test_the_main_job_registers_new_logs_and_reruns_replaced_ones(one_log, tmp_path, mlflow_uri, monkeypatch):
    from assets.main_job import register_missions
    from assets.settings import load_dagster_settings

    archive, mission, log = archive_copy(one_log, tmp_path)
    monkeypatch.setenv("LRAUV_FDD_ARCHIVE", str(archive))
    settings = load_dagster_settings()
    resources = make_resources(archive, str(tmp_path / "store"), mlflow_uri)
    with dg.instance_for_test() as instance:
        assert register_missions(instance, settings) == ([mission], [mission])
        materialise_mission(instance, resources, mission, dg.AssetSelection.assets("raw_log"))
        assert register_missions(instance, settings) == ([mission], [])
        replace_log(log, changed=True)
        assert register_missions(instance, settings) == ([mission], [mission])


STALENESS = """query($keys: [AssetKeyInput!], $partition: String) { assetNodes(assetKeys: $keys) {
    assetKey { path } dataVersion(partition: $partition) staleStatus(partition: $partition)
    staleCauses(partition: $partition) { key { path } category reason } } }"""


def staleness(workspace, mission: str) -> dict[str, dict]:
    """What the UI shows of the mission's first assets: data version, stale status and causes (GraphQL; a
    request context of its own, as each UI request has, since it caches what it resolved)."""
    keys = [{"path": [name]} for name in ("raw_log", "state_table", "control_table")]
    result = execute_dagster_graphql(workspace.create_request_context(), STALENESS, {"keys": keys, "partition": mission})
    assert not result.errors, result.errors
    return {node["assetKey"]["path"][0]: node for node in result.data["assetNodes"]}


def test_downstream_assets_are_stale_after_a_replaced_log_only(one_log, tmp_path, mlflow_uri):
    archive, mission, log = archive_copy(one_log, tmp_path)
    resources = make_resources(archive, str(tmp_path / "store"), mlflow_uri)
    with dg.instance_for_test() as instance:
        instance.add_dynamic_partitions("missions", [mission])
        materialise_mission(instance, resources, mission, dg.AssetSelection.assets("raw_log", "state_table",
                                                                                  "control_table"))
        with define_out_of_process_workspace(str(PROJECT / "workspace.yaml"), None, instance) as workspace:
            fresh = staleness(workspace, mission)
            assert fresh["raw_log"]["dataVersion"] == sha256_of(log)
            assert {node["staleStatus"] for node in fresh.values()} == {"FRESH"}
            replace_log(log, changed=False)
            materialise_mission(instance, resources, mission, dg.AssetSelection.assets("raw_log"))
            assert {node["staleStatus"] for node in staleness(workspace, mission).values()} == {"FRESH"}
            replace_log(log, changed=True)
            materialise_mission(instance, resources, mission, dg.AssetSelection.assets("raw_log"))
            replaced = staleness(workspace, mission)
    assert replaced["raw_log"]["dataVersion"] == sha256_of(log) != fresh["raw_log"]["dataVersion"]
    for table in ("state_table", "control_table"):
        assert replaced[table]["staleStatus"] == "STALE"
        assert [(c["key"], c["category"], c["reason"]) for c in replaced[table]["staleCauses"]] == [
            ({"path": ["raw_log"]}, "DATA", "has a new data version")]


def test_mission_assets_carry_the_settings_code_version():
    from assets.settings import load_dagster_settings

    graph = load_defs().resolve_asset_graph()
    versions = {key.to_user_string(): graph.get(key).code_version for key in graph.get_all_asset_keys()}
    mission_assets = ("raw_log", "state_table", "control_table", "calibration", "diagnosis", "simulated_pitch",
                      "residuals")
    assert {versions[name] for name in mission_assets} == {load_dagster_settings().code_version}


def test_a_missing_archive_is_a_skip_naming_the_folder(tmp_path):
    with dg.instance_for_test() as instance:
        data = tick("archive_sensor", instance, {"archive": ArchiveResource(root=str(tmp_path / "nowhere"))})
    assert not data.run_requests and str(tmp_path / "nowhere") in data.skip_reason.skip_message


def test_nightly_schedule_targets_exactly_the_unmaterialised_missions(materialised, mission_ids, instance):
    registered_only = ["tethys_209901010000_209901010100", "daphne_209901010000_209901010100"]
    instance.add_dynamic_partitions("missions", registered_only)
    try:
        schedule = load_defs().resolve_schedule_def("nightly_schedule")
        context = dg.build_schedule_context(instance=instance, repository_def=load_defs().get_repository_def(), 
                                          scheduled_execution_time=datetime(2026, 12, 13, 2, tzinfo=timezone.utc))
        requests = schedule.evaluate_tick(context).run_requests
        assert sorted(r.partition_key for r in requests) == sorted(registered_only)
        assert all(r.run_key.startswith("nightly-") and r.partition_key in r.run_key for r in requests)
    finally:
        for key in registered_only:
            instance.delete_dynamic_partition("missions", key)


def test_pooled_refit_follows_the_refits_whoever_ran_them(pooled, instance, resources, mission_ids):
    after_a_refit = tick("pooled_refit_sensor", instance)  # e.g. switched on after the main job refitted
    assert not after_a_refit.run_requests and "no new residuals" in after_a_refit.skip_reason.skip_message
    materialise_mission(instance, resources, mission_ids[0], dg.AssetSelection.assets("simulated_pitch", "residuals"))
    first = tick("pooled_refit_sensor", instance)
    (request,) = first.run_requests
    assert request.run_key.startswith("pooled-")
    second = tick("pooled_refit_sensor", instance, cursor=first.cursor)
    assert not second.run_requests and "no new residuals" in second.skip_reason.skip_message


def test_pooled_refit_skips_before_any_residuals():
    with dg.instance_for_test() as instance:
        data = tick("pooled_refit_sensor", instance)
    assert not data.run_requests and "no residuals" in data.skip_reason.skip_message
