"""Mission tables from an open-loop simulation, for tests of calibration machinery that need no closed loop."""
import numpy as np
import pandas as pd

from pipeline.archive.grid import MissionTables
from pipeline.calibrate import select_windows
from pipeline.diagnose.selection import Selection, forward_selection
from pipeline.mission_data import kinematic_depth_rate, mission_data
from pipeline.manoeuvres import yoyo_manoeuvre
from pipeline.simulate import DEFAULT_FORCED_STATES, simulate
from pipeline.vehicle.extensions import ModelExtensions


def open_loop_tables(vehicle, extensions: ModelExtensions, hours: float, seed: int,
                     pitch_noise_deg: float = 0.05) -> MissionTables:
    """A yo-yo flown open loop by the plant with ``extensions``, logged with noise, as ingest would give it."""
    rng = np.random.default_rng(seed)
    m = yoyo_manoeuvre(vehicle.coefficients, hours * 3600.0, 0.4)
    x = simulate(vehicle, m.controls, m.measured[0], extensions=extensions, measured=m.measured,
                 forced_states=DEFAULT_FORCED_STATES)
    n = m.controls.n
    depth_rate = kinematic_depth_rate(x)
    time = 1.6e9 + m.time
    state = pd.DataFrame({"time": time, "u": x[:, 0], "p": 0.0, "q": x[:, 4], "r": x[:, 5],
                          "z": 500.0 + np.cumsum(depth_rate) * 0.4,
                          "depth_rate": depth_rate + rng.normal(0, 0.01, n), "phi": 0.0,
                          "theta": x[:, 10] + rng.normal(0, np.radians(pitch_noise_deg), n), "psi": x[:, 11],
                          "valid": True, "fault": False})
    control = pd.DataFrame({"time": time, "elevator": m.controls.elevator, "rudder": m.controls.rudder,
                            "propeller_rate": 31.4, "mass_position": m.controls.mass_position,
                            "buoyancy_volume": 5e-4, "valid": True})
    return MissionTables(state, control, {"mission_id": f"openloop_{seed}"})


def selection_on(tables: MissionTables, vehicle, settings) -> Selection:
    """Forward selection over the catalogue on every window of normal flight of ``tables``."""
    data = mission_data(tables, vehicle, settings)
    windows = select_windows(data, settings)
    return forward_selection(vehicle, data, windows.fit_starts, windows.length, settings)
