import json
from pathlib import Path

import yaml

from pipeline.calibration import Calibration
from pipeline.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv" / "testYoYoCircle"


def test_real_lrauv_csvs_diagnose_with_non_negative_heldout_gain(tmp_path):
    logs = sorted(DATA.glob("*.csv"))
    out, report = tmp_path / "diag.json", tmp_path / "report"
    assert main(["diagnose", *map(str, logs), "--json", str(out), "--report", str(report)]) == 0
    results = json.loads(out.read_text())
    assert len(results) == len(logs) == 2
    for result in results:
        held = result["heldout"]
        assert held["pitch_rmse_deg_after"] <= held["pitch_rmse_deg_before"]
        assert set(result["parameters"]) == {"elevator_offset", "elevator_backlash", "elevator_lag", "buoyancy_offset",
                                             "cg_x_offset", "pitch_damping_scale", "lift_slope_scale"}
        mission = result["mission"]
        for suffix in (".md", ".regressors.png", ".heldout.png", ".xcorr.png"):
            assert (report / f"{mission}{suffix}").stat().st_size > 0
        path = report / f"{mission}.calibration.yaml"
        document = yaml.safe_load(path.read_text())
        assert {name: entry["value"] for name, entry in document["extensions"].items()} == result["parameters"]
        assert Calibration.read(path).version == document["version"]
        assert len(document["version"]) == 12 and document["base"]
