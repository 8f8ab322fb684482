"""``lrauv-fdd evaluate`` and ``lrauv-fdd score`` as a user runs them (calibrations reused from the cache)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd


def test_evaluate_then_score(evaluated, store_copy, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(evaluated["data"], data)
    env = {**os.environ, "LRAUV_FDD_MLFLOW_URI": store_copy}
    out = tmp_path / "evaluation.json"
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "evaluate", evaluated["archive"], "--data", str(data),
                           "--json", str(out)], capture_output=True, text=True, env=env)
    assert proc.returncode == 2, proc.stderr  # the corrupt log
    errors = [line for line in proc.stderr.splitlines() if line.startswith("lrauv-fdd: error:")]
    assert len(errors) == 1 and "201309130400_201309130500.nc4" in errors[0] and "Traceback" not in proc.stderr
    assert "mlflow ui --backend-store-uri " + store_copy in proc.stdout
    result = json.loads(out.read_text())
    assert result["missions"] == 12 and set(result["classifiers"]) == {"empirical", "simulated", "combined", "predicted"}
    assert abs(result["classifiers"]["simulated"]["auc"] - evaluated["result"]["classifiers"]["simulated"]["auc"]) < 1e-9

    mission = "daphne_201403051810_201403051910"
    log = next(Path(evaluated["archive"]).rglob("201403051810_201403051910.nc4"))
    calibration = next((data / "calibration" / mission).rglob("*.calibration.yaml"))
    scores = tmp_path / "scores.csv"
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "score", str(log), "--model",
                           "models:/lrauv-fault-simulated@champion", "--calibration", str(calibration),
                           "--out", str(scores)], capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(scores)
    residuals = pd.read_parquet(data / "residuals" / f"{mission}.parquet")
    fault = residuals["fault"].to_numpy(bool) & frame["usable"].to_numpy(bool)
    normal = ~residuals["fault"].to_numpy(bool) & frame["usable"].to_numpy(bool)
    p = frame["fault_probability"].to_numpy()
    assert len(frame) == len(residuals) and p[fault].mean() > 5 * p[normal].mean()


def test_score_with_an_unknown_model_is_one_line(evaluated, store_copy):
    log = next(Path(evaluated["archive"]).rglob("201403051810_201403051910.nc4"))
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "score", str(log), "--model",
                           "models:/lrauv-fault-nothing@champion"], capture_output=True, text=True,
                          env={**os.environ, "LRAUV_FDD_MLFLOW_URI": store_copy})
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("lrauv-fdd: error: models:/lrauv-fault-nothing@champion") and "Traceback" not in proc.stderr
