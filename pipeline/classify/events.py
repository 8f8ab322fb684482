"""Event-level figures of a classifier at one threshold: episodes detected, delays, false alarms per day.

Sample-level ROC (§2.5) weighs a 900 s fault 300 times more than a 3 s collision; an operator sees
events. Alarm samples (score at or above the threshold, which may differ from row to row: each held-out
mission has its training fold's) closer than ``merge_s`` form one alarm event (`alarm_events`). An episode
(consecutive catalogued samples of one kind, `pipeline.classify.residuals.fault_episodes`) is detected when
an alarm event *starts* from ``lead_s`` before its onset to ``grace_s`` after its end: an alarm that was
already on before the episode began does not detect it. The delay is from the onset to that alarm's start
[s]. Normal samples within ``grace_s`` after an episode (the vehicle recovering, `recovering_mask`) are
not counted as normal operation; the alarm events among the others are false alarms, reported per 24 h of
normal operation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

SECONDS_PER_DAY = 86_400.0


@dataclass(frozen=True)
class EpisodeOutcome:
    """One fault episode at the threshold: when it started and ended [s since 1970], whether and when it was
    detected (``delay_s`` from onset, NaN when missed)."""

    mission: str
    episode: int
    kind: str
    onset_s: float
    end_s: float
    detected: bool
    delay_s: float


@dataclass(frozen=True)
class EventSummary:
    """Episodes detected, delays, and false alarms per 24 h of normal operation at ``threshold``."""

    threshold: float
    episodes: tuple[EpisodeOutcome, ...]
    false_alarms: int
    normal_hours: float

    @property
    def false_alarms_per_day(self) -> float:
        return self.false_alarms / self.normal_hours * 24.0 if self.normal_hours > 0 else float("nan")

    def _summary(self, episodes: list[EpisodeOutcome]) -> dict[str, Any]:
        delays = [e.delay_s for e in episodes if e.detected]
        return {"episodes": len(episodes), "detected": sum(e.detected for e in episodes),
                "fraction_detected": (sum(e.detected for e in episodes) / len(episodes)) if episodes else None,
                "median_delay_s": float(np.median(delays)) if delays else None,
                "max_delay_s": float(np.max(delays)) if delays else None}

    def as_json(self) -> dict[str, Any]:
        kinds = sorted({e.kind for e in self.episodes})
        return {"threshold": self.threshold, **self._summary(list(self.episodes)),
                "false_alarms": self.false_alarms, "normal_hours": self.normal_hours,
                "false_alarms_per_24h": self.false_alarms_per_day,
                "per_kind": {k: self._summary([e for e in self.episodes if e.kind == k]) for k in kinds}}


def alarm_events(times: np.ndarray, merge_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Start and end [s] of the alarm events among sorted alarm sample ``times`` [s]: a new event after a gap
    longer than ``merge_s`` [s]."""
    if times.size == 0:
        return np.zeros(0), np.zeros(0)
    new = np.flatnonzero(np.diff(times) > merge_s) + 1
    return times[np.r_[0, new]], times[np.r_[new - 1, times.size - 1]]


def recovering_mask(training: pd.DataFrame, grace_s: float) -> np.ndarray:
    """Rows of ``training`` (``mission``, ``time`` [s], ``fault``, ``episode``) outside every fault episode but
    within ``grace_s`` [s] after one of their mission ends: the vehicle recovering from it (a jammed elevator
    freed, a collision's pitch transient, the depth regained), neither normal flight nor the fault."""
    recovering = np.zeros(len(training), dtype=bool)
    for _, rows in training.groupby("mission", sort=False):
        position = training.index.get_indexer(rows.index)
        time = rows["time"].to_numpy(float)
        episode = rows["episode"].to_numpy()
        after = np.zeros(time.size, dtype=bool)
        for number in np.unique(episode[episode >= 0]):
            end = float(time[episode == number].max())
            after |= (time > end) & (time <= end + grace_s)
        recovering[position] = after & ~rows["fault"].to_numpy().astype(bool)
    return recovering


def event_summary(training: pd.DataFrame, scores: np.ndarray, threshold: float | np.ndarray, *, grace_s: float,
                  merge_s: float, lead_s: float) -> EventSummary:
    """Event-level figures of ``scores`` (one per row of ``training``) at ``threshold``.

    Parameters
    ----------
    training : pandas.DataFrame
        Rows with ``mission``, ``time`` [s], ``fault``, ``fault_kind``, ``episode`` (`training_set`).
    scores : ndarray
        Fault probability of every row.
    threshold : float or ndarray
        Alarm when score >= threshold (one for all rows, or one per row).
    grace_s, merge_s, lead_s : float
        See the module docstring [s].

    Returns
    -------
    EventSummary
        ``threshold`` is the one given, or the median of the per-row ones.
    """
    alarm_all = np.asarray(scores, dtype=float) >= threshold
    recovering_all = recovering_mask(training, grace_s)
    outcomes: list[EpisodeOutcome] = []
    false_alarms, normal_s = 0, 0.0
    for mission, rows in training.groupby("mission", sort=True):
        index = rows.index.to_numpy()
        time = rows["time"].to_numpy(float)
        order = np.argsort(time, kind="stable")
        index, time = index[order], time[order]
        position = training.index.get_indexer(index)
        alarm, recovering = alarm_all[position], recovering_all[position]
        fault = rows["fault"].to_numpy()[order].astype(bool)
        episode = rows["episode"].to_numpy()[order]
        kind = rows["fault_kind"].to_numpy()[order]
        dt = float(np.median(np.diff(time))) if time.size > 1 else 0.0
        starts, _ = alarm_events(time[alarm], merge_s)
        for number in np.unique(episode[episode >= 0]):
            members = episode == number
            onset, end = float(time[members].min()), float(time[members].max())
            hits = starts[(starts >= onset - lead_s) & (starts <= end + grace_s)]
            detected = hits.size > 0
            outcomes.append(EpisodeOutcome(str(mission), int(number), str(kind[members][0]), onset, end, detected,
                                           float(hits.min() - onset) if detected else float("nan")))
        normal = ~fault & ~recovering
        false_alarms += alarm_events(time[normal & alarm], merge_s)[0].size
        normal_s += float(normal.sum()) * dt
    return EventSummary(float(np.median(threshold)), tuple(outcomes), false_alarms, normal_s / 3600.0)
