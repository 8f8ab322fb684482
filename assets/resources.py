"""Resources: the mission archive, the vehicle configurations and the MLflow tracking store.

Every field may be left empty, meaning "as ``configs/dagster/settings.yaml`` says, after its environment
overrides"; the settings are read when a run uses the resource, not when the code location loads.
"""
from __future__ import annotations

from pathlib import Path

import dagster as dg

from assets.settings import LAYOUTS, load_dagster_settings
from pipeline.archive import LogEntry, discover_logs, find_fault_catalogue, load_fault_catalogue
from pipeline.archive.discover import FaultInterval
from pipeline.errors import ArchiveError, ConfigError
from pipeline.vehicle.config import VehicleConfig, load_vehicle_config, vehicle_for


class ArchiveResource(dg.ConfigurableResource):
    """The archive of raw mission logs: its root folder and layout (``mbari`` or ``flat``)."""

    root: str = ""
    layout: str = ""

    def root_path(self) -> Path:
        return Path(self.root) if self.root else load_dagster_settings().archive_root

    def layout_name(self) -> str:
        layout = self.layout or load_dagster_settings().archive_layout
        if layout not in LAYOUTS:
            raise ConfigError("ArchiveResource.layout", f"{layout!r} is not one of {LAYOUTS}")
        return layout

    def logs(self) -> list[LogEntry]:
        """Every log of the archive (`pipeline.archive.discover_logs`); a missing root is an ArchiveError."""
        entries = discover_logs(self.root_path())
        if self.layout_name() == "flat":
            return entries
        # MBARI layout: a log outside <vehicle>/missionlogs/... is not part of the archive
        return [e for e in entries if "missionlogs" in e.path.relative_to(self.root_path()).parts]

    def log(self, mission_id: str) -> LogEntry:
        """The log of one mission; ArchiveError when the archive holds none."""
        for entry in self.logs():
            if entry.mission_id == mission_id:
                return entry
        raise ArchiveError(self.root_path(), f"no log of mission {mission_id} in the archive")

    def faults(self) -> list[FaultInterval]:
        """The archive's fault catalogue (``faults.csv``), empty when there is none."""
        path = find_fault_catalogue(self.root_path())
        return load_fault_catalogue(path) if path is not None else []


class VehiclesResource(dg.ConfigurableResource):
    """The vehicle configurations: ``<folder>/<vehicle>.yaml``, else the ``default`` vehicle."""

    folder: str = ""
    default: str = ""

    def folder_path(self) -> Path:
        return Path(self.folder) if self.folder else load_dagster_settings().vehicles_folder

    def config_for(self, vehicle: str | None) -> VehicleConfig:
        """The configuration of a vehicle (`pipeline.vehicle.config.vehicle_for`; a ConfigError names a bad file)."""
        default = self.folder_path() / f"{self.default or load_dagster_settings().default_vehicle}.yaml"
        return vehicle_for(vehicle, load_vehicle_config(default))


class MlflowResource(dg.ConfigurableResource):
    """The MLflow tracking store and experiment the classifiers are logged and registered in.

    Empty fields fall back to ``configs/dagster/settings.yaml``, then to ``configs/classifiers.yaml``
    (whose environment override is ``LRAUV_FDD_MLFLOW_URI``).
    """

    tracking_uri: str = ""
    experiment: str = ""
    ui_url: str = ""

    def uri(self) -> str:
        if self.tracking_uri:
            return self.tracking_uri
        configured = load_dagster_settings().mlflow_tracking_uri
        return configured or _classifier_settings().tracking_uri()

    def experiment_name(self) -> str:
        if self.experiment:
            return self.experiment
        configured = load_dagster_settings().mlflow_experiment
        return configured or str(_classifier_settings().mlflow["experiment"])

    def ui_base(self) -> str:
        """Where the MLflow UI is served (``mlflow ui`` on the configured port unless ``ui_url`` is set)."""
        return (self.ui_url or f"http://127.0.0.1:{load_dagster_settings().mlflow_ui_port}").rstrip("/")

    def run_url(self, run_url_path: str) -> str:
        return f"{self.ui_base()}/{run_url_path.lstrip('/')}"


def _classifier_settings():
    from pipeline.classify import load_classifier_settings

    return load_classifier_settings()
