"""Killed runs on a real instance (temporary DAGSTER_HOME with the shipped dagster.yaml): runs whose worker
was SIGKILLed are found, failed and their pool slots freed, after which the next run completes; the pooled
refit is not held back by them; killing the main job's parent leaves no orphan step process; hostile
partition keys never become paths; a clashing pair of logs does not stop the archive sensor."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import dagster as dg
import pytest
from upath import UPath

from assets.io_managers import MissionStore
from assets.resources import ArchiveResource
from assets.run_health import dead_runs, fail_dead_runs
from assets.sensors import archive_requests, pooled_requests
from pipeline.archive import write_lrauv_nc4
from pipeline.atomic import process_alive
from pipeline.errors import ArchiveError

HERE = Path(__file__).parent
PROJECT = HERE.parents[1]
DEADLINE_S = 300.0  # generous: a loaded machine takes long to import dagster


def wait_for(condition, what: str, processes: tuple[subprocess.Popen, ...] = ()) -> None:
    """Wait until ``condition()`` holds (a guard against hanging for ever, not a timing assertion); a process
    that ends meanwhile fails the test with its stderr."""
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        assert time.monotonic() < deadline, f"still waiting for {what}"
        ended = [p for p in processes if p.poll() is not None]
        assert not ended, [p.stderr.read() for p in ended if p.stderr]
        time.sleep(0.2)


@pytest.fixture
def home(tmp_path, monkeypatch) -> Path:
    home = tmp_path / "dagster_home"
    home.mkdir()
    shutil.copyfile(PROJECT / "configs" / "dagster" / "dagster.yaml", home / "dagster.yaml")
    monkeypatch.setenv("DAGSTER_HOME", str(home))
    with dg.DagsterInstance.get() as instance:  # create the storage once: two processes would race to migrate it
        instance.get_runs(limit=1)
    return home


def slot_run(mode: str, ready: Path, home: Path) -> subprocess.Popen:
    env = {**os.environ, "DAGSTER_HOME": str(home), "PYTHONPATH": str(PROJECT)}
    return subprocess.Popen([sys.executable, str(HERE / "slot_holder.py"), mode, str(ready)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_killed_runs_free_their_pool_slots_and_the_next_run_completes(home, tmp_path):
    holders = []
    for i in range(2):  # one after the other: two first claims at once race in SQLite's slot table
        holders.append(slot_run("hold", tmp_path / f"ready{i}", home))
        wait_for((tmp_path / f"ready{i}").exists, f"run {i} to hold a slot", tuple(holders))
    with dg.DagsterInstance.get() as instance:
        assert len(instance.event_log_storage.get_concurrency_info("calibration").claimed_slots) == 2  # the limit
        instance.report_runless_asset_event(dg.AssetMaterialization("residuals", partition="tethys_x"))
        assert isinstance(pooled_requests(instance, None), dg.SkipReason)  # live mission runs: the refit waits
        assert dead_runs(instance) == []
        for holder in holders:
            holder.send_signal(signal.SIGKILL)
            assert holder.wait() == -signal.SIGKILL
        started = instance.get_runs(dg.RunsFilter(statuses=[dg.DagsterRunStatus.STARTED]))
        assert len(started) == 2  # what kill -9 leaves: STARTED for ever, both slots held
        assert {r.run_id for r in dead_runs(instance)} == {r.run_id for r in started}
        # the daemon's run monitoring asks the launcher; it now knows the workers are gone
        assert {instance.run_launcher.check_run_worker_health(r).status.value for r in started} == {"FAILED"}
        assert isinstance(pooled_requests(instance, None), dg.SensorResult)  # a killed run never blocks the refit
        assert sorted(fail_dead_runs(instance)) == sorted(r.run_id for r in started)
        assert {instance.get_run_by_id(r.run_id).status for r in started} == {dg.DagsterRunStatus.FAILURE}
        assert instance.event_log_storage.get_concurrency_info("calibration").claimed_slots == []
    after = slot_run("finish", tmp_path / "ready-next", home)
    _, stderr = after.communicate(timeout=DEADLINE_S)  # blocked for ever if the slots were still held
    assert after.returncode == 0, stderr
    with dg.DagsterInstance.get() as instance:
        assert instance.get_runs(limit=1)[0].status == dg.DagsterRunStatus.SUCCESS


def test_killing_the_main_jobs_parent_leaves_no_orphan(tmp_path):
    pids_file = tmp_path / "pids"
    parent = subprocess.Popen([sys.executable, str(HERE / "orphan_parent.py"), str(pids_file)],
                              env={**os.environ, "PYTHONPATH": str(PROJECT)})
    wait_for(lambda: pids_file.exists() and pids_file.read_text(), "the worker and its step process")
    worker, step = map(int, pids_file.read_text().split())
    assert process_alive(worker) and process_alive(step)
    parent.send_signal(signal.SIGKILL)
    assert parent.wait() == -signal.SIGKILL
    wait_for(lambda: not process_alive(worker) and not process_alive(step), "the worker and the step to end")


@pytest.mark.parametrize("key", ["../../../x/evil", "/tmp/evil", "a/b"])
def test_the_store_refuses_partition_keys_that_are_not_mission_ids(tmp_path, key):
    store = MissionStore(UPath(tmp_path / "store"), "json")
    context = dg.build_output_context(asset_key=dg.AssetKey("raw_log"), partition_key=key)
    with pytest.raises(ArchiveError, match="not a mission id"):
        store.handle_output(context, {"mission": key})
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]


def test_a_clashing_pair_does_not_stop_the_archive_sensor(tmp_path, home):
    import numpy as np

    time_s = 1.378995303e9 + np.arange(0.0, 60.0, 0.4)
    variables = {"depth": (time_s, np.full(time_s.shape, 10.0), "m"),
                 "platform_pitch_angle": (time_s, np.zeros(time_s.shape), "radian"),
                 "ElevatorServo/platform_elevator_angle": (time_s, np.zeros(time_s.shape), "radian"),
                 "MassServo/platform_mass_position": (time_s, np.zeros(time_s.shape), "m")}
    for name in ("中文.nc4", "日本.nc4", "other.nc4"):
        write_lrauv_nc4(tmp_path / "archive" / name, variables, attrs={"vehicle": "tethys"})
    warnings: list[str] = []
    with dg.DagsterInstance.get() as instance:
        result = archive_requests(instance, ArchiveResource(root=str(tmp_path / "archive"), layout="flat"),
                                  warnings.append)
    assert sorted(r.partition_key for r in result.run_requests) == ["tethys_", "tethys_other"]
    assert len(warnings) == 1 and "mission id tethys_ given to both" in warnings[0] and "skipped" in warnings[0]
