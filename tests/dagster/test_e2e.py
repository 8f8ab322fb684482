"""End to end: `dg dev -w workspace.yaml` on 127.0.0.1 with a temporary DAGSTER_HOME; over GraphQL the
code location loads and lists the assets, a mission partition is added and its run (multiprocess executor,
queued, launched by the daemon) succeeds, then the pooled job's, and the MLflow client reads back the
model's signature, its training set as a dataset and the link to the Dagster run; headless Chromium saves a
screenshot of the asset graph."""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import mlflow
import pytest
from dagster_graphql import DagsterGraphQLClient
from mlflow import MlflowClient

from assets.settings import load_dagster_settings
from conftest import START_S, synthesise
from pipeline.classify import load_classifier_settings
from pipeline.classify.registry import tracking
from pipeline.synth import FaultRequest

PROJECT = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(os.environ.get("LRAUV_FDD_TEST_ARTIFACTS", PROJECT / "build" / "test-artifacts"))
CHROMIUM = Path("/usr/bin/chromium")
LOCATION, REPOSITORY = "assets.definitions", "__repository__"
STARTUP_S, RUN_S = 180.0, 300.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def graphql(port: int, query: str, variables: dict | None = None) -> dict:
    body = json.dumps({"query": query, "variables": variables or {}}).encode()
    request = urllib.request.Request(f"http://127.0.0.1:{port}/graphql", data=body,
                                     headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=60) as response:
        answer = json.loads(response.read())
    assert "errors" not in answer, answer
    return answer["data"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("e2e")
    archive, home = tmp / "archive", tmp / "dagster_home"
    mission = synthesise(archive, "tethys", {"elevator_offset": 1.0},
                         FaultRequest("collision", start_s=600.0, duration_s=3.0, value=-20.0),
                         START_S + 2e6, seed=11)
    home.mkdir()
    shutil.copyfile(PROJECT / "configs" / "dagster" / "dagster.yaml", home / "dagster.yaml")
    env = {**os.environ, "DAGSTER_HOME": str(home), "LRAUV_FDD_ARCHIVE": str(archive),
           "LRAUV_FDD_STORE": str(tmp / "store"), "LRAUV_FDD_MLFLOW_URI": f"sqlite:///{tmp / 'mlflow.db'}"}
    port = free_port()
    log = (tmp / "dagster-dev.log").open("w")
    process = subprocess.Popen([str(Path(sys.executable).parent / "dg"), "dev", "-w", "workspace.yaml",
                                "-h", "127.0.0.1", "-p", str(port)], cwd=PROJECT, env=env, stdout=log,
                               stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + STARTUP_S
        while True:
            assert process.poll() is None, (tmp / "dagster-dev.log").read_text()[-3000:]
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/server_info", timeout=5)
                break
            except OSError:
                assert time.monotonic() < deadline, "dg dev did not answer in time"
                time.sleep(1.0)
        yield port, mission, tmp
    finally:
        os.killpg(process.pid, signal.SIGTERM)  # the process group this fixture started (webserver, daemon)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        log.close()


def test_code_location_loads_and_lists_the_assets(server):
    port, _, _ = server
    deadline = time.monotonic() + STARTUP_S
    while True:
        data = graphql(port, """{ workspaceOrError { __typename ... on Workspace { locationEntries {
            name loadStatus locationOrLoadError { __typename ... on PythonError { message } } } } } }""")
        (entry,) = data["workspaceOrError"]["locationEntries"]
        if entry["loadStatus"] == "LOADED" or time.monotonic() > deadline:
            break
        time.sleep(1.0)
    assert entry["name"] == LOCATION and entry["locationOrLoadError"]["__typename"] == "RepositoryLocation", entry
    nodes = graphql(port, "{ assetNodes { assetKey { path } } }")["assetNodes"]
    keys = {"/".join(n["assetKey"]["path"]) for n in nodes}
    assert {"raw_log", "state_table", "control_table", "calibration", "diagnosis", "simulated_pitch", "residuals",
            "training_set", "classifier_simulated", "classifier_evaluation"} <= keys


def run_job(port: int, tmp: Path, job: str, tags: dict[str, str] | None = None) -> str:
    """Submit ``job`` through the webserver and wait for its run to succeed; its run id."""
    client = DagsterGraphQLClient("127.0.0.1", port_number=port)
    run_id = client.submit_job_execution(job, repository_location_name=LOCATION, repository_name=REPOSITORY,
                                         tags=tags or {})
    deadline = time.monotonic() + RUN_S
    while (status := client.get_run_status(run_id).value) not in ("SUCCESS", "FAILURE", "CANCELED"):
        assert time.monotonic() < deadline, f"run {run_id} still {status}"
        time.sleep(2.0)
    assert status == "SUCCESS", (tmp / "dagster-dev.log").read_text()[-3000:]
    return run_id


def test_add_a_partition_launch_its_run_and_see_it_succeed(server):
    port, mission, tmp = server
    added = graphql(port, """mutation($name: String!, $key: String!, $repo: RepositorySelector!) {
        addDynamicPartition(partitionsDefName: $name, partitionKey: $key, repositorySelector: $repo) {
          __typename ... on AddDynamicPartitionSuccess { partitionKey } ... on PythonError { message } } }""",
                    {"name": "missions", "key": mission,
                     "repo": {"repositoryLocationName": LOCATION, "repositoryName": REPOSITORY}})
    assert added["addDynamicPartition"] == {"__typename": "AddDynamicPartitionSuccess", "partitionKey": mission}
    run_job(port, tmp, "mission_job", {"dagster/partition": mission})
    assert (tmp / "store" / "residuals" / f"{mission}.parquet").is_file()


def test_pooled_run_registers_a_model_with_signature_dataset_and_dagster_link(server):
    """After the mission's run: the pooled job through the webserver, then MLflow read as a user would."""
    port, mission, tmp = server
    run_id = run_job(port, tmp, "pooled_job")
    uri = f"sqlite:///{tmp / 'mlflow.db'}"
    settings = load_classifier_settings()
    client = MlflowClient(tracking_uri=uri, registry_uri=uri)
    name = settings.model_name("simulated")
    version = client.get_model_version_by_alias(name, settings.mlflow.champion_alias)
    run = client.get_run(version.run_id)
    assert run.data.tags["dagster_run_id"] == run_id
    assert run.data.tags["dagster_run_url"] == (f"http://127.0.0.1:{load_dagster_settings().dagster_ui_port}"
                                                f"/runs/{run_id}")
    (dataset,) = [d for d in run.inputs.dataset_inputs if d.dataset.digest == run.data.params["training_digest"]]
    assert json.loads(dataset.dataset.profile)["num_rows"] > 0
    assert {t.key: t.value for t in dataset.tags}["mlflow.data.context"] == "training"
    assert json.loads(run.data.params["calibration_versions"]).keys() == {mission}
    with tracking(uri):
        info = mlflow.models.get_model_info(f"models:/{name}/{version.version}")
    assert info.name == name and info.saved_input_example_info is not None
    assert info.signature.inputs.input_names() == ["const", *settings.indicator_columns("simulated")]
    assert info.signature.outputs.input_names() == ["fault_probability"]


def ensure_chromium() -> bool:
    """Debian's chromium: there already, or installed here when apt-get can (as the test setup does)."""
    if not CHROMIUM.exists() and shutil.which("apt-get") and os.geteuid() == 0:
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], capture_output=True, timeout=900,
                       env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    return CHROMIUM.exists()


def test_asset_graph_screenshot(server):
    port, _, _ = server
    if not ensure_chromium():
        pytest.skip("no /usr/bin/chromium and `apt-get install chromium` was not possible here")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / "dagster-asset-graph.png"
    shot.unlink(missing_ok=True)
    subprocess.run([str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--window-size=1600,1000", "--virtual-time-budget=20000", f"--screenshot={shot}",
                    f"http://127.0.0.1:{port}/locations/{LOCATION}/asset-groups/mission"], capture_output=True, timeout=120, check=True)
    assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
