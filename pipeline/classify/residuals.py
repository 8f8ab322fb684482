"""Simulated pitch over a whole mission and the residuals that indicate faults (§3.2, Eq. 2.14, Figure 6).

The mission's calibrated model is simulated with u, p and φ forced from the log (§3.2), re-initialised
from the measured state at the start of each window ("multiple shooting"). A window that restarts inside
a fault starts from the faulty state and hides the fault until the model drifts away again, so the
windows here are not the calibration's: in every run of usable samples a window of ``window_s`` starts
every ``restart_every_s``, and each sample takes its residual from the *oldest* window that covers it.
After the first ``restart_every_s`` of a run, every residual comes from a simulation that has run at
least ``restart_every_s`` without being corrected, so a fault shorter than that is always seen from a
window that started before it (the reference simulated whole dives). In practice the pitch dynamics
are so strongly restored (hydrostatic stiffness and damping) that the simulated pitch forgets its initial
state within seconds, and the window placement changes little.

With ``actuator_inputs: command`` the elevator and battery enter the simulation as their *commands*
passed through a rate-limited servo (`servo_response`), not as their logged positions: the model then says
what the vehicle should have done, so a jammed elevator or battery (whose logged position is the jammed
one, consistent with the flight) shows as a residual; the reference's simulator likewise "responds
directly to the control loop actuator commands" (§4).

Inside a severe fault the open-loop simulation can run away (an 85 % loss of elevator lift sent the
simulated pitch past a thousand degrees). A sample whose simulated state is beyond what the vehicle can do
(`diverged_samples`, limits in ``configs/classifiers.yaml``) re-initialises its simulation from the measured
state there (`bounded_simulation`): the residual stays a physical angle, and the samples served by such a
restart carry ``diverged`` and the time since their simulation started (``since_reinit_s``) as indicators.
Beside it, `prediction_errors` is a residual that cannot run away at all: the error of a
``prediction_horizon_s``-ahead prediction from the measured state (a bounded horizon, so a fault shows as a
recurring error instead of a drift).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from pipeline.archive.grid import COLUMN_MEANINGS, MissionTables
from pipeline.calibrate import initial_state_steps
from pipeline.calibration_settings import CalibrationSettings
from pipeline.mission_data import MissionData, kinematic_depth_rate, mission_data, runs_of
from pipeline.classify.settings import ClassifierSettings, load_classifier_settings
from pipeline.simulate import DEFAULT_FORCED_STATES, run_segments
from pipeline.vehicle.actuators import servo_response
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import ModelExtensions
from pipeline.vehicle.model import STATE_INDEX

THETA, Z, Q, W = STATE_INDEX["theta"], STATE_INDEX["z"], STATE_INDEX["q"], STATE_INDEX["w"]
RESIDUAL_UNITS: dict[str, str] = {
    "mission": "text", "time": "s", "depth_m": "m", "depth_rate_m_s": "m/s", "pitch_deg": "deg",
    "pitch_sim_deg": "deg", "pitch_residual_deg": "deg", "depth_rate_sim_m_s": "m/s",
    "depth_rate_residual_m_s": "m/s", "elevator_deg": "deg", "elevator_saturated": "bool", "diverged": "bool",
    "since_reinit_s": "s", "pitch_prediction_error_deg": "deg", "depth_rate_prediction_error_m_s": "m/s",
    "elevator_servo_residual_deg": "deg", "mass_position_servo_residual_mm": "mm", "usable": "bool",
    "fault": "0/1", "fault_kind": "text", "episode": "index",
}
"""Columns of `mission_residuals`, in order, and their units."""
RESIDUAL_COLUMNS = tuple(RESIDUAL_UNITS)
RESIDUAL_MEANINGS: dict[str, str] = {
    "mission": "mission id, <vehicle>_<log stem>",
    "time": COLUMN_MEANINGS["time"],
    "depth_m": COLUMN_MEANINGS["z"],
    "depth_rate_m_s": f"measured {COLUMN_MEANINGS['depth_rate']}",
    "pitch_deg": f"measured {COLUMN_MEANINGS['theta']}",
    "pitch_sim_deg": "pitch of the calibrated model simulated from the actuator commands (staggered windows)",
    "pitch_residual_deg": "observed minus simulated pitch (Eq. 2.14 without the absolute value)",
    "depth_rate_sim_m_s": "depth rate of the calibrated model's simulation, positive descending",
    "depth_rate_residual_m_s": "observed minus simulated depth rate",
    "elevator_deg": COLUMN_MEANINGS["elevator"],
    "elevator_saturated": "|elevator| within the saturation margin of the vehicle's elevator limit",
    "diverged": "served by a simulation restarted from the measured state after it diverged",
    "since_reinit_s": "time since the simulation serving this sample started (its window or its restart)",
    "pitch_prediction_error_deg": "observed pitch minus its prediction from the measured state a horizon earlier",
    "depth_rate_prediction_error_m_s": "observed depth rate minus its prediction from the measured state a horizon earlier",
    "elevator_servo_residual_deg": "logged elevator minus its command passed through the servo model",
    "mass_position_servo_residual_mm": "logged battery position minus its command passed through the servo model",
    "usable": "enters the classifiers: valid state and controls, finite depth rate, below the surface",
    "fault": f"1 when {COLUMN_MEANINGS['fault']}, else 0",
    "fault_kind": COLUMN_MEANINGS["fault_kind"],
    "episode": "index of the fault episode (consecutive fault samples of one kind); -1 in normal flight",
}
"""What each column of `mission_residuals` means (shown as the column schema in the Dagster UI)."""


def staggered_windows(mask: np.ndarray, restart: int, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Windows of ``length`` samples starting every ``restart`` samples in each run of ``mask``.

    Parameters
    ----------
    mask : ndarray of bool, shape (N,)
        Samples that may be simulated; a window never spans a False sample.
    restart, length : int
        Window spacing and length [samples], ``1 <= restart <= length``.

    Returns
    -------
    starts, lengths : ndarray of int, shape (W,)
        First sample and number of samples of each window (windows are cut at the end of their run).
    source : ndarray of int, shape (N,)
        For every sample in a run, the index into the concatenated window outputs (window order) of its
        value in the oldest window covering it; −1 outside the runs.
    """
    starts, lengths = [], []
    source = np.full(np.asarray(mask).shape[0], -1, dtype=np.int64)
    offset = 0
    for a, b in runs_of(mask):
        run_starts = np.arange(a, b, restart, dtype=np.int64)
        run_lengths = np.minimum(length, b - run_starts)
        offsets = offset + np.concatenate(([0], np.cumsum(run_lengths)[:-1]))
        i = np.arange(a, b)
        # window k covers i iff a + k·restart <= i < a + k·restart + length: the oldest is the smallest k
        k = np.maximum(0, -((-(i - a - length + 1)) // restart))
        source[a:b] = offsets[k] + (i - run_starts[k])
        starts.append(run_starts)
        lengths.append(run_lengths)
        offset += int(run_lengths.sum())
    if not starts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), source
    return np.concatenate(starts), np.concatenate(lengths), source


def commanded_controls(data: MissionData, tables: MissionTables, vehicle: VehicleConfig,
                       classifier: ClassifierSettings) -> MissionData:
    """``data`` with the elevator and battery positions replaced by their commands through the vehicle's
    rate-limited servos (`pipeline.vehicle.actuators.servo_response`; the elevator clipped to its travel).

    Where ``elevator_cmd`` or ``mass_position_cmd`` is not logged (NaN) the measured position is used;
    with ``actuator_inputs: measured`` the data is returned unchanged.
    """
    if classifier.residuals.actuator_inputs == "measured":
        return data
    c, vc = data.controls, vehicle.coefficients
    changes = {}
    for name, column, rate, limit in (("elevator", "elevator_cmd", vc.elevator_rate, vc.elevator_limit),
                                      ("mass_position", "mass_position_cmd", vc.mass_position_rate, math.inf)):
        measured = getattr(c, name)
        if column not in tables.control:
            continue
        command = tables.control[column].to_numpy(float)
        logged = np.isfinite(command)
        if not logged.any():
            continue
        follows = servo_response(np.where(logged, command, measured), c.dt, rate, limit=limit, initial=measured[0])
        changes[name] = np.where(logged, follows, measured)
    return dataclasses.replace(data, controls=dataclasses.replace(c, **changes)) if changes else data


def fault_episodes(fault: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Episode number of every sample: consecutive fault samples of one kind form an episode.

    Returns an int array, −1 where ``fault`` is False, episodes numbered 0, 1, … in time order.
    """
    fault = np.asarray(fault, dtype=bool)
    kind = np.asarray(kind, dtype=object)
    change = np.ones(fault.shape[0], dtype=bool)
    change[1:] = (fault[1:] != fault[:-1]) | (kind[1:] != kind[:-1])
    starts = change & fault
    episode = np.cumsum(starts) - 1
    return np.where(fault, episode, -1).astype(np.int64)


def usable_mask(data: MissionData, tables: MissionTables, settings: CalibrationSettings) -> np.ndarray:
    """Samples that enter the classifiers: valid state and controls, finite depth rate, below the surface.

    Unlike the calibration's `MissionData.usable` this keeps catalogued faults and slow or steep flight
    (a fault makes both), and uses no label: the scoring of an unlabelled log sees the same samples.
    """
    valid = tables.state["valid"].to_numpy(bool) & tables.control["valid"].to_numpy(bool)
    return valid & np.isfinite(data.depth_rate) & (data.measured[:, Z] >= settings.windows.min_depth_m)


def _settled_initial_states(vehicle: VehicleConfig, data: MissionData, extensions: ModelExtensions,
                            starts: np.ndarray, lengths: np.ndarray, settings: CalibrationSettings,
                            classifier: ClassifierSettings) -> np.ndarray:
    """Initial states of the windows with the unmeasured heave velocity w (and q, differentiated from a
    noisy pitch) fitted to the first ``initial_state_fit_s`` of each window.

    A window started from the measured state alone opens with a transient of several degrees (w comes
    from a noisy depth rate); one Gauss–Newton step of the free initial states against the observed pitch
    and depth rate (weighted by their noise, as the calibration) settles it. Only the first seconds enter,
    so a fault later in the window is not fitted away.
    """
    steps = initial_state_steps(settings)
    free = settings.fit.free_initial_states
    fitted = max(2, int(round(classifier.residuals.initial_state_fit_s / data.controls.dt)))
    head = np.minimum(lengths, fitted)
    x0 = data.measured[starts]
    w = starts.size
    trials = np.vstack([x0] + [x0 + step for step in steps])
    out = run_segments(vehicle, data.controls, [extensions], trials, np.tile(starts, 1 + len(free)),
                       np.tile(head, 1 + len(free)), np.zeros(trials.shape[0], np.int64), measured=data.measured,
                       forced_states=DEFAULT_FORCED_STATES)
    offsets = np.concatenate(([0], np.cumsum(np.tile(head, 1 + len(free)))[:-1]))

    def residual(k: int, trial: int) -> np.ndarray:
        segment = out[offsets[trial * w + k]: offsets[trial * w + k] + head[k]]
        index = np.arange(starts[k], starts[k] + head[k])
        pitch = (segment[:, THETA] - data.measured[index, THETA]) / data.noise_pitch
        depth_rate = (kinematic_depth_rate(segment) - data.depth_rate[index]) / data.noise_depth_rate
        return np.nan_to_num(np.concatenate([pitch, depth_rate]))

    settled = x0.copy()
    for k in range(w):
        base = residual(k, 0)
        basis = np.column_stack([(residual(k, 1 + i) - base) / steps[i].sum() for i in range(len(free))])
        change, *_ = np.linalg.lstsq(basis, -base, rcond=None)
        settled[k] += change @ (steps / steps.sum(axis=1)[:, None])  # per unit of each free state
    return settled


def diverged_samples(states: np.ndarray, measured: np.ndarray, classifier: ClassifierSettings) -> np.ndarray:
    """Samples whose simulated state is beyond what the vehicle can do (``residuals.divergence_*``).

    Parameters
    ----------
    states, measured : ndarray, shape (N, 12)
        Simulated and measured states (SI, Eq. 2.9 order).
    classifier : ClassifierSettings

    Returns
    -------
    ndarray of bool, shape (N,)
        True where a simulated state is not finite, |θ| or |q| or |w| passes its limit, or the pitch
        residual |θ_measured − θ| passes ``divergence_pitch_residual_deg``.
    """
    r = classifier.residuals
    finite = np.isfinite(states).all(axis=1)
    with np.errstate(invalid="ignore"):
        beyond = ((np.abs(states[:, THETA]) > math.radians(r.divergence_pitch_deg))
                  | (np.abs(states[:, Q]) > math.radians(r.divergence_pitch_rate_deg_s))
                  | (np.abs(states[:, W]) > r.divergence_heave_m_s)
                  | (np.abs(measured[:, THETA] - states[:, THETA]) > math.radians(r.divergence_pitch_residual_deg)))
    return ~finite | beyond


def bounded_simulation(vehicle: VehicleConfig, data: MissionData, extensions: ModelExtensions, usable: np.ndarray,
                       states: np.ndarray, segment: np.ndarray,
                       classifier: ClassifierSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Re-initialise every simulated segment from the measured state where it diverges, until none does.

    Parameters
    ----------
    vehicle, data, extensions
        As `simulate_residual_windows`.
    usable : ndarray of bool, shape (N,)
    states : ndarray, shape (N, 12)
        Simulated state of every usable sample (its serving window's), changed in place.
    segment : ndarray of int, shape (N,)
        First sample of the simulation serving each usable sample (samples served by one simulation are
        consecutive).
    classifier : ClassifierSettings

    Returns
    -------
    states : ndarray, shape (N, 12)
    segment : ndarray of int, shape (N,)
        As given, with the restarts' first samples.
    diverged : ndarray of bool, shape (N,)
        Samples served by a simulation restarted after a divergence.

    Notes
    -----
    The first sample of a simulation is never taken as diverged (it is the measured state, or the window's
    settled one), so every restart moves on by at least one sample and the loop ends.
    """
    n = usable.shape[0]
    index = np.arange(n)
    diverged = np.zeros(n, dtype=bool)
    while True:
        bad = usable & (segment != index) & diverged_samples(states, data.measured, classifier)
        if not bad.any():
            return states, segment, diverged
        # the first bad sample of each serving simulation restarts it up to the end of what it serves
        served_end = np.zeros(n, dtype=np.int64)
        np.maximum.at(served_end, segment[usable], index[usable] + 1)
        candidates = np.flatnonzero(bad)
        _, first = np.unique(segment[candidates], return_index=True)
        starts = candidates[first]
        lengths = served_end[segment[starts]] - starts
        out = run_segments(vehicle, data.controls, [extensions], data.measured[starts], starts, lengths,
                           np.zeros(starts.size, np.int64), measured=data.measured,
                           forced_states=DEFAULT_FORCED_STATES)
        rows = np.concatenate([np.arange(a, a + m) for a, m in zip(starts, lengths)])
        states[rows] = out
        segment[rows] = np.repeat(starts, lengths)
        diverged[rows] = True


def simulate_residual_windows(vehicle: VehicleConfig, data: MissionData, extensions: ModelExtensions,
                              usable: np.ndarray, classifier: ClassifierSettings,
                              settings: CalibrationSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulated states of every sample from its oldest covering window, bounded by `bounded_simulation`.

    Returns
    -------
    states : ndarray, shape (N, 12)
        NaN where unusable.
    since_start_s : ndarray, shape (N,)
        Time since the serving simulation started (its window or its restart) [s]; NaN where unusable.
    diverged : ndarray of bool, shape (N,)
        See `bounded_simulation`.
    """
    dt = data.controls.dt
    restart = max(1, int(round(classifier.residuals.restart_every_s / dt)))
    length = max(restart, int(round(classifier.residuals.window_s / dt)))
    starts, lengths, source = staggered_windows(usable, restart, length)
    states = np.full(data.measured.shape, np.nan)
    since = np.full(usable.shape[0], np.nan)
    if starts.size == 0:
        return states, since, np.zeros(usable.shape[0], dtype=bool)
    x0 = _settled_initial_states(vehicle, data, extensions, starts, lengths, settings, classifier)
    out = run_segments(vehicle, data.controls, [extensions], x0, starts, lengths,
                       np.zeros(starts.size, np.int64), measured=data.measured, forced_states=DEFAULT_FORCED_STATES)
    inside = source >= 0
    states[inside] = out[source[inside]]
    offsets = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    segment = np.full(usable.shape[0], -1, dtype=np.int64)
    segment[inside] = starts[np.searchsorted(offsets, source[inside], side="right") - 1]
    states, segment, diverged = bounded_simulation(vehicle, data, extensions, inside, states, segment, classifier)
    since[inside] = (np.flatnonzero(inside) - segment[inside]) * dt
    return states, since, diverged


def prediction_errors(vehicle: VehicleConfig, data: MissionData, extensions: ModelExtensions, usable: np.ndarray,
                      classifier: ClassifierSettings) -> tuple[np.ndarray, np.ndarray]:
    """Predicted state of every usable sample from the measured state ``prediction_horizon_s`` before it.

    Each sample is predicted by its own simulation started from the measured state k samples earlier (k
    from the horizon; fewer within the first k of a run of usable samples, none at a run's first sample,
    which is its own measured state), driven by the same controls as the residual simulation. A prediction
    that diverges within its horizon (`diverged_samples`: a model unstable at that state, e.g. an identified
    structure far from the file's) is replaced by the measured state it started from, so that its error is
    the vehicle's own motion over the horizon: bounded by what the vehicle can do, whatever the model.

    Returns
    -------
    predicted : ndarray, shape (N, 12)
        NaN where not usable.
    diverged : ndarray of bool, shape (N,)
        Usable samples whose prediction diverged.
    """
    dt = data.controls.dt
    k = max(1, int(round(classifier.residuals.prediction_horizon_s / dt)))
    predicted = np.full(data.measured.shape, np.nan)
    origin = np.zeros(data.measured.shape[0], np.int64)
    for a, b in runs_of(usable):
        target = np.arange(a, b)
        starts = np.maximum(target - k, a)
        lengths = target - starts + 1
        out = run_segments(vehicle, data.controls, [extensions], data.measured[starts], starts, lengths,
                           np.zeros(starts.size, np.int64), measured=data.measured,
                           forced_states=DEFAULT_FORCED_STATES)
        predicted[target] = out[np.cumsum(lengths) - 1]
        origin[target] = starts
    diverged = usable & diverged_samples(predicted, data.measured, classifier)
    predicted[diverged] = data.measured[origin[diverged]]
    return predicted, diverged


def mission_residuals(tables: MissionTables, vehicle: VehicleConfig, extensions: ModelExtensions,
                      settings: CalibrationSettings, *, classifier: ClassifierSettings | None = None) -> pd.DataFrame:
    """One row per grid sample: observed and simulated pitch and depth rate, their residuals, labels.

    Parameters
    ----------
    tables : MissionTables
        The mission's state and control tables (uniform grid).
    vehicle : VehicleConfig
    extensions : ModelExtensions
        The mission's calibrated model (`pipeline.diagnose.Diagnosis.extensions`).
    settings : CalibrationSettings
        Inputs (speed smoothing) and the surface depth, as the calibration used them.
    classifier : ClassifierSettings, optional
        Window placement, actuator inputs and the elevator limit (default ``configs/classifiers.yaml``).

    Returns
    -------
    pandas.DataFrame
        Columns `RESIDUAL_COLUMNS`: ``pitch_residual_deg`` = observed − simulated pitch [deg] (Eq. 2.14
        without the absolute value), ``depth_rate_residual_m_s`` = observed − simulated depth rate [m/s,
        positive down], ``elevator_saturated`` where |elevator| is within ``saturation_margin_deg`` of
        the vehicle's ``elevator_limit``, ``usable`` as `usable_mask`, ``fault`` 0/1 and ``fault_kind`` from the
        catalogue, ``episode`` as `fault_episodes`; ``diverged`` and ``since_reinit_s`` [s] as
        `simulate_residual_windows`; ``pitch_prediction_error_deg`` and ``depth_rate_prediction_error_m_s``
        the observed minus `prediction_errors`' prediction; ``elevator_servo_residual_deg`` and
        ``mass_position_servo_residual_mm`` the logged actuator position minus its command through the
        servo (zero with ``actuator_inputs: measured``). Simulated and residual columns are NaN where not
        usable.
    """
    classifier = classifier or load_classifier_settings()
    data = mission_data(tables, vehicle, settings)
    usable = usable_mask(data, tables, settings)
    commanded = commanded_controls(data, tables, vehicle, classifier)
    simulated, since, diverged = simulate_residual_windows(vehicle, commanded, extensions, usable, classifier,
                                                           settings)
    predicted, prediction_diverged = prediction_errors(vehicle, commanded, extensions, usable, classifier)
    diverged = diverged | prediction_diverged
    pitch = np.degrees(np.where(tables.state["valid"].to_numpy(bool), tables.state["theta"].to_numpy(float), np.nan))
    pitch_sim = np.degrees(simulated[:, THETA] + data.pitch_sensor_bias)  # as the vehicle's sensor reads it
    depth_rate_sim = kinematic_depth_rate(simulated)
    elevator = np.degrees(tables.control["elevator"].to_numpy(float))
    limit = math.degrees(vehicle.coefficients.elevator_limit) - classifier.residuals.saturation_margin_deg
    fault = tables.state["fault"].to_numpy(bool) if "fault" in tables.state else np.zeros(len(pitch), bool)
    kind = (tables.state["fault_kind"].fillna("").astype(str).to_numpy(object) if "fault_kind" in tables.state
            else np.full(len(pitch), "", dtype=object))
    kind = np.where(fault, kind, "")
    return pd.DataFrame({
        "mission": data.mission,
        "time": data.time,
        "depth_m": tables.state["z"].to_numpy(float),
        "depth_rate_m_s": data.depth_rate,
        "pitch_deg": pitch,
        "pitch_sim_deg": pitch_sim,
        "pitch_residual_deg": pitch - pitch_sim,
        "depth_rate_sim_m_s": depth_rate_sim,
        "depth_rate_residual_m_s": data.depth_rate - depth_rate_sim,
        "elevator_deg": elevator,
        "elevator_saturated": np.abs(np.nan_to_num(elevator)) >= limit,
        "diverged": diverged,
        "since_reinit_s": since,
        "pitch_prediction_error_deg": pitch - np.degrees(predicted[:, THETA] + data.pitch_sensor_bias),
        "depth_rate_prediction_error_m_s": data.depth_rate - kinematic_depth_rate(predicted),
        "elevator_servo_residual_deg": np.degrees(data.controls.elevator - commanded.controls.elevator),
        "mass_position_servo_residual_mm": 1e3 * (data.controls.mass_position - commanded.controls.mass_position),
        "usable": usable,
        "fault": fault.astype(np.int64),
        "fault_kind": kind.astype(str),
        "episode": fault_episodes(fault, kind),
    }, columns=list(RESIDUAL_COLUMNS))


def grid_step(frame: pd.DataFrame) -> float:
    """Median sample spacing [s] of a residual frame (one mission)."""
    time = frame["time"].to_numpy(float)
    return float(np.median(np.diff(time))) if time.size > 1 else math.nan
