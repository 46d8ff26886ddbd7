"""Calibration of the predictive distribution across runs (notebook 08), from the
``calibration`` block and the NLL-by-horizon figures of each run's ``metrics.json``
(:mod:`gava_lab.metrics.calibration`): ellipse coverage against horizon beside the share a
calibrated Gaussian puts there, and reliability diagrams of the maneuver probabilities; and,
for the evals of runs with a post-hoc calibration (``calibrated`` block,
:mod:`gava_lab.metrics.recalibration`), raw against calibrated coverage, NLL and ECE."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from gava_lab.data.prediction import HORIZONS_S, horizon_column
from gava_lab.metrics.recalibration import CONFORMAL_LEVELS
from gava_lab.metrics.calibration import SIGMA_LEVELS, expected_coverage
from gava_lab.reporting.palette import colour
from gava_lab.reporting.plots import ci_phrase, legend_outside
from gava_lab.results import NO_CI, SHARE_CI
from gava_lab.runs import RunDir

HEADS = {"lat": "lateral", "lon": "longitudinal"}


def coverage_columns(level: int) -> list[str]:
    return [horizon_column(h, f"calibration/coverage_{level}sigma") for h in HORIZONS_S]


def coverage_figure(summary: pd.DataFrame, title: str = ""):
    """Coverage against horizon, one panel per sigma level: one line per (dataset, model) of a
    ``results.summarize`` frame over the coverage columns, 95% CI bars where n > 1 (the
    ``_lo``/``_hi`` bounds of ``results.share_ci``), and the calibrated share dashed (black); with
    several datasets each has its own line style, and the lines are nudged apart in time."""
    fig, axes = plt.subplots(1, len(SIGMA_LEVELS), figsize=(5.2 * len(SIGMA_LEVELS) + 1.5, 3.6), squeeze=False)
    several = summary["dataset"].nunique() > 1
    line_style = dict(zip(summary["dataset"].unique(), ["-", "--", ":", "-."] * len(summary)))  # one per dataset
    nudge = 0.05 * (np.arange(len(summary)) - (len(summary) - 1) / 2)  # (rows,) s: bars side by side
    for ax, level in zip(axes[0], SIGMA_LEVELS):
        columns = coverage_columns(level)
        for row, (_, r) in enumerate(summary.iterrows()):
            values = np.array([r.get(c, np.nan) for c in columns], dtype=float)
            bounds = np.array([[r.get(f"{c}_lo", np.nan) for c in columns], [r.get(f"{c}_hi", np.nan) for c in columns]],
                              dtype=float)
            below_above = np.clip([values - bounds[0], bounds[1] - values], 0, None)  # (2, horizon)
            label = f"{r['model']} [{r['dataset']}]" if several else str(r["model"])
            ax.errorbar(np.asarray(HORIZONS_S) + nudge[row], values,
                        yerr=below_above if np.isfinite(bounds).any() else None, marker="o",
                        linestyle=line_style[r["dataset"]], color=colour(r["model"]), capsize=3,
                        label=f"{label} (n = {int(r['n'])})")
        target = expected_coverage(level)
        ax.axhline(target, color="black", linestyle="--", linewidth=1.0, label="calibrated Gaussian")
        ax.set(xlabel="horizon (s)", ylabel=f"share inside the {level}-sigma ellipse", ylim=(0, 1.02),
               xticks=list(HORIZONS_S), title=f"{level}-sigma coverage (calibrated: {100 * target:.1f}%)")
        ax.grid(alpha=0.3)
    legend_outside(axes[0, -1])
    scope = ci_phrase(summary)
    scope = scope if scope == NO_CI else f"{scope}, {SHARE_CI}"
    fig.suptitle(title or f"Ellipse coverage ({scope}); above the line: too wide, below: too narrow", fontsize=10)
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


# the region each method calls "k sigma" per level k: raw ellipses, the variance-scaled ones, the
# isotonic map's calibrated 39.3% / 86.5% regions (columns of a ``results.collect`` frame)
RECALIBRATION_METHODS = {"raw": "calibration", "variance scaling": "calibrated/variance_scaling",
                         "isotonic": "calibrated/isotonic"}
METHOD_STYLES = {"raw": ":", "variance scaling": "--", "isotonic": "-"}


def calibrated_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows of a ``results.collect(..., include_evals=True)`` frame whose run scored a
    post-hoc calibration, with a ``label``: the run directory's name and the dataset."""
    column = horizon_column(1, "calibrated/isotonic/coverage_1sigma")
    if frame.empty or column not in frame:
        return frame.iloc[0:0].assign(label=[])
    runs = frame[frame[column].notna()].copy()
    runs["label"] = [f"{Path(d).name} [{dataset}]" for d, dataset in zip(runs["run_dir"], runs["dataset"])]
    return runs.reset_index(drop=True)


