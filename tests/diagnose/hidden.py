"""Synthesise a mission with hidden effects and diagnose its log through the command line.

The test draws the effect, the synthesiser writes the log (and, apart, the truth), and the diagnosis
sees only the log file. ``LRAUV_TEST_SEED`` changes every draw, so no test is tuned to one seed.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from pipeline.cli import main
from pipeline.synth import EffectsRequest, MissionSpec, load_synth_settings, synthesise_mission
from pipeline.vehicle.config import VehicleConfig

BASE_SEED = int(os.environ.get("LRAUV_TEST_SEED", "20261213"))

# Realistic sizes, in each effect's unit (sizes a vehicle engineer meets; backlash as the reference's dead band).
SIZE_RANGES: dict[str, tuple[tuple[float, float], ...]] = {
    "elevator_offset": ((-3.0, -1.0), (1.0, 3.0)),
    "elevator_backlash": ((1.0, 3.0),),
    "elevator_lag": ((0.5, 1.5),),
    "buoyancy_offset": ((-1.0, -0.3), (0.3, 1.0)),
    "cg_x_offset": ((-0.004, -0.0015), (0.0015, 0.004)),
    "pitch_damping_scale": ((0.5, 0.75), (1.5, 2.5)),
    "lift_slope_scale": ((0.5, 0.75), (1.5, 2.5)),
}


def draw_size(name: str, rng: np.random.Generator) -> float:
    ranges = SIZE_RANGES[name]
    low, high = ranges[int(rng.integers(len(ranges)))]
    return float(rng.uniform(low, high))


def synthesise_and_diagnose(vehicle: VehicleConfig, effects: dict[str, float], hours: float, seed: int,
                            tmp: Path) -> dict:
    spec = MissionSpec(vehicle, 1.7e9, hours * 3600.0, load_synth_settings(), EffectsRequest(fixed=effects))
    mission = synthesise_mission(spec, tmp / "archive", np.random.default_rng(seed))
    out = tmp / "diagnosis.json"
    assert main(["diagnose", str(mission.log_path), "--json", str(out)]) == 0
    (result,) = json.loads(out.read_text())
    return result


def describe(seed: int, effects: dict[str, float], result: dict) -> str:
    return (f"seed {seed}, hidden {effects}: causes {result['causes']}, classes {result['equivalence_classes']}, "
            f"held-out {result['heldout']['pitch_rmse_deg_before']:.2f} -> {result['heldout']['pitch_rmse_deg_after']:.2f} deg")
