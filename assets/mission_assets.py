"""Per-mission assets, one partition per mission: raw log → tables → calibration and diagnosis → simulated
pitch and residuals. Each calls `pipeline` and adds what the UI shows."""

import tempfile
from pathlib import Path
from typing import Any

import dagster as dg
import pandas as pd

from assets.checks import calibration_check_results, calibration_check_specs
from assets.metadata import column_schema, embed_figures, encode_png, figures_markdown, one_line_errors, time_span
from assets.partitions import missions
from assets.resources import ArchiveResource, VehiclesResource
from assets.settings import load_dagster_settings
from pipeline.archive import METADATA_KEY, MissionTables, tabulate_log
from pipeline.archive.tables import sha256_of
from pipeline.calibrate import extensions_from, load_calibration_settings
from pipeline.diagnose import diagnose_mission, load_calibrated_model, write_calibrated_model
from pipeline.diagnose.report import write_report

from assets.jobs import MISSION_GROUP
TABLES_KEY = METADATA_KEY.decode()
DOCUMENTS = "document_io_manager"


def mission_tables(state: pd.DataFrame, control: pd.DataFrame) -> MissionTables:
    """The `MissionTables` of two stored tables (their metadata travels in the DataFrames' ``attrs``)."""
    return MissionTables(state, control, dict(state.attrs.get(TABLES_KEY, {})))


@dg.asset(partitions_def=missions, io_manager_key=DOCUMENTS, group_name=MISSION_GROUP, kinds={"netcdf"},
          description="The mission's raw log in the archive, observed: path, size and SHA-256.")
def raw_log(context: dg.AssetExecutionContext, archive: ArchiveResource) -> dg.Output[dict[str, Any]]:
    mission = context.partition_key
    with one_line_errors(mission):
        entry = archive.log(mission)
        reference = {"mission": mission, "path": str(entry.path), "vehicle": entry.vehicle,
                     "syslog": str(entry.syslog) if entry.syslog else None,
                     "size_bytes": entry.path.stat().st_size, "sha256": sha256_of(entry.path)}
    return dg.Output(reference, metadata={
        "log path": dg.MetadataValue.path(reference["path"]),
        "size [MiB]": dg.MetadataValue.float(round(reference["size_bytes"] / 2**20, 3)),
        "sha256": reference["sha256"], "vehicle": str(entry.vehicle)})


@dg.multi_asset(
    partitions_def=missions, group_name=MISSION_GROUP,
    outs={"state_table": dg.AssetOut(kinds={"parquet"}, description="Vehicle state on the 0.4 s grid, SI units."),
          "control_table": dg.AssetOut(kinds={"parquet"}, description="Actuators and commands on the same grid.")},
)
def tables(context: dg.AssetExecutionContext, raw_log: dict[str, Any], archive: ArchiveResource):
    """Read the log, resample it, label faults (catalogue) and syslog CRITICAL lines."""
    with one_line_errors(raw_log["path"]):
        built = tabulate_log(raw_log["path"], faults=archive.faults(), syslog=raw_log["syslog"])
    meta = built.metadata
    for name, frame in (("state", built.state), ("control", built.control)):
        frame.attrs[TABLES_KEY] = meta
        yield dg.Output(frame, output_name=f"{name}_table", metadata={
            **time_span(frame["time"].to_numpy()),
            "valid rows": meta["valid_rows"][name],
            "missing columns": ", ".join(meta["missing_columns"][name]) or "none",
            "dagster/column_schema": column_schema(meta["units"][name], frame.dtypes.to_dict()),
            **({"fault rows": int(frame["fault"].sum()), "vehicle": str(meta["vehicle"])} if name == "state" else {}),
        })


