"""Per-mission assets, one partition per mission: raw log → tables → calibration and diagnosis → simulated
pitch and residuals. Each calls `pipeline` and adds what the UI shows."""

import math
import tempfile
from pathlib import Path

import dagster as dg
import pandas as pd

from assets.checks import (calibration_check_results, calibration_check_specs, diagnosis_check_results,
                           diagnosis_check_specs, residual_check_results, residual_check_specs)
from assets.jobs import MISSION_GROUP
from assets.metadata import (column_schema, embed_figures, encode_png, figures_markdown, one_line_errors, shown,
                             time_span)
from assets.partitions import missions
from assets.resources import ArchiveResource, VehiclesResource
from assets.settings import load_dagster_settings
from pipeline.archive import COLUMN_MEANINGS, METADATA_NAME, LogIdentity, identify_log, tables_of
from pipeline.calibration import Calibration
from pipeline.calibration_settings import load_calibration_settings
from pipeline.diagnose.report import write_report
from pipeline.errors import ArchiveError
from pipeline.runner import calibrate, residuals, tabulate

DOCUMENTS = "document_io_manager"
LOG_CHECKSUM = "sha256"
"""raw_log's metadata key of the log's checksum, which the archive sensor compares a log with."""


@dg.asset(partitions_def=missions, io_manager_key=DOCUMENTS, group_name=MISSION_GROUP, kinds={"netcdf"},
          tags={"stage": "ingest"}, description="The mission's raw log in the archive, identified once: path, size, SHA-256, vehicle.")
def raw_log(context: dg.AssetExecutionContext, archive: ArchiveResource) -> dg.Output[LogIdentity]:
    mission = context.partition_key
    with one_line_errors(mission):
        log = identify_log(archive.log(mission))
        if log.mission_id != mission:
            raise ArchiveError(log.path, f"the log is mission {log.mission_id}, not the partition {mission}")
    # the checksum as data version: a replaced log makes every downstream asset stale, an unchanged one none
    return dg.Output(log, data_version=dg.DataVersion(log.sha256), metadata=shown({
        "log path": dg.MetadataValue.path(str(log.path)),
        "size [MiB]": dg.MetadataValue.float(log.size_bytes / 2**20),
        LOG_CHECKSUM: log.sha256, "vehicle": str(log.vehicle)}))


@dg.multi_asset(
    partitions_def=missions, group_name=MISSION_GROUP,
    outs={"state_table": dg.AssetOut(kinds={"parquet"}, tags={"stage": "ingest"},
                                     description="Vehicle state on the 0.4 s grid, SI units."),
          "control_table": dg.AssetOut(kinds={"parquet"}, tags={"stage": "ingest"},
                                       description="Actuators and commands on the same grid.")},
)
def tables(context: dg.AssetExecutionContext, raw_log: LogIdentity, archive: ArchiveResource,
           vehicles: VehiclesResource):
    """Read the log, resample it, label faults (catalogue) and syslog CRITICAL lines (`pipeline.runner.tabulate`)."""
    with one_line_errors(str(raw_log.path)):
        built = tabulate(raw_log, vehicles.config_for(raw_log.vehicle), faults=archive.faults())
    meta = built.metadata
    for name, frame in (("state", built.state), ("control", built.control)):
        frame.attrs[METADATA_NAME] = meta
        yield dg.Output(frame, output_name=f"{name}_table", metadata=shown({
            **time_span(frame["time"].to_numpy()),
            "valid rows": meta["valid_rows"][name],
            "missing columns": ", ".join(meta["missing_columns"][name]) or "none",
            "dagster/column_schema": column_schema(meta["units"][name], COLUMN_MEANINGS, frame.dtypes.to_dict()),
            **({"fault rows": int(frame["fault"].sum()), "vehicle": str(meta["vehicle"])} if name == "state" else {}),
        }))


