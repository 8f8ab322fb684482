"""The ``lrauv-fdd`` command line.

Every stage's error (`pipeline.errors.LrauvFddError`) is printed as one line on stderr with exit status 2.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Sequence

from pipeline.errors import LrauvFddError, SimulationError
from pipeline.package import code_version, package_version
from pipeline.vehicle.config import default_vehicle_path, load_vehicle_config
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions


def _parse_extensions(pairs: Sequence[str]) -> ModelExtensions:
    known = {spec.name for spec in CATALOGUE}
    values: dict[str, float] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or name not in known:
            raise SimulationError("--set", f"expected NAME=VALUE with NAME one of {sorted(known)}, got {pair!r}")
        try:
            values[name] = float(text)
        except ValueError:
            raise SimulationError("--set", f"{name}: {text!r} is not a number") from None
    try:
        return ModelExtensions.from_units(values)
    except ValueError as exc:
        raise SimulationError("--set", str(exc)) from None


def _cmd_simulate(args: argparse.Namespace) -> int:
    from pipeline import manoeuvres
    from pipeline.simulate import DEFAULT_FORCED_STATES, simulate
    from pipeline.trajectory import summarise_trajectory, trajectory_frame, write_trajectory

    vehicle = load_vehicle_config(args.vehicle)
    vc = vehicle.coefficients
    if args.script:
        manoeuvre = manoeuvres.script_manoeuvre(vc, args.script, args.dt)
    elif args.yoyo:
        manoeuvre = manoeuvres.yoyo_manoeuvre(vc, args.duration, args.dt)
    else:
        manoeuvre = manoeuvres.constant_manoeuvre(vc, args.duration, args.dt, elevator_deg=args.elevator,
                                                  rudder_deg=args.rudder, speed=args.speed,
                                                  mass_position=args.mass_position)
    extensions = _parse_extensions(args.set)
    forced = DEFAULT_FORCED_STATES if args.force_speed else ()
    x0 = manoeuvre.measured[0].copy()
    states = simulate(vehicle, manoeuvre.controls, x0, extensions=extensions, measured=manoeuvre.measured,
                      forced_states=forced)
    frame = trajectory_frame(manoeuvre.time, states, manoeuvre.controls)
    print(summarise_trajectory(frame))
    if args.out:
        write_trajectory(frame, args.out)
        print(f"wrote {len(frame)} samples to {args.out}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from pipeline.demo import run_demo

    run_demo(load_vehicle_config(args.vehicle))
    print("\nA whole archive: `lrauv-fdd synth ARCHIVE` then `lrauv-fdd evaluate ARCHIVE`, or the Dagster main job "
          "(`python -m assets.main_job`, README command one).")
    return 0


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive number")
    return value


def _cmd_ingest(args: argparse.Namespace) -> int:
    from pipeline.archive import ingest_logs

    outcomes = ingest_logs(args.logs, args.out, vehicle=args.vehicle, grid_s=args.grid, max_gap_s=args.max_gap,
                           faults_csv=args.faults)
    for outcome in outcomes:
        if outcome.ok:
            print(f"{outcome.mission_id}: {outcome.outputs[0]} {outcome.outputs[1]}")
        else:
            print(f"lrauv-fdd: error: {outcome.error}", file=sys.stderr)
    failed = sum(not o.ok for o in outcomes)
    print(f"ingested {len(outcomes) - failed} of {len(outcomes)} logs into {args.out}")
    return 2 if failed else 0


def _cmd_diagnose(args: argparse.Namespace) -> int:
    from pipeline.archive import identify_log, log_entry
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import prepare_log
    from pipeline.diagnose.report import write_json, write_report
    from pipeline.diagnose.static_trim import TEST_KINDS, load_static_trim_settings, static_trim
    from pipeline.diagnose.structure import write_identified_vehicle
    from pipeline.errors import CalibrationError
    from pipeline.runner import calibrate_together, mission_vehicle, tabulate

    settings = load_calibration_settings(args.settings)
    # Logs are grouped by the vehicle configuration they are simulated with: where a vehicle's model fails,
    # its logs identify its structure together; logs of different vehicles are never identified jointly.
    groups: dict[tuple, tuple] = {}
    paths: dict[str, str] = {}  # mission id -> the log given
    results, failed = [], 0
    for path in args.logs:
        try:
            log = identify_log(log_entry(path))
            vehicle = mission_vehicle(log.vehicle, args.vehicle)
            tables = tabulate(log, vehicle)  # no catalogue: calibration leaves faulty windows out by their residual
            prepared = prepare_log(tables, vehicle, settings)
        except CalibrationError as refusal:  # no window of normal flight: what kind of test, what it identifies
            try:
                trim = static_trim(tables, vehicle, load_static_trim_settings(), refusal=str(refusal))
            except LrauvFddError as exc:
                print(f"lrauv-fdd: error: {exc}", file=sys.stderr)
                failed += 1
                continue
            results.append(trim.as_json())
            print(f"{trim.mission}: {TEST_KINDS[trim.test_kind]}; " + (trim.why_not or "static trim: " + ", ".join(
                f"{e.name} {e.value:.4g} {e.unit} [{e.ci95[0]:.4g}, {e.ci95[1]:.4g}]" for e in trim.estimates)))
            continue
        except LrauvFddError as exc:
            print(f"lrauv-fdd: error: {exc}", file=sys.stderr)
            failed += 1
            continue
        groups.setdefault(vehicle.key, (vehicle, []))[1].append(prepared)
        paths[prepared.data.mission] = str(path)
    for vehicle, prepared in groups.values():
        try:
            diagnosed = calibrate_together(prepared, vehicle, settings, code_version=code_version())
        except LrauvFddError as exc:
            print(f"lrauv-fdd: error: {exc}", file=sys.stderr)
            failed += len(prepared)
            continue
        identified_file = None
        for diagnosis, calibration in diagnosed:
            summary = diagnosis.as_json()
            held = summary["heldout"]
            rmse = (held.get("pitch_rmse_deg_before", 0.0), held.get("pitch_rmse_deg_after", 0.0))
            if not all(math.isfinite(value) for value in rmse):  # a NaN RMSE is never a result
                print(f"lrauv-fdd: error: {paths.get(summary['mission'], summary['mission'])}: held-out pitch RMSE is not finite ({rmse[0]} -> "
                      f"{rmse[1]} deg): the simulation or the log holds non-finite values", file=sys.stderr)
                failed += 1
                continue
            results.append(summary)
            named = ", ".join(f"{c['name']} {c['estimate']:.3g} {c['unit']}" for c in summary["causes"]) or "nothing beyond noise"
            gain = (f"held-out pitch RMSE {held['pitch_rmse_deg_before']:.2f} -> {held['pitch_rmse_deg_after']:.2f} deg"
                    if "pitch_rmse_deg_before" in held else "no window held out")
            untested = ", ".join(a["name"] for a in summary["absorbed_by_structure"])
            untested = f"; untested, taken in by the structure identified with this log: {untested}" if untested else ""
            print(f"{summary['mission']}: {summary['windows_used']} windows; model {summary['adequacy']['verdict']}; "
                  f"causes: {named}{untested}; {gain}")
            if args.report:
                args.report.mkdir(parents=True, exist_ok=True)
                if diagnosis.structure is not None and identified_file is None:
                    identified_file = write_identified_vehicle(
                        diagnosis.structure, diagnosis.base_vehicle,
                        args.report / f"{diagnosis.base_vehicle.name}.identified.yaml")
                    print(f"{vehicle.name}: identified vehicle file {identified_file}")
                write_report(diagnosis, args.report)
                calibration.write(args.report)
    if args.json:
        write_json(results, args.json)
    return 2 if failed else 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from pipeline.synth import demo_definition_path, synthesise_archive

    missions = synthesise_archive(args.definition or demo_definition_path(), args.out, seed=args.seed)
    for mission in missions:
        faults = ", ".join(sorted({f.fault.kind for f in mission.faults})) or "no faults"
        print(f"{mission.mission_id}: {mission.log_path} ({faults})")
    print(f"synthesised {len(missions)} missions into {args.out} (fault catalogue {args.out / 'faults.csv'}; "
          f"the truth of the hidden effects is in {args.out / 'truth'}, which the pipeline never reads)")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import json

    from pipeline.atomic import atomic_path
    from pipeline.classify.registry import ClassifierRun
    from pipeline.classify.settings import load_classifier_settings
    from pipeline.runner import evaluate_archive

    settings = load_classifier_settings(args.classifiers) if args.classifiers else None
    result = evaluate_archive(args.archive, faults=args.faults, data_dir=args.data, vehicle=args.vehicle,
                              tracking_uri=args.tracking_uri, settings=settings, compare_labels=args.compare_labels)
    for name, summary in result["classifiers"].items():
        if "error" in summary:
            print(f"{name}: error: {summary['error']}")
            continue
        kinds = ", ".join(f"{k} {v:.3f}" for k, v in summary["per_kind_auc"].items())
        print(f"{name}: LOMO AUC {summary['auc']:.4f}; TPR {summary['tpr']:.3f} at FPR {summary['fpr']:.4f} "
              f"(p >= {summary['threshold']:.3g}); per kind: {kinds}; version {summary['run']['version']}"
              f" {ClassifierRun(**summary['run']).role_text()}")
    for failure in result["failed"]:
        print(f"lrauv-fdd: error: {failure['mission']} ({failure['stage']}): {failure['error']}", file=sys.stderr)
    if "calibration_labels" in result:
        labels = result["calibration_labels"]
        print(f"calibration without labels: {labels['same_causes']} of {labels['missions']} missions with catalogued "
              f"faults name the causes the labelled calibration names; held-out pitch RMSE changes by at most "
              f"{labels['max_heldout_rmse_change_deg']:.3f} deg; fault/normal residual separation at least "
              f"{labels['min_separation_ratio']:.2f} of the labelled one")
    print(f"evaluated {result['missions']} missions, {len(result['failed'])} failed; see the runs with: "
          f"{result['mlflow_ui']}")
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(result, indent=1, default=float))
    classifier_failed = any("error" in summary for summary in result["classifiers"].values())
    return 2 if result["failed"] or classifier_failed else 0


def _cmd_score(args: argparse.Namespace) -> int:
    from pipeline.runner import score_log

    frame = score_log(args.log, args.model, vehicle=args.vehicle, calibration=args.calibration,
                      tracking_uri=args.tracking_uri, trust_local_model=args.trust_local_model)
    usable = frame["usable"]
    print(f"{args.log}: {int(usable.sum())} usable samples, fault probability max "
          f"{frame['fault_probability'].max():.3f}, above 0.5 for {int((frame['fault_probability'] >= 0.5).sum())}")
    if args.out:
        from pipeline.atomic import atomic_path

        with atomic_path(args.out) as tmp:
            frame.to_csv(tmp, index=False)
        print(f"wrote {len(frame)} samples to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lrauv-fdd", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    commands = parser.add_subparsers(dest="command", required=True)

    sim = commands.add_parser("simulate", help="simulate a constant-input or scripted manoeuvre")
    sim.add_argument("--vehicle", type=Path, default=default_vehicle_path(), help="vehicle YAML")
    sim.add_argument("--duration", type=float, default=600.0, help="duration [s] (default 600)")
    sim.add_argument("--dt", type=float, default=0.4, help="time step [s] (default 0.4)")
    sim.add_argument("--elevator", type=float, default=0.0, help="constant elevator angle [deg]")
    sim.add_argument("--rudder", type=float, default=0.0, help="constant rudder angle [deg]")
    sim.add_argument("--speed", type=float, default=1.0, help="speed [m/s]; thrust balances drag at it")
    sim.add_argument("--mass-position", type=float, default=0.0, help="battery position [m], + forward")
    sim.add_argument("--yoyo", action="store_true", help="scripted open-loop yo-yo instead of constant inputs")
    sim.add_argument("--script", type=Path, help="CSV script with columns time, elevator_deg, rudder_deg, "
                                                  "speed, mass_position")
    sim.add_argument("--force-speed", action="store_true",
                     help="force u (and p, φ) from the script, as the reference's partial simulation")
    sim.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="a model extension, e.g. elevator_offset=1.5 (deg); repeatable")
    sim.add_argument("--out", type=Path, help="write the trajectory (.csv or .parquet)")
    sim.set_defaults(handler=_cmd_simulate)

    ingest = commands.add_parser("ingest", help="LRAUV logs (.nc4 or unserialize CSV) to Parquet state/control tables")
    ingest.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    ingest.add_argument("--out", type=Path, required=True, help="output folder")
    ingest.add_argument("--vehicle", help="vehicle name for logs whose path and attributes name none")
    ingest.add_argument("--faults", type=Path, help="fault catalogue CSV (mission,start,end,kind,note)")
    ingest.add_argument("--grid", type=_positive, default=0.4, help="grid step [s] (default 0.4)")
    ingest.add_argument("--max-gap", type=_positive, default=5.0,
                        help="longest gap interpolated across [s] (default 5); longer gaps are invalid")
    ingest.set_defaults(handler=_cmd_ingest)

    diag = commands.add_parser("diagnose", help="calibrate and diagnose mission logs: what the model gets wrong, and why")
    diag.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    diag.add_argument("--vehicle", type=Path, help="vehicle YAML (default: the log's vehicle if configured, else Tethys)")
    diag.add_argument("--settings", type=Path, help="calibration settings YAML (default configs/calibration.yaml)")
    diag.add_argument("--json", type=Path, help="write one JSON object per log (a list) to this file")
    diag.add_argument("--report", type=Path, help="folder for the Markdown report, figures and calibrated model")
    diag.set_defaults(handler=_cmd_diagnose)

    synth = commands.add_parser("synth", help="synthesise an archive of LRAUV missions with hidden effects and faults")
    synth.add_argument("out", type=Path, help="archive root to write")
    synth.add_argument("--definition", type=Path, help="archive definition YAML (default configs/demo_archive.yaml)")
    synth.add_argument("--seed", type=int, help="override the definition's seed")
    synth.set_defaults(handler=_cmd_synth)

    evaluate = commands.add_parser("evaluate", help="calibrate every mission of an archive, fit and evaluate the "
                                                    "pooled fault classifiers, register them in MLflow")
    evaluate.add_argument("archive", type=Path, help="archive root")
    evaluate.add_argument("--faults", type=Path, help="fault catalogue CSV (default: the archive's faults.csv)")
    evaluate.add_argument("--json", type=Path, help="write the evaluation of every classifier to this file")
    evaluate.add_argument("--data", type=Path, default=Path("data"),
                          help="data folder for tables, calibrations, residuals and figures (default ./data)")
    evaluate.add_argument("--vehicle", type=Path, help="default vehicle YAML (default configs/vehicles/tethys.yaml)")
    evaluate.add_argument("--tracking-uri", help="MLflow store (default configs/classifiers.yaml, or "
                                                 "$LRAUV_FDD_MLFLOW_URI)")
    evaluate.add_argument("--classifiers", type=Path, help="classifier settings YAML (default configs/classifiers.yaml)")
    evaluate.add_argument("--compare-labels", action="store_true",
                          help="also calibrate every mission with catalogued faults with them ruled out, and report "
                               "beside the label-free calibration that is used (about doubles their calibration time)")
    evaluate.set_defaults(handler=_cmd_evaluate)

    score = commands.add_parser("score", help="fault probability over time of one log under a registered classifier")
    score.add_argument("log", type=Path, metavar="LOG")
    score.add_argument("--model", required=True, help="model URI, e.g. models:/lrauv-fault-simulated@champion")
    score.add_argument("--out", type=Path, help="write time, fault_probability, usable to this CSV")
    score.add_argument("--trust-local-model", action="store_true",
                       help="also load --model from a local path (unpickling runs whatever code it holds)")
    score.add_argument("--calibration", type=Path, help="the log's calibration YAML (default: calibrate the log)")
    score.add_argument("--vehicle", type=Path, help="vehicle YAML (default: the log's vehicle, else Tethys); an "
                                                    "identified file's structure is kept")
    score.add_argument("--tracking-uri", help="MLflow store (default configs/classifiers.yaml, or "
                                              "$LRAUV_FDD_MLFLOW_URI)")
    score.set_defaults(handler=_cmd_score)

    demo = commands.add_parser("demo", help="the model and simulator checked against the reference, in seconds")
    demo.add_argument("--vehicle", type=Path, default=default_vehicle_path(), help="vehicle YAML")
    demo.set_defaults(handler=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except LrauvFddError as exc:
        print(f"lrauv-fdd: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
