"""One runner for the chain of stages: log identity → tables → calibration and diagnosis → residuals →
pooled classifiers.

Each stage is one function of the stage before; the command line (`lrauv-fdd diagnose`, `evaluate`,
`score`) and the Dagster assets call these same functions, so there is one path for the data.
`evaluate_archive` runs the chain over a whole archive with a cache under ``data_dir``: ``tables/``
(Parquet), ``calibration/<mission>/<key>/<mission>.calibration.yaml`` (the key hashes the tables' content but
for the catalogue's labels, which calibration never reads, the calibration settings and the vehicle files, so
a rerun on unchanged data, or with a corrected catalogue, reuses every calibration),
``vehicles/<vehicle>/<key>/`` (the structure of a vehicle whose file's model fails its logs, identified from all
of them together, `archive_vehicle`), ``residuals/<mission>.parquet``, ``figures/``. A mission that fails at any
stage is reported in one line and left out; the others finish.
"""
from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from pipeline.archive import (
    LogIdentity,
    MissionTables,
    build_tables,
    find_fault_catalogue,
    identify_log,
    ingest_logs,
    log_entry,
    read_log,
    read_syslog,
    read_tables,
    scan_archive,
)
from pipeline.archive.discover import FaultInterval, LogEntry, sha256_of
from pipeline.archive.grid import CATALOGUE_COLUMNS
from pipeline.archive.store import METADATA_NAME, table_paths
from pipeline.atomic import atomic_path
from pipeline.calibration import Calibration
from pipeline.calibration_labels import (
    comparison_summary,
    heldout_pitch_rmse_deg,
    mission_comparison,
    residual_separation,
)
from pipeline.calibration_settings import CalibrationSettings, default_settings_path, load_calibration_settings
from pipeline.classify.figures import mission_figures, roc_figure
from pipeline.classify.indicators import training_set
from pipeline.classify.pooled import (
    ClassifierEvaluation,
    ClassifierFit,
    evaluate_classifier,
    fit_classifier,
    prospective_evaluation,
)
from pipeline.classify.registry import ClassifierRun, load_model, log_classifier, ui_command
from pipeline.classify.residuals import mission_residuals
from pipeline.classify.scoring import score_frame
from pipeline.classify.settings import ClassifierSettings, load_classifier_settings
from pipeline.diagnose import Diagnosis, PreparedLog, diagnose_prepared, prepare_log, vehicle_structure
from pipeline.diagnose.structure import write_identified_vehicle
from pipeline.errors import ArchiveError, CalibrationError, LrauvFddError
from pipeline.package import code_version as current_code_version
from pipeline.structure_settings import StructureSettings, default_structure_path, load_structure_settings
from pipeline.vehicle.config import VehicleConfig, default_vehicle_path, load_vehicle_config, vehicle_for


# --- the stages ----------------------------------------------------------------------------------------


def mission_vehicle(log_vehicle: str | None, explicit: str | Path | None = None) -> VehicleConfig:
    """The configuration a log is simulated with: ``explicit`` when given, else the shipped
    ``configs/vehicles/<vehicle>.yaml`` of the vehicle that flew it, else the baseline Tethys."""
    if explicit is not None:
        return load_vehicle_config(explicit)
    return vehicle_for(log_vehicle, load_vehicle_config(default_vehicle_path()))


def tabulate(log: LogIdentity, vehicle: VehicleConfig, *, faults: Sequence[FaultInterval] = ()) -> MissionTables:
    """The log's state and control tables on the default grid, labelled by the catalogued ``faults`` and the
    CRITICAL lines of its syslog; speed from the propeller rate, where needed, by ``vehicle``'s advance ratio.
    The log is read with the checksum its identity already holds.

    Raises
    ------
    ArchiveError
        If the log cannot be read, or names another mission than its identity.
    """
    raw = read_log(log.path, vehicle=log.vehicle, sha256=log.sha256)
    if raw.mission.mission_id != log.mission_id:
        raise ArchiveError(log.path, f"the log reads as mission {raw.mission.mission_id}, "
                                     f"its archive entry as {log.mission_id}")
    return build_tables(raw, faults=list(faults), syslog_labels=read_syslog(log.syslog) if log.syslog else None,
                        speed_per_prop_rate=vehicle.coefficients.speed_per_prop_rate)


