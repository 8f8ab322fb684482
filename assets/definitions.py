"""The Dagster code location: one `Definitions` object, ``defs``, loaded by ``workspace.yaml``.

Per-mission assets are partitioned by `assets.partitions.missions`; pooled assets read every materialised
partition. Resources and the IO manager resolve their settings (``configs/dagster/settings.yaml`` and the
``LRAUV_FDD_*`` environment variables) when a run starts. Runs use the multiprocess executor, one process per
core, forked from a server that has this module (dagster, pandas, the pipeline) imported already: a step then
starts in about a second instead of four (numba still loads its cache, compiled once, in each step).
"""
import dagster as dg

from assets import checks, mission_assets
from assets.io_managers import MissionStoreIOManager
from assets.jobs import mission_job, pooled_job
from assets.pooled_assets import build_classifiers, build_evaluation, training_set
from assets.resources import ArchiveResource, MlflowResource, VehiclesResource
from assets.schedules import build_schedule
from assets.sensors import build_sensors
from assets.settings import load_dagster_settings
from pipeline.classify import load_classifier_settings

_settings = load_dagster_settings()
_indicator_sets = list(load_classifier_settings().indicator_sets)

RESOURCES = {
    "io_manager": MissionStoreIOManager(format="parquet"),
    "document_io_manager": MissionStoreIOManager(format="json"),
    "archive": ArchiveResource(),
    "vehicles": VehiclesResource(),
    "mlflow": MlflowResource(),
}

defs = dg.Definitions(
    assets=[mission_assets.raw_log, mission_assets.tables, mission_assets.calibration_and_diagnosis,
            mission_assets.simulated_pitch_and_residuals, training_set, build_classifiers(_indicator_sets),
            build_evaluation(_indicator_sets)],
    asset_checks=[checks.state_table_schema, checks.control_table_schema],
    jobs=[mission_job, pooled_job],
    sensors=build_sensors(_settings),
    schedules=[build_schedule(_settings)],
    resources=RESOURCES,
    executor=dg.multiprocess_executor.configured(
        {"start_method": {"forkserver": {"preload_modules": ["assets.definitions"]}}}),
)
