"""A classifier that cannot be fitted (a singular design) makes ``lrauv-fdd evaluate`` exit 2, in one line,
while the other classifiers are still registered. A real archive: two short synthesised missions."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from pipeline.package import config_path
from pipeline.synth import EffectsRequest, FaultRequest, MissionSpec, load_synth_settings, synthesise_mission
from pipeline.vehicle.config import load_vehicle_config

ROOT = Path(__file__).resolve().parents[2]


def test_a_singular_classifier_makes_evaluate_exit_2(tmp_path):
    archive = tmp_path / "archive"
    for i, vehicle in enumerate(("tethys", "daphne")):
        spec = MissionSpec(load_vehicle_config(config_path("vehicles", f"{vehicle}.yaml")), 1.75e9 + 4000.0 * i,
                           1500.0, load_synth_settings(), EffectsRequest(fixed={}),
                           (FaultRequest("collision", start_s=700.0, duration_s=3.0, value=-20.0),))
        synthesise_mission(spec, archive, np.random.default_rng(7 + i))  # with its rows of faults.csv
    settings = yaml.safe_load(config_path("classifiers.yaml").read_text())
    settings["indicators"]["always_usable"] = {"column": "usable", "transform": "identity"}  # constant 1
    settings["indicator_sets"] = {"simulated": settings["indicator_sets"]["simulated"], "singular": ["always_usable"]}
    classifiers = tmp_path / "classifiers.yaml"
    classifiers.write_text(yaml.safe_dump(settings))
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "evaluate", str(archive), "--data", str(tmp_path / "data"),
                           "--classifiers", str(classifiers), "--tracking-uri", f"sqlite:///{tmp_path / 'mlflow.db'}"],
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert "evaluated 2 missions, 0 failed" in proc.stdout
    singular = [line for line in proc.stdout.splitlines() if line.startswith("singular: error: ")]
    assert len(singular) == 1 and "singular design" in singular[0], proc.stdout
    assert any(line.startswith("simulated: LOMO AUC") for line in proc.stdout.splitlines())
