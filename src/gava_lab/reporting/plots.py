"""Plots over summaries (``results.summarize`` frames: ``<metric>``, ``<metric>_ci95``, ``n``).

Measured values are solid with 95% CI error bars, and without any bar where there is one seed
(labels then say :data:`gava_lab.results.NO_CI`); reported values from the paper are dashed with hollow
markers, so the two are never mistaken for each other. Colours come from
:mod:`gava_lab.reporting.palette` (fixed per model and variant); legends sit outside the axes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from gava_lab.data.prediction import RMSE_COLUMNS, column_horizon, horizon_column, horizon_label
from gava_lab.reporting.palette import colours
from gava_lab.results import NO_CI, ci_scope


def _ci(values) -> np.ndarray | None:
    """Error-bar half-widths; None (no bars at all) when no value has an interval."""
    arr = np.asarray(values, dtype=float)
    return arr if np.isfinite(arr).any() else None


def seeds_label(n) -> str:
    return NO_CI if int(n) <= 1 else f"n = {int(n)}"


def ci_phrase(summary: pd.DataFrame) -> str:
    """For figure titles: :func:`gava_lab.results.ci_scope` of the summary's groups."""
    return ci_scope(summary["n"] if "n" in summary else [])


def add_note(fig, note: str | None, width: int = 140):
    """``note`` (e.g. ``results.budget_note``) in small type under the figure; nothing for None."""
    if note:
        import textwrap

        fig.text(0.0, -0.02, textwrap.fill(note, width), ha="left", va="top", fontsize=7, style="italic")
    return fig


def legend_outside(ax, **kwargs) -> None:
    """The legend to the right of the axes, off the data."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


def table_figure(tables: Sequence[tuple[str, pd.DataFrame]], note: str | None = None):
    """Tables drawn as an image (for the README and docs): ``(title, frame)`` pairs stacked top
    to bottom, cells as text (NaN as ``-``), the header row shaded; ``note`` under the last."""
    from gava_lab.reporting.outputs import _cell

    heights = [len(frame) + 2 for _, frame in tables]
    width = max(1.1 * len(frame.columns) for _, frame in tables)
    fig, axes = plt.subplots(len(tables), 1, figsize=(max(width, 6.0), 0.28 * sum(heights)),
                             gridspec_kw={"height_ratios": heights}, squeeze=False)
    for ax, (title, frame) in zip(axes[:, 0], tables):
        ax.axis("off")
        cells = [[_cell(v, ".2f") for v in row] for row in frame.itertuples(index=False, name=None)]
        table = ax.table(cellText=cells, colLabels=[str(c) for c in frame.columns], loc="upper center",
                         cellLoc="center")
        table.auto_set_font_size(False)
        table.set_fontsize(8)
        table.auto_set_column_width(list(range(len(frame.columns))))
        table.scale(1.25, 1.3)
        for (row, _), cell in table.get_celld().items():
            if row == 0:
                cell.set_facecolor("#e8e8e8")
                cell.set_text_props(weight="bold")
        ax.set_title(title, fontsize=9, loc="left")
    fig.tight_layout()
    return add_note(fig, note)


def _horizon_panels(panels: list, metrics: Sequence[str]):
    """A row of RMSE-against-horizon axes, one per panel, and the horizons in seconds."""
    fig, axes = plt.subplots(1, max(len(panels), 1), figsize=(6.8 * max(len(panels), 1), 3.8), squeeze=False)
    return fig, axes[0], [column_horizon(m) for m in metrics]


def _draw_reported(ax, horizons, rows: pd.DataFrame, metrics: Sequence[str], hue: str, cmap: dict) -> None:
    for _, row in rows.iterrows():
        ax.plot(horizons, [row[m] for m in metrics], linestyle="--", marker="o", markerfacecolor="none",
                color=cmap[row[hue]], label=f"{row[hue]} (paper)")


def _finish_horizon_panels(fig, axes, panels: list, horizons, title: str | None):
    for ax, value in zip(axes, panels):
        ax.set_title(str(value))
        ax.set_xlabel("prediction horizon (s)")
        ax.set_ylabel("RMSE (m)")
        ax.set_xticks(horizons)
        ax.grid(alpha=0.3)
        legend_outside(ax)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def rmse_vs_horizon(
    summary: pd.DataFrame,
    reported: pd.DataFrame | None = None,
    hue: str = "model",
    panel: str = "dataset",
    reported_panel: str = "dataset",
    panel_map: dict | None = None,
    metrics: Sequence[str] = RMSE_COLUMNS,
    title: str | None = None,
):
    """RMSE against horizon, one panel per ``panel`` value of the measured summary.

    ``reported`` rows whose ``reported_panel`` equals ``panel_map[panel value]`` (or the value
    itself) and whose ``hue`` appears among the measured ones are drawn dashed.
    """
    panels = list(dict.fromkeys(summary[panel]))
    fig, axes, horizons = _horizon_panels(panels, metrics)
    cmap = colours(list(summary[hue]) + (list(reported[hue]) if reported is not None else []))
    for ax, value in zip(axes, panels):
        part = summary[summary[panel] == value]
        for _, row in part.iterrows():
            ax.errorbar(horizons, [row[m] for m in metrics], yerr=_ci([row[f"{m}_ci95"] for m in metrics]),
                        marker="o", capsize=3, color=cmap[row[hue]], label=f"{row[hue]} (ours, {seeds_label(row['n'])})")
        if reported is not None:
            paper_value = (panel_map or {}).get(value, value)
            rows = reported[(reported[reported_panel] == paper_value) & reported[hue].isin(set(part[hue]))]
            _draw_reported(ax, horizons, rows, metrics, hue, cmap)
    return _finish_horizon_panels(fig, axes, panels, horizons, title)


def reported_vs_horizon(reported: pd.DataFrame, models: Sequence[str] | None = None, title: str | None = None,
                        metrics: Sequence[str] = RMSE_COLUMNS):
    """The paper's numbers alone (dashed, hollow markers), one panel per dataset."""
    rows = reported if models is None else reported[reported["model"].isin(list(models))]
    panels = list(dict.fromkeys(rows["dataset"]))
    fig, axes, horizons = _horizon_panels(panels, metrics)
    cmap = colours(list(rows["model"]))
    for ax, dataset in zip(axes, panels):
        _draw_reported(ax, horizons, rows[rows["dataset"] == dataset], metrics, "model", cmap)
    return _finish_horizon_panels(fig, axes, panels, horizons, title)


