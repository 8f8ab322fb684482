import pytest

from pipeline.vehicle.config import VehicleConfig, default_vehicle_path, load_vehicle_config


@pytest.fixture(scope="session")
def tethys() -> VehicleConfig:
    return load_vehicle_config(default_vehicle_path())
