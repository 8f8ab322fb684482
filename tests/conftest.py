import pytest

from pipeline.vehicle.config import VehicleConfig, default_vehicle_path, load_vehicle_config

# Under xdist (`--dist loadgroup`) the tests that share a build run on one worker. The classifier archives and
# the Dagster missions are session builds of minutes: the archives are built once under a file lock
# (tests/classify/conftest.py), where another worker would sit blocked, and the missions would be materialised
# again by every worker. A module-scoped fixture (a dg dev server, a Postgres + Dask cluster) is built once per
# worker that runs one of its tests, and its tests may read what an earlier one did there: they stay together.
SHARED_BUILDS = {"evaluated": "classify-archive", "store_copy": "classify-archive",
                 "second_plant_evaluated": "classify-second-plant",
                 "materialised": "dagster-missions", "pooled": "dagster-missions"}


def _group(item: pytest.Item) -> str | None:
    names = getattr(item, "fixturenames", ())
    shared = {SHARED_BUILDS[name] for name in names if name in SHARED_BUILDS}
    if len(shared) == 1:
        return shared.pop()
    definitions = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
    if any(defs and defs[-1].scope == "module" for defs in definitions.values()):
        return item.nodeid.split("::")[0]
    return None


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        group = _group(item)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture(scope="session")
def tethys() -> VehicleConfig:
    return load_vehicle_config(default_vehicle_path())
