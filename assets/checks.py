"""Asset checks: table schemas and units; calibration converged with a held-out gain that is not negative;
the diagnosis' verdict on the model and its causes inside their bounds; residuals finite and bounded where
they are used; a classifier's AUC not below the champion's it challenged.

Each check's result is built by a function of the asset's value (tested on real frames), and its metadata
goes through `assets.metadata.shown` like every value the UI shows."""

import math
import warnings
from contextlib import contextmanager
from typing import Iterator, Mapping

import dagster as dg
import numpy as np
import pandas as pd

from assets.metadata import shown
from assets.partitions import missions
from pipeline.archive import CONTROL_UNITS, METADATA_NAME, STATE_UNITS
from pipeline.calibration_settings import CalibrationSettings
from pipeline.classify.settings import ClassifierSettings
from pipeline.diagnose import Diagnosis
from pipeline.diagnose.adequacy import INADEQUATE
from pipeline.diagnose.selection import Cause

@contextmanager
def _partitioned_checks():
    """Checks partitioned like their asset are "preview" in Dagster 1.13: without a partitions_def a check of a
    per-mission asset would load every mission, so we use it, quietly."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dg.PreviewWarning)
        yield


TABLE_UNITS = {"state_table": ("state", STATE_UNITS), "control_table": ("control", CONTROL_UNITS)}
BOUND_TOLERANCE = 1e-6
"""A fitted value this close to a bound (as a fraction of the bound interval) sits on the bound."""


def table_schema_result(frame: pd.DataFrame, table: str, units: Mapping[str, str]) -> dg.AssetCheckResult:
    """Columns and units as the archive stage defines them; time strictly increasing on a uniform grid."""
    problems = []
    missing = [c for c in units if c not in frame.columns]
    extra = [c for c in frame.columns if c not in units]
    if missing or extra:
        problems.append(f"columns missing {missing}, unexpected {extra}")
    metadata = frame.attrs.get(METADATA_NAME, {})
    recorded = metadata.get("units", {}).get(table)
    if recorded != dict(units):
        problems.append(f"recorded units {recorded} differ from {dict(units)}")
    time = frame["time"].to_numpy() if "time" in frame else np.array([])
    steps = np.diff(time)
    if time.size and not (np.all(steps > 0) and np.allclose(steps, metadata.get("grid_s", np.nan), rtol=1e-6)):
        problems.append("time is not strictly increasing on the recorded grid")
    return dg.AssetCheckResult(passed=not problems, description="; ".join(problems) or "columns, units and grid as defined",
                               metadata=shown({"columns": len(frame.columns), "rows": len(frame)}))


with _partitioned_checks():
    @dg.asset_check(asset="state_table", partitions_def=missions, name="schema_and_units")
    def state_table_schema(state_table: pd.DataFrame) -> dg.AssetCheckResult:
        return table_schema_result(state_table, *TABLE_UNITS["state_table"])

    @dg.asset_check(asset="control_table", partitions_def=missions, name="schema_and_units")
    def control_table_schema(control_table: pd.DataFrame) -> dg.AssetCheckResult:
        return table_schema_result(control_table, *TABLE_UNITS["control_table"])


CONVERGED, GAIN = "converged", "heldout_gain_not_negative"


def calibration_check_specs() -> list[dg.AssetCheckSpec]:
    with _partitioned_checks():
        return [dg.AssetCheckSpec(CONVERGED, asset="calibration", partitions_def=missions,
                                  description="Every fitted extension finite and inside (not on) its bounds."),
                dg.AssetCheckSpec(GAIN, asset="calibration", partitions_def=missions,
                                  description="Held-out pitch RMSE after calibration not above the baseline's.")]


def calibration_check_results(diagnosis: Diagnosis, settings: CalibrationSettings,
                              tolerance_deg: float) -> Iterator[dg.AssetCheckResult]:
    """The two calibration checks of a diagnosis."""
    problems = {cause.name: _estimate_problem(cause, settings) for cause in diagnosis.causes}
    on_bound = [name for name, problem in problems.items() if problem == ON_BOUND]
    not_finite = [name for name, problem in problems.items() if problem == NOT_FINITE]
    not_finite += [k for k, v in diagnosis.extensions.as_dict().items() if not math.isfinite(v)]
    # No window held out: the gain cannot be measured, and the checks say so (NaN fails both).
    before = diagnosis.heldout_before.pitch_rmse_deg if diagnosis.heldout_before is not None else math.nan
    after = diagnosis.heldout_after.pitch_rmse_deg if diagnosis.heldout_after is not None else math.nan
    windows_used = diagnosis.fit_windows + diagnosis.heldout_windows
    converged = not on_bound and not not_finite and windows_used > 0 and math.isfinite(after)
    yield dg.AssetCheckResult(check_name=CONVERGED, asset_key="calibration", passed=converged, metadata=shown({
        "windows used": windows_used, "on a bound": ", ".join(on_bound) or "none",
        "not finite": ", ".join(not_finite) or "none"}))
    gain = before - after
    yield dg.AssetCheckResult(check_name=GAIN, asset_key="calibration", passed=bool(gain >= -tolerance_deg),
                              metadata=shown({"held-out gain [deg]": gain, "pitch RMSE before [deg]": before,
                                              "pitch RMSE after [deg]": after}))


NOT_FINITE, ON_BOUND = "not finite", "on or beyond a bound"


def _estimate_problem(cause: Cause, settings: CalibrationSettings) -> str | None:
    """What is wrong with a cause's estimate against its calibration bounds [SI], if anything."""
    low, high = settings.bound(cause.name)
    if not math.isfinite(cause.estimate):
        return NOT_FINITE
    if min(cause.estimate - low, high - cause.estimate) <= BOUND_TOLERANCE * (high - low):
        return ON_BOUND
    return None


