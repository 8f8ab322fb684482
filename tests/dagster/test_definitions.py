"""The code location: it loads from workspace.yaml, holds what issue 6 lists, and its settings and instance
configurations parse (overrides by environment, one-line errors)."""
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import dagster as dg
import pytest
import sqlalchemy.exc
import yaml
from dagster_postgres.utils import DagsterPostgresException

from assets.definitions import defs as load_defs
from assets.settings import load_dagster_settings
from pipeline.errors import ConfigError

PROJECT = Path(__file__).resolve().parents[2]
MISSION_ASSETS = {"raw_log", "state_table", "control_table", "calibration", "diagnosis", "simulated_pitch", "residuals"}


def test_code_location_loads_from_workspace():
    proc = subprocess.run([str(Path(sys.executable).parent / "dagster"), "definitions", "validate", "-w",
                           "workspace.yaml"], cwd=PROJECT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_definitions_hold_the_assets_partitions_jobs_and_automation():
    graph = load_defs().resolve_asset_graph()
    keys = {key.to_user_string() for key in graph.get_all_asset_keys()}
    classifiers = {k for k in keys if k.startswith("classifier_") and k != "classifier_evaluation"}
    assert MISSION_ASSETS <= keys and {"training_set", "classifier_evaluation"} <= keys
    assert {"classifier_empirical", "classifier_simulated", "classifier_combined"} <= classifiers
    for key in MISSION_ASSETS:
        partitions = graph.get(dg.AssetKey(key)).partitions_def
        assert isinstance(partitions, dg.DynamicPartitionsDefinition) and partitions.name == "missions"
    assert graph.get(dg.AssetKey("training_set")).partitions_def is None
    assert {j.name for j in load_defs().jobs} == {"mission_job", "pooled_job"}
    assert {s.name for s in load_defs().sensors} == {"archive_sensor", "pooled_refit_sensor"}
    assert [s.name for s in load_defs().schedules] == ["nightly_schedule"]
    assert load_defs().executor.name == "in_process"
    for name in ("archive", "vehicles", "mlflow"):
        assert isinstance(load_defs().resources[name], dg.ConfigurableResource)
    checks = {(key.asset_key.to_user_string(), key.name) for key in graph.asset_check_keys}
    assert {("state_table", "schema_and_units"), ("calibration", "converged"),
            ("calibration", "heldout_gain_not_negative"), ("diagnosis", "model_adequate"),
            ("diagnosis", "causes_within_bounds"), ("residuals", "usable_samples_finite"),
            ("residuals", "no_runaway_values"), ("classifier_simulated", "auc_not_below_champion")} <= checks


TABLES = ("state_table", "control_table", "simulated_pitch", "residuals", "training_set")


def test_every_asset_has_owners_tags_kinds_code_and_every_table_its_column_meanings():
    settings = load_dagster_settings()
    graph = load_defs().resolve_asset_graph()
    for key in graph.get_all_asset_keys():
        node, name = graph.get(key), key.to_user_string()
        assert list(node.owners) == list(settings.owners) and settings.owners, name
        assert dict(settings.asset_tags).items() <= node.tags.items() and node.tags.get("stage"), name
        assert node.kinds, name
        (reference,) = node.metadata["dagster/code_references"].code_references
        source = Path(reference.file_path)
        assert source.is_file() and source.parent.name == "assets", (name, source)
        line = source.read_text().splitlines()[reference.line_number - 1].strip()
        assert line.startswith(("@dg.", "def ")), (name, reference)  # where the computing function is defined
        schema = node.metadata.get("dagster/column_schema")
        assert (schema is not None) == (name in TABLES), name
        for column in schema.columns if schema else ():
            meaning, unit = column.description.rsplit(" [", 1)
            assert len(meaning.split()) >= 2 and unit.endswith("]"), (name, column)


def test_bad_catalogue_settings_are_one_line_errors(tmp_path):
    data = yaml.safe_load((PROJECT / "configs" / "dagster" / "settings.yaml").read_text())
    data["catalogue"]["owners"] = "team:lrauv-fdd"  # a string, not a list
    path = tmp_path / "settings.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as error:
        load_dagster_settings(path)
    assert str(error.value).startswith(str(path)) and "catalogue.owners" in str(error.value)
    del data["catalogue"]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="catalogue: missing section"):
        load_dagster_settings(path)