def calibrate(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings, *,
              code_version: str, excluded: np.ndarray | None = None,
              structure: StructureSettings | None = None) -> tuple[Diagnosis, Calibration]:
    """Diagnose the mission and take its calibrated model (`pipeline.diagnose.diagnose_prepared`). The fault
    catalogue is never read; ``excluded`` samples are ruled out beside (only `label_comparison` passes any).

    A ``vehicle`` whose file states the covariance of coefficients identified from logs (every identified file:
    `archive_vehicle`, ``diagnose --report``) is a vehicle's identified structure, and the log keeps it, adequate
    on it or not: its own log would identify a structure that absorbs its faults, and a classifier trained on the
    vehicle's missions would score it on another model. Only a file without one lets an inadequate log identify
    its structure."""
    (diagnosis,) = diagnose_prepared([prepare_log(tables, vehicle, settings, excluded=excluded)], vehicle, settings,
                                     structure, identify=vehicle.uncertainty is None)
    return diagnosis, diagnosis.calibration(code_version=code_version)


def calibrate_together(logs: Sequence[PreparedLog], vehicle: VehicleConfig, settings: CalibrationSettings, *,
                       code_version: str, structure: StructureSettings | None = None
                       ) -> list[tuple[Diagnosis, Calibration]]:
    """Diagnose prepared logs of one vehicle given together (`pipeline.diagnose.diagnose_prepared`): where
    the vehicle file's model is not adequate, their structure is identified jointly; a log whose model is
    adequate is diagnosed as by `calibrate`."""
    diagnoses = diagnose_prepared(logs, vehicle, settings, structure)
    return [(d, d.calibration(code_version=code_version)) for d in diagnoses]


def residuals(tables: MissionTables, vehicle: VehicleConfig, calibration: Calibration,
              settings: CalibrationSettings, classifier: ClassifierSettings) -> pd.DataFrame:
    """The calibrated model simulated over the whole mission, and its residuals (`mission_residuals`); the
    frame records the calibration it was simulated with (``attrs[METADATA_NAME]``: ``mission_id``,
    ``calibration_version``), which the classifiers log."""
    frame = mission_residuals(tables, calibration.vehicle_model(vehicle), calibration.extensions, settings,
                              classifier=classifier)
    frame.attrs[METADATA_NAME] = {"mission_id": calibration.mission, "calibration_version": calibration.version}
    return frame


@dataclass(frozen=True)
class PooledClassifier:
    """One indicator set's pooled classifier: the fit, its leave-one-mission-out evaluation, its MLflow run."""

    fit: ClassifierFit
    evaluation: ClassifierEvaluation
    run: ClassifierRun


def pooled_classifier(training: pd.DataFrame, indicator_set: str, settings: ClassifierSettings, *,
                      tracking_uri: str, experiment: str, code_version: str, figures_dir: Path,
                      tags: dict[str, str] | None = None,
                      lost_samples: int = 0) -> PooledClassifier:
    """Fit, evaluate leave-one-mission-out, log and register one classifier (champion alias as configured;
    an identical refit registers nothing, `log_classifier`). The calibration versions come with ``training``
    (`training_set`), the code version is logged beside them, ``tags`` on the run."""
    fit = fit_classifier(training, indicator_set, settings)
    evaluation = evaluate_classifier(training, indicator_set, settings, lost_samples=lost_samples, fitted=fit)
    run = log_classifier(fit, evaluation, tracking_uri=tracking_uri, experiment=experiment,
                         code_version=code_version, params={}, figures_dir=figures_dir, tags=tags,
                         settings=settings)
    return PooledClassifier(fit, evaluation, run)


# --- a whole archive -----------------------------------------------------------------------------------


