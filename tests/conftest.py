import pytest

from pipeline.vehicle.config import VehicleConfig, default_vehicle_path, load_vehicle_config

# Session fixtures that take minutes to build: their tests run on one xdist worker (`--dist loadgroup`). The
# classifier archives are built once under a file lock (tests/classify/conftest.py), where another worker would
# sit blocked while they are built; the Dagster missions would be materialised again by every worker.
SHARED_BUILDS = {"evaluated": "classify-archive", "store_copy": "classify-archive",
                 "second_plant_evaluated": "classify-second-plant",
                 "materialised": "dagster-missions", "pooled": "dagster-missions"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        groups = {SHARED_BUILDS[name] for name in getattr(item, "fixturenames", ()) if name in SHARED_BUILDS}
        if len(groups) == 1:
            item.add_marker(pytest.mark.xdist_group(groups.pop()))


@pytest.fixture(scope="session")
def tethys() -> VehicleConfig:
    return load_vehicle_config(default_vehicle_path())
