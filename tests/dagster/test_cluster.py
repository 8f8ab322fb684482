"""Issue 14, a distributed engine really run: a real PostgreSQL server holds the Dagster instance (the
``storage`` section of ``configs/dagster/cluster/dagster.yaml`` as it stands) and, in a database of its
own, the MLflow tracking server's store; a real Dask LocalCluster (two worker processes) runs the steps
through the project's dask executor. The two missions of the shared archive run at once (as a backfill
does), then the pooled classifiers; what they left is read back from Postgres with psycopg2."""
import json
import os
import time
from pathlib import Path
from types import SimpleNamespace

import dagster as dg
import pytest
import yaml

from assets.local_services import cluster_services
from assets.main_job import materialise, materialise_pooled, register_missions
from assets.pooled_assets import classifier_asset_name
from assets.settings import load_dagster_settings
from pipeline.classify import load_classifier_settings

PROJECT = Path(__file__).resolve().parents[2]
MISSION_ASSETS = {"raw_log", "state_table", "control_table", "calibration", "diagnosis", "simulated_pitch",
                  "residuals"}
MISSION_STEPS = {"raw_log", "tables", "calibration_and_diagnosis", "simulated_pitch_and_residuals"}
INDICATOR_SETS = list(load_classifier_settings().indicator_sets)
POOLED_ASSETS = {"training_set", "classifier_evaluation", *(classifier_asset_name(s) for s in INDICATOR_SETS)}


def rows(connection, query: str, *params) -> list[tuple]:
    with connection.cursor() as cursor:
        cursor.execute(query, params)
        return cursor.fetchall()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, archive_root, mission_ids):
    work = tmp_path_factory.mktemp("cluster")
    started = time.perf_counter()
    with pytest.MonkeyPatch.context() as env:
        env.setenv("DAGSTER_HOME", str(work / "dagster_home"))
        env.setenv("LRAUV_FDD_ARCHIVE", str(archive_root))
        env.setenv("LRAUV_FDD_STORE", str(work / "store"))
        with cluster_services(work, engine="dask", storage="postgres", dask_workers=2) as services:
            from distributed import Client

            with Client(services.dask_scheduler) as client:
                worker_pids = set(client.run(os.getpid).values())
            up_s = time.perf_counter() - started
            settings = load_dagster_settings()
            with dg.DagsterInstance.get() as instance:
                storage = (type(instance.run_storage).__name__, type(instance.event_log_storage).__name__)
                register_missions(instance, settings)
                runs_started = time.perf_counter()
                failed = materialise(mission_ids, 2)  # both missions at once, each run in a process of its own
                pooled_ok = materialise_pooled()
                runs_s = time.perf_counter() - runs_started
            dagster_db = services.postgres.connect("dagster")
            mlflow_db = services.postgres.connect("mlflow")
            try:
                yield SimpleNamespace(services=services, settings=settings, worker_pids=worker_pids, failed=failed,
                                      pooled_ok=pooled_ok, storage=storage, dagster=dagster_db, mlflow=mlflow_db,
                                      work=work, missions=list(mission_ids))
            finally:
                dagster_db.close()
                mlflow_db.close()
    print(f"\ncluster test: services up in {up_s:.0f} s, runs {runs_s:.0f} s, "
          f"all {time.perf_counter() - started:.0f} s")


def test_the_code_location_runs_on_postgres_and_dask(cluster):
    assert cluster.settings.executor == "dask"
    assert cluster.settings.dask_scheduler_address == cluster.services.dask_scheduler
    assert cluster.storage == ("PostgresRunStorage", "PostgresEventLogStorage")
    assert cluster.services.mlflow_uri.startswith("http://127.0.0.1:")
    assert len(cluster.worker_pids) == 2 and os.getpid() not in cluster.worker_pids


def test_runs_are_in_postgres_one_per_mission_and_the_pooled_one(cluster):
    assert cluster.failed == [] and cluster.pooled_ok, (cluster.work / "dagster_home" / "main_job.log").read_text()[-3000:]
    runs = rows(cluster.dagster, "SELECT run_id, pipeline_name, status FROM runs")
    by_job = {}
    for run_id, job, status in runs:
        assert status == "SUCCESS", (run_id, job, status)
        by_job.setdefault(job, []).append(run_id)
    assert sorted(by_job) == ["mission_job", "pooled_job"] and len(by_job["pooled_job"]) == 1
    partitions = dict(rows(cluster.dagster, "SELECT run_id, value FROM run_tags WHERE key = 'dagster/partition'"))
    assert sorted(partitions[r] for r in by_job["mission_job"]) == sorted(cluster.missions)