@dg.multi_asset(
    partitions_def=missions, group_name=MISSION_GROUP,
    outs={"calibration": dg.AssetOut(io_manager_key=DOCUMENTS, kinds={"yaml"}, tags={"stage": "calibration"},
                                     description="Calibrated model extensions (coefficients and offsets) and version."),
          "diagnosis": dg.AssetOut(io_manager_key=DOCUMENTS, kinds={"markdown"}, tags={"stage": "calibration"},
                                   description="The diagnosis report: named causes, held-out gain, figures.")},
    check_specs=calibration_check_specs() + diagnosis_check_specs(), pool="calibration",
)
def calibration_and_diagnosis(context: dg.AssetExecutionContext, state_table: pd.DataFrame,
                              control_table: pd.DataFrame, vehicles: VehiclesResource):
    """Calibrate the mission's model and name the causes (`pipeline.runner.calibrate`)."""
    mission = context.partition_key
    settings = load_dagster_settings()
    with one_line_errors(mission), tempfile.TemporaryDirectory() as tmp:
        mission_tables = tables_of(state_table, control_table, mission)
        vehicle = vehicles.config_for(mission_tables.metadata.get("vehicle"))
        calibration_settings = load_calibration_settings()
        diagnosis, calibration = calibrate(mission_tables, vehicle, calibration_settings,
                                           code_version=settings.code_version)
        report_path = write_report(diagnosis, Path(tmp))
        figures = {p.name: encode_png(p) for p in sorted(Path(tmp).glob("*.png"))}
        report = report_path.read_text()
    summary = diagnosis.as_json()
    held, envelope = summary["heldout"], summary["envelope"]
    causes = ", ".join(f"{c['name']} {c['estimate']:.3g} {c['unit']}" for c in summary["causes"]) or "none"
    yield dg.Output(calibration, output_name="calibration", metadata=shown({
        "version": calibration.version, "vehicle": vehicle.name, "named causes": causes,
        "extensions": dg.MetadataValue.json(summary["parameters"])}))
    yield dg.Output({"summary": summary, "report": report, "figures": figures}, output_name="diagnosis", metadata=shown({
        "named causes": causes,
        "windows used": summary["windows_used"],
        "model": summary["adequacy"]["verdict"],
        "pitch RMSE before [deg]": float(held.get("pitch_rmse_deg_before", math.nan)),
        "pitch RMSE after [deg]": float(held.get("pitch_rmse_deg_after", math.nan)),
        "cannot tell apart": "; ".join(" ~ ".join(c) for c in summary["equivalence_classes"]) or "none",
        "untested, taken in by the structure": ", ".join(a["name"] for a in summary["absorbed_by_structure"]) or "none",
        "beyond the identified envelope": (f"{envelope['heldout_windows_outside']} of {envelope['heldout_windows']} "
                                           "held-out windows" if envelope else "no envelope: the vehicle file states none"),
        "report": dg.MetadataValue.md(embed_figures(report, figures)),
    }))
    yield from calibration_check_results(diagnosis, calibration_settings, settings.heldout_gain_tolerance_deg)
    yield from diagnosis_check_results(diagnosis, calibration_settings)


SIMULATED_COLUMNS = ("mission", "time", "pitch_deg", "pitch_sim_deg", "depth_rate_m_s", "depth_rate_sim_m_s",
                     "elevator_deg", "usable")


@dg.multi_asset(
    partitions_def=missions, group_name=MISSION_GROUP,
    outs={"simulated_pitch": dg.AssetOut(kinds={"parquet"}, tags={"stage": "residuals"},
                                         description="The calibrated model's pitch and depth rate over the whole mission."),
          "residuals": dg.AssetOut(kinds={"parquet"}, tags={"stage": "residuals"},
                                   description="Observed − simulated pitch and depth rate with fault labels, per sample.")},
    check_specs=residual_check_specs(),
)
def simulated_pitch_and_residuals(context: dg.AssetExecutionContext, state_table: pd.DataFrame,
                                  control_table: pd.DataFrame, calibration: Calibration,
                                  vehicles: VehiclesResource):
    """Simulate the calibrated model over the mission (`pipeline.runner.residuals`)."""
    from pipeline.classify import load_classifier_settings, mission_figures
    from pipeline.classify.residuals import RESIDUAL_MEANINGS, RESIDUAL_UNITS

    mission = context.partition_key
    classifier = load_classifier_settings()
    with one_line_errors(mission), tempfile.TemporaryDirectory() as tmp:
        mission_tables = tables_of(state_table, control_table, mission)
        vehicle = vehicles.config_for(mission_tables.metadata.get("vehicle"))
        frame = residuals(mission_tables, vehicle, calibration, load_calibration_settings(), classifier)
        figures = {p.name: encode_png(p) for p in mission_figures(frame, Path(tmp))}
    usable = frame["usable"].to_numpy(bool)
    residual = frame["pitch_residual_deg"].to_numpy()[usable]
    rms = float((residual ** 2).mean() ** 0.5) if residual.size else float("nan")
    simulated = frame[[c for c in SIMULATED_COLUMNS if c in frame.columns]]
    yield dg.Output(simulated, output_name="simulated_pitch", metadata=shown({
        **time_span(frame["time"].to_numpy()), "usable rows": int(usable.sum()),
        "calibration version": calibration.version,
        "dagster/column_schema": column_schema({c: RESIDUAL_UNITS[c] for c in simulated.columns}, RESIDUAL_MEANINGS,
                                               simulated.dtypes.to_dict())}))
    yield dg.Output(frame, output_name="residuals", metadata=shown({
        **time_span(frame["time"].to_numpy()), "usable rows": int(usable.sum()),
        "fault rows": int(frame["fault"].sum()), "fault episodes": int(frame.loc[frame["fault"].astype(bool), "episode"].nunique()),
        "pitch residual RMS, usable [deg]": rms, "figures": figures_markdown(figures),
        "dagster/column_schema": column_schema(RESIDUAL_UNITS, RESIDUAL_MEANINGS, frame.dtypes.to_dict())}))
    yield from residual_check_results(frame, classifier)


def versioned(code_version: str) -> list[dg.AssetsDefinition]:
    """The per-mission assets, each with ``code_version`` (settings ``code_version``): Dagster then derives a
    downstream data version from the code version and its inputs' data versions, so a rerun on an unchanged
    log changes nothing downstream, and a new code version shows every mission asset stale in the UI."""
    return list(dg.map_asset_specs(lambda spec: spec.replace_attributes(code_version=code_version),
                                   [raw_log, tables, calibration_and_diagnosis, simulated_pitch_and_residuals]))