def calibration_key(tables: MissionTables, vehicle: VehicleConfig, settings_path: Path, code_version: str,
                    excluded: np.ndarray | None = None) -> str:
    """Hex key of what a calibration depends on: the code that computes it (``code_version``,
    `pipeline.package.code_version`), the tables' content but for the catalogue's labels, the settings file,
    the structural catalogue and adequacy thresholds, the vehicle files, and the ``excluded`` samples when
    there are any (their key ends in ``-excluded``)."""
    digest = hashlib.sha256(code_version.encode())
    for frame in (tables.state.drop(columns=list(CATALOGUE_COLUMNS), errors="ignore"), tables.control):
        digest.update(pd.util.hash_pandas_object(frame, index=True).to_numpy().tobytes())
    for path in (settings_path, default_structure_path(), *vehicle.files):
        digest.update(Path(path).read_bytes())
    if excluded is None:
        return digest.hexdigest()[:16]
    digest.update(np.packbits(np.asarray(excluded, dtype=bool)).tobytes())
    return digest.hexdigest()[:16] + "-excluded"


def cached_calibration(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings,
                       cache_dir: Path, *, settings_path: Path, code_version: str,
                       excluded: np.ndarray | None = None, vehicle_file: VehicleConfig | None = None) -> Calibration:
    """The mission's calibrated model, from the cache when its key matches, else by `calibrate` on
    ``vehicle``; where ``vehicle`` derives from ``vehicle_file`` (`archive_vehicle`), the calibration is
    stored as one of ``vehicle_file`` (`Calibration.on_file`), and this log does not identify its structure
    again (the identified file states its covariance, `calibrate`): the vehicle's structure was identified from its other logs too, this one's own would absorb its
    faults (on the second-plant test archive, a mission with ten minutes of elevator lift at 15 % not adequate
    on the vehicle's structure took a lift slope of 2.10 from its own log, against 5.04 from all twelve and the
    plant's 4.13)."""
    mission = str(tables.metadata.get("mission_id", "mission"))
    folder = cache_dir / mission / calibration_key(tables, vehicle, settings_path, code_version, excluded)
    path = folder / f"{mission}.calibration.yaml"
    if path.exists():
        return Calibration.read(path)
    _, calibration = calibrate(tables, vehicle, settings, code_version=code_version, excluded=excluded)
    if vehicle_file is not None:
        calibration = calibration.on_file(vehicle_file, vehicle)
    calibration.write(folder)
    return calibration


def archive_vehicle(missions: Sequence[MissionTables], vehicle: VehicleConfig, settings: CalibrationSettings,
                    cache_dir: Path, *, settings_path: Path, code_version: str) -> Path | None:
    """The vehicle file with its structure identified from these missions' logs together
    (`pipeline.diagnose.vehicle_structure`), from the cache when its key matches; None where the vehicle
    file's model fits every log well enough to need none. A log without a window of normal flight is left
    out (its own calibration reports it).

    Cached as ``<vehicle>/<key>/<vehicle>.identified.yaml`` (`write_identified_vehicle`: ``base:`` the
    vehicle file, every value with the logs and its interval), or a ``file-model-kept`` marker; the key
    hashes every mission's calibration key, so a new log or changed settings identify it again."""
    ordered = sorted(missions, key=lambda t: str(t.metadata.get("mission_id", "")))
    digest = hashlib.sha256()
    for key in sorted(calibration_key(t, vehicle, settings_path, code_version) for t in ordered):
        digest.update(key.encode())
    folder = cache_dir / vehicle.name / digest.hexdigest()[:16]
    identified, kept = folder / f"{vehicle.name}.identified.yaml", folder / "file-model-kept"
    if identified.exists() or kept.exists():
        return identified if identified.exists() else None
    prepared = []
    for tables in ordered:
        try:
            prepared.append(prepare_log(tables, vehicle, settings))
        except CalibrationError:
            continue
    identification = vehicle_structure(prepared, vehicle, settings)
    folder.mkdir(parents=True, exist_ok=True)
    if identification is None:
        with atomic_path(kept) as tmp:
            tmp.write_text(f"none of {len(prepared)} logs is fitted decisively badly by {vehicle.files[-1]}: "
                           "its structure is kept\n")
        return None
    return write_identified_vehicle(identification, vehicle, identified)


