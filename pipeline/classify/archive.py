"""A whole archive, end to end: ingestion → calibration → residuals → pooled classifiers → MLflow; and the
scoring of one log with a registered model.

Under ``data_dir``: ``tables/`` (Parquet), ``calibration/<mission>/<key>/<mission>.calibration.yaml`` (the
key hashes the tables' content, the calibration settings and the vehicle files, so a rerun on unchanged
data reuses every calibration), ``residuals/<mission>.parquet``, ``figures/``. A mission that fails at
any stage is reported in one line and left out; the others finish.
"""
from __future__ import annotations

import hashlib
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.archive import (
    build_tables,
    discover_logs,
    find_fault_catalogue,
    ingest_logs,
    read_log,
    read_tables,
)
from pipeline.archive.tables import MissionTables, table_paths
from pipeline.atomic import atomic_path
from pipeline.calibrate import CalibrationSettings, default_settings_path, load_calibration_settings
from pipeline.classify.figures import mission_figures, roc_figure
from pipeline.classify.indicators import indicator_frame, training_set
from pipeline.classify.pooled import evaluate_classifier, fit_classifier
from pipeline.classify.registry import load_model, log_classifier, model_columns, ui_command
from pipeline.classify.residuals import mission_residuals
from pipeline.classify.settings import ClassifierSettings, load_classifier_settings
from pipeline.diagnose import diagnose_mission, load_calibrated_model, write_calibrated_model
from pipeline.errors import LrauvFddError
from pipeline.vehicle.config import VehicleConfig, default_vehicle_path, load_vehicle_config, vehicle_for
from pipeline.vehicle.extensions import ModelExtensions


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("lrauv-fdd")
    except PackageNotFoundError:
        return "unknown"


def calibration_key(tables: MissionTables, vehicle: VehicleConfig, settings_path: Path) -> str:
    """Hex key of what a calibration depends on: the tables' content, the settings file, the vehicle files."""
    digest = hashlib.sha256()
    for frame in (tables.state, tables.control):
        digest.update(pd.util.hash_pandas_object(frame, index=True).to_numpy().tobytes())
    for path in (settings_path, *vehicle.files):
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()[:16]


def calibrated_extensions(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings,
                          cache_dir: Path, *, settings_path: Path, code_version: str) -> tuple[ModelExtensions, dict]:
    """The mission's calibrated model, from the cache when its key matches, else by `diagnose_mission`."""
    mission = str(tables.metadata.get("mission_id", "mission"))
    folder = cache_dir / mission / calibration_key(tables, vehicle, settings_path)
    path = folder / f"{mission}.calibration.yaml"
    if not path.exists():
        write_calibrated_model(diagnose_mission(tables, vehicle, settings), folder, code_version=code_version)
    return load_calibrated_model(path)