def recalibration_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per run and method: coverage of the 1- and 2-sigma regions at 1-5 s, the mean
    |coverage - level| over the levels 0.05-0.95 at 1 and 5 s, the mixture NLL (raw; variance
    scaling: the calibrated density) and the ECE of both heads (raw; calibrated: tempered), and
    for the conformal regions their coverage at 80% and 95%."""
    rows = []
    for _, r in runs.iterrows():
        for method, prefix in RECALIBRATION_METHODS.items():
            row = {"run": r["label"], "method": method}
            for level in SIGMA_LEVELS:
                row.update({f"{level}σ {h} s": r.get(horizon_column(h, f"{prefix}/coverage_{level}sigma"))
                            for h in HORIZONS_S})
            gap = "calibrated/raw" if method == "raw" else prefix
            row.update({f"gap {h} s": r.get(horizon_column(h, f"{gap}/level_gap")) for h in (1, 5)})
            if method != "isotonic":
                nll = "nll_mixture" if method == "raw" else f"{prefix}/nll_mixture"
                row["NLL"] = r.get(nll)
                row.update({f"ECE {head}": r.get(f"calibration/{head}/ece" if method == "raw"
                                                 else f"calibrated/{head}/ece") for head in HEADS})
            rows.append(row)
        row = {"run": r["label"], "method": "conformal"}
        for level in CONFORMAL_LEVELS:
            name = round(100 * level)
            row.update({f"{name}% {h} s": r.get(horizon_column(h, f"calibrated/conformal/coverage_{name}"))
                        for h in HORIZONS_S})
        rows.append(row)
    return pd.DataFrame(rows)


def recalibration_figure(runs: pd.DataFrame, title: str = ""):
    """Coverage against horizon, raw (dotted), variance-scaled (dashed) and isotonic (solid), one
    panel per sigma level, and the conformal regions' at 80% and 95%; one colour per run, the
    target level as a black line."""
    panels = [*SIGMA_LEVELS, "conformal"]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels) + 2.0, 3.8), squeeze=False)
    colours = plt.get_cmap("tab10").colors
    for ax, panel in zip(axes[0], panels):
        for i, (_, r) in enumerate(runs.iterrows()):
            colour_ = colours[i % len(colours)]
            if panel == "conformal":
                for level, style in zip(CONFORMAL_LEVELS, ("--", "-")):
                    name = round(100 * level)
                    values = [r.get(horizon_column(h, f"calibrated/conformal/coverage_{name}")) for h in HORIZONS_S]
                    ax.plot(HORIZONS_S, values, style, marker="o", color=colour_, label=f"{r['label']}, {name}%")
                continue
            for method, prefix in RECALIBRATION_METHODS.items():
                values = [r.get(horizon_column(h, f"{prefix}/coverage_{panel}sigma")) for h in HORIZONS_S]
                ax.plot(HORIZONS_S, values, METHOD_STYLES[method], marker="o", color=colour_,
                        label=f"{r['label']}, {method}")
        targets = CONFORMAL_LEVELS if panel == "conformal" else (expected_coverage(panel),)
        for target in targets:
            ax.axhline(target, color="black", linewidth=1.0)
        name = "conformal regions (80%, 95%)" if panel == "conformal" else (
            f"{panel}-sigma region (nominal {100 * expected_coverage(panel):.1f}%)")
        ax.set(xlabel="horizon (s)", ylabel="share of test positions inside", ylim=(0, 1.02),
               xticks=list(HORIZONS_S), title=name)
        ax.grid(alpha=0.3)
    legend_outside(axes[0, -1])
    handles = [plt.Line2D([], [], color="grey", linestyle=style, label=method) for method, style in METHOD_STYLES.items()]
    axes[0, 0].legend(handles=handles, fontsize=7, loc="lower right", title="method", title_fontsize=7)
    fig.suptitle(title or "Post-hoc calibration fitted on validation, scored on test: raw against calibrated",
                 fontsize=10)
    fig.tight_layout()
    return fig