def test_every_asset_of_each_mission_is_materialised_by_its_own_run(cluster):
    """Two runs of one job on one scheduler at once: each materialises its own mission (upstream's dask
    executor gives both runs the first one's steps, dagster #21418)."""
    partitions = dict(rows(cluster.dagster, "SELECT run_id, value FROM run_tags WHERE key = 'dagster/partition'"))
    events = rows(cluster.dagster, "SELECT run_id, asset_key, partition FROM event_logs "
                                   "WHERE dagster_event_type = 'ASSET_MATERIALIZATION'")
    mission, pooled = {}, set()
    for run_id, asset_key, partition in events:
        name = "/".join(json.loads(asset_key))
        if partition is None:
            pooled.add(name)
        else:
            assert partitions.get(run_id) == partition, f"{name} of {partition} materialised by another run"
            mission.setdefault(partition, set()).add(name)
    assert mission == {m: MISSION_ASSETS for m in cluster.missions}
    assert pooled == POOLED_ASSETS
    checks = rows(cluster.dagster, "SELECT count(*) FROM event_logs WHERE dagster_event_type = 'ASSET_CHECK_EVALUATION'")
    assert checks[0][0] >= 2 * len(cluster.missions)  # at least the two table schema checks of each mission


def test_every_step_ran_in_a_dask_worker(cluster):
    starts = rows(cluster.dagster, "SELECT r.pipeline_name, e.step_key, e.event FROM event_logs e "
                                   "JOIN runs r ON r.run_id = e.run_id WHERE e.dagster_event_type = 'STEP_START'")
    mission_steps = [step for job, step, _ in starts if job == "mission_job"]
    assert MISSION_STEPS <= set(mission_steps)
    assert len([s for s in mission_steps if s in MISSION_STEPS]) == len(MISSION_STEPS) * len(cluster.missions)
    assert {"training_set", "classifiers", "classifier_evaluation"} <= {s for job, s, _ in starts if job == "pooled_job"}
    pids = {json.loads(event)["dagster_event"]["pid"] for _, _, event in starts}
    assert pids and pids <= cluster.worker_pids, f"steps ran in {pids}, the Dask workers are {cluster.worker_pids}"


def test_the_classifiers_are_registered_in_the_mlflow_server_on_postgres(cluster):
    names = {f"lrauv-fault-{s}" for s in INDICATOR_SETS}
    assert {n for (n,) in rows(cluster.mlflow, "SELECT name FROM registered_models")} == names
    versions = rows(cluster.mlflow, "SELECT name, version, status, run_id FROM model_versions")
    assert sorted(n for n, *_ in versions) == sorted(names)
    assert all(status == "READY" and run_id for _, _, status, run_id in versions)
    aliases = dict(rows(cluster.mlflow, "SELECT name, version FROM registered_model_aliases WHERE alias = 'champion'"))
    assert aliases == {name: version for name, version, _, _ in versions}
    finished = {r for (r,) in rows(cluster.mlflow, "SELECT run_uuid FROM runs WHERE status = 'FINISHED'")}
    assert {run_id for *_, run_id in versions} <= finished
    models = list((cluster.work / "mlflow" / "artifacts").rglob("MLmodel"))
    assert len(models) >= len(names)  # artifacts went through the server into its folder


def test_the_cluster_files_say_what_this_test_ran(cluster):
    instance = yaml.safe_load((PROJECT / "configs" / "dagster" / "cluster" / "dagster.yaml").read_text())
    written = yaml.safe_load((cluster.work / "dagster_home" / "dagster.yaml").read_text())
    assert written["storage"] == instance["storage"]
    assert instance["storage"]["postgres"]["postgres_db"]["scheme"] == "postgresql+psycopg2"
    values = yaml.safe_load((PROJECT / "configs" / "dagster" / "cluster" / "values.yaml").read_text())
    assert values["postgresql"]["postgresqlScheme"] == "postgresql+psycopg2"
    settings = yaml.safe_load((PROJECT / "configs" / "dagster" / "cluster" / "settings.yaml").read_text())
    assert settings["executor"]["kind_env"] == "LRAUV_FDD_EXECUTOR"
    assert settings["executor"]["dask_scheduler_env"] == "LRAUV_FDD_DASK_SCHEDULER"