def label_comparison(tables: MissionTables, vehicle: VehicleConfig, calibration: Calibration, frame: pd.DataFrame,
                     settings: CalibrationSettings, classifier: ClassifierSettings, cache_dir: Path, *,
                     settings_path: Path, code_version: str,
                     vehicle_file: VehicleConfig | None = None) -> dict[str, Any] | None:
    """The label-free ``calibration`` of a mission beside one calibrated with its catalogued fault samples ruled
    out (`pipeline.calibration_labels`), ``frame`` being the label-free residuals; None without catalogued faults
    (the labelled calibration would be the same computation). The labelled calibration is cached as the other."""
    catalogued = tables.state["fault"].to_numpy(bool)
    if not catalogued.any():
        return None
    labelled = cached_calibration(tables, vehicle, settings, cache_dir, settings_path=settings_path,
                                  code_version=code_version, excluded=catalogued, vehicle_file=vehicle_file)
    free_windows, labelled_windows = prepare_log(tables, vehicle, settings), prepare_log(tables, vehicle, settings,
                                                                                        excluded=catalogued)
    rmse = tuple(heldout_pitch_rmse_deg(c, vehicle, labelled_windows, settings) for c in (calibration, labelled))
    separation = (residual_separation(frame),
                  residual_separation(residuals(tables, vehicle, labelled, settings, classifier)))
    return mission_comparison(calibration, labelled, catalogued=catalogued, windows_label_free=free_windows.windows,
                              usable=free_windows.data.usable, heldout_rmse_deg=rmse,
                              heldout_windows=int(labelled_windows.windows.heldout_starts.size),
                              separation=separation)


def current_tables(entry: LogEntry, tables_dir: Path, catalogue: Path | None) -> MissionTables | None:
    """The stored tables of a log when they are still its tables, else None (ingest again).

    Checked: the pair is complete (`read_tables`), it came from this log's path and content (SHA-256 in the
    tables' metadata) and from this code (`pipeline.package.code_version`), and it is newer than everything else
    it depends on (the fault catalogue, the syslog).
    """
    state_path, control_path = table_paths(tables_dir, entry.mission_id)
    if not state_path.exists() or not control_path.exists():
        return None
    try:
        tables = read_tables(state_path, control_path)
    except ArchiveError:
        return None
    source = tables.metadata["source"]
    labels = [p for p in (catalogue, entry.syslog) if p is not None]
    written = min(state_path.stat().st_mtime, control_path.stat().st_mtime)
    if (source.get("sha256") != sha256_of(entry.path) or Path(source["path"]).resolve() != entry.path.resolve()
            or tables.metadata.get("code_version") != current_code_version()
            or any(p.stat().st_mtime > written for p in labels)):
        return None
    return tables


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


def one_line(exc: BaseException) -> str:
    """A stage's error as one line; anything else says it was unexpected."""
    text = str(exc) if isinstance(exc, LrauvFddError) else f"unexpected {type(exc).__name__}: {exc}"
    return " ".join(text.split())


