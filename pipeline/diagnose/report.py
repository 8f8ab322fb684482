"""The diagnosis as a person reads it: figures (PNG), a Markdown report, and the JSON contract."""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.atomic import atomic_path  # noqa: E402
from pipeline.diagnose.analysis import WindowResiduals, binned_means, cross_correlation  # noqa: E402

if TYPE_CHECKING:
    from pipeline.diagnose import Diagnosis


def regressor_figure(res: WindowResiduals, path: Path, title: str) -> None:
    """Binned pitch residual against every regressor, one panel each."""
    names = list(res.regressors)
    cols = 3
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    y = np.degrees(res.pitch).ravel()
    for ax, name in zip(axes.ravel(), names):
        centres, means, corr = binned_means(res.regressors[name].ravel(), y)
        ax.plot(centres, means, "o-")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(name)
        ax.set_ylabel("pitch residual [deg]")
        ax.set_title(f"r = {corr:+.2f}", fontsize=9)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)


def cross_correlation_figure(before: WindowResiduals, after: WindowResiduals, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for label, res in (("baseline", before), ("calibrated", after)):
        lags, xc = cross_correlation(res.pitch, res.elevator, int(round(10.0 / res.dt)))
        ax.plot(lags * res.dt, xc, label=label)
    ax.axvline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("lag of elevator behind residual [s]")
    ax.set_ylabel("cross-correlation")
    ax.legend()
    fig.tight_layout()
    _save(fig, path)


def residual_figure(before: WindowResiduals, after: WindowResiduals, path: Path, after_label: str = "calibrated") -> None:
    """Held-out pitch residual along the windows, before and after calibration."""
    fig, ax = plt.subplots(figsize=(9, 3.5))
    x = np.arange(before.pitch.size) * before.dt / 60.0
    ax.plot(x, np.degrees(before.pitch.ravel()), lw=0.7, label=f"baseline, RMSE {before.pitch_rmse_deg:.2f} deg")
    ax.plot(x, np.degrees(after.pitch.ravel()), lw=0.7, label=f"{after_label}, RMSE {after.pitch_rmse_deg:.2f} deg")
    ax.set_xlabel("held-out windows, concatenated [min]")
    ax.set_ylabel("observed - simulated pitch [deg]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _save(fig: plt.Figure, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)


def markdown(diagnosis: "Diagnosis", figures: dict[str, str]) -> str:
    d = diagnosis.as_json()
    envelope = diagnosis.envelope.sentence() if diagnosis.envelope is not None else ""
    lines = [f"# Diagnosis of {d['mission']}", "", diagnosis.adequacy.sentence(), "", *([envelope, ""] if envelope else []),
             f"Windows of normal flight used: {d['windows_used']} ({diagnosis.fit_windows} fitted, "
             f"{diagnosis.heldout_windows} held out); rejected: {dict(diagnosis.rejected) or 'none'}.", "",
             "## What the baseline model gets wrong", "",
             f"- pitch residual RMS {d['baseline']['pitch_rmse_deg']:.2f} deg, bias {diagnosis.baseline_bias_deg:+.2f} deg",
             f"- depth-rate residual RMS {d['baseline']['depth_rate_rmse_m_s']:.3f} m/s", "",
             f"![residual against regressors]({figures['regressors']})", "",
             "## Adequacy of the model", "",
             "| evidence | " + ("vehicle file's model | identified structure |" if diagnosis.adequacy.before_structure
                                else "value |"), "|---|---|" + ("---|" if diagnosis.adequacy.before_structure else "")]
    evidence = [e for e in (diagnosis.adequacy.before_structure, diagnosis.adequacy.evidence) if e is not None]
    for key, label in (("ljung_box_q_per_lag", "Ljung-Box Q per lag (held out)"), ("ljung_box_p", "Ljung-Box p"),
                       ("heldout_pitch_rmse_deg", "held-out pitch RMSE [deg]"), ("noise_floor_deg", "noise floor [deg]"),
                       ("rmse_to_noise", "RMSE / noise floor"),
                       ("speed_noise_m_s", "logged speed's noise [m/s]"),
                       ("noise_floor_with_speed_deg", "floor with the speed's noise [deg]"),
                       ("rmse_to_floor_with_speed", "RMSE / floor with the speed's noise"),
                       ("cv_to_in_sample", "CV / in-sample RMSE"),
                       ("at_bound", "estimates at a bound")):
        cells = [", ".join(e.as_json()[key]) or "none" if key == "at_bound" else f"{e.as_json()[key]:.3g}" for e in evidence]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if diagnosis.adequacy.before_structure is not None:
        lines += ["", f"The vehicle file's model was calibrated by {diagnosis.adequacy.before_structure_basis}."]
    if diagnosis.structure is not None:
        ident = d["structure_identifiability"]
        lines += ["", f"## Structure identified from {', '.join(ident['logs'])}", "",
                  "| coefficient | estimate | 95 % interval | prior (centre ± s.d.) |", "|---|---|---|---|"]
        for e in d["structure"]:
            flag = " (clipped)" if e["ci95_clipped"] else ""
            bound = " **at a bound**" if e["at_bound"] else ""
            lines.append(f"| `{e['name']}` | {e['estimate']:.4g} {e['unit']}{bound} | [{e['ci95'][0]:.4g}, "
                         f"{e['ci95'][1]:.4g}]{flag} | {e['prior']['centre']:.4g} ± {e['prior']['sd']:.3g} |")
        lines += ["", f"Directions the data determine (prior-scaled singular value ≥ the configured ratio): "
                      f"{len(ident['determined'])}."]
        for members, advice in ident["separating_data"].items():
            lines.append(f"- not told apart: {members}; would be separated by {advice}")
        for name, e in ident["effects_explained_by_structure"].items():
            lines.append(f"- `{name}` is explained by the structure together (multiple correlation "
                         f"{e['multiple_correlation']:.2f}, most with {', '.join(e['with'])}): not told apart from it")
    lines += ["", "## Causes named", ""]
    if d["causes"]:
        lines += ["| cause | estimate | 95 % interval | CV gain in pitch RMSE [deg] |", "|---|---|---|---|"]
        for c in d["causes"]:
            flag = " (clipped at a bound)" if c["ci95_clipped"] else ""
            lines.append(f"| `{c['name']}` | {c['estimate']:.4g} {c['unit']} | [{c['ci95'][0]:.4g}, "
                         f"{c['ci95'][1]:.4g}]{flag} | {c['cv_gain_pitch_rmse_deg']:.3f} |")
    elif d["within_uncertainty"] or d["at_bound"] or d["confounded_with_structure"] or d["absorbed_by_structure"]:
        lines.append("No cause named:")
    else:
        lines.append("Nothing beyond noise: no extension reduces the cross-validated error consistently.")
    for c in d["confounded_with_structure"]:
        lines.append(f"- `{c['name']}` ({c['estimate']:.4g} {c['unit']}) was selected, but this log does not tell it "
                     f"apart from the structure identified from it ({' ~ '.join(c['class'])}): not a cause.")
    for c in d["at_bound"]:
        lines.append(f"- `{c['name']}` was selected but sits at its bound ({c['estimate']:.4g} {c['unit']}): "
                     "evidence that the catalogue cannot explain the data, not a cause.")
    for c in d["within_uncertainty"]:
        lines.append(f"- `{c['name']}` was selected ({c['estimate']:.4g} {c['unit']}), but its 95 % interval "
                     f"[{c['ci95'][0]:.4g}, {c['ci95'][1]:.4g}] holds no effect once what no window shows is allowed "
                     "for (the log's timing, the pitch sensor's bias, the vehicle file's own uncertainty): not a cause.")
    own = f"{d['mission']}:"
    for a in d["absorbed_by_structure"]:
        others = " ~ ".join(m for m in a["class"] if m != own + a["name"])
        lines.append(f"- `{a['name']}` was not tested: the structure identified with this log ({others}) took in what "
                     "it would do, and the log cannot tell the two apart; neither named nor ruled out.")
    if d["absorbed_by_structure"]:
        lines.append("- Diagnosed on a vehicle file identified from other logs of this vehicle (`lrauv-fdd diagnose "
                     "--report` on those, then `--vehicle` with its file), each untested effect would be a departure "
                     "from them, and tested.")
    lines += ["", "Selection rounds (leave-one-window-out, blocked by window):", ""]
    lines += [f"- {s.candidate}: CV pitch RMSE {s.cv_pitch_rmse_deg:.3f} deg, t = {s.t_statistic:.1f}, "
              f"relative gain {s.relative_gain:.1%} — {('removed' if s.candidate.startswith('-') else 'kept') if s.accepted else 'stopped'}" for s in diagnosis.steps]
    if d["equivalence_classes"]:
        lines += ["", "## Not told apart by this mission", ""]
        for members in d["equivalence_classes"]:
            key = "+".join(sorted(members[:2]))
            lines.append(f"- {' ~ '.join(members)}: would be separated by "
                         f"{diagnosis.separating_advice.get(key, 'more varied manoeuvres')}")
    h = d["heldout"]
    lines += ["", "## Gain on held-out windows", ""]
    if "pitch_rmse_deg_before" not in h:
        lines += ["No window was held out: the gain cannot be measured on data the fit did not see.", ""]
        return "\n".join(lines)
    lines += [f"- pitch RMSE {h['pitch_rmse_deg_before']:.2f} → {h['pitch_rmse_deg_after']:.2f} deg; "
              f"max |error| {h['max_abs_error_deg_before']:.2f} → {h['max_abs_error_deg_after']:.2f} deg",
              f"- residual lag-1 autocorrelation {h['independence_before']['lag1_autocorrelation']:.3f} → "
              f"{h['independence_after']['lag1_autocorrelation']:.3f}; max |residual-elevator cross-correlation| "
              f"{h['independence_before']['max_abs_elevator_xcorr']:.3f} → {h['independence_after']['max_abs_elevator_xcorr']:.3f}",
              "", f"![held-out residuals]({figures['heldout']})", "",
              f"![cross-correlation]({figures['xcorr']})", ""]
    return "\n".join(lines)


def write_report(diagnosis: "Diagnosis", report_dir: Path) -> Path:
    """Figures and ``<mission>.md`` in ``report_dir``; returns the Markdown path."""
    report_dir.mkdir(parents=True, exist_ok=True)
    stem = diagnosis.mission
    figures = {"regressors": f"{stem}.regressors.png", "heldout": f"{stem}.heldout.png", "xcorr": f"{stem}.xcorr.png"}
    regressor_figure(diagnosis.baseline_residuals, report_dir / figures["regressors"],
                     f"{stem}: baseline pitch residual (observed - simulated)")
    if diagnosis.heldout_before is not None and diagnosis.heldout_after is not None:
        residual_figure(diagnosis.heldout_before, diagnosis.heldout_after, report_dir / figures["heldout"],
                        "structure identified, calibrated" if diagnosis.structure is not None else "calibrated")
        cross_correlation_figure(diagnosis.heldout_before, diagnosis.heldout_after, report_dir / figures["xcorr"])
    path = report_dir / f"{stem}.md"
    with atomic_path(path) as tmp:
        tmp.write_text(markdown(diagnosis, figures))
    return path


def write_json(objects: list[dict[str, Any]], path: Path) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(objects, indent=2))
