"""Two refits racing for @champion on one MLflow store, as two real processes: promotion is one
compare-and-set, so they never both claim it, and a refit that lost the race says so; two identical refits at
once register one version."""
from __future__ import annotations

import fcntl
import importlib.util
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from mlflow import MlflowClient

from pipeline.classify.registry import promotion_lock, registration_lock

RACER = Path(__file__).with_name("promotion_racer.py")
# loaded from its path: a test directory on sys.path would shadow the other test folders' conftest modules
_spec = importlib.util.spec_from_file_location("promotion_racer", RACER)
_racer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_racer)
refit = _racer.refit
NAME = "lrauv-fault-simulated"


def test_concurrent_refits_never_both_take_the_champion(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    first = refit(uri, "negative_pitch_deg", str(tmp_path))  # a noise indicator: the champion to beat
    assert first.champion
    client = MlflowClient(tracking_uri=uri, registry_uri=uri)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2]), os.environ.get("PYTHONPATH", "")])}
    lock = Path(str(tmp_path / "mlflow.db") + ".promotion.lock")
    with lock.open("a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # hold promotions until both racers have read the champion
        racers = {indicator: subprocess.Popen([sys.executable, str(RACER), uri, indicator, str(tmp_path / indicator)],
                                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
                  for indicator in ("abs_pitch_residual_deg", "abs_depth_rate_residual_m_s")}
        while len(client.search_model_versions(f"name='{NAME}'")) < 3:  # both registered: both read version 1
            assert all(p.poll() is None for p in racers.values()), [p.communicate() for p in racers.values()]
            time.sleep(0.5)
        fcntl.flock(held, fcntl.LOCK_UN)
    outputs = {k: p.communicate() for k, p in racers.items()}
    assert all(p.returncode == 0 for p in racers.values()), outputs
    runs = {k: json.loads(out.strip().splitlines()[-1]) for k, (out, _) in outputs.items()}
    best, weaker = runs["abs_pitch_residual_deg"], runs["abs_depth_rate_residual_m_s"]
    assert best["auc"] > weaker["auc"] > first.auc
    assert client.get_model_version_by_alias(NAME, "champion").version == int(best["version"])
    assert client.get_model_version(NAME, best["version"]).tags["role"] == "champion"
    if weaker["champion"]:  # it promoted first; the best one then decided against it, not against version 1
        assert best["champion_version_before"] == weaker["version"]
    else:  # the best one promoted first: the weaker one says it lost the race
        assert weaker["lost_race_to"] == best["version"] and weaker["champion_version_before"] == best["version"]
        assert f"(challenger: lost the race to version {best['version']})" in outputs["abs_depth_rate_residual_m_s"][0]
        assert client.get_model_version(NAME, weaker["version"]).tags["role"] == "challenger"
    with promotion_lock(uri):  # released by both
        pass


def test_identical_refits_at_once_register_one_version(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    first = refit(uri, "negative_pitch_deg", str(tmp_path))
    client = MlflowClient(tracking_uri=uri, registry_uri=uri)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2]), os.environ.get("PYTHONPATH", "")])}
    lock = Path(str(tmp_path / "mlflow.db") + f".{NAME}.registration.lock")
    with lock.open("a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # both racers fit, then meet the registry at once when it is released
        racers = [subprocess.Popen([sys.executable, str(RACER), uri, "abs_pitch_residual_deg", str(tmp_path / str(k))],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) for k in range(2)]
        for racer in racers:
            assert racer.stdout.readline().strip() == "fitted", racer.communicate()
        time.sleep(1.0)  # past the print, into log_classifier
        fcntl.flock(held, fcntl.LOCK_UN)
    outputs = [p.communicate() for p in racers]
    assert all(p.returncode == 0 for p in racers), outputs
    runs = [json.loads(out.strip().splitlines()[-1]) for out, _ in outputs]
    versions = client.search_model_versions(f"name='{NAME}'")
    assert len(versions) == 2 and runs[0]["version"] == runs[1]["version"] != first.version
    with registration_lock(uri, NAME):  # released by both
        pass