def _archive_vehicles(ingested: Sequence[tuple[LogEntry, MissionTables]], default_vehicle: VehicleConfig,
                      settings: CalibrationSettings, cache_dir: Path, settings_path: Path,
                      code_version: str, failed: list[dict[str, str]], bar: "_Progress"
                      ) -> tuple[dict[str, tuple[VehicleConfig, VehicleConfig | None]], dict[str, dict[str, Any]]]:
    """Every mission's vehicle for calibration: its vehicle file, or that file with the structure identified from
    all of the vehicle's missions in the archive (`archive_vehicle`), with the file it derives from (None for
    the file itself); and per vehicle what was done. A structural fit that fails is reported (stage ``vehicle
    structure``) and the file's model is used."""
    groups: dict[tuple, tuple[VehicleConfig, list[str], list[MissionTables]]] = {}
    for entry, tables in ingested:
        vehicle = vehicle_for(entry.vehicle, default_vehicle)
        group = groups.setdefault(vehicle.key, (vehicle, [], []))
        group[1].append(entry.mission_id)
        group[2].append(tables)
    vehicles, structures = {}, {}
    for vehicle, missions, tables in groups.values():
        chosen, summary = (vehicle, None), {"missions": len(missions), "identified": None}
        try:
            identified = archive_vehicle(tables, vehicle, settings, cache_dir, settings_path=settings_path,
                                         code_version=code_version)
        except Exception as exc:  # noqa: BLE001 - the missions are still calibrated, on the vehicle file
            failed.append({"mission": vehicle.name, "stage": "vehicle structure", "error": one_line(exc)})
            bar.line(f"{vehicle.name}: vehicle structure FAILED: {one_line(exc)}")
            identified = None
        if identified is not None:
            chosen = (load_vehicle_config(identified), vehicle)
            summary["identified"] = str(identified)
            bar.line(f"{vehicle.name}: structure identified from its {len(missions)} missions together: {identified}")
        structures[vehicle.name] = summary
        vehicles.update(dict.fromkeys(missions, chosen))
    return vehicles, structures


