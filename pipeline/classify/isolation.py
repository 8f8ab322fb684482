"""Fault isolation: the most likely kind of a detected episode from its residual signature (issue 12, item 4).

An episode detected at a classifier's operating point (`pipeline.classify.events`) is described by the
samples of the alarm event that detected it — what an operator has without the catalogue: from the alarm's
start to its end, at least ``isolation_min_window_s``. Its signature (`SIGNATURE_FEATURES`) reads the cause
off the residuals, as the diagnosis notes' table of causes does [D]:

| feature                          | what it separates                                                   |
|----------------------------------|---------------------------------------------------------------------|
| ``log_duration_s``               | a collision (seconds) from loss, jam, stuck battery (minutes)       |
| ``pitch_error_deg``, its abs     | a moment offset (battery, jam: one sign) from oscillating errors    |
| ``depth_rate_error_m_s``         | pitch vs depth rate: a seafloor or a buoyancy change moves depth    |
| ``elevator_servo_deg``           | a jammed elevator: the logged angle leaves its command              |
| ``battery_servo_mm``             | a stuck battery: the logged position leaves its command             |
| ``elevator_correlation``         | lost elevator lift: the error follows the elevator                  |
| ``elevator_spread_deg``          | a jam holds the logged elevator still                               |

A multinomial logistic regression (scikit-learn, standardised features) names the kind; it is evaluated
leave-one-mission-out over the detected episodes: a mission's episodes are named by a model trained on
the other missions' only. The result is a confusion matrix (rows the catalogued kind, columns the named).
"""
from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from pipeline.classify.events import alarm_events
from pipeline.classify.indicators import SIGNATURE_COLUMNS
from pipeline.classify.settings import ClassifyError
SIGNATURE_FEATURES = ("log_duration_s", "pitch_error_deg", "abs_pitch_error_deg", "depth_rate_error_m_s",
                      "elevator_servo_deg", "battery_servo_mm", "elevator_correlation", "elevator_spread_deg")


def episode_signature(rows: pd.DataFrame, dt: float) -> dict[str, float]:
    """The signature (`SIGNATURE_FEATURES`) of the samples ``rows`` of one alarm event, ``dt`` [s] apart.

    Means of the signed and absolute 3 s prediction errors [deg, m/s], mean absolute servo residuals [deg,
    mm], the correlation of the pitch prediction error with the elevator (0 when either is constant), the
    elevator's standard deviation [deg] and the log of the event's duration [log s].
    """
    pitch = rows["pitch_prediction_error_deg"].to_numpy(float)
    elevator = rows["elevator_deg"].to_numpy(float)
    spread = float(np.std(elevator))
    correlation = float(np.corrcoef(pitch, elevator)[0, 1]) if spread > 0 and np.std(pitch) > 0 else 0.0
    return {"log_duration_s": float(np.log(max(dt, float(np.ptp(rows["time"].to_numpy(float))) + dt))),
            "pitch_error_deg": float(np.mean(pitch)), "abs_pitch_error_deg": float(np.mean(np.abs(pitch))),
            "depth_rate_error_m_s": float(np.mean(rows["depth_rate_prediction_error_m_s"])),
            "elevator_servo_deg": float(np.mean(np.abs(rows["elevator_servo_residual_deg"]))),
            "battery_servo_mm": float(np.mean(np.abs(rows["mass_position_servo_residual_mm"]))),
            "elevator_correlation": correlation, "elevator_spread_deg": spread}


def detected_signatures(training: pd.DataFrame, scores: np.ndarray, thresholds: np.ndarray, *, lead_s: float,
                        grace_s: float, merge_s: float, min_window_s: float) -> pd.DataFrame:
    """One row per detected episode: mission, catalogued kind and the signature of the detecting alarm.

    The alarm event is the first that starts inside the episode's detection window (as
    `pipeline.classify.events.event_summary` counts it); its samples from its start to its end, or to
    ``min_window_s`` [s] after its start if longer, are the signature's.
    """
    missing = [c for c in SIGNATURE_COLUMNS if c not in training]
    if missing:
        raise ClassifyError("fault isolation", f"the training set has no column {missing[0]!r}")
    alarm_all = np.asarray(scores, float) >= np.asarray(thresholds, float)
    out = []
    for mission, rows in training.groupby("mission", sort=True):
        rows = rows.sort_values("time", kind="stable")
        time = rows["time"].to_numpy(float)
        dt = float(np.median(np.diff(time))) if time.size > 1 else 0.0
        starts, ends = alarm_events(time[alarm_all[training.index.get_indexer(rows.index)]], merge_s)
        episode = rows["episode"].to_numpy()
        for number in np.unique(episode[episode >= 0]):
            members = episode == number
            onset, end = float(time[members].min()), float(time[members].max())
            inside = np.flatnonzero((starts >= onset - lead_s) & (starts <= end + grace_s))
            if inside.size == 0:
                continue
            a = starts[inside[0]]
            b = max(ends[inside[0]], a + min_window_s)
            window = rows[(time >= a) & (time <= b)]
            out.append({"mission": str(mission), "episode": int(number),
                        "kind": str(rows["fault_kind"].to_numpy()[members][0]), **episode_signature(window, dt)})
    return pd.DataFrame(out, columns=["mission", "episode", "kind", *SIGNATURE_FEATURES])


def isolation_model(signatures: pd.DataFrame, c: float) -> Any:
    """A multinomial logistic regression (L2, inverse strength ``c``) of the kind on standardised signatures."""
    model = make_pipeline(StandardScaler(), LogisticRegression(C=c, max_iter=2000))
    return model.fit(signatures[list(SIGNATURE_FEATURES)].to_numpy(float), signatures["kind"].to_numpy(str))


def isolation_confusion(signatures: pd.DataFrame, c: float) -> dict[str, Any]:
    """Leave-one-mission-out isolation of detected episodes, as a confusion matrix.

    Returns
    -------
    dict
        ``kinds`` (row and column order), ``confusion`` (rows: catalogued kind, columns: named kind, counts),
        ``episodes`` (named), ``correct``, ``accuracy`` (None without episodes), ``unnamed`` (episodes of a
        mission whose training fold holds fewer than two kinds), ``scheme``.
    """
    kinds = sorted(signatures["kind"].unique()) if len(signatures) else []
    confusion = np.zeros((len(kinds), len(kinds)), dtype=np.int64)
    unnamed = 0
    for mission in signatures["mission"].unique():
        held = signatures["mission"] == mission
        train = signatures[~held]
        if train["kind"].nunique() < 2:
            unnamed += int(held.sum())
            continue
        named = isolation_model(train, c).predict(signatures.loc[held, list(SIGNATURE_FEATURES)].to_numpy(float))
        for truth, guess in zip(signatures.loc[held, "kind"], named):
            confusion[kinds.index(truth), kinds.index(guess)] += 1
    total = int(confusion.sum())
    return {"scheme": "leave-one-mission-out over detected episodes", "kinds": kinds,
            "confusion": confusion.tolist(), "episodes": total, "correct": int(np.trace(confusion)),
            "accuracy": float(np.trace(confusion) / total) if total else None, "unnamed": unnamed}
