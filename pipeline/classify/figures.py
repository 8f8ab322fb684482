"""Figures: per mission like the reference's Figures 4 and 6, per classifier like Figures 7 and 8.

Every figure is drawn with matplotlib's Agg backend and written atomically as PNG.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
import pandas as pd

from pipeline.atomic import atomic_path

if TYPE_CHECKING:
    from pipeline.classify.pooled import ClassifierEvaluation, ClassifierFit

FAULT_COLOUR = "tab:orange"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    _pyplot().close(fig)
    return path


def mission_figures(residual_frame: pd.DataFrame, out_dir: str | Path) -> list[Path]:
    """Two PNGs of one mission's residual frame (`mission_residuals`).

    ``<mission>.profile.png`` (Figure 4): the depth profile against time and pitch against depth rate,
    catalogued fault samples in orange. ``<mission>.residual.png`` (Figure 6): the same two panels coloured by
    |pitch residual| [deg], catalogued faults ringed in orange.
    """
    plt = _pyplot()
    frame = residual_frame[residual_frame["usable"].to_numpy(bool)]
    mission = str(residual_frame["mission"].iloc[0]) if len(residual_frame) else "mission"
    hours = (frame["time"] - residual_frame["time"].min()) / 3600.0
    fault = frame["fault"].to_numpy(bool)
    out_dir = Path(out_dir)
    paths = []

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    left.plot(hours[~fault], frame["depth_m"][~fault], ".", ms=1, color="tab:blue", label="normal")
    left.plot(hours[fault], frame["depth_m"][fault], ".", ms=2, color=FAULT_COLOUR, label="catalogued fault")
    right.plot(frame["depth_rate_m_s"][~fault], frame["pitch_deg"][~fault], ".", ms=1, color="tab:blue")
    right.plot(frame["depth_rate_m_s"][fault], frame["pitch_deg"][fault], ".", ms=2, color=FAULT_COLOUR)
    _axes(left, right, mission, "depth profile and pitch against depth rate (cf. Figure 4)")
    left.legend(loc="lower right", markerscale=6, fontsize=8)
    paths.append(_save(fig, out_dir / f"{mission}.profile.png"))

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    error = frame["pitch_residual_deg"].abs().to_numpy()
    order = np.argsort(error)  # large residuals on top
    vmax = max(float(np.nanquantile(error, 0.999)), 1.0) if error.size else 1.0
    left.scatter(hours.to_numpy()[order], frame["depth_m"].to_numpy()[order], c=error[order], s=1, cmap="viridis",
                 vmin=0, vmax=vmax)
    points = right.scatter(frame["depth_rate_m_s"].to_numpy()[order], frame["pitch_deg"].to_numpy()[order],
                           c=error[order], s=1, cmap="viridis", vmin=0, vmax=vmax)
    for axis, x, y in ((left, hours, frame["depth_m"]), (right, frame["depth_rate_m_s"], frame["pitch_deg"])):
        axis.scatter(np.asarray(x)[fault], np.asarray(y)[fault], s=14, facecolors="none", edgecolors=FAULT_COLOUR,
                     linewidths=0.4, label="catalogued fault")
    _axes(left, right, mission, "|pitch residual| (cf. Figure 6)")
    fig.colorbar(points, ax=right, label="|observed - simulated pitch| [deg]")
    paths.append(_save(fig, out_dir / f"{mission}.residual.png"))
    return paths


def _axes(left, right, mission: str, title: str) -> None:
    left.set(xlabel="time since start [h]", ylabel="depth [m]")
    left.invert_yaxis()
    right.set(xlabel="depth rate [m/s, + down]", ylabel="pitch [deg, + nose up]")
    left.figure.suptitle(f"{mission}: {title}", fontsize=10)


def roc_figure(evaluations: Sequence["ClassifierEvaluation"], path: str | Path) -> Path:
    """ROC curves of out-of-fold scores (cf. Figure 8), each with its AUC and FPR-limit operating point."""
    plt = _pyplot()
    fig, axis = plt.subplots(figsize=(5.2, 5))
    for ev in evaluations:
        line, = axis.plot(ev.roc_fpr, ev.roc_tpr, label=f"{ev.indicator_set} (AUC {ev.auc:.4f})")
        axis.plot([ev.at_fpr_limit.fpr], [ev.at_fpr_limit.tpr], "o", color=line.get_color(), ms=4)
    axis.plot([0, 1], [0, 1], ":", color="grey")
    axis.set(xlabel="false positive rate FP/(FP+TN)", ylabel="true positive rate TP/(TP+FN)",
             title=f"ROC, {evaluations[0].scheme}" if evaluations else "ROC")
    axis.legend(loc="lower right", fontsize=8)
    return _save(fig, Path(path))


def sigmoid_figure(fit: "ClassifierFit", training: pd.DataFrame, path: str | Path, *, bins: int = 40) -> Path:
    """Fitted sigmoid against each indicator with binned data (cf. Figure 7).

    Each panel varies one indicator (the others at their median over normal samples) and shows, per bin
    of that indicator, the fraction of fault samples (dot area ∝ samples in the bin).
    """
    plt = _pyplot()
    columns = fit.columns
    fig, axes = plt.subplots(1, len(columns), figsize=(4.6 * len(columns), 4), squeeze=False)
    normal = training[training["fault"] == 0]
    for axis, column in zip(axes[0], columns):
        values = training[column].to_numpy(float)
        low, high = np.nanquantile(values, [0.001, 0.999]) if values.size else (0.0, 1.0)
        high = high if high > low else low + 1.0
        edges = np.linspace(low, high, bins + 1)
        which = np.clip(np.digitize(values, edges) - 1, 0, bins - 1)
        counts = np.bincount(which, minlength=bins)
        faults = np.bincount(which, weights=training["fault"].to_numpy(float), minlength=bins)
        centres = 0.5 * (edges[1:] + edges[:-1])
        seen = counts > 0
        axis.scatter(centres[seen], faults[seen] / counts[seen], s=4 + 60 * counts[seen] / counts.max(),
                     color="black", label="fault fraction per bin")
        grid = pd.DataFrame({c: np.full(200, float(normal[c].median()) if len(normal) else 0.0) for c in columns})
        grid[column] = np.linspace(low, high, 200)
        axis.plot(grid[column], fit.predict(grid), color="tab:blue", label="logistic fit (Eq. 2.15)")
        axis.set(xlabel=column, ylabel="p(fault)", ylim=(-0.05, 1.05))
        axis.legend(loc="center right", fontsize=7)
    fig.suptitle(f"{fit.indicator_set}: logit(y) ~ b0 + b.x, {len(fit.missions)} missions", fontsize=10)
    return _save(fig, Path(path))