def grouped_bars(
    summary: pd.DataFrame,
    x: str,
    hue: str,
    metric: str = "rmse_5s",
    ax=None,
    x_order: Sequence | None = None,
    reported: pd.DataFrame | None = None,
    ylabel: str | None = None,
    label_suffix: str = " (ours)",
):
    """Bars of ``metric`` per ``x`` value, one bar per ``hue`` value, with CI error bars;
    ``reported`` (same ``x``/``hue`` columns) adds hollow markers. Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 3.8))
    xs = list(x_order) if x_order is not None else list(dict.fromkeys(summary[x]))
    hues = list(dict.fromkeys(summary[hue]))
    cmap = colours(hues)
    width = 0.8 / max(len(hues), 1)
    for j, name in enumerate(hues):
        part = summary[summary[hue] == name].set_index(x)
        means = [float(part[metric].get(v, math.nan)) if v in part.index else math.nan for v in xs]
        cis = [float(part[f"{metric}_ci95"].get(v, math.nan)) if v in part.index else math.nan for v in xs]
        pos = np.arange(len(xs)) + (j - (len(hues) - 1) / 2) * width
        ax.bar(pos, means, width, yerr=_ci(cis), capsize=3 if _ci(cis) is not None else 0, color=cmap[name],
               label=f"{name}{label_suffix}")
        if reported is not None:
            rep = reported[reported[hue] == name].set_index(x)
            values = [float(rep[metric].get(v, math.nan)) if v in rep.index else math.nan for v in xs]
            ax.plot(pos, values, linestyle="none", marker="D", markerfacecolor="none", markeredgecolor="black",
                    label=f"{name} (paper)" if np.isfinite(values).any() else None)
    ax.set_xticks(np.arange(len(xs)), [str(v) for v in xs], rotation=0)
    ax.set_ylabel(ylabel or _metric_label(metric))
    ax.grid(axis="y", alpha=0.3)
    legend_outside(ax)
    return ax


def metric_vs(
    summary: pd.DataFrame,
    x: str,
    hue: str,
    metric: str = "rmse_5s",
    ax=None,
    xlabel: str | None = None,
    categorical: bool = False,
):
    """Lines of ``metric`` (with CI bars) against ``x`` per ``hue`` value. Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.8))
    cmap = colours(list(summary[hue]))
    order = list(dict.fromkeys(summary[x])) if categorical else sorted(set(summary[x]))
    for name, part in summary.groupby(hue, sort=False):
        part = part.set_index(x).reindex(order).dropna(subset=[metric])
        pos = [order.index(v) for v in part.index] if categorical else list(part.index)
        yerr = _ci(part[f"{metric}_ci95"]) if f"{metric}_ci95" in part else None
        ax.errorbar(pos, part[metric], yerr=yerr, marker="o", capsize=3, color=cmap[name], label=str(name))
    if categorical:
        ax.set_xticks(range(len(order)), [str(v) for v in order])
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel(_metric_label(metric))
    ax.grid(alpha=0.3)
    legend_outside(ax)
    return ax


