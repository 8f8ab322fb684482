"""The classifier tests' archives, synthesised, ingested, calibrated and evaluated once per test session: the
first plant's (`evaluated`) and one flown by the second plant with severe faults (`second_plant_evaluated`).

Under pytest-xdist every worker has its own session, so the first worker builds the archive under a file
lock in the shared base folder and the others read its result. A corrupt log sits in the archive so that
the same run shows a failing mission reported while the others finish.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from filelock import FileLock

from pipeline.runner import evaluate_archive
from pipeline.synth import synthesise_archive

DEFINITION = Path(__file__).with_name("archive.yaml")
SECOND_PLANT_DEFINITION = Path(__file__).with_name("second_plant_archive.yaml")
CORRUPT_LOG = "tethys/missionlogs/2013/20130912_20130913/20130913T040000/201309130400_201309130500.nc4"


def _build(root: Path, definition: Path, corrupt_log: str | None) -> dict:
    archive, data = root / "archive", root / "data"
    seed = os.environ.get("LRAUV_TEST_SEED")
    synthesise_archive(definition, archive, seed=int(seed) if seed else None)
    if corrupt_log:
        corrupt = archive / corrupt_log
        corrupt.parent.mkdir(parents=True, exist_ok=True)
        corrupt.write_bytes(b"\x89HDF\r\n\x1a\n" + b"truncated by a failing disk")
    uri = f"sqlite:///{root / 'mlflow' / 'mlflow.db'}"
    result = evaluate_archive(archive, data_dir=data, tracking_uri=uri, progress=True)
    return {"archive": str(archive), "data": str(data), "tracking_uri": uri, "db": str(root / "mlflow" / "mlflow.db"),
            "result": result}


def _once(tmp_path_factory, name: str, definition: Path, corrupt_log: str | None) -> dict:
    """`_build` once per session (under a file lock shared by xdist workers), its result read back."""
    base = tmp_path_factory.getbasetemp()
    # xdist workers' base folders share the session's; without xdist the parent is shared across sessions
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    root = shared / name
    done = shared / f"{name}.json"
    with FileLock(str(shared / f"{name}.lock")):
        if not done.exists():
            if root.exists():
                shutil.rmtree(root)
            done.write_text(json.dumps(_build(root, definition, corrupt_log), default=float))
    return json.loads(done.read_text())


@pytest.fixture(scope="session")
def evaluated(tmp_path_factory) -> dict:
    """``{"archive", "data", "tracking_uri", "db", "result"}`` of `evaluate_archive` on the test archive."""
    return _once(tmp_path_factory, "classify-archive", DEFINITION, CORRUPT_LOG)


@pytest.fixture(scope="session")
def second_plant_evaluated(tmp_path_factory) -> dict:
    """As `evaluated`, on missions flown by the second plant with severe faults (``second_plant_archive.yaml``)."""
    return _once(tmp_path_factory, "classify-second-plant", SECOND_PLANT_DEFINITION, None)


@pytest.fixture
def store_copy(evaluated, tmp_path) -> str:
    """A private copy of the evaluated MLflow store (registry included) for tests that write to it."""
    copy = tmp_path / "mlflow.db"
    shutil.copy(evaluated["db"], copy)
    return f"sqlite:///{copy}"
