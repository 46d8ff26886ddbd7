"""Calibration of the predictive distribution across runs (notebook 08), from the
``calibration`` block and the NLL-by-horizon figures of each run's ``metrics.json``
(:mod:`gava_lab.metrics.calibration`): ellipse coverage against horizon beside the share a
calibrated Gaussian puts there, and reliability diagrams of the maneuver probabilities."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from gava_lab.data.prediction import HORIZONS_S, horizon_column
from gava_lab.metrics.calibration import SIGMA_LEVELS, expected_coverage
from gava_lab.reporting.palette import colour
from gava_lab.reporting.plots import ci_phrase, legend_outside
from gava_lab.runs import RunDir

HEADS = {"lat": "lateral", "lon": "longitudinal"}


def coverage_columns(level: int) -> list[str]:
    return [horizon_column(h, f"calibration/coverage_{level}sigma") for h in HORIZONS_S]


def coverage_figure(summary: pd.DataFrame, title: str = ""):
    """Coverage against horizon, one panel per sigma level: one line per (dataset, model) of a
    ``results.summarize`` frame over the coverage columns, 95% CI bars where n > 1, and the
    calibrated share dashed."""
    fig, axes = plt.subplots(1, len(SIGMA_LEVELS), figsize=(5.2 * len(SIGMA_LEVELS) + 1.5, 3.6), squeeze=False)
    several = summary["dataset"].nunique() > 1
    for ax, level in zip(axes[0], SIGMA_LEVELS):
        columns = coverage_columns(level)
        for _, r in summary.iterrows():
            values = np.array([r.get(c, np.nan) for c in columns], dtype=float)
            half = np.array([r.get(f"{c}_ci95", np.nan) for c in columns], dtype=float)
            label = f"{r['model']} [{r['dataset']}]" if several else str(r["model"])
            ax.errorbar(HORIZONS_S, values, yerr=half if np.isfinite(half).any() else None, marker="o",
                        color=colour(r["model"]), capsize=3, label=f"{label} (n = {int(r['n'])})")
        target = expected_coverage(level)
        ax.axhline(target, color="black", linestyle="--", linewidth=1.0, label="calibrated Gaussian")
        ax.set(xlabel="horizon (s)", ylabel=f"share inside the {level}-sigma ellipse", ylim=(0, 1.02),
               xticks=list(HORIZONS_S), title=f"{level}-sigma coverage (calibrated: {100 * target:.1f}%)")
        ax.grid(alpha=0.3)
    legend_outside(axes[0, -1])
    fig.suptitle(title or f"Ellipse coverage ({ci_phrase(summary)}); above the line: too wide, below: too narrow",
                 fontsize=10)
    fig.tight_layout()
    return fig


def reliability(runs: pd.DataFrame) -> pd.DataFrame:
    """Reliability bins pooled over the runs of each (dataset, model) of a ``collect`` frame:
    columns dataset, model, head, bin, confidence (mean top-class probability), accuracy,
    count, runs. Runs without the block are skipped."""
    rows = []
    for _, r in runs.iterrows():
        block = (((RunDir(r["run_dir"]).metrics.get("models") or {}).get(r["model"]) or {}).get("calibration") or {})
        for head in HEADS:
            bins = (block.get(head) or {}).get("reliability")
            if not bins:
                continue
            for b, (conf, acc, count) in enumerate(zip(bins["confidence"], bins["accuracy"], bins["count"])):
                rows.append({"dataset": r["dataset"], "model": r["model"], "head": head, "bin": b, "count": count,
                             "conf_sum": (conf or 0.0) * count, "correct": (acc or 0.0) * count, "run": r["run_dir"]})
    if not rows:
        return pd.DataFrame(columns=["dataset", "model", "head", "bin", "confidence", "accuracy", "count", "runs"])
    frame = pd.DataFrame(rows)
    pooled = frame.groupby(["dataset", "model", "head", "bin"], sort=False).agg(
        count=("count", "sum"), conf_sum=("conf_sum", "sum"), correct=("correct", "sum"), runs=("run", "nunique"))
    pooled = pooled.reset_index()
    pooled["confidence"] = pooled["conf_sum"] / pooled["count"].where(pooled["count"] > 0)
    pooled["accuracy"] = pooled["correct"] / pooled["count"].where(pooled["count"] > 0)
    return pooled[["dataset", "model", "head", "bin", "confidence", "accuracy", "count", "runs"]]


def reliability_figure(pooled: pd.DataFrame, title: str = ""):
    """Reliability diagrams (accuracy against confidence of the top class), one panel per
    maneuver head, one line per (dataset, model); marker area by the bin's share of samples."""
    fig, axes = plt.subplots(1, len(HEADS), figsize=(5.0 * len(HEADS) + 1.5, 4.0), squeeze=False)
    several = pooled["dataset"].nunique() > 1
    for ax, (head, name) in zip(axes[0], HEADS.items()):
        ax.plot([0, 1], [0, 1], color="black", linestyle="--", linewidth=1.0, label="calibrated")
        part = pooled[(pooled["head"] == head) & (pooled["count"] > 0)]
        for (dataset, model), group in part.groupby(["dataset", "model"], sort=False):
            share = group["count"] / group["count"].sum()
            label = f"{model} [{dataset}]" if several else str(model)
            ax.plot(group["confidence"], group["accuracy"], color=colour(model), linewidth=1.0,
                    label=f"{label} ({int(group['runs'].max())} run(s))")
            ax.scatter(group["confidence"], group["accuracy"], s=10 + 300 * share, color=colour(model), alpha=0.7)
        ax.set(xlim=(0, 1.02), ylim=(0, 1.02), xlabel="predicted probability of the top class",
               ylabel="share correct", title=f"{name} maneuver")
        ax.grid(alpha=0.3)
    legend_outside(axes[0, -1])
    fig.suptitle(title or "Reliability of the maneuver probabilities (bins pooled over runs)", fontsize=10)
    fig.tight_layout()
    return fig
