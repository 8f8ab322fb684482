"""A mission as the simulator sees it: the adapter from state and control tables to simulator inputs and
measured states, used by calibration, diagnosis and the residuals alike.

The fault catalogue's columns (``fault``, ``fault_kind``) are never read here: a log to score has no
catalogue, so the calibration it gets must not depend on one (faulty flight is left out by its own residual,
`pipeline.calibrate.trim_windows`); the labels only score.

SNAME body axes (x forward, z down), SI units; the 12-state order of Eq. 2.9 (`STATE_NAMES`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np
from scipy.ndimage import uniform_filter1d

from pipeline.archive.grid import MissionTables
from pipeline.calibration_settings import CalibrationSettings
from pipeline.errors import CalibrationError
from pipeline.jit import kernel
from pipeline.seawater import in_situ_density
from pipeline.simulate import ControlSeries
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.model import STATE_INDEX, STATE_NAMES, axial_drag_thrust

U, V, W, P, Q, R, Z, PHI, THETA, PSI = (STATE_INDEX[k] for k in ("u", "v", "w", "p", "q", "r", "z", "phi",
                                                                  "theta", "psi"))


def runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) sample indices of every maximal run of True in ``mask`` (end exclusive)."""
    edges = np.diff(np.concatenate(([0], np.asarray(mask, dtype=np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


@kernel
def depth_rate_of(state: np.ndarray) -> float:
    """ż [m/s, positive down] of one 12-state vector: −u sin θ + v cos θ sin φ + w cos θ cos φ."""
    cos_theta = math.cos(state[THETA])
    return (-state[U] * math.sin(state[THETA]) + state[V] * cos_theta * math.sin(state[PHI])
            + state[W] * cos_theta * math.cos(state[PHI]))


@kernel
def _depth_rate_rows(states: np.ndarray) -> np.ndarray:
    out = np.empty(states.shape[0])
    for i in range(states.shape[0]):
        out[i] = depth_rate_of(states[i])
    return out


def kinematic_depth_rate(states: np.ndarray) -> np.ndarray:
    """ż [m/s, positive down] of states (…, 12) (`depth_rate_of` of each)."""
    states = np.asarray(states, dtype=np.float64)
    return _depth_rate_rows(np.ascontiguousarray(states.reshape(-1, states.shape[-1]))).reshape(states.shape[:-1])


def heave_of(depth_rate: np.ndarray, u: np.ndarray, theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """The heave velocity w [m/s] that, with sway v = 0, gives the depth rate ż [m/s, positive down] at surge u,
    pitch θ and roll φ: the inverse of `depth_rate_of`, ż = −u sin θ + w cos θ cos φ."""
    return (depth_rate + u * np.sin(theta)) / (np.cos(theta) * np.cos(phi))


def smooth_ignoring_gaps(values: np.ndarray, samples: int) -> np.ndarray:
    """Centred moving average over ``samples`` of the finite values only (normalised convolution): next to
    a gap the mean is of the samples that exist, not pulled towards a fill value. NaN where none exist."""
    finite = np.isfinite(values)
    total = uniform_filter1d(np.where(finite, values, 0.0), samples, mode="nearest")
    weight = uniform_filter1d(finite.astype(float), samples, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(weight > 0, total / weight, np.nan)


def _noise_sd(values: np.ndarray, floor: float) -> float:
    """Measurement noise s.d. from second differences (a smooth signal's are ~0): sd(Δ²x)/√6."""
    second = np.diff(values[np.isfinite(values)], 2)
    if second.size < 10:
        return floor
    mad = np.median(np.abs(second - np.median(second))) / 0.6745
    return max(float(mad / math.sqrt(6.0)), floor)


@dataclass(frozen=True)
class MissionData:
    """One mission as the calibration sees it, on the tables' uniform grid.

    Attributes
    ----------
    measured : ndarray, shape (N, 12)
        Measured states (Eq. 2.9 order, SI); v, x, y are 0, w is the kinematic estimate, unlogged angles
        and rates are 0 (level roll, no heading).
    depth_rate : ndarray, shape (N,)
        Observed depth rate [m/s].
    usable : ndarray of bool
        Samples calibration may use: no gap, below the surface, flying speed, pitch within the limit, and not
        ``excluded`` by the caller.
    noise_pitch, noise_depth_rate : float
        Measurement noise estimates [rad], [m/s] used as residual weights.
    noise_speed : float
        The logged speed's noise [m/s] (second differences, before smoothing); 0 where the speed is a command
        or the propeller rate times the advance ratio. It limits how closely even a correct model can follow
        pitch (`pipeline.diagnose.adequacy.floor_with_speed`).
    pitch_sensor_bias : float
        The vehicle's ``pitch_sensor_bias`` [rad] that ``measured``'s pitch has been corrected by (logged
        pitch − bias): a model with another bias compares through the difference (`pipeline.calibrate.WindowProblem`).
    """

    mission: str
    time: np.ndarray
    controls: ControlSeries
    measured: np.ndarray
    depth_rate: np.ndarray
    usable: np.ndarray
    noise_pitch: float
    noise_depth_rate: float
    exclusions: Mapping[str, int]
    noise_speed: float = 0.0
    pitch_sensor_bias: float = 0.0


def mission_data(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings, *,
                 excluded: np.ndarray | None = None) -> MissionData:
    """Turn a mission's state and control tables into simulator inputs and measured states.

    ``excluded`` (bool, one per sample) rules samples out beside the gaps, the surface and slow or steep flight;
    only the evaluation's comparison with a labelled calibration passes one (the catalogued faults).

    The logged speed is smoothed over ``speed_smoothing_s`` before it is forced (speed through water is
    the noisiest LRAUV sensor; the reference used the speed command instead); w and q, which only start the
    windows, over ``initial_state_smoothing_s``. Thrust is the hull drag at
    that speed, the reference's propulsion model; the propeller torque
    acts while the propeller turns; the buoyancy engine enters relative to its median setting (a constant
    departure from neutral is the ``buoyancy_offset`` extension), at the vehicle's ``buoyancy_engine_x``, and
    so does the water's density, at the centre of buoyancy, where the log has a CTD (`density_volume`). The
    logged pitch is corrected by the vehicle's ``pitch_sensor_bias``.
    """
    state, control = tables.state, tables.control
    mission = str(tables.metadata.get("mission_id", "mission"))
    n = len(state)
    if n < 3 or len(control) != n:
        raise CalibrationError(mission, "state and control tables must share one grid of ≥ 3 samples")
    time = state["time"].to_numpy(float)
    dt = float(np.median(np.diff(time)))
    column = lambda frame, name: (frame[name].to_numpy(float) if name in frame else np.full(n, np.nan))  # noqa: E731
    fill = lambda values: np.where(np.isfinite(values), values, 0.0)  # noqa: E731
    measured = np.zeros((n, len(STATE_NAMES)))
    for name in ("u", "p", "q", "r", "z", "phi", "theta", "psi"):
        measured[:, STATE_INDEX[name]] = fill(column(state, name))
    measured[:, U] = fill(smooth_forced_speed(column(state, "u"), settings, dt))
    vc = vehicle.coefficients
    measured[:, THETA] -= vc.pitch_sensor_bias
    depth_rate = column(state, "depth_rate")
    heave = heave_of(depth_rate, measured[:, U], measured[:, THETA], measured[:, PHI])
    settle = max(1, int(round(settings.inputs.initial_state_smoothing_s / dt)))
    measured[:, W] = fill(smooth_ignoring_gaps(heave, settle))
    measured[:, Q] = fill(smooth_ignoring_gaps(column(state, "q"), settle))

    propeller = fill(column(control, "propeller_rate"))
    engine = column(control, "buoyancy_volume")
    engine = fill(engine - np.nanmedian(engine)) if np.isfinite(engine).any() else np.zeros(n)
    buoyancy = engine + density_volume(vehicle, column(state, "temperature"), column(state, "salinity"),
                                       measured[:, Z])
    controls = ControlSeries(dt, fill(column(control, "elevator")), fill(column(control, "rudder")),
                             _thrust(vehicle, measured[:, U]),
                             np.where(np.abs(propeller) > 0, vc.propeller_torque, 0.0),
                             fill(column(control, "mass_position")), buoyancy, engine)

    win = settings.windows
    valid = state["valid"].to_numpy(bool) & control["valid"].to_numpy(bool) & np.isfinite(depth_rate)
    ruled_out = np.zeros(n, bool) if excluded is None else np.asarray(excluded, dtype=bool)
    shallow = measured[:, Z] < win.min_depth_m
    slow = measured[:, U] < win.min_speed_m_s
    steep = np.abs(np.degrees(measured[:, THETA])) > win.max_abs_pitch_deg
    usable = valid & ~ruled_out & ~shallow & ~slow & ~steep
    exclusions = {"gap or invalid": int((~valid).sum()), "at the surface": int(shallow.sum()),
                  "too slow": int(slow.sum()), "pitch beyond limit": int(steep.sum()),
                  **({"excluded by the caller": int(ruled_out.sum())} if excluded is not None else {})}
    floor = settings.noise_floor
    theta_obs = np.where(valid, column(state, "theta"), np.nan)
    return MissionData(mission, time, controls, measured, depth_rate, usable,
                       _noise_sd(theta_obs, math.radians(floor.pitch_deg)),
                       _noise_sd(np.where(valid, depth_rate, np.nan), floor.depth_rate_m_s), exclusions,
                       _noise_sd(np.where(valid, column(state, "u"), np.nan), 0.0), vc.pitch_sensor_bias)


def density_volume(vehicle: VehicleConfig, temperature_c: np.ndarray, practical_salinity: np.ndarray,
                   depth_m: np.ndarray) -> np.ndarray:
    """The buoyancy of the water's density as a volume [m³], relative to the vehicle's ``ballast_density``:
    V (ρ − ρ_ballast) / ρ_file, so that ρ_file g (V + this) = g V (ρ_file + ρ − ρ_ballast) in Eq. 2.3's buoyancy.

    ρ is the in-situ density from the CTD (`pipeline.seawater.in_situ_density`); zero where the log has no CTD
    or a sample is missing. A pycnocline of 1.5 kg/m³ moves a Tethys's buoyancy by 0.2 kg, as much as the
    catalogue's buoyancy offsets. The reference is the vehicle's, not the log's: relative to each log's median
    density, logs of one vehicle flown over different depths of the same water differed in buoyancy by
    V × (their medians' difference), and a vehicle file identified on one of them named a buoyancy offset of
    0.02-0.10 kg on effect-free others (`python -m pipeline.bench seeds --references 1`)."""
    vc = vehicle.coefficients
    if not (np.isfinite(temperature_c) & np.isfinite(practical_salinity)).any():
        return np.zeros(np.shape(depth_m))
    density = in_situ_density(temperature_c, practical_salinity, depth_m, vc.rho, vc.g)
    change = vc.volume * (density - vc.ballast_density) / vc.rho
    return np.where(np.isfinite(change), change, 0.0)


def smooth_forced_speed(speed: np.ndarray, settings: CalibrationSettings, dt: float) -> np.ndarray:
    """The logged ``speed`` [m/s] on a grid of step ``dt`` [s] as it is forced: a centred moving average over
    ``inputs.speed_smoothing_s`` of its finite samples (`smooth_ignoring_gaps`)."""
    return smooth_ignoring_gaps(speed, max(1, int(round(settings.inputs.speed_smoothing_s / dt))))


def _thrust(vehicle: VehicleConfig, speed: np.ndarray) -> np.ndarray:
    """Thrust [N]: the hull's axial drag at the forced ``speed`` (the reference's propulsion model)."""
    return np.asarray(axial_drag_thrust(vehicle.coefficients, speed), float)


def with_speed_offset(data: MissionData, vehicle: VehicleConfig, offset: np.ndarray) -> MissionData:
    """``data`` with ``offset`` [m/s] added to the forced speed, and the thrust, the drag at that speed, with it."""
    measured = data.measured.copy()
    measured[:, U] += offset
    return replace(data, measured=measured, controls=replace(data.controls, thrust=_thrust(vehicle, measured[:, U])))
