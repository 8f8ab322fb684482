"""Run by test_simulate in a child process with NUMBA_DISABLE_JIT=1: the same functions as plain Python."""
import math
import sys

import numpy as np

from pipeline.simulate import DEFAULT_FORCED_STATES, ControlSeries, simulate
from pipeline.vehicle.config import default_vehicle_path, load_vehicle_config
from pipeline.vehicle.extensions import ModelExtensions


def random_case(seed: int):
    rng = np.random.default_rng(seed)
    n, dt = 400, 0.4
    controls = ControlSeries(dt, np.radians(rng.uniform(-8, 8, n)), np.radians(rng.uniform(-5, 5, n)),
                             rng.uniform(3, 10, n), np.full(n, 0.23), rng.uniform(-0.02, 0.02, n),
                             rng.uniform(-2e-4, 2e-4, n))
    measured = np.zeros((n, 12))
    measured[:, 0] = rng.uniform(0.7, 1.4, n)
    measured[:, 3] = rng.normal(0, 0.01, n)
    measured[:, 9] = rng.normal(0, 0.02, n)
    extensions = ModelExtensions(elevator_offset=math.radians(1.3), elevator_backlash=math.radians(0.8), elevator_lag=0.7,
                                 buoyancy_offset=-0.4, cg_x_offset=0.002, pitch_damping_scale=1.6,
                                 lift_slope_scale=0.7)
    x0 = measured[0].copy()
    x0[10] = 0.1
    return controls, measured, extensions, x0


def run(seed: int) -> np.ndarray:
    controls, measured, extensions, x0 = random_case(seed)
    return simulate(load_vehicle_config(default_vehicle_path()), controls, x0, extensions=extensions,
                    measured=measured, forced_states=DEFAULT_FORCED_STATES)


if __name__ == "__main__":
    np.save(sys.argv[2], run(int(sys.argv[1])))
