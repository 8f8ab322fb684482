"""README command one, `python -m assets.main_job`, on a small archive: it registers the missions in a
persistent DAGSTER_HOME, materialises everything with the multiprocess executor and prints the summary; a
second run reuses it all; the sensors switched on afterwards request nothing."""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import dagster as dg

from assets.resources import ArchiveResource
from assets.sensors import archive_requests, pooled_requests

PROJECT = Path(__file__).resolve().parents[2]


def main_job(env: dict) -> tuple[str, float]:
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "assets.main_job"], cwd=PROJECT, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc.stdout, time.perf_counter() - started


def test_main_job_twice_on_a_small_archive(archive_root, mission_ids, tmp_path, monkeypatch):
    data = tmp_path / "data"
    shutil.copytree(archive_root, data / "demo_archive")
    env = {k: v for k, v in os.environ.items() if k != "DAGSTER_HOME"}
    env.update(LRAUV_FDD_DATA=str(data), LRAUV_FDD_MLFLOW_URI=f"sqlite:///{tmp_path / 'mlflow.db'}")
    first, first_s = main_job(env)
    assert f"missions registered: {len(mission_ids)}" in first and "FAILED" not in first
    tethys = next(m for m in mission_ids if m.startswith("tethys"))
    (line,) = [row for row in first.splitlines() if row.strip().startswith(tethys) and "->" in row]
    assert "elevator_offset" in line
    for indicator_set in ("empirical", "simulated", "combined"):
        assert any(row.split()[:1] == [indicator_set] for row in first.splitlines())
    assert "0.9908" in first and "dg dev -w workspace.yaml" in first and "mlflow ui" in first and "--workers 1" in first
    assert (data / "dagster_home" / "dagster.yaml").is_file()
    second, second_s = main_job(env)
    assert "every mission is materialised: reusing it" in second and "materialising" not in second
    assert line in second.splitlines() and second_s < first_s
    monkeypatch.setenv("DAGSTER_HOME", str(data / "dagster_home"))
    with dg.DagsterInstance.get() as instance:  # the sensors switched on after the main job start with no cursor
        assert not archive_requests(instance, ArchiveResource(root=str(data / "demo_archive"))).run_requests
        assert isinstance(pooled_requests(instance, None), dg.SkipReason)  # the main job refitted already