class _Progress:
    """A tqdm bar on a terminal, plain lines otherwise, nothing when disabled."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.enabled = enabled
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="mission", file=sys.stderr)
        self.total, self.done = total, 0

    def line(self, text: str) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    def step(self, mission: str, text: str) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(mission)
            self.bar.update(1)
        self.line(f"[{self.done}/{self.total}] {mission}: {text}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _one_line(exc: BaseException) -> str:
    text = str(exc) if isinstance(exc, LrauvFddError) else f"unexpected {type(exc).__name__}: {exc}"
    return " ".join(text.split())


def evaluate_archive(archive_root: str | Path, *, faults: str | Path | None = None, data_dir: str | Path,
                     vehicle: str | Path | None = None, tracking_uri: str | None = None, progress: bool = True,
                     settings: ClassifierSettings | None = None, calibration_settings: str | Path | None = None,
                     experiment: str | None = None) -> dict[str, Any]:
    """Evaluate every mission of an archive and fit, evaluate and register the pooled classifiers.

    Parameters
    ----------
    archive_root : str or Path
        Archive to search for logs (`discover_logs`).
    faults : str or Path, optional
        Fault catalogue CSV (default: the archive's own, `find_fault_catalogue`).
    data_dir : str or Path
        Folder for tables, calibrations, residuals and figures (see the module docstring).
    vehicle : str or Path, optional
        Default vehicle YAML; a mission whose vehicle has ``configs/vehicles/<name>.yaml`` uses that.
    tracking_uri : str, optional
        MLflow store (default `ClassifierSettings.tracking_uri`).
    progress : bool
        Report mission by mission on stderr (a tqdm bar on a terminal).

    Returns
    -------
    dict
        ``{"classifiers": {set: evaluation JSON + "run"}, "missions": N, "failed": [{"mission", "stage",
        "error"}], "tracking_uri": ..., "mlflow_ui": ...}``.
    """
    settings = settings or load_classifier_settings()
    root, data_dir = Path(archive_root), Path(data_dir)
    tables_dir = data_dir / "tables"
    catalogue = Path(faults) if faults is not None else find_fault_catalogue(root)
    default_vehicle = load_vehicle_config(vehicle or default_vehicle_path())
    settings_path = Path(calibration_settings) if calibration_settings else default_settings_path()
    calibration = load_calibration_settings(settings_path)
    tracking_uri = tracking_uri or settings.tracking_uri()
    code_version = _package_version()
    entries = discover_logs(root)
    bar = _Progress(len(entries), progress)
    frames, versions, failed = [], {}, []
    for entry in entries:
        stage = "ingest"
        try:
            state_path, control_path = table_paths(tables_dir, entry.mission_id)
            newest = max([entry.path.stat().st_mtime] + ([catalogue.stat().st_mtime] if catalogue else []))
            if not control_path.exists() or control_path.stat().st_mtime < newest:
                outcome = ingest_logs([entry.path], tables_dir, faults_csv=catalogue)[0]
                if not outcome.ok:
                    raise _Failed(outcome.error or f"{entry.path}: ingestion failed")
            tables = read_tables(state_path, control_path)
            mission_vehicle = vehicle_for(entry.vehicle, default_vehicle)
            stage = "calibration"
            extensions, document = calibrated_extensions(tables, mission_vehicle, calibration,
                                                         data_dir / "calibration", settings_path=settings_path,
                                                         code_version=code_version)
            stage = "residuals"
            frame = mission_residuals(tables, mission_vehicle, extensions, calibration, classifier=settings)
            with atomic_path(data_dir / "residuals" / f"{entry.mission_id}.parquet") as tmp:
                frame.to_parquet(tmp)
            mission_figures(frame, data_dir / "figures")
        except Exception as exc:  # noqa: BLE001 - one failing mission must not lose the others
            message = _one_line(exc)
            failed.append({"mission": entry.mission_id, "stage": stage, "error": message})
            bar.step(entry.mission_id, f"FAILED ({stage}): {message}")
            continue
        frames.append(frame)
        versions[entry.mission_id] = document["version"]
        usable = frame["usable"].to_numpy(bool)
        bar.step(entry.mission_id, f"calibration {document['version']}, {int(usable.sum())} usable samples, "
                                   f"{int(frame['fault'].to_numpy()[usable].sum())} catalogued fault samples")
    bar.close()
    result: dict[str, Any] = {"classifiers": {}, "missions": len(frames), "failed": failed,
                              "tracking_uri": tracking_uri, "mlflow_ui": ui_command(tracking_uri)}
    if not frames:
        return result
    training = training_set(frames, settings)
    evaluations = []
    for indicator_set in settings.indicator_sets:
        try:
            fit = fit_classifier(training, indicator_set, settings)
            evaluation = evaluate_classifier(training, indicator_set, settings)
            run = log_classifier(fit, evaluation, tracking_uri=tracking_uri,
                                 experiment=experiment or str(settings.mlflow["experiment"]),
                                 params={"calibration_versions": versions, "code_version": code_version,
                                         "missions": sorted(versions)},
                                 figures_dir=data_dir / "figures", settings=settings)
        except LrauvFddError as exc:
            result["classifiers"][indicator_set] = {"error": _one_line(exc)}
            bar.line(f"classifier {indicator_set}: FAILED: {_one_line(exc)}")
            continue
        evaluations.append(evaluation)
        summary = evaluation.as_json()
        summary["coefficients"] = fit.coefficients.to_dict(orient="records")
        summary["run"] = run.as_json()
        result["classifiers"][indicator_set] = summary
        bar.line(f"classifier {indicator_set}: LOMO AUC {evaluation.auc:.4f}, TPR {evaluation.at_fpr_limit.tpr:.3f} "
                 f"at FPR {evaluation.at_fpr_limit.fpr:.4f}; version {run.version}"
                 f"{' @' + str(settings.mlflow['champion_alias']) if run.champion else ' (challenger)'}")
    if evaluations:
        roc_figure(evaluations, data_dir / "figures" / "roc.png")
    return result


class _Failed(LrauvFddError):
    def __init__(self, message: str) -> None:
        Exception.__init__(self, message)


def score_log(log_path: str | Path, model_uri: str, *, vehicle: str | Path | None = None,
              calibration: str | Path | None = None, tracking_uri: str | None = None,
              settings: ClassifierSettings | None = None) -> pd.DataFrame:
    """Fault probability over time of one log under a logged or registered classifier.

    Parameters
    ----------
    log_path : str or Path
        An LRAUV log (``.nc4`` or ``unserialize`` CSV); no fault catalogue is read.
    model_uri : str
        e.g. ``models:/lrauv-fault-simulated@champion``.
    vehicle : str or Path, optional
        Vehicle YAML (default: the log's vehicle if configured, else Tethys).
    calibration : str or Path, optional
        A ``<mission>.calibration.yaml``; without it the log is calibrated first (`diagnose_mission`,
        robust loss, with no catalogue to leave faults out).
    tracking_uri : str, optional
        Store holding the model (default `ClassifierSettings.tracking_uri`).

    Returns
    -------
    pandas.DataFrame
        ``time`` [s since 1970], ``fault_probability`` (NaN where the sample is not usable), ``usable``.
    """
    settings = settings or load_classifier_settings()
    results = load_model(model_uri, tracking_uri or settings.tracking_uri())
    raw = read_log(log_path)
    tables = build_tables(raw, faults=[])
    default = load_vehicle_config(vehicle or default_vehicle_path())
    mission_vehicle = default if vehicle else vehicle_for(raw.mission.vehicle, default)
    calibration_settings = load_calibration_settings()
    if calibration is not None:
        extensions, _ = load_calibrated_model(calibration)
    else:
        extensions = diagnose_mission(tables, mission_vehicle, calibration_settings).extensions
    frame = mission_residuals(tables, mission_vehicle, extensions, calibration_settings, classifier=settings)
    return score_frame(frame, results, settings)


def score_frame(frame: pd.DataFrame, results: Any, settings: ClassifierSettings) -> pd.DataFrame:
    """Fault probability of every usable row of a residual frame under fitted logit ``results``."""
    from pipeline.classify.pooled import design_matrix

    indicators = indicator_frame(frame, settings)
    usable = frame["usable"].to_numpy(bool) & np.isfinite(indicators.to_numpy()).all(axis=1)
    probability = np.full(len(frame), np.nan)
    if usable.any():
        exog = design_matrix(indicators[usable], model_columns(results))
        probability[usable] = np.asarray(results.predict(exog), float)
    return pd.DataFrame({"time": frame["time"].to_numpy(float), "fault_probability": probability, "usable": usable})