def _interval_problem(cause: Cause, settings: CalibrationSettings) -> str | None:
    """What is wrong with a cause's 95 % interval: not finite, or reaching past a bound (one clipped at the
    bound is within it)."""
    low, high = settings.bound(cause.name)
    margin = BOUND_TOLERANCE * (high - low)
    ci_low, ci_high = cause.ci95
    if not (math.isfinite(ci_low) and math.isfinite(ci_high)):
        return "interval not finite"
    if ci_low < low - margin or ci_high > high + margin or not ci_low <= cause.estimate <= ci_high:
        return f"interval [{ci_low:.4g}, {ci_high:.4g}] outside the bounds [{low:.4g}, {high:.4g}] or the estimate"
    return None


MODEL_ADEQUATE, WITHIN_BOUNDS = "model_adequate", "causes_within_bounds"


def diagnosis_check_specs() -> list[dg.AssetCheckSpec]:
    with _partitioned_checks():
        return [dg.AssetCheckSpec(MODEL_ADEQUATE, asset="diagnosis", partitions_def=missions,
                                  description="The adequacy verdict is not 'inadequate' (a warning: the causes are "
                                              "then the catalogue's best account, not a diagnosis)."),
                dg.AssetCheckSpec(WITHIN_BOUNDS, asset="diagnosis", partitions_def=missions,
                                  description="Every named cause's estimate finite and strictly inside its "
                                              "calibration bounds, its 95 % interval finite, around it and "
                                              "within the bounds.")]


def diagnosis_check_results(diagnosis: Diagnosis, settings: CalibrationSettings) -> Iterator[dg.AssetCheckResult]:
    """The verdict check (a warning when the model is inadequate) and the bounds check of a diagnosis."""
    adequacy = diagnosis.adequacy
    yield dg.AssetCheckResult(check_name=MODEL_ADEQUATE, asset_key="diagnosis", passed=adequacy.verdict != INADEQUATE,
                              severity=dg.AssetCheckSeverity.WARN, description=adequacy.sentence(),
                              metadata={"verdict": adequacy.verdict, "failed": "; ".join(adequacy.failed) or "none"})
    problems = {cause.name: _estimate_problem(cause, settings) or _interval_problem(cause, settings)
                for cause in diagnosis.causes}
    outside = [f"{name}: {problem}" for name, problem in problems.items() if problem]
    yield dg.AssetCheckResult(check_name=WITHIN_BOUNDS, asset_key="diagnosis", passed=not outside,
                              metadata={"named causes": len(problems), "problems": "; ".join(outside) or "none"})


FINITE, BOUNDED = "usable_samples_finite", "no_runaway_values"


def residual_check_specs() -> list[dg.AssetCheckSpec]:
    with _partitioned_checks():
        return [dg.AssetCheckSpec(FINITE, asset="residuals", partitions_def=missions,
                                  description="Every numeric column finite in every usable sample (the classifiers "
                                              "refuse a non-finite indicator, never drop it)."),
                dg.AssetCheckSpec(BOUNDED, asset="residuals", partitions_def=missions,
                                  description="Simulated pitch, pitch residual and pitch prediction error of the "
                                              "usable samples within the divergence limits of "
                                              "configs/classifiers.yaml (a bounded simulation never serves more).")]


def residual_check_results(frame: pd.DataFrame, settings: ClassifierSettings) -> Iterator[dg.AssetCheckResult]:
    """The two residual checks of a mission's residual frame (`pipeline.classify.mission_residuals`)."""
    usable = frame[frame["usable"].to_numpy(bool)]
    numeric = usable.select_dtypes("number")
    not_finite = {column: int((~np.isfinite(numeric[column].to_numpy(float))).sum()) for column in numeric}
    not_finite = {column: count for column, count in not_finite.items() if count}
    yield dg.AssetCheckResult(check_name=FINITE, asset_key="residuals", passed=not not_finite, metadata=shown({
        "usable samples": len(usable),
        "not finite": ", ".join(f"{column} ({count})" for column, count in not_finite.items()) or "none"}))
    limits = settings.residuals
    bounds = {"pitch_sim_deg": limits.divergence_pitch_deg,
              "pitch_residual_deg": limits.divergence_pitch_residual_deg,
              "pitch_prediction_error_deg": limits.divergence_pitch_residual_deg}
    largest = {column: float(np.nanmax(np.abs(usable[column].to_numpy(float)), initial=0.0)) for column in bounds}
    beyond = [f"{column} {largest[column]:.4g} > {limit:g}" for column, limit in bounds.items()
              if not largest[column] <= limit]
    yield dg.AssetCheckResult(check_name=BOUNDED, asset_key="residuals", passed=not beyond, metadata=shown({
        **{f"max |{column}| [deg]": value for column, value in largest.items()},
        "beyond the limits": "; ".join(beyond) or "none"}))


AUC_CHECK = "auc_not_below_champion"


def classifier_check_spec(asset: str) -> dg.AssetCheckSpec:
    return dg.AssetCheckSpec(AUC_CHECK, asset=asset,
                             description="Leave-one-mission-out AUC not below the champion's (less the tolerance).")


def classifier_check_result(asset: str, auc: float, champion_auc_before: float | None,
                            tolerance: float) -> dg.AssetCheckResult:
    """Passed when there was no champion or ``auc >= champion - tolerance``."""
    passed = champion_auc_before is None or (math.isfinite(auc) and auc >= champion_auc_before - tolerance)
    return dg.AssetCheckResult(check_name=AUC_CHECK, asset_key=asset, passed=bool(passed), metadata=shown({
        "AUC": float(auc), "champion AUC before": "none" if champion_auc_before is None else float(champion_auc_before),
        "tolerance": float(tolerance)}))
