"""Show what the simulation gets wrong: residuals against the regressors that tell causes apart.

Each cause leaves its own fingerprint in the pitch residual (derived from the equations of motion): an
elevator offset grows with speed², an x_G offset does not depend on speed, a lag peaks the
residual–elevator cross-correlation off zero lag, backlash splits the residual by the direction the
elevator moves, a damping error shows with q|q|.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.calibrate import WindowProblem
from pipeline.mission_data import Q, THETA, U


@dataclass(frozen=True)
class WindowResiduals:
    """Observed − simulated pitch [rad] and depth rate [m/s] on the scored samples of each window, with the
    regressors at the same samples; arrays of shape (windows, samples)."""

    pitch: np.ndarray
    depth_rate: np.ndarray
    regressors: dict[str, np.ndarray]
    elevator: np.ndarray
    dt: float

    @property
    def pitch_rmse_deg(self) -> float:
        return math.degrees(float(np.sqrt(np.mean(self.pitch ** 2))))

    @property
    def pitch_bias_deg(self) -> float:
        return math.degrees(float(np.mean(self.pitch)))

    @property
    def pitch_max_abs_deg(self) -> float:
        return math.degrees(float(np.max(np.abs(self.pitch))))

    @property
    def depth_rate_rmse(self) -> float:
        return float(np.sqrt(np.mean(self.depth_rate ** 2)))


def window_residuals(problem: WindowProblem, values: np.ndarray) -> WindowResiduals:
    """Residuals of ``problem``'s windows with the parameters at ``values``, and the regressors.

    The residuals are those the fit and the cross-validation score (`WindowProblem.residual`: each window's
    initial w and q at their best values), in physical units and with the sign observed − simulated; one
    definition for the fit, the cross-validation and the held-out gain.
    """
    data = problem.data
    projected = problem.residual(np.asarray(values, dtype=float)).reshape(problem.windows, 2, problem.scored.size)
    index = problem.starts[:, None] + problem.scored[None, :]
    elevator = data.controls.elevator[index]
    elevator_rate = np.gradient(data.controls.elevator, data.controls.dt)[index]
    speed = data.measured[index, U]
    q = data.measured[index, Q]
    regressors = {
        "speed [m/s]": speed,
        "speed^2 [m2/s2]": speed ** 2,
        "elevator, rising [deg]": np.where(elevator_rate > 0, np.degrees(elevator), np.nan),
        "elevator, falling [deg]": np.where(elevator_rate < 0, np.degrees(elevator), np.nan),
        "elevator rate [deg/s]": np.degrees(elevator_rate),
        "q|q| [rad2/s2]": q * np.abs(q),
        "cos(theta) [-]": np.cos(data.measured[index, THETA]),
        "battery position [m]": data.controls.mass_position[index],
        "depth rate [m/s]": data.depth_rate[index],
    }
    return WindowResiduals(-projected[:, 0] * data.noise_pitch, -projected[:, 1] * data.noise_depth_rate,
                           regressors, elevator, data.controls.dt)


def binned_means(x: np.ndarray, y: np.ndarray, bins: int = 10) -> tuple[np.ndarray, np.ndarray, float]:
    """Mean of ``y`` in quantile bins of ``x`` (bin centres, means) and the correlation of x and y."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 2 * bins or np.ptp(x) == 0:
        return np.zeros(0), np.zeros(0), 0.0
    edges = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
    which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, edges.size - 2)
    centres = np.array([x[which == b].mean() for b in range(edges.size - 1)])
    means = np.array([y[which == b].mean() for b in range(edges.size - 1)])
    return centres, means, float(np.corrcoef(x, y)[0, 1])


def cross_correlation(residual: np.ndarray, signal: np.ndarray, max_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Normalised cross-correlation of residual(t) with signal(t − lag), averaged over windows.

    Lags in samples from −max_lag to max_lag; a peak at a positive lag means the residual follows the
    signal late, the mark of a missing delay.
    """
    lags = np.arange(-max_lag, max_lag + 1)
    values = np.zeros(lags.size)
    for r, s in zip(residual, signal):
        r = (r - r.mean()) / (r.std() or 1.0)
        s = (s - s.mean()) / (s.std() or 1.0)
        for i, lag in enumerate(lags):
            if lag >= 0:
                values[i] += np.mean(r[lag:] * s[: s.size - lag])
            else:
                values[i] += np.mean(r[: r.size + lag] * s[-lag:])
    return lags, values / max(len(residual), 1)


def independence(res: WindowResiduals, max_lag_s: float = 10.0) -> dict[str, float]:
    """Residual whiteness and independence from the input: the mean lag-one autocorrelation of the
    pitch residual within windows, and the largest |cross-correlation| with the elevator within
    ±``max_lag_s`` (with its lag [s])."""
    lag1 = np.mean([np.corrcoef(r[:-1], r[1:])[0, 1] for r in res.pitch if r.std() > 0]) if len(res.pitch) else 0.0
    lags, xc = cross_correlation(res.pitch, res.elevator, int(round(max_lag_s / res.dt)))
    peak = int(np.argmax(np.abs(xc)))
    return {"lag1_autocorrelation": float(lag1), "max_abs_elevator_xcorr": float(abs(xc[peak])),
            "xcorr_peak_lag_s": float(lags[peak] * res.dt)}
