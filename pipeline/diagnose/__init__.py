"""Calibration and diagnosis of missions: show what the simulation gets wrong, name the cause, extend
the model, measure the gain.

`diagnose_missions` runs the steps on the tables of logs of one vehicle given together:

0. windows of normal flight, those whose own residual is far out left out (`pipeline.calibrate.trim_windows`):
   the fault catalogue is never read, so a log to score is calibrated as a labelled one;
1. baseline residuals against the regressors that tell the causes apart (`analysis`);
2. greedy forward selection over the catalogue of extensions, scored by leave-one-window-out
   cross-validation with a stopping rule (`selection`);
3. identifiability: causes that this mission's data cannot separate form equivalence classes;
4. the adequacy verdict on the calibrated model (`adequacy`); where it is not adequate, the model's
   structure is identified from those logs together (`structure`) and steps 2–4 run again on that model;
5. the selected extensions (and the identified structure, if any) become the mission's calibrated model
   (`Diagnosis.calibration`);
6. the gain on held-out windows, which neither the fit nor the selection saw.

A log whose vehicle file's model is adequate is diagnosed exactly as on its own (`diagnose_mission`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from pipeline.archive.grid import MissionTables
from pipeline.calibrate import WindowProblem, WindowSelection, evenly_spread, fit, select_windows, trim_windows
from pipeline.calibration import CalibratedCause, Calibration
from pipeline.calibration_settings import CalibrationSettings
from pipeline.diagnose.adequacy import (
    ADEQUATE,
    INADEQUATE,
    STRUCTURE_IDENTIFIED,
    Adequacy,
    AdequacyEvidence,
    adequacy_evidence,
    floor_with_speed,
)
from pipeline.diagnose.analysis import WindowResiduals, independence, window_residuals
from pipeline.diagnose.envelope import EnvelopeCheck, check_envelope
from pipeline.diagnose.selection import (Cause, CrossValidation, Selection, SelectionStep, estimates_at_bound,
                                        forward_selection, score_fit)
from pipeline.diagnose.structure import LogWindows, StructureIdentification, identify_structure
from pipeline.mission_data import MissionData, mission_data
from pipeline.structure_settings import StructureSettings, load_structure_settings
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import EXTENSION_NAMES, NEUTRAL, ModelExtensions


@dataclass(frozen=True)
class Diagnosis:
    """Everything the diagnosis found for one mission (see `as_json` for the output contract).

    ``base_vehicle`` is the vehicle file's model; ``vehicle`` the model the causes are on: the same, or the
    one with its structure identified (``structure``). ``heldout_before``/``heldout_after`` are ``None``
    when no window was held out (the gain cannot then be measured, and is not pretended).
    """

    mission: str
    vehicle: VehicleConfig
    fit_windows: int
    heldout_windows: int
    rejected: Mapping[str, int]
    baseline_residuals: WindowResiduals
    causes: tuple[Cause, ...]
    steps: tuple[SelectionStep, ...]
    equivalence_classes: tuple[tuple[str, ...], ...]
    separating_advice: Mapping[str, str]
    extensions: ModelExtensions
    heldout_before: WindowResiduals | None
    heldout_after: WindowResiduals | None
    adequacy: Adequacy
    base_vehicle: VehicleConfig
    at_bound: tuple[Cause, ...] = ()
    within_uncertainty: tuple[Cause, ...] = ()
    structure: StructureIdentification | None = None
    correlations: Mapping[str, float] = field(default_factory=dict)
    confounded: tuple[tuple[Cause, tuple[str, ...]], ...] = ()
    envelope: EnvelopeCheck | None = None  # held-out windows against the envelope the model was identified over
    absorbed: tuple[tuple[str, tuple[str, ...]], ...] = ()  # untested effects and their class: the structure took them

    def calibration(self, *, code_version: str) -> Calibration:
        """The mission's calibrated model: every extension's value, the named causes' intervals and, when the
        structure was identified, the identified coefficients (on the vehicle file it extends)."""
        causes = tuple(CalibratedCause(c.name, c.ci95) for c in self.causes)
        structure = {e.name: e.estimate for e in self.structure.estimates} if self.structure is not None else {}
        return Calibration.create(self.mission, self.base_vehicle, self.extensions, causes,
                                  code_version=code_version, structure=structure)

    @property
    def baseline_bias_deg(self) -> float:
        return self.baseline_residuals.pitch_bias_deg

    def as_json(self) -> dict[str, Any]:
        before, after = self.heldout_before, self.heldout_after
        heldout: dict[str, Any] = {"windows": self.heldout_windows}
        if before is not None and after is not None:
            heldout.update({"pitch_rmse_deg_before": before.pitch_rmse_deg, "pitch_rmse_deg_after": after.pitch_rmse_deg,
                            "max_abs_error_deg_before": before.pitch_max_abs_deg,
                            "max_abs_error_deg_after": after.pitch_max_abs_deg,
                            "independence_before": independence(before), "independence_after": independence(after)})
        structure = self.structure
        return {
            "mission": self.mission,
            "windows_used": self.fit_windows + self.heldout_windows,
            "adequacy": self.adequacy.as_json(),
            "baseline": {"pitch_rmse_deg": self.baseline_residuals.pitch_rmse_deg,
                         "depth_rate_rmse_m_s": self.baseline_residuals.depth_rate_rmse},
            "structure": [e.as_json() for e in structure.estimates] if structure else [],
            "structure_identifiability": ({"logs": list(structure.logs),
                                           "singular_values": list(structure.singular_values),
                                           "determined": [dict(d) for d in structure.determined],
                                           "equivalence_classes": [list(c) for c in structure.equivalence_classes],
                                           "effects_explained_by_structure": {
                                               name: {"multiple_correlation": r, "with": list(members)}
                                               for name, (r, members) in structure.explained_effects.items()},
                                           "separating_data": dict(structure.separating_advice)}
                                          if structure else None),
            "causes": [c.as_json() for c in self.causes],
            "at_bound": [c.as_json() for c in self.at_bound],
            "within_uncertainty": [c.as_json() for c in self.within_uncertainty],
            "confounded_with_structure": [{**c.as_json(), "class": list(members)} for c, members in self.confounded],
            "absorbed_by_structure": [{"name": name, "class": list(members)} for name, members in self.absorbed],
            "equivalence_classes": [list(members) for members in self.equivalence_classes],
            "parameters": self.extensions.in_units(),
            "heldout": heldout,
            "envelope": self.envelope.as_json() if self.envelope is not None else None,
        }


def _values(problem: WindowProblem, extensions: ModelExtensions) -> np.ndarray:
    return np.array([getattr(extensions, n) for n in problem.names], dtype=float)


@dataclass(frozen=True)
class _Calibrated:
    """One log calibrated on one model: the selection (``None`` for a screen), its held-out residuals and the
    adequacy evidence."""

    vehicle: VehicleConfig
    selection: Selection | None
    heldout: WindowResiduals | None
    evidence: AdequacyEvidence | None
    failed: tuple[str, ...]
    basis: str = "forward selection over the catalogue"


def _calibrate(vehicle: VehicleConfig, data: MissionData, windows: WindowSelection, settings: CalibrationSettings,
               structure: StructureSettings, identified: StructureIdentification | None = None) -> _Calibrated:
    """The catalogue on ``vehicle``; a structural coefficient of ``identified`` at its bound is evidence too."""
    selection = forward_selection(vehicle, data, windows.fit_starts, windows.length, settings)
    if not windows.heldout_starts.size:
        return _Calibrated(vehicle, selection, None, None, ("no window held out: adequacy cannot be shown",))
    problem = WindowProblem(vehicle, data, windows.heldout_starts, windows.length, EXTENSION_NAMES, settings)
    values = _values(problem, selection.final.fit.extensions())
    bounded = [c.name for c in selection.at_bound]
    bounded += [e.name for e in identified.estimates if e.at_bound] if identified is not None else []
    heldout = window_residuals(problem, values)
    evidence = _heldout_evidence(problem, values, heldout, selection.final.cv, tuple(bounded), structure)
    return _Calibrated(vehicle, selection, heldout, evidence, evidence.failures(structure.adequacy))


def _heldout_evidence(heldout_problem: WindowProblem, values: np.ndarray, heldout: WindowResiduals,
                      cv: CrossValidation, bounded: tuple[str, ...], structure: StructureSettings) -> AdequacyEvidence:
    """The adequacy evidence of the model at ``values`` (``EXTENSION_NAMES`` order) with its ``heldout``
    residuals on ``heldout_problem``'s windows."""
    floor = floor_with_speed(heldout_problem, values, heldout, structure.adequacy.speed_floor_draws)
    return adequacy_evidence(heldout, heldout_problem.data, floor, cv, bounded, structure.adequacy.ljung_box_lags)


