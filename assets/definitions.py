"""The Dagster code location: one `Definitions`, built by ``defs`` when the location loads (``workspace.yaml``).

Per-mission assets are partitioned by `assets.partitions.missions`; pooled assets read every materialised
partition. The settings (``configs/dagster/settings.yaml`` and the ``LRAUV_FDD_*`` environment variables)
are read when the definitions are built, never at import, so a test or a cluster sets its environment
first. By default (``executor.kind: in_process``) each run executes its steps in its own process, one after
the other: a mission is a chain (tables → calibration → residuals) with nothing to run beside it, so a process
per step (``multiprocess``) only added its start-up (imports and numba's cache, about four seconds) to every
step; runs in parallel (the queue's limits, the main job's ``--workers``) use the cores. With
``executor.kind: dask`` (``LRAUV_FDD_EXECUTOR=dask``) the steps go to a Dask cluster instead
(`assets.dask_executor`), whose long-lived workers keep imports and numba warm too: the scheduler at
``executor.dask_scheduler`` (``LRAUV_FDD_DASK_SCHEDULER``), else a LocalCluster of each run's own.
"""
import os
from typing import Any

import dagster as dg

from assets import checks, mission_assets
from assets.catalogue import described
from assets.io_managers import MissionStoreIOManager
from assets.jobs import mission_job, pooled_job
from assets.pooled_assets import build_classifiers, build_evaluation, training_set
from assets.resources import ArchiveResource, MlflowResource, VehiclesResource
from assets.schedules import build_schedule
from assets.sensors import build_sensors
from assets.settings import DagsterSettings, load_dagster_settings
from pipeline.classify import load_classifier_settings


def build_executor(settings: DagsterSettings) -> dg.ExecutorDefinition:
    """The executor of every job, from ``executor`` of the settings."""
    if settings.executor == "dask":
        from assets.dask_executor import dask_executor, executor_config

        return dask_executor.configured(executor_config(settings.dask_scheduler_address, os.cpu_count() or 1))
    if settings.executor == "in_process":
        return dg.in_process_executor
    return dg.multiprocess_executor.configured(
        {"start_method": {"forkserver": {"preload_modules": ["assets.definitions"]}}})


def build_resources(settings: DagsterSettings) -> dict[str, Any]:
    """The resources of the code location, from the resolved settings; what the environment set is passed
    as ``dg.EnvVar`` (`DagsterSettings.environment`)."""
    classifier = load_classifier_settings()

    def value(name: str, resolved: Any) -> Any:
        env = settings.environment.get(name)
        return dg.EnvVar(env) if env else resolved

    mlflow_env = classifier.mlflow.tracking_uri_env
    tracking_uri = settings.mlflow_tracking_uri or (
        dg.EnvVar(mlflow_env) if os.environ.get(mlflow_env) else classifier.tracking_uri())
    return {
        "io_manager": MissionStoreIOManager(root=value("store_root", settings.store_root), format="parquet"),
        "document_io_manager": MissionStoreIOManager(root=value("store_root", settings.store_root), format="json"),
        "archive": ArchiveResource(root=value("archive_root", str(settings.archive_root)),
                                   layout=value("archive_layout", settings.archive_layout)),
        "vehicles": VehiclesResource(folder=value("vehicles_folder", str(settings.vehicles_folder)),
                                     default=settings.default_vehicle),
        "mlflow": MlflowResource(tracking_uri=tracking_uri,
                                 experiment=settings.mlflow_experiment or classifier.mlflow.experiment,
                                 ui_url=f"http://127.0.0.1:{settings.mlflow_ui_port}"),
    }


@dg.definitions
def defs() -> dg.Definitions:
    settings = load_dagster_settings()
    classifier = load_classifier_settings()
    indicator_sets = list(classifier.indicator_sets)
    return dg.Definitions(
        assets=described([*mission_assets.versioned(settings.code_version), training_set,
                          build_classifiers(indicator_sets), build_evaluation(indicator_sets)], settings, classifier),
        asset_checks=[checks.state_table_schema, checks.control_table_schema],
        jobs=[mission_job, pooled_job],
        sensors=build_sensors(settings),
        schedules=[build_schedule(settings)],
        resources=build_resources(settings),
        executor=build_executor(settings),
    )