def evaluate_archive(archive_root: str | Path, *, faults: str | Path | None = None, data_dir: str | Path,
                     vehicle: str | Path | None = None, tracking_uri: str | None = None, progress: bool = True,
                     settings: ClassifierSettings | None = None, calibration_settings: str | Path | None = None,
                     experiment: str | None = None, compare_labels: bool = False) -> dict[str, Any]:
    """Evaluate every mission of an archive and fit, evaluate and register the pooled classifiers.

    Each mission is calibrated on its vehicle's file, or, where that model fits the vehicle's logs decisively
    badly, on the structure identified from all of them together (`archive_vehicle`); no label is read.

    Parameters
    ----------
    archive_root : str or Path
        Archive to search for logs (`discover_logs`).
    faults : str or Path, optional
        Fault catalogue CSV (default: the archive's own, `find_fault_catalogue`).
    data_dir : str or Path
        Folder for tables, calibrations, residuals and figures (see the module docstring).
    vehicle : str or Path, optional
        Default vehicle YAML; a mission whose vehicle has ``<name>.yaml`` beside it uses that.
    tracking_uri : str, optional
        MLflow store (default `ClassifierSettings.tracking_uri`).
    progress : bool
        Report mission by mission on stderr (a tqdm bar on a terminal).
    compare_labels : bool
        Calibrate every mission with catalogued faults a second time, with those samples ruled out, and set it
        beside the label-free calibration that is used (`label_comparison`): about doubles their calibration.

    Returns
    -------
    dict
        ``{"classifiers": {set: evaluation JSON + "run"}, "prospective": {set: evaluation JSON + "splits",
        "skipped"}, "missions": N, "failed": [{"mission", "stage", "error"}], "vehicle_structures":
        {vehicle: {"missions", "identified": the identified vehicle file or None}}, "tracking_uri": ...,
        "mlflow_ui": ...}``; every evaluation JSON has ``lost_samples``, the usable samples of missions
        whose residuals had a non-finite indicator (they fail at the ``residuals`` stage). With
        ``compare_labels``, ``"calibration_labels"`` (`pipeline.calibration_labels.comparison_summary`); a
        comparison that fails is reported in ``failed`` (stage ``label comparison``) and loses no mission.
    """
    settings = settings or load_classifier_settings()
    root, data_dir = Path(archive_root), Path(data_dir)
    tables_dir = data_dir / "tables"
    catalogue = Path(faults) if faults is not None else find_fault_catalogue(root)
    default_vehicle = load_vehicle_config(vehicle or default_vehicle_path())
    settings_path = Path(calibration_settings) if calibration_settings else default_settings_path()
    calibration_settings_ = load_calibration_settings(settings_path)
    tracking_uri = tracking_uri or settings.tracking_uri()
    code_version = current_code_version()
    scan = scan_archive(root)
    bar = _Progress(len(scan.entries), progress)
    frames, vehicles, lost, compared, without_faults = [], {}, 0, [], []
    failed = [{"mission": c.mission_id, "stage": "discover", "error": str(c)} for c in scan.conflicts]
    for conflict in scan.conflicts:
        bar.line(f"{conflict.mission_id}: SKIPPED: {conflict}")
    ingested: list[tuple[LogEntry, MissionTables]] = []
    for entry in scan.entries:
        try:
            tables = current_tables(entry, tables_dir, catalogue)
            if tables is None:
                outcome = ingest_logs([entry.path], tables_dir, faults_csv=catalogue)[0]
                if not outcome.ok:
                    raise ArchiveError(entry.path, (outcome.error or "ingestion failed").removeprefix(f"{entry.path}: "))
                tables = read_tables(*outcome.outputs)
        except Exception as exc:  # noqa: BLE001 - one failing mission must not lose the others
            failed.append({"mission": entry.mission_id, "stage": "ingest", "error": one_line(exc)})
            bar.step(entry.mission_id, f"FAILED (ingest): {one_line(exc)}")
            continue
        ingested.append((entry, tables))
    mission_vehicles, structures = _archive_vehicles(ingested, default_vehicle, calibration_settings_,
                                                     data_dir / "vehicles", settings_path, code_version, failed, bar)
    for entry, tables in ingested:
        mission_vehicle_, vehicle_file = mission_vehicles[entry.mission_id]
        try:
            stage = "calibration"
            calibration = cached_calibration(tables, mission_vehicle_, calibration_settings_, data_dir / "calibration",
                                             settings_path=settings_path, code_version=code_version,
                                             vehicle_file=vehicle_file)
            stage = "residuals"
            frame = residuals(tables, mission_vehicle_, calibration, calibration_settings_, settings)
            try:  # a usable sample with a non-finite indicator fails its mission, named, and is counted lost
                training_set([frame], settings)
            except LrauvFddError:
                lost += int(frame["usable"].sum())
                raise
            with atomic_path(data_dir / "residuals" / f"{entry.mission_id}.parquet") as tmp:
                frame.to_parquet(tmp)
            mission_figures(frame, data_dir / "figures")
        except Exception as exc:  # noqa: BLE001 - one failing mission must not lose the others
            message = one_line(exc)
            failed.append({"mission": entry.mission_id, "stage": stage, "error": message})
            bar.step(entry.mission_id, f"FAILED ({stage}): {message}")
            continue
        frames.append(frame)
        vehicles[entry.mission_id] = entry.vehicle or "unknown"
        usable = frame["usable"].to_numpy(bool)
        bar.step(entry.mission_id, f"calibration {calibration.version}, {int(usable.sum())} usable samples, "
                                   f"{int(frame['fault'].to_numpy()[usable].sum())} catalogued fault samples")
        if compare_labels:
            try:
                comparison = label_comparison(tables, mission_vehicle_, calibration, frame, calibration_settings_,
                                              settings, data_dir / "calibration", settings_path=settings_path,
                                              code_version=code_version, vehicle_file=vehicle_file)
            except Exception as exc:  # noqa: BLE001 - a failed check is reported; the mission stays evaluated
                failed.append({"mission": entry.mission_id, "stage": "label comparison", "error": one_line(exc)})
                bar.line(f"{entry.mission_id}: label comparison FAILED: {one_line(exc)}")
                continue
            if comparison is None:
                without_faults.append(entry.mission_id)
            else:
                compared.append(comparison)
                bar.line(f"{entry.mission_id}: causes label-free {comparison['causes']['label_free']}, labelled "
                         f"{comparison['causes']['labelled']}; held-out RMSE change "
                         f"{comparison['heldout_rmse_change_deg']:+.3f} deg")
    bar.close()
    result: dict[str, Any] = {"classifiers": {}, "prospective": {}, "missions": len(frames), "failed": failed,
                              "vehicle_structures": structures, "tracking_uri": tracking_uri,
                              "mlflow_ui": ui_command(tracking_uri)}
    if compare_labels:
        result["calibration_labels"] = comparison_summary(compared, without_faults)
    if not frames:
        return result
    training = training_set(frames, settings)
    evaluations = []
    for indicator_set in settings.indicator_sets:
        try:
            pooled = pooled_classifier(training, indicator_set, settings, tracking_uri=tracking_uri,
                                       experiment=experiment or settings.mlflow.experiment,
                                       code_version=code_version,
                                       figures_dir=data_dir / "figures", lost_samples=lost)
        except LrauvFddError as exc:
            result["classifiers"][indicator_set] = {"error": one_line(exc)}
            bar.line(f"classifier {indicator_set}: FAILED: {one_line(exc)}")
            continue
        evaluation, run = pooled.evaluation, pooled.run
        evaluations.append(evaluation)
        summary = evaluation.as_json()
        summary["coefficients"] = pooled.fit.coefficients.to_dict(orient="records")
        summary["run"] = run.as_json()
        result["classifiers"][indicator_set] = summary
        try:
            prospective, splits = prospective_evaluation(training, indicator_set, settings, vehicles)
            result["prospective"][indicator_set] = {**prospective.as_json(), **splits}
            ahead = f"{prospective.auc:.4f}"
        except LrauvFddError as exc:
            result["prospective"][indicator_set] = {"error": one_line(exc)}
            ahead = f"FAILED: {one_line(exc)}"
        low, high = summary["auc_ci95"]
        bar.line(f"classifier {indicator_set}: LOMO AUC {evaluation.auc:.4f} [{low:.3f}, {high:.3f}], in-fold TPR "
                 f"{evaluation.in_fold['tpr']:.3f} at FPR {evaluation.in_fold['fpr']:.4f}, prospective AUC "
                 f"{ahead}; version {run.version}"
                 f"{' @' + settings.mlflow.champion_alias if run.champion and not run.reused else ' ' + run.role_text()}")
    if evaluations:
        roc_figure(evaluations, data_dir / "figures" / "roc.png")
    return result


