"""Measured against reported: run selection, side-by-side tables and the paper's improvement.

Frames here are ``gava_lab.results.collect`` (one row per run) or ``gava_lab.results.summarize``
outputs (one row per group: ``rmse_<h>s``, ``rmse_<h>s_ci95``, ``n``; a share's ``_lo``, ``_hi``
bounds), and the reported frames of :mod:`gava_lab.reporting.paper`.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from gava_lab.data.prediction import RMSE_COLUMNS, horizon_label
from gava_lab.reporting.experiments import paper_dataset
from gava_lab.results import mean_ci_cell, metric_label, seeds_cell, summary_cell


def select_runs(
    frame: pd.DataFrame,
    experiments: Sequence[str] | None = None,
    models: Sequence[str] | None = None,
    kinds: Sequence[str] = ("trained",),
) -> pd.DataFrame:
    """Rows of a ``collect`` frame whose experiment matches one of the ``fnmatch`` patterns
    (``None``: any, also runs without one such as sweep trials), whose model is in ``models``
    (``None``: any) and whose kind (``trained``/``baseline``) is in ``kinds``."""
    keep = pd.Series(True, index=frame.index)
    if experiments is not None:
        patterns = list(experiments)
        keep &= frame["experiment"].map(
            lambda e: isinstance(e, str) and any(fnmatch.fnmatchcase(e, p) for p in patterns)
        ).astype(bool)
    if models is not None:
        keep &= frame["model"].isin(list(models))
    if "kind" in frame:
        keep &= frame["kind"].isin(list(kinds))
    return frame[keep].reset_index(drop=True)


def improvement_over_best_baseline(
    table: pd.DataFrame,
    ours: str = "GAVA",
    metric: str = "rmse_5s",
    by: str = "dataset",
    exclude: Iterable[str] = (),
) -> pd.DataFrame:
    """The paper's improvement: relative reduction of ``metric`` against the best baseline,
    ``(best_baseline - ours) / best_baseline``, per ``by`` group.

    ``table`` holds one row per (group, model) with a ``metric`` column (a summary or a reported
    table). Baselines are every other model of the group with a finite value, minus ``exclude``.
    Columns: ``by``, ``ours``, ``ours_rmse``, ``best_baseline``, ``best_baseline_rmse``,
    ``improvement`` (a fraction; negative when a baseline is better; NaN without a value),
    ``n_baselines``.
    """
    duplicated = table.duplicated([by, "model"], keep=False)
    if duplicated.any():
        pairs = table.loc[duplicated, [by, "model"]].drop_duplicates().values.tolist()
        raise ValueError(f"improvement_over_best_baseline: several rows for {pairs}; pass one row per {by} and model")
    excluded = set(exclude) | {ours}
    rows = []
    for group, part in table.groupby(by, sort=False, dropna=False):
        mine = part.loc[part["model"] == ours, metric]
        if mine.empty:
            continue
        ours_value = float(mine.iloc[0])
        baselines = part[~part["model"].isin(excluded) & np.isfinite(part[metric].astype(float))]
        if baselines.empty:
            best_name, best_value = None, math.nan
        else:
            best = baselines.loc[baselines[metric].astype(float).idxmin()]
            best_name, best_value = str(best["model"]), float(best[metric])
        improvement = (best_value - ours_value) / best_value if best_value > 0 and math.isfinite(ours_value) else math.nan
        rows.append({by: group, "ours": ours, "ours_rmse": ours_value, "best_baseline": best_name,
                     "best_baseline_rmse": best_value, "improvement": improvement, "n_baselines": len(baselines)})
    return pd.DataFrame(rows, columns=[by, "ours", "ours_rmse", "best_baseline", "best_baseline_rmse",
                                       "improvement", "n_baselines"])


def side_by_side(
    measured: pd.DataFrame,
    reported: pd.DataFrame,
    metrics: Sequence[str] = RMSE_COLUMNS,
    dataset_map: dict[str, str] | None = None,
) -> pd.DataFrame:
    """Each measured summary row beside the paper's number for the same dataset and model.

    Columns: ``dataset`` (ours), ``paper_dataset``, ``model``, then per metric the measured mean
    ``<m>``, its 95% CI half-width ``<m>_ci95``, the ``reported_<m>`` value (NaN where the paper
    has no such row) and ``n`` (seeds). Our datasets map to the paper's by ``dataset_map``
    (default: ``report.paper_datasets`` of ``conf/train.yaml``); simulated data has no row there.
    """
    left = measured.copy()
    left["paper_dataset"] = left["dataset"].map(lambda d: dataset_map.get(d) if dataset_map else paper_dataset(d))
    right = reported[["dataset", "model", *metrics]].rename(
        columns={"dataset": "paper_dataset", **{m: f"reported_{m}" for m in metrics}}
    )
    merged = left.merge(right, on=["paper_dataset", "model"], how="left")
    columns = ["dataset", "paper_dataset", "model"]
    for m in metrics:
        columns += [m, f"{m}_ci95", f"reported_{m}"]
    return merged[columns + ["n"]]


def format_side_by_side(frame: pd.DataFrame, metrics: Sequence[str] = RMSE_COLUMNS) -> pd.DataFrame:
    """Display version of :func:`side_by_side`: one ``'<h> s ours'`` and one ``'<h> s paper'``
    text column per horizon."""
    out = frame[["dataset", "model"]].copy()
    for m in metrics:
        label = horizon_label(m)
        out[f"{label} ours"] = [mean_ci_cell(a, b) for a, b in zip(frame[m], frame[f"{m}_ci95"])]
        out[f"{label} paper"] = [mean_ci_cell(v, math.nan) for v in frame[f"reported_{m}"]]
    out["seeds"] = frame["n"].astype(int)
    return out


def format_summary(summary: pd.DataFrame, keys: Sequence[str], metrics: Sequence[str] = RMSE_COLUMNS) -> pd.DataFrame:
    """Display version of a ``summarize`` frame: ``keys`` then ``'mean ± ci'`` per metric
    (a share: ``'mean [lo, hi]'``, :func:`gava_lab.results.summary_cell`)."""
    out = summary[list(keys)].copy()
    for m in metrics:
        out[m] = [summary_cell(r, m) for _, r in summary.iterrows()]
    out["seeds"] = summary["n"].astype(int)
    return out


def _cells(frame: pd.DataFrame, metric: str, decimals: int) -> list[str]:
    return [summary_cell(r, metric, decimals) for _, r in frame.iterrows()]


def table1_layout(frame: pd.DataFrame, models: Sequence[str] | None = None,
                  metrics: Sequence[str] = RMSE_COLUMNS, absent: str = "-", decimals: int = 2) -> pd.DataFrame:
    """The paper's Table I layout: one block of horizon rows per dataset, the models side by
    side (columns, in ``models`` order or the frame's). ``frame``: a summary (cells
    ``'mean ± ci'``, a share's ``'mean [lo, hi]'``) or a reported table (cells ``'0.40'``);
    ``absent`` (``'-'``) where a model has no row: ``absent="not run"`` lists a measured table's
    rows without runs; ``'-'`` where a row lacks a metric. The rows are named by
    :func:`gava_lab.results.metric_label`: ``metrics=results.uncertainty_panel(summary).values()``
    gives the uncertainty panel."""
    names = list(models) if models is not None else list(dict.fromkeys(frame["model"]))
    rows = []
    for dataset, part in frame.groupby("dataset", sort=False):
        part = part.drop_duplicates("model").set_index("model")
        for m in metrics:
            cells = dict(zip(part.index, _cells(part.reset_index(), m, decimals)))
            rows.append({"dataset": dataset, "time": metric_label(m), **{n: cells.get(n, absent) for n in names}})
        if "n" in part:
            rows.append({"dataset": dataset, "time": "seeds",
                         **{n: seeds_cell(part["n"].get(n)) if n in part.index else absent for n in names}})
    return pd.DataFrame(rows, columns=["dataset", "time", *names])


def table2_layout(frame: pd.DataFrame, variants: Sequence[str] | None = None,
                  metrics: Sequence[str] = RMSE_COLUMNS, absent: str = "-", decimals: int = 2) -> pd.DataFrame:
    """The paper's Table II layout for one dataset: horizons as rows, variants as columns;
    ``absent`` where a variant has no row, rows and cells as in :func:`table1_layout`."""
    if "dataset" in frame and frame["dataset"].nunique() > 1:
        raise ValueError(f"table2_layout: one dataset at a time, got {sorted(frame['dataset'].unique())}")
    names = list(variants) if variants is not None else list(dict.fromkeys(frame["model"]))
    part = frame.drop_duplicates("model").set_index("model")
    rows = []
    for m in metrics:
        cells = dict(zip(part.index, _cells(part.reset_index(), m, decimals)))
        rows.append({"time": metric_label(m), **{n: cells.get(n, absent) for n in names}})
    if "n" in part:
        rows.append({"time": "seeds", **{n: seeds_cell(part["n"].get(n)) if n in part.index else absent
                                         for n in names}})
    return pd.DataFrame(rows, columns=["time", *names])