def _screen(vehicle: VehicleConfig, prepared: "PreparedLog", settings: CalibrationSettings,
            structure: StructureSettings) -> _Calibrated | None:
    """The whole catalogue fitted at once on the structural fit's windows (`structure_windows`), scored on
    every held-out window: ``None`` unless its held-out pitch RMSE exceeds ``adequacy.decisive_rmse_to_noise``
    times the pitch noise floor and its evidence fails the adequacy checks, i.e. unless even every extension
    together leaves the file's model far from adequate. Only then is the forward selection on the file's model
    skipped; any other log is diagnosed as on its own."""
    windows = prepared.windows
    if not windows.heldout_starts.size:
        return None
    data, sub = prepared.data, structure_windows(prepared, structure)
    problem = WindowProblem(vehicle, data, sub.starts, sub.length, EXTENSION_NAMES, settings)
    result = fit(problem, starts=structure.adequacy.screen_starts)
    heldout_problem = WindowProblem(vehicle, data, windows.heldout_starts, windows.length, EXTENSION_NAMES, settings)
    heldout = window_residuals(heldout_problem, result.values)
    if heldout.pitch_rmse_deg / math.degrees(data.noise_pitch) <= structure.adequacy.decisive_rmse_to_noise:
        return None  # decided on the pitch noise alone: the rest of the evidence is not needed
    # A bound that is the extension's neutral value (no backlash, no lag) is where an unused extension rests.
    resting = np.abs(result.values - problem.neutral) <= problem.steps
    bounded = tuple(n for n, b, r in zip(problem.names, estimates_at_bound(problem, result.values), resting)
                    if b and not r)
    evidence = _heldout_evidence(heldout_problem, result.values, heldout, score_fit(problem, result).cv, bounded,
                                 structure)
    failed = evidence.failures(structure.adequacy)
    if not failed:
        return None  # far from the pitch noise, yet within the floor with the speed's noise: diagnosed as any log
    return _Calibrated(vehicle, None, heldout, evidence, failed,
                       f"screen: every extension fitted at once on {sub.starts.size} windows, held-out RMSE "
                       f"{evidence.rmse_to_noise:.0f}x the pitch noise floor (> {structure.adequacy.decisive_rmse_to_noise:g}x)")