def penetration_figure(by_model: pd.DataFrame, by_automation: pd.DataFrame, metric: str, ours: str = "GAVA"):
    """Two panels against the AV penetration rate: ``metric`` per model (``results.summarize`` by
    model and ``av_penetration``, the baselines tested in the same runs among them: each rate is
    its own simulation, so they show how hard its test set is), and ``ours`` per automation type
    of the target (``groups.summarize_by_group`` by model and ``av_penetration``)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    metric_vs(by_model, x="av_penetration", hue="model", metric=metric, ax=axes[0], xlabel="AV penetration rate")
    axes[0].set_title(f"every test target, {horizon_label(metric)}", fontsize=9)
    mine = by_automation[by_automation["model"] == ours] if len(by_automation) else by_automation
    if len(mine):
        metric_vs(mine, x="av_penetration", hue="group", metric=metric, ax=axes[1], xlabel="AV penetration rate")
        axes[1].set_title(f"{ours} by the target's automation type, {horizon_label(metric)}", fontsize=9)
    else:
        axes[1].set_axis_off()
    fig.suptitle(f"RMSE against AV penetration ({ci_phrase(by_model)})", fontsize=10)
    fig.tight_layout()
    return fig


def long_by_horizon(frame: pd.DataFrame, metrics: Sequence[str] = RMSE_COLUMNS) -> pd.DataFrame:
    """Stack the horizons of a summary: ``horizon`` (``'1 s'``...), ``value``, ``value_ci95``
    (NaN where the frame has no interval, e.g. reported numbers)."""
    parts = []
    for m in metrics:
        ci = frame[f"{m}_ci95"] if f"{m}_ci95" in frame else np.nan
        parts.append(frame.assign(horizon=horizon_label(m), value=frame[m], value_ci95=ci))
    return pd.concat(parts, ignore_index=True)


def per_group_figure(summary: pd.DataFrame, metric: str, title: str):
    """Bars of ``metric`` per group (speed bin, automation type) and model, one panel per dataset
    and AV penetration of a ``groups.summarize_by_group`` frame; ticks name each group's samples."""
    panels = list(summary.groupby(["dataset", "av_penetration"], dropna=False, sort=True))
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 3.9), squeeze=False)
    for ax, ((dataset, share), part) in zip(axes[0], panels):
        order = list(dict.fromkeys(part["group"]))
        grouped_bars(part, x="group", hue="model", metric=metric, ax=ax, x_order=order)
        counts = part.groupby("group", sort=False)["num_samples"].max()
        ax.set_xticks(range(len(order)), [f"{g}\n(n={int(counts[g])})" for g in order], fontsize=7)
        ax.set_title(f"{dataset}" + ("" if pd.isna(share) else f", AV penetration {share:g}"), fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def paired_gain_figure(gains: pd.DataFrame, ylabel: str, what: str = "gain"):
    """Bars of a paired gain (``groups.paired_gain`` rows with ``by``: ``speed bin`` / ``automation
    type``) per group, one panel per grouping, one bar per dataset and AV penetration."""
    panels = [g for g in ("speed bin", "automation type") if g in set(gains["by"])]
    fig, axes = plt.subplots(1, max(len(panels), 1), figsize=(6.5 * max(len(panels), 1), 3.8), squeeze=False)
    for ax, name in zip(axes[0], panels):
        part = gains[gains["by"] == name].assign(
            data=lambda f: f["dataset"] + f["av_penetration"].map(lambda v: "" if pd.isna(v) else f", AV {v:g}"))
        grouped_bars(part.rename(columns={"gain": "value", "gain_ci95": "value_ci95"}), x="group", hue="data",
                     metric="value", ax=ax, ylabel=ylabel, label_suffix="")
        ax.axhline(0, color="black", linewidth=0.8)
        pairs = int(part["pairs"].max()) if len(part) else 0
        scope = "n = 1 pair, no CI" if pairs <= 1 else f"95% CI over {pairs} paired seeds"
        ax.set_title(f"{what} by {name} ({scope})", fontsize=9)
    fig.tight_layout()
    return fig


def _metric_label(metric: str) -> str:
    """``'rmse_5s'`` -> ``'RMSE at 5 s (m)'``; another column keeps its name (``'value (m)'``)."""
    try:
        return f"RMSE at {horizon_label(metric)} (m)"
    except ValueError:
        return f"{metric} (m)"


def horizon_metric(seconds: int) -> str:
    """The RMSE column of a horizon in seconds (:func:`gava_lab.data.prediction.horizon_column`)."""
    return horizon_column(seconds)
