"""Resources: the mission archive, the vehicle configurations and the MLflow tracking store.

Their values come from ``configs/dagster/settings.yaml`` when the definitions are loaded
(`assets.definitions.build_resources`); a value that the environment overrides is passed as ``dg.EnvVar``,
so the UI shows where it came from and the run reads it from its own environment.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import dagster as dg

from assets.settings import LAYOUTS
from pipeline.archive import ArchiveScan, LogEntry, find_fault_catalogue, find_log, load_fault_catalogue, scan_archive
from pipeline.archive.discover import FaultInterval
from pipeline.errors import ConfigError
from pipeline.vehicle.config import VehicleConfig, load_vehicle_config, vehicle_for


class ArchiveResource(dg.ConfigurableResource):
    """The archive of raw mission logs: its root folder and layout (``mbari`` or ``flat``)."""

    root: str
    layout: str = "mbari"

    def root_path(self) -> Path:
        return Path(self.root)

    def layout_name(self) -> str:
        if self.layout not in LAYOUTS:
            raise ConfigError("ArchiveResource.layout", f"{self.layout!r} is not one of {LAYOUTS}")
        return self.layout

    def scan(self) -> ArchiveScan:
        """Every log of the archive and the logs left out for sharing a mission id (`pipeline.archive.scan_archive`);
        a missing root is an ArchiveError."""
        scan = scan_archive(self.root_path())
        if self.layout_name() == "flat":
            return scan
        # MBARI layout: a log outside <vehicle>/missionlogs/... is not part of the archive
        inside = [e for e in scan.entries if "missionlogs" in e.path.relative_to(self.root_path()).parts]
        return dataclasses.replace(scan, entries=tuple(inside))

    def logs(self) -> list[LogEntry]:
        """The logs of `scan`."""
        return list(self.scan().entries)

    def log(self, mission_id: str) -> LogEntry:
        """The log of one mission, found from its id (`pipeline.archive.find_log`, no walk of the archive);
        ArchiveError when the archive holds none."""
        return find_log(self.root_path(), mission_id, mbari_layout=self.layout_name() == "mbari")

    def faults(self) -> list[FaultInterval]:
        """The archive's fault catalogue (``faults.csv``), empty when there is none."""
        path = find_fault_catalogue(self.root_path())
        return load_fault_catalogue(path) if path is not None else []


class VehiclesResource(dg.ConfigurableResource):
    """The vehicle configurations: ``<folder>/<vehicle>.yaml``, else the ``default`` vehicle."""

    folder: str
    default: str = "tethys"

    def config_for(self, vehicle: str | None) -> VehicleConfig:
        """The configuration of a vehicle (`pipeline.vehicle.config.vehicle_for`; a ConfigError names a bad file)."""
        return vehicle_for(vehicle, load_vehicle_config(Path(self.folder) / f"{self.default}.yaml"))


class MlflowResource(dg.ConfigurableResource):
    """The MLflow tracking store and experiment the classifiers are logged and registered in, and where its
    UI is served (for the run links)."""

    tracking_uri: str
    experiment: str
    ui_url: str = "http://127.0.0.1:5000"

    def run_url(self, run_url_path: str) -> str:
        return f"{self.ui_url.rstrip('/')}/{run_url_path.lstrip('/')}"