@dg.multi_asset(
    partitions_def=missions, group_name=MISSION_GROUP,
    outs={"calibration": dg.AssetOut(io_manager_key=DOCUMENTS, kinds={"yaml"},
                                     description="Calibrated model extensions (coefficients and offsets) and version."),
          "diagnosis": dg.AssetOut(io_manager_key=DOCUMENTS, kinds={"markdown"},
                                   description="The diagnosis report: named causes, held-out gain, figures.")},
    check_specs=calibration_check_specs(), pool="calibration",
)
def calibration_and_diagnosis(context: dg.AssetExecutionContext, state_table: pd.DataFrame,
                              control_table: pd.DataFrame, vehicles: VehiclesResource):
    """Calibrate the mission's model and name the causes (`pipeline.diagnose.diagnose_mission`)."""
    mission = context.partition_key
    settings = load_dagster_settings()
    with one_line_errors(mission), tempfile.TemporaryDirectory() as tmp:
        tables = mission_tables(state_table, control_table)
        vehicle = vehicles.config_for(tables.metadata.get("vehicle"))
        calibration_settings = load_calibration_settings()
        diagnosis = diagnose_mission(tables, vehicle, calibration_settings)
        _, calibration = load_calibrated_model(
            write_calibrated_model(diagnosis, Path(tmp), code_version=settings.code_version))
        report_path = write_report(diagnosis, Path(tmp))
        figures = {p.name: encode_png(p) for p in sorted(Path(tmp).glob("*.png"))}
        report = report_path.read_text()
    summary = diagnosis.as_json()
    held = summary["heldout"]
    causes = ", ".join(f"{c['name']} {c['estimate']:.3g} {c['unit']}" for c in summary["causes"]) or "none"
    yield dg.Output(calibration, output_name="calibration", metadata={"version": calibration["version"], "vehicle": vehicle.name, "named causes": causes,
                              "extensions": dg.MetadataValue.json(summary["parameters"])})
    yield dg.Output({"summary": summary, "report": report, "figures": figures}, output_name="diagnosis", metadata={
        "named causes": causes,
        "windows used": summary["windows_used"],
        "pitch RMSE before [deg]": float(held["pitch_rmse_deg_before"]),
        "pitch RMSE after [deg]": float(held["pitch_rmse_deg_after"]),
        "cannot tell apart": "; ".join(" ~ ".join(c) for c in summary["equivalence_classes"]) or "none",
        "report": dg.MetadataValue.md(embed_figures(report, figures)),
    })
    yield from calibration_check_results(summary, calibration_settings, settings.heldout_gain_tolerance_deg)


def calibrated_extensions(calibration: dict[str, Any]):
    """The `ModelExtensions` of a stored calibration document."""
    entries = calibration["extensions"]
    return extensions_from(list(entries), [float(e["value"]) for e in entries.values()])


SIMULATED_COLUMNS = ("mission", "time", "pitch_deg", "pitch_sim_deg", "depth_rate_m_s", "depth_rate_sim_m_s",
                     "elevator_deg", "usable")


@dg.multi_asset(
    partitions_def=missions, group_name=MISSION_GROUP,
    outs={"simulated_pitch": dg.AssetOut(kinds={"parquet"},
                                         description="The calibrated model's pitch and depth rate over the whole mission."),
          "residuals": dg.AssetOut(kinds={"parquet"},
                                   description="Observed − simulated pitch and depth rate with fault labels, per sample.")},
)
def simulated_pitch_and_residuals(context: dg.AssetExecutionContext, state_table: pd.DataFrame,
                                  control_table: pd.DataFrame, calibration: dict[str, Any],
                                  vehicles: VehiclesResource):
    """Simulate the calibrated model over the mission (`pipeline.classify.mission_residuals`)."""
    from pipeline.classify import mission_figures, mission_residuals

    mission = context.partition_key
    with one_line_errors(mission), tempfile.TemporaryDirectory() as tmp:
        tables = mission_tables(state_table, control_table)
        vehicle = vehicles.config_for(tables.metadata.get("vehicle"))
        frame = mission_residuals(tables, vehicle, calibrated_extensions(calibration), load_calibration_settings())
        figures = {p.name: encode_png(p) for p in mission_figures(frame, Path(tmp))}
    usable = frame["usable"].to_numpy(bool)
    residual = frame["pitch_residual_deg"].to_numpy()[usable]
    rms = float((residual ** 2).mean() ** 0.5) if residual.size else float("nan")
    simulated = frame[[c for c in SIMULATED_COLUMNS if c in frame.columns]]
    yield dg.Output(simulated, output_name="simulated_pitch", metadata={
        **time_span(frame["time"].to_numpy()), "usable rows": int(usable.sum()),
        "calibration version": str(calibration["version"])})
    yield dg.Output(frame, output_name="residuals", metadata={
        **time_span(frame["time"].to_numpy()), "usable rows": int(usable.sum()),
        "fault rows": int(frame["fault"].sum()), "fault episodes": int(frame.loc[frame["fault"].astype(bool), "episode"].nunique()),
        "pitch residual RMS, usable [deg]": rms, "figures": figures_markdown(figures)})
