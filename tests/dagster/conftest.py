"""Shared fixtures: a small synthesised archive (two 30 min missions, one per vehicle), the resources of
the code location pointed at temporary folders, and a real MLflow SQLite store."""
from pathlib import Path

import dagster as dg
import numpy as np
import pytest

from assets.definitions import defs
from assets.io_managers import MissionStoreIOManager
from assets.resources import ArchiveResource, MlflowResource, VehiclesResource
from pipeline.synth import EffectsRequest, FaultRequest, MissionSpec, load_synth_settings, synthesise_mission
from pipeline.vehicle.config import load_vehicle_config

PROJECT = Path(__file__).resolve().parents[2]
VEHICLES = PROJECT / "configs" / "vehicles"
MISSION_S = 1800.0
START_S = 1.75e9
# Two short missions: an elevator offset with a collision, and a lag with a jammed elevator.
MISSIONS = (
    ("tethys", {"elevator_offset": -1.5}, FaultRequest("collision", start_s=900.0, duration_s=3.0, value=-20.0)),
    ("daphne", {"elevator_lag": 0.8}, FaultRequest("elevator_stuck", start_s=700.0, duration_s=400.0, value=2.0)),
)


def synthesise(root: Path, vehicle: str, effects: dict, fault: FaultRequest, start_s: float, seed: int,
               duration_s: float = MISSION_S) -> str:
    """One short mission into the archive at ``root``; returns its mission id."""
    spec = MissionSpec(load_vehicle_config(VEHICLES / f"{vehicle}.yaml"), start_s, duration_s, load_synth_settings(),
                       EffectsRequest(fixed=effects), (fault,))
    return synthesise_mission(spec, root, np.random.default_rng(seed)).mission_id


@pytest.fixture(scope="session")
def archive_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("archive")
    for i, (vehicle, effects, fault) in enumerate(MISSIONS):
        synthesise(root, vehicle, effects, fault, START_S + i * 2 * MISSION_S, seed=100 + i)
    return root


@pytest.fixture(scope="session")
def mission_ids(archive_root) -> list[str]:
    from pipeline.archive import discover_logs

    return [e.mission_id for e in discover_logs(archive_root)]


@pytest.fixture(scope="session")
def mlflow_uri(tmp_path_factory) -> str:
    return f"sqlite:///{tmp_path_factory.mktemp('mlflow') / 'mlflow.db'}"


def make_resources(archive_root: Path, store: str, mlflow_uri: str) -> dict:
    return {**defs().resources,
            "io_manager": MissionStoreIOManager(root=store, format="parquet"),
            "document_io_manager": MissionStoreIOManager(root=store, format="json"),
            "archive": ArchiveResource(root=str(archive_root), layout="mbari"),
            "vehicles": VehiclesResource(folder=str(VEHICLES), default="tethys"),
            "mlflow": MlflowResource(tracking_uri=mlflow_uri, experiment="lrauv-fdd-tests")}


@pytest.fixture(scope="session")
def store(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("store")


@pytest.fixture(scope="session")
def resources(archive_root, store, mlflow_uri) -> dict:
    return make_resources(archive_root, str(store), mlflow_uri)


def all_assets() -> list:
    return list(defs().assets) + list(defs().asset_checks)


def materialise_mission(instance: dg.DagsterInstance, resources: dict, mission: str,
                        selection=None) -> dg.ExecuteInProcessResult:
    return dg.materialize(all_assets(), instance=instance, resources=resources, partition_key=mission,
                          selection=selection or dg.AssetSelection.groups("mission"))


@pytest.fixture(scope="session")
def instance():
    with dg.instance_for_test() as instance:
        yield instance


@pytest.fixture(scope="session")
def materialised(instance, resources, mission_ids) -> dict[str, dg.ExecuteInProcessResult]:
    """Every per-mission asset of both missions, materialised once for the session."""
    instance.add_dynamic_partitions("missions", mission_ids)
    return {m: materialise_mission(instance, resources, m) for m in mission_ids}


@pytest.fixture(scope="session")
def pooled(materialised, instance, resources) -> dg.ExecuteInProcessResult:
    """The pooled assets over both missions, materialised once for the session."""
    return dg.materialize(all_assets(), instance=instance, resources=resources,
                          selection=dg.AssetSelection.groups("pooled"))
