"""Asset checks: table schemas and units; calibration converged with a held-out gain that is not negative;
a classifier's AUC not below the champion's it challenged."""

import math
import warnings
from contextlib import contextmanager
from typing import Iterator, Mapping

import dagster as dg
import numpy as np
import pandas as pd

from assets.partitions import missions
from pipeline.archive import CONTROL_UNITS, METADATA_NAME, STATE_UNITS
from pipeline.calibration_settings import CalibrationSettings
from pipeline.diagnose import Diagnosis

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
                               metadata={"columns": len(frame.columns), "rows": len(frame)})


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
    on_bound, not_finite = [], []
    for cause in diagnosis.causes:
        low, high = settings.bound(cause.name)
        if not math.isfinite(cause.estimate):
            not_finite.append(cause.name)
        elif min(cause.estimate - low, high - cause.estimate) <= BOUND_TOLERANCE * (high - low):
            on_bound.append(cause.name)
    not_finite += [k for k, v in diagnosis.extensions.as_dict().items() if not math.isfinite(v)]
    # No window held out: the gain cannot be measured, and the checks say so (NaN fails both).
    before = diagnosis.heldout_before.pitch_rmse_deg if diagnosis.heldout_before is not None else math.nan
    after = diagnosis.heldout_after.pitch_rmse_deg if diagnosis.heldout_after is not None else math.nan
    windows_used = diagnosis.fit_windows + diagnosis.heldout_windows
    converged = not on_bound and not not_finite and windows_used > 0 and math.isfinite(after)
    yield dg.AssetCheckResult(check_name=CONVERGED, asset_key="calibration", passed=converged, metadata={
        "windows used": windows_used, "on a bound": ", ".join(on_bound) or "none",
        "not finite": ", ".join(not_finite) or "none"})
    gain = before - after
    yield dg.AssetCheckResult(check_name=GAIN, asset_key="calibration", passed=bool(gain >= -tolerance_deg),
                              metadata={"held-out gain [deg]": gain, "pitch RMSE before [deg]": before,
                                        "pitch RMSE after [deg]": after})


AUC_CHECK = "auc_not_below_champion"


def classifier_check_spec(asset: str) -> dg.AssetCheckSpec:
    return dg.AssetCheckSpec(AUC_CHECK, asset=asset,
                             description="Leave-one-mission-out AUC not below the champion's (less the tolerance).")


def classifier_check_result(asset: str, auc: float, champion_auc_before: float | None,
                            tolerance: float) -> dg.AssetCheckResult:
    """Passed when there was no champion or ``auc >= champion - tolerance``."""
    passed = champion_auc_before is None or (math.isfinite(auc) and auc >= champion_auc_before - tolerance)
    return dg.AssetCheckResult(check_name=AUC_CHECK, asset_key=asset, passed=bool(passed), metadata={
        "AUC": float(auc), "champion AUC before": "none" if champion_auc_before is None else float(champion_auc_before),
        "tolerance": float(tolerance)})
