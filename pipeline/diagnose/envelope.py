"""The flight envelope of windows: where a structure was identified, and which windows of a later log fly
beyond it.

A structure identified from logs determines what those logs' windows excite, and no more: a fin stall angle
that no window reached stays at its prior, a lift slope fitted at small angles of attack is extrapolated at
large ones. The diagnosis counts a log's held-out windows beyond the envelope of the model they were scored
on and gives their held-out error apart from the others'. On second-plant missions diagnosed from a vehicle file
identified on one effect-free 2 h reference (``bench seeds --references 1``, seeds 2027, 2031 and 2035), 47 of 60
had windows beyond it, and those were worse than the windows inside on only 13: mostly the identified model
carries to that plant's other speeds. Of the six missions beyond 1.5x their floor, five had windows
beyond, worse there on four; a mission 0.47 kg heavy held out 8 of 24 windows at 0.37-0.67 m/s (the
reference: 0.67-1.38 m/s, fin angle of attack up to 6.8 deg), 0.50 deg RMS there against 0.36 deg inside.

Each window is summarised by its mean measured speed u [m/s] and the 95th percentile of |α| [rad], the
angle of attack of the horizontal fins as the model's fin sees it (`pipeline.vehicle.model.fin_force` on the
centreline): α = δ_e + (w − q·x_fin)/u, from the logged elevator and the measured states (SNAME body axes,
w positive down, fins aft at x_fin < 0).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pipeline.mission_data import Q, U, W, MissionData
from pipeline.vehicle.config import FlightEnvelope, VehicleConfig

ANGLE_PERCENTILE = 95.0
"""The percentile of a window's |fin angle of attack| that stands for the window: high, but not its largest
sample, which the noise of q (differentiated from the pitch) sets."""


def window_flight(data: MissionData, vehicle: VehicleConfig, starts: np.ndarray,
                  length: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean speed [m/s] and 95th percentile of |fin angle of attack| [rad] of each window."""
    index = np.asarray(starts, dtype=np.int64)[:, None] + np.arange(int(length))[None, :]
    measured = data.measured[index]
    speed = np.maximum(measured[..., U], vehicle.coefficients.fin_speed_cutoff)
    alpha = data.controls.elevator[index] + (measured[..., W] - measured[..., Q] * vehicle.coefficients.fin_x) / speed
    return measured[..., U].mean(axis=1), np.percentile(np.abs(alpha), ANGLE_PERCENTILE, axis=1)


def envelope_of(windows: Sequence[tuple[MissionData, np.ndarray, int]], vehicle: VehicleConfig,
                source: str) -> FlightEnvelope:
    """The envelope of the windows (data, starts, length) of some logs, flown with ``vehicle``'s fins."""
    speeds, angles = zip(*(window_flight(data, vehicle, starts, length) for data, starts, length in windows))
    speed, angle = np.concatenate(speeds), np.concatenate(angles)
    return FlightEnvelope(float(speed.min()), float(speed.max()), float(angle.max()), source)


@dataclass(frozen=True)
class EnvelopeCheck:
    """The held-out windows of a log against the envelope of the model they were scored on."""

    envelope: FlightEnvelope
    outside: np.ndarray  # per held-out window, True where it flew beyond the envelope
    speed_m_s: np.ndarray
    fin_angle_of_attack: np.ndarray  # [rad]
    pitch_rmse_deg: np.ndarray  # per held-out window

    def _rmse(self, mask: np.ndarray) -> float | None:
        return float(np.sqrt(np.mean(self.pitch_rmse_deg[mask] ** 2))) if mask.any() else None

    def as_json(self) -> dict:
        e = self.envelope
        outside = self.outside
        return {"identified_over": {"speed_m_s": [e.speed_low, e.speed_high],
                                    "fin_angle_of_attack_deg": float(np.degrees(e.fin_angle_of_attack)),
                                    "source": e.source},
                "heldout_windows": int(outside.size), "heldout_windows_outside": int(outside.sum()),
                "pitch_rmse_deg_inside": self._rmse(~outside), "pitch_rmse_deg_outside": self._rmse(outside),
                "outside_speed_m_s": ([float(self.speed_m_s[outside].min()), float(self.speed_m_s[outside].max())]
                                      if outside.any() else None),
                "outside_max_fin_angle_of_attack_deg": (float(np.degrees(self.fin_angle_of_attack[outside].max()))
                                                        if outside.any() else None)}

    def sentence(self) -> str:
        """One sentence for the report; empty when every held-out window is inside."""
        d = self.as_json()
        if not d["heldout_windows_outside"]:
            return ""
        e = self.envelope
        return (f"{d['heldout_windows_outside']} of {d['heldout_windows']} held-out windows flew beyond the envelope "
                f"the model's structure was identified over (mean speed {e.speed_low:.2f}-{e.speed_high:.2f} m/s, "
                f"fin angle of attack up to {np.degrees(e.fin_angle_of_attack):.1f} deg): held-out pitch RMSE "
                f"{d['pitch_rmse_deg_outside']:.3g} deg there"
                + (f" against {d['pitch_rmse_deg_inside']:.3g} deg inside" if d["pitch_rmse_deg_inside"] is not None
                   else "")
                + "; the coefficients are extrapolated there: a log flown there, identified with the others, would "
                  "determine them.")


def check_envelope(envelope: FlightEnvelope, data: MissionData, vehicle: VehicleConfig, starts: np.ndarray,
                   length: int, pitch_rmse_deg: np.ndarray, speed_margin: float, angle_margin: float) -> EnvelopeCheck:
    """Which held-out windows (``starts``) fly beyond ``envelope`` by more than the margins [m/s, rad]."""
    speed, angle = window_flight(data, vehicle, starts, length)
    outside = ((speed < envelope.speed_low - speed_margin) | (speed > envelope.speed_high + speed_margin)
               | (angle > envelope.fin_angle_of_attack + angle_margin))
    return EnvelopeCheck(envelope, outside, speed, angle, np.asarray(pitch_rmse_deg, dtype=float))


__all__ = ["ANGLE_PERCENTILE", "EnvelopeCheck", "check_envelope", "envelope_of", "window_flight"]
