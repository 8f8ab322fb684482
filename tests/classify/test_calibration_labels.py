"""``lrauv-fdd evaluate --compare-labels``: the evaluation shows that the labels no longer change the calibration
(issue 12, item 2), on a small archive of its own (``labels_archive.yaml``; comparing doubles the calibration of
every mission with catalogued faults, too slow for the shared test archive)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from pipeline.synth import synthesise_archive

DEFINITION = Path(__file__).with_name("labels_archive.yaml")


def test_evaluate_compares_the_label_free_calibration_with_the_labelled_one(tmp_path):
    seed = os.environ.get("LRAUV_TEST_SEED")
    synthesise_archive(DEFINITION, tmp_path / "archive", seed=int(seed) if seed else None)
    out = tmp_path / "evaluation.json"
    env = {**os.environ, "LRAUV_FDD_MLFLOW_URI": f"sqlite:///{tmp_path / 'mlflow.db'}"}
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "evaluate", str(tmp_path / "archive"), "--data",
                           str(tmp_path / "data"), "--json", str(out), "--compare-labels"],
                          capture_output=True, text=True, env=env)
    assert "Traceback" not in proc.stderr, proc.stderr
    result = json.loads(out.read_text())
    assert not [f for f in result["failed"] if f["stage"] == "label comparison"], result["failed"]
    labels = result["calibration_labels"]
    context = json.dumps(labels, indent=1, default=float)
    assert labels["missions"] == 2 and len(labels["without_catalogued_faults"]) == 1, context
    assert labels["same_causes"] == 2, context
    assert labels["max_heldout_rmse_change_deg"] <= 0.02, context
    assert labels["min_separation_ratio"] >= 0.8, context
    for mission in labels["per_mission"]:
        # what of a fault the windows still hold is reported, not bounded: a drawn lift loss may be mild
        assert (0 <= mission["fault_samples_in_label_free_windows"] <= mission["fault_samples_in_usable_flight"]
                <= mission["catalogued_fault_samples"]), context
    assert "calibration without labels: 2 of 2 missions" in proc.stdout