def score_log(log_path: str | Path, model_uri: str, *, vehicle: str | Path | None = None,
              calibration: str | Path | None = None, tracking_uri: str | None = None,
              settings: ClassifierSettings | None = None, trust_local_model: bool = False) -> pd.DataFrame:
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
        A ``<mission>.calibration.yaml``; without it the log is calibrated first, as every log is: without a
        catalogue, faulty windows left out by their own residual. On a ``vehicle`` file with its structure
        identified (``diagnose --report``, or the archive's ``vehicles/<vehicle>/<key>/``), the log keeps that
        structure, adequate on it or not.
    tracking_uri : str, optional
        Store holding the model (default `ClassifierSettings.tracking_uri`).
    trust_local_model : bool
        Load ``model_uri`` also when it is a local path (`load_model`: unpickling can run code).

    Returns
    -------
    pandas.DataFrame
        ``time`` [s since 1970], ``fault_probability`` (NaN where the sample is not usable), ``usable``.
    """
    settings = settings or load_classifier_settings()
    results = load_model(model_uri, tracking_uri or settings.tracking_uri(), trust_local=trust_local_model)
    log = identify_log(log_entry(log_path))
    mission_vehicle_ = mission_vehicle(log.vehicle, vehicle)
    tables = build_tables(read_log(log.path, sha256=log.sha256), faults=[],
                          speed_per_prop_rate=mission_vehicle_.coefficients.speed_per_prop_rate)
    calibration_settings = load_calibration_settings()
    if calibration is not None:
        model = Calibration.read(calibration)
    else:
        _, model = calibrate(tables, mission_vehicle_, calibration_settings, code_version=current_code_version())
    frame = residuals(tables, mission_vehicle_, model, calibration_settings, settings)
    return score_frame(frame, results, settings)