@dataclass(frozen=True)
class PreparedLog:
    """One log ready for diagnosis: its data as calibration sees them and its windows."""

    data: MissionData
    windows: WindowSelection


def prepare_log(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings, *,
                excluded: np.ndarray | None = None) -> PreparedLog:
    """A log's data and windows of normal flight, judged by their own residual (`trim_windows`), never by the
    fault catalogue; ``excluded`` samples (`mission_data`) are ruled out beside. A log without a window of normal
    flight is a `CalibrationError`."""
    data = mission_data(tables, vehicle, settings, excluded=excluded)
    return PreparedLog(data, trim_windows(vehicle, data, select_windows(data, settings), settings))


def structure_windows(prepared: PreparedLog, structure: StructureSettings, logs: int = 1) -> LogWindows:
    """The log's fitted windows that enter the structural fit, evenly spread over the log (the catalogue
    afterwards fits on all of them): at most ``fit.max_windows_per_log``, and its share of
    ``fit.max_windows_per_vehicle`` when ``logs`` logs are fitted together."""
    starts = prepared.windows.fit_starts
    cap = min(structure.fit.max_windows_per_log, max(1, structure.fit.max_windows_per_vehicle // logs))
    return LogWindows(prepared.data, starts[evenly_spread(starts.size, cap)], prepared.windows.length)


def vehicle_structure(prepared: Sequence[PreparedLog], vehicle: VehicleConfig, settings: CalibrationSettings,
                      structure: StructureSettings | None = None) -> StructureIdentification | None:
    """The structure of one vehicle identified jointly from its logs (at most ``fit.max_logs_per_vehicle``,
    evenly spread; the caller orders them in time) where the vehicle file's model fits any of them decisively
    badly (`_screen`: even every extension at once leaves held-out pitch far beyond the noise floor); None
    where it fits none so. No label is read.

    An archive's missions are calibrated on it (`pipeline.runner.evaluate_archive`): one faulty log cannot tell
    a long fault from the structure, its vehicle's other logs can. Identified from a 1 h second-plant mission
    with ten minutes of elevator lift at 15 %, M_q|q| came out -22 (its fault-free neighbours: -340 and -358)
    and the mission's own calibration was inadequate (held out 2.7 deg); identified from the twelve missions of
    the second-plant test archive (``tests/classify``) together, every mission's calibration on it was adequate
    (held out 0.25-1.25 deg, before that plant's added mass acted on the relative acceleration) and the trimming,
    which judges windows under that structure, left out 5 windows of that mission, all inside its faults (none
    under the mission's own structure). A log the screen passes still
    enters: the structure is the vehicle's, and from the 8 of those 12 missions that the screen failed alone it
    came out with M_q|q| -726 and the fins 1.53 m aft (0.85 m from all 12; the plant's: 1.05 m)."""
    structure = structure if structure is not None else load_structure_settings()
    if not any(_screen(vehicle, p, settings, structure) is not None for p in prepared):
        return None
    chosen = [prepared[i] for i in evenly_spread(len(prepared), structure.fit.max_logs_per_vehicle)]
    return identify_structure(vehicle, [structure_windows(p, structure, len(chosen)) for p in chosen], settings,
                              structure)


def diagnose_missions(tables: Sequence[MissionTables], vehicle: VehicleConfig, settings: CalibrationSettings,
                      structure: StructureSettings | None = None) -> list[Diagnosis]:
    """Calibrate and diagnose logs of one vehicle given together (see `diagnose_prepared`)."""
    return diagnose_prepared([prepare_log(t, vehicle, settings) for t in tables], vehicle, settings, structure)


def diagnose_prepared(prepared: Sequence[PreparedLog], vehicle: VehicleConfig, settings: CalibrationSettings,
                      structure: StructureSettings | None = None, *, identify: bool = True) -> list[Diagnosis]:
    """Calibrate and diagnose prepared logs of one vehicle given together.

    Every log is first calibrated on ``vehicle`` (forward selection as on its own, unless a screen with every
    extension at once already leaves the model decisively inadequate, `_screen`); where that model is not
    adequate (`adequacy`) and held-out windows can show it, the structure is identified jointly from those
    logs (`structure`) and they are calibrated again on the identified model. The caller groups logs by vehicle: logs of different vehicles
    must never be given together. With ``identify`` False the structure stays ``vehicle``'s, whatever the
    verdict: for logs of a vehicle whose structure was identified from its other logs too, where a log's own
    structure would absorb its faults (`pipeline.runner.archive_vehicle`).
    """
    structure = structure if structure is not None else load_structure_settings()
    first = [(identify and _screen(vehicle, p, settings, structure))
             or _calibrate(vehicle, p.data, p.windows, settings, structure) for p in prepared]
    failing = [i for i, c in enumerate(first) if identify and c.failed and c.evidence is not None]
    identification, second = None, {}
    if failing:
        identification = identify_structure(vehicle, [structure_windows(prepared[i], structure, len(failing))
                                                      for i in failing],
                                            settings, structure)
        second = {i: _calibrate(identification.vehicle, prepared[i].data, prepared[i].windows, settings, structure,
                                identification) for i in failing}
    # An identified structure that does worse than the file's model on the windows neither fit saw is not kept.
    worse = {i: (c.heldout.pitch_rmse_deg, first[i].heldout.pitch_rmse_deg) for i, c in second.items()
             if c.heldout.pitch_rmse_deg > first[i].heldout.pitch_rmse_deg}
    for i in worse:
        del second[i]
        if first[i].selection is None:  # a screen: the file's model has yet to be calibrated by selection
            first[i] = _calibrate(vehicle, prepared[i].data, prepared[i].windows, settings, structure)
    out = []
    for i, p in enumerate(prepared):
        before, after = first[i], second.get(i)
        if after is None:
            failed = before.failed + ((f"the structure identified from these logs did worse on held-out windows "
                                       f"({worse[i][0]:.3g} deg against {worse[i][1]:.3g} deg with the vehicle "
                                       "file's model): not used",) if i in worse else ())
            adequacy = Adequacy(INADEQUATE if failed else ADEQUATE, before.evidence, failed)
        else:
            adequacy = Adequacy(INADEQUATE if after.failed else STRUCTURE_IDENTIFIED, after.evidence, after.failed,
                                before.evidence, before.failed, before.basis)
        out.append(_diagnosis(vehicle, p.data, p.windows, settings, after or before, adequacy,
                              identification if after is not None else None, structure))
    return out


def confounded_with_structure(causes: Sequence[Cause], structure: StructureIdentification | None,
                              mission: str) -> tuple[tuple[Cause, ...], tuple[tuple[Cause, tuple[str, ...]], ...]]:
    """The causes this mission's data tell apart from the identified structure, and those they do not.

    A catalogue effect whose per-log value falls in one equivalence class with a structural coefficient
    identified from the same logs (a lift-slope scale with the fin lift slope, a pitch-damping scale with
    M_qq, an x_G offset with x_G, a buoyancy offset with ρ) is split between the two by their priors alone:
    it is reported with its class, never as a cause. So is one that several structural coefficients explain
    together (an elevator lag with M_q̇, Z_uq and M_uq), with them as its class."""
    if structure is None:
        return tuple(causes), ()
    kept, confounded = [], []
    for cause in causes:
        members = _class_with_structure(structure, mission, cause.name)
        if members is None:
            kept.append(cause)
        else:
            confounded.append((cause, members))
    return tuple(kept), tuple(confounded)


def absorbed_by_structure(structure: StructureIdentification | None, mission: str,
                          selected: Sequence[str]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The catalogue effects, of those not ``selected``, that this mission's log cannot tell apart from the
    structure identified from it (its class, as `confounded_with_structure` finds it): neither named nor ruled
    out. Fitted beside the structure from the same log, such an effect has gone into the identified coefficients
    (a battery offset into x_G, a damping scale into M_qq), so the catalogue afterwards had nothing left of it to
    find. Several logs given together do not separate it where they share it: what their effects share is the
    vehicle's. What does is a vehicle file identified from other logs of the vehicle (references): diagnosed on it,
    the effect is a departure from them, and tested; for a log the structure was not identified from, this is ()."""
    if structure is None or mission not in structure.logs:
        return ()
    classes = ((effect, _class_with_structure(structure, mission, effect)) for effect in EXTENSION_NAMES
               if effect not in selected)
    return tuple((effect, members) for effect, members in classes if members is not None)


def _class_with_structure(structure: StructureIdentification, mission: str, effect: str) -> tuple[str, ...] | None:
    """The equivalence class of ``mission``'s ``effect`` with the structure, or the effect and the structural
    coefficients that explain it together; None where the log tells it apart from them."""
    name = f"{mission}:{effect}"
    members = next((c for c in structure.equivalence_classes if name in c), None)
    if members is None and name in structure.explained_effects:
        members = (name, *structure.explained_effects[name][1])
    return members


def _envelope_check(final: _Calibrated, data: MissionData, windows: WindowSelection,
                    identified: StructureIdentification | None, settings: StructureSettings) -> EnvelopeCheck | None:
    """The held-out windows against the envelope of the model scored on them: the structure identified from
    these logs, else the vehicle file's (None for a file that states none, such as ``tethys.yaml``)."""
    envelope = identified.envelope if identified is not None else final.vehicle.envelope
    if envelope is None or final.heldout is None:
        return None
    rmse = np.degrees(np.sqrt(np.mean(final.heldout.pitch ** 2, axis=1)))
    return check_envelope(envelope, data, final.vehicle, windows.heldout_starts, windows.length, rmse,
                          settings.adequacy.envelope_speed_margin_m_s,
                          math.radians(settings.adequacy.envelope_angle_margin_deg))


def _diagnosis(base: VehicleConfig, data: MissionData, windows: WindowSelection, settings: CalibrationSettings,
               final: _Calibrated, adequacy: Adequacy, structure: StructureIdentification | None,
               structure_settings: StructureSettings) -> Diagnosis:
    selection = final.selection
    causes, confounded = confounded_with_structure(selection.causes, structure, data.mission)
    # Residuals are evaluated with every extension as a named input, so both models share one problem.
    every = np.sort(np.concatenate([windows.fit_starts, windows.heldout_starts]))
    baseline_problem = WindowProblem(base, data, every, windows.length, EXTENSION_NAMES, settings)
    before = None
    if windows.heldout_starts.size:
        heldout_problem = WindowProblem(base, data, windows.heldout_starts, windows.length, EXTENSION_NAMES, settings)
        before = window_residuals(heldout_problem, _values(heldout_problem, NEUTRAL))
    return Diagnosis(
        mission=data.mission, vehicle=final.vehicle, fit_windows=int(windows.fit_starts.size),
        heldout_windows=int(windows.heldout_starts.size), rejected=windows.rejected,
        baseline_residuals=window_residuals(baseline_problem, _values(baseline_problem, NEUTRAL)),
        causes=causes, confounded=confounded, steps=selection.steps, equivalence_classes=selection.equivalence_classes,
        separating_advice=selection.separating_advice, extensions=selection.final.fit.extensions(),
        heldout_before=before, heldout_after=final.heldout, adequacy=adequacy, base_vehicle=base,
        at_bound=selection.at_bound, within_uncertainty=selection.within_uncertainty, structure=structure, correlations=selection.correlations,
        envelope=_envelope_check(final, data, windows, structure, structure_settings),
        absorbed=absorbed_by_structure(structure, data.mission, [c.name for c in (*selection.causes, *selection.at_bound,
                                                                                  *selection.within_uncertainty)]),
    )


def diagnose_mission(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings,
                     structure: StructureSettings | None = None) -> Diagnosis:
    """Calibrate and diagnose one mission from its state and control tables (`diagnose_missions` of one)."""
    (diagnosis,) = diagnose_missions([tables], vehicle, settings, structure)
    return diagnosis


__all__ = ["Diagnosis", "PreparedLog", "diagnose_mission", "diagnose_missions", "diagnose_prepared", "prepare_log",
           "structure_windows", "vehicle_structure"]
