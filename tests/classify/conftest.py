"""The classifier tests' archive: synthesised, ingested, calibrated and evaluated once per test session.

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
CORRUPT_LOG = "tethys/missionlogs/2013/20130912_20130913/20130913T040000/201309130400_201309130500.nc4"


def _build(root: Path) -> dict:
    archive, data = root / "archive", root / "data"
    seed = os.environ.get("LRAUV_TEST_SEED")
    synthesise_archive(DEFINITION, archive, seed=int(seed) if seed else None)
    corrupt = archive / CORRUPT_LOG
    corrupt.parent.mkdir(parents=True, exist_ok=True)
    corrupt.write_bytes(b"\x89HDF\r\n\x1a\n" + b"truncated by a failing disk")
    uri = f"sqlite:///{root / 'mlflow' / 'mlflow.db'}"
    result = evaluate_archive(archive, data_dir=data, tracking_uri=uri, progress=True)
    return {"archive": str(archive), "data": str(data), "tracking_uri": uri, "db": str(root / "mlflow" / "mlflow.db"),
            "result": result}


@pytest.fixture(scope="session")
def evaluated(tmp_path_factory) -> dict:
    """``{"archive", "data", "tracking_uri", "db", "result"}`` of `evaluate_archive` on the test archive."""
    shared = tmp_path_factory.getbasetemp().parent
    root = shared / "classify-archive"
    done = shared / "classify-archive.json"
    with FileLock(str(shared / "classify-archive.lock")):
        if not done.exists():
            if root.exists():
                shutil.rmtree(root)
            done.write_text(json.dumps(_build(root), default=float))
    return json.loads(done.read_text())


@pytest.fixture
def store_copy(evaluated, tmp_path) -> str:
    """A private copy of the evaluated MLflow store (registry included) for tests that write to it."""
    copy = tmp_path / "mlflow.db"
    shutil.copy(evaluated["db"], copy)
    return f"sqlite:///{copy}"