def test_settings_resolve_paths_and_take_environment_overrides(monkeypatch, tmp_path):
    settings = load_dagster_settings()
    assert settings.dagster_home == PROJECT / "data" / "dagster_home"
    assert settings.archive_root == PROJECT / "data" / "demo_archive"
    monkeypatch.setenv("LRAUV_FDD_DATA", str(tmp_path))
    monkeypatch.setenv("LRAUV_FDD_STORE", "memory://lrauv/store")
    moved = load_dagster_settings()
    assert moved.archive_root == tmp_path / "demo_archive" and moved.dagster_home == tmp_path / "dagster_home"
    assert moved.store_root == "memory://lrauv/store"
    assert (settings.executor, settings.dask_scheduler_address) == ("in_process", "")
    monkeypatch.setenv("LRAUV_FDD_EXECUTOR", "dask")
    monkeypatch.setenv("LRAUV_FDD_DASK_SCHEDULER", "tcp://127.0.0.1:8786")
    dask = load_dagster_settings()
    assert (dask.executor, dask.dask_scheduler_address) == ("dask", "tcp://127.0.0.1:8786")
    executor = load_defs().executor
    assert executor.name == "dask"
    resolved = executor.config_schema.resolve_config({}).value["config"]
    assert resolved == {"cluster": {"existing": {"address": "tcp://127.0.0.1:8786"}}}
    monkeypatch.setenv("LRAUV_FDD_EXECUTOR", "threads")
    with pytest.raises(ConfigError, match="executor.kind"):
        load_dagster_settings()


def test_bad_settings_are_one_line_errors(tmp_path):
    data = yaml.safe_load((PROJECT / "configs" / "dagster" / "settings.yaml").read_text())
    data["archive"]["layout"] = "zigzag"
    path = tmp_path / "settings.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as error:
        load_dagster_settings(path)
    assert str(error.value).startswith(str(path)) and "archive.layout" in str(error.value)
    assert "\n" not in str(error.value)


def test_local_instance_config_builds_a_persistent_instance(tmp_path):
    shutil.copyfile(PROJECT / "configs" / "dagster" / "dagster.yaml", tmp_path / "dagster.yaml")
    with dg.DagsterInstance.from_config(str(tmp_path)) as instance:
        assert isinstance(instance.run_coordinator, dg.QueuedRunCoordinator)
        config = instance.get_concurrency_config()
        assert config.run_queue_config.max_concurrent_runs == 3
        assert config.run_queue_config.tag_concurrency_limits == [{"key": "dagster/backfill", "limit": 2}]
        assert config.pool_config.default_pool_limit == 2
        instance.add_dynamic_partitions("missions", ["tethys_a"])
        assert (tmp_path / "history").is_dir() and (tmp_path / "schedules").is_dir()  # storage under the home
    with dg.DagsterInstance.from_config(str(tmp_path)) as again:  # partitions survive a restart
        assert list(again.get_dynamic_partitions("missions")) == ["tethys_a"]


def test_cluster_instance_config_passes_the_instance_schema(tmp_path, monkeypatch):
    """The cluster's dagster.yaml is validated by Dagster's instance schema; building it then needs the
    cluster's Kubernetes and S3 packages (dagster-k8s, dagster-aws), which are not installed here, and its
    Postgres server (its storage section runs against a real one in test_cluster.py)."""
    for name in ("DAGSTER_PG_HOST", "DAGSTER_PG_USERNAME", "DAGSTER_PG_PASSWORD", "DAGSTER_PG_DB",
                 "LRAUV_FDD_LOG_BUCKET", "DAGSTER_K8S_NAMESPACE"):
        monkeypatch.setenv(name, "x")
    with socket.socket() as s:  # a port of this machine where nothing listens: the storage cannot connect
        s.bind(("127.0.0.1", 0))
        monkeypatch.setenv("DAGSTER_PG_HOST", "127.0.0.1")
        monkeypatch.setenv("DAGSTER_PG_PORT", str(s.getsockname()[1]))
    shutil.copyfile(PROJECT / "configs" / "dagster" / "cluster" / "dagster.yaml", tmp_path / "dagster.yaml")
    try:
        with dg.DagsterInstance.from_config(str(tmp_path)):
            pass
    except dg.DagsterInvalidConfigError as error:  # the schema rejected the file
        pytest.fail(f"cluster dagster.yaml does not validate: {error}")
    except Exception as error:  # noqa: BLE001 - past validation, a missing cluster package or the server stops it
        assert isinstance(error, (ImportError, sqlalchemy.exc.OperationalError, DagsterPostgresException)) or (
            "dagster_k8s" in str(error)), error
    (tmp_path / "dagster.yaml").write_text((tmp_path / "dagster.yaml").read_text() + "\nbogus_section: 1\n")
    with pytest.raises(dg.DagsterInvalidConfigError):  # and the schema does look at the file
        dg.DagsterInstance.from_config(str(tmp_path))
