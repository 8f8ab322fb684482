"""``lrauv-fdd demo``: the check of the vehicle model a vehicle engineer makes first.

That it trims where the reference's own simulator trims, how fast a long mission simulates, and how
strongly each named model extension moves the pitch. The archive itself goes through `lrauv-fdd evaluate`
or the Dagster main job (`assets.main_job`).
"""
from __future__ import annotations

import math
import time

import numpy as np

from pipeline.manoeuvres import constant_manoeuvre, yoyo_manoeuvre
from pipeline.simulate import DEFAULT_FORCED_STATES, simulate, simulate_windows
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions
from pipeline.vehicle.model import STATE_INDEX

THETA = STATE_INDEX["theta"]
REFERENCE_TRIM_DEG = {"battery 0 (drop weight aft)": 16.31, "x_G = 0": 8.85}
"""Pitch at 600 s of the reference's MATLAB simulator (braanan/lrauv.sim at 482550e, run unchanged in GNU
Octave 7.3 with the run globals of Appendix B), elevator -1 deg, u = 1 m/s, thrust equal to drag."""
TYPICAL_SIZE = {"elevator_offset": 1.0, "elevator_backlash": 1.0, "elevator_lag": 1.0, "buoyancy_offset": 0.5,
                "cg_x_offset": 0.002, "pitch_damping_scale": 2.0, "lift_slope_scale": 0.6}


def _trim_deg(vehicle: VehicleConfig) -> float:
    m = constant_manoeuvre(vehicle.coefficients, 600.0, 0.4, elevator_deg=-1.0, speed=1.0)
    states = simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=DEFAULT_FORCED_STATES)
    return math.degrees(states[-1, THETA])


def run_demo(vehicle: VehicleConfig) -> None:
    print(f"vehicle: {vehicle.name} ({', '.join(str(f) for f in vehicle.files)})\n")
    print("1. Trim against the reference's simulator (elevator -1 deg, u forced to 1 m/s, 600 s)")
    for label, cfg in (("battery 0 (drop weight aft)", vehicle), ("x_G = 0", vehicle.replace(drop_weight_mass=0.0))):
        ours = _trim_deg(cfg)
        ref = REFERENCE_TRIM_DEG[label]
        print(f"   {label:30s} ours {ours:7.3f} deg   reference {ref:6.2f} deg   difference {ours - ref:+.3f} deg")

    print("\n2. A 6 h open-loop yo-yo, u/p/phi forced, 240 s windows (multiple shooting)")
    m = yoyo_manoeuvre(vehicle.coefficients, 6 * 3600.0, 0.4)
    start = time.perf_counter()
    truth = simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=DEFAULT_FORCED_STATES)
    elapsed = time.perf_counter() - start
    theta = np.degrees(truth[:, THETA])
    print(f"   {m.controls.n - 1} RK4 steps in {elapsed:.3f} s ({(m.controls.n - 1) / elapsed:,.0f} steps/s); "
          f"pitch {theta.min():+.1f} .. {theta.max():+.1f} deg")

    print("\n3. What each model extension does to pitch on that yo-yo (windowed, vs the baseline model)")
    sets = [ModelExtensions()] + [ModelExtensions.from_units({spec.name: TYPICAL_SIZE[spec.name]}) for spec in CATALOGUE]
    start = time.perf_counter()
    runs = simulate_windows(vehicle, m.controls, truth, extensions=sets).states
    elapsed = time.perf_counter() - start
    base = np.degrees(runs[0, :, THETA])
    for spec, run in zip(CATALOGUE, runs[1:]):
        diff = np.degrees(run[:, THETA]) - base
        print(f"   {spec.name:20s} {TYPICAL_SIZE[spec.name]:>6g} {spec.unit:3s}  pitch RMS change "
              f"{np.sqrt(np.mean(diff ** 2)):6.2f} deg, max {np.max(np.abs(diff)):6.2f} deg")
    print(f"   ({len(sets)} parameter sets over the 6 h record in one batched call: {elapsed:.3f} s)")
