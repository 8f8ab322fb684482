"""Simulated trajectories as tables: build, summarise and write them (CSV or Parquet)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.atomic import atomic_path
from pipeline.errors import SimulationError
from pipeline.simulate import ControlSeries
from pipeline.vehicle.model import STATE_NAMES


def trajectory_frame(time: np.ndarray, states: np.ndarray, controls: ControlSeries) -> pd.DataFrame:
    """One row per sample: ``time`` [s], the 12 states (SI, Eq. 2.9 order) and the inputs."""
    frame = pd.DataFrame(states, columns=list(STATE_NAMES))
    frame.insert(0, "time", time)
    frame["depth_rate"] = np.gradient(frame["z"].to_numpy(), controls.dt)
    for name in ("elevator", "rudder", "thrust", "torque", "mass_position", "buoyancy_volume"):
        frame[name] = getattr(controls, name)
    return frame


def summarise_trajectory(frame: pd.DataFrame) -> str:
    """A few lines a person reads: duration, final pitch and depth, pitch and depth-rate ranges."""
    theta = np.degrees(frame["theta"].to_numpy())
    return "\n".join([
        f"samples          {len(frame)} over {frame['time'].iloc[-1] - frame['time'].iloc[0]:.1f} s",
        f"final pitch      {theta[-1]:+.3f} deg   (range {theta.min():+.2f} .. {theta.max():+.2f} deg)",
        f"final depth      {frame['z'].iloc[-1]:+.3f} m   "
        f"(depth rate {frame['depth_rate'].min():+.3f} .. {frame['depth_rate'].max():+.3f} m/s)",
        f"final speed      u = {frame['u'].iloc[-1]:.3f} m/s, w = {frame['w'].iloc[-1]:+.4f} m/s",
    ])


def write_trajectory(frame: pd.DataFrame, path: str | Path) -> None:
    """Write ``frame`` atomically as CSV or Parquet, chosen by the file suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise SimulationError(path, "output must end in .csv or .parquet")
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False)
