"""The two jobs: one mission from raw log to residuals, and the pooled classifiers over every mission."""
import dagster as dg

MISSION_GROUP, POOLED_GROUP = "mission", "pooled"

mission_job = dg.define_asset_job(
    "mission_job", selection=dg.AssetSelection.groups(MISSION_GROUP),
    description="One mission (partition): raw log → tables → calibration, diagnosis → simulated pitch, residuals.")
pooled_job = dg.define_asset_job(
    "pooled_job", selection=dg.AssetSelection.groups(POOLED_GROUP),
    description="Training set over every materialised mission → one classifier per indicator set → evaluation.")
