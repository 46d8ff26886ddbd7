"""Errors per group of test samples: target speed bin (``rmse_by_speed``) and target automation
type (``rmse_by_automation``), as ``results.collect`` flattens them into columns
``<prefix>/<group>/rmse_<h>s`` and ``<prefix>/<group>/num_samples``.

Speed-bin labels follow the run's visual-sector thresholds (``'<30 km/h'``, ``'30-60 km/h'``,
..., ``'>=90 km/h'``), so runs with other thresholds have other bins.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
import pandas as pd

from gava_lab.data.ngsim_format import AUTOMATION_NAMES
from gava_lab.data.prediction import RMSE_COLUMNS
from gava_lab.results import mean_ci, summarize

SPEED = "rmse_by_speed"
AUTOMATION = "rmse_by_automation"


def speed_label_key(label: str) -> tuple[float, float]:
    """Sort key of a speed-bin label: (lower, upper) bound in km/h."""
    numbers = [float(v) for v in re.findall(r"\d+(?:\.\d+)?", label)]
    if label.startswith("<"):
        return (-math.inf, numbers[0] if numbers else math.inf)
    if label.startswith(">="):
        return (numbers[0] if numbers else math.inf, math.inf)
    return (numbers[0], numbers[1]) if len(numbers) >= 2 else (math.inf, math.inf)


def group_labels(frame: pd.DataFrame, prefix: str) -> list[str]:
    """Groups present as ``<prefix>/<group>/...`` columns, in speed or automation order."""
    labels = []
    for column in frame.columns:
        if column.startswith(prefix + "/"):
            label = column[len(prefix) + 1:].rsplit("/", 1)[0]
            if label not in labels:
                labels.append(label)
    if prefix == SPEED:
        return sorted(labels, key=speed_label_key)
    return sorted(labels, key=lambda g: AUTOMATION_NAMES.index(g) if g in AUTOMATION_NAMES else len(AUTOMATION_NAMES))


def long_by_group(
    frame: pd.DataFrame,
    prefix: str,
    keys: Sequence[str] = ("run_dir", "model", "experiment", "dataset", "seed", "av_penetration"),
    metrics: Sequence[str] = RMSE_COLUMNS,
) -> pd.DataFrame:
    """One row per (run, group): ``keys``, ``group``, the metrics and ``num_samples``. Groups
    without test samples in a run are dropped."""
    keys = [k for k in keys if k in frame.columns]
    parts = []
    for label in group_labels(frame, prefix):
        columns = {f"{prefix}/{label}/{m}": m for m in [*metrics, "num_samples"]}
        present = [c for c in columns if c in frame.columns]
        part = frame[keys + present].rename(columns=columns)
        for m in [*metrics, "num_samples"]:
            if m not in part:
                part[m] = np.nan
        part.insert(len(keys), "group", label)
        parts.append(part[part["num_samples"].fillna(0) > 0])
    if not parts:
        return pd.DataFrame(columns=[*keys, "group", *metrics, "num_samples"])
    return pd.concat(parts, ignore_index=True)


def summarize_by_group(long: pd.DataFrame, by: Sequence[str] = ("dataset", "model"),
                       metrics: Sequence[str] = RMSE_COLUMNS) -> pd.DataFrame:
    """Mean, 95% CI and seeds per ``by`` + group (``results.summarize``), with the group's test
    samples in one run (``num_samples``: the most of any run; runs of one test split agree, so
    with the AV penetration in ``by`` it is that split's count, not a sum over seeds), in group
    order."""
    if long.empty:
        return pd.DataFrame(columns=[*by, "group", *metrics, "n", "num_samples"])
    summary = summarize(long, metrics=metrics, by=[*by, "group"])
    samples = long.groupby([*by, "group"], dropna=False, sort=False)["num_samples"].max().astype(int).reset_index()
    return summary.merge(samples, on=[*by, "group"], how="left")


def paired_gain(
    frame: pd.DataFrame,
    prefix: str | None,
    ours: str = "GAVA",
    reference: str = "GAVA (-VM)",
    metric: str = "rmse_5s",
    pair_on: Sequence[str] = ("dataset", "av_penetration", "seed"),
) -> pd.DataFrame:
    """How much ``ours`` lowers ``metric`` against ``reference`` (``reference - ours``, metres;
    positive: ours is better), per group, over runs paired on ``pair_on`` (same data, same seed).

    ``prefix`` None compares the overall metric (group ``'all'``). Columns: the ``pair_on`` keys
    but the seed (by default ``dataset``, ``av_penetration``), ``group``, ``gain``, ``gain_ci95``,
    ``relative_gain`` (mean of ``gain / reference``), ``pairs``.
    """
    pair_on = [k for k in pair_on if k in frame.columns]
    if prefix is None:
        long = frame[[*pair_on, "model", metric]].assign(group="all")
    else:
        long = long_by_group(frame, prefix, keys=[*pair_on, "model"], metrics=[metric])
    mine = long[long["model"] == ours].drop(columns="model")
    theirs = long[long["model"] == reference].drop(columns="model")
    keys = [*pair_on, "group"]
    for part, name in ((mine, ours), (theirs, reference)):
        dup = part.duplicated(keys, keep=False)
        if dup.any():
            raise ValueError(f"paired_gain: several {name!r} runs share {keys} = "
                             f"{part.loc[dup, keys].iloc[0].tolist()}; select one run per seed first")
    paired = mine.merge(theirs, on=keys, suffixes=("_ours", "_ref"), how="inner", sort=False)
    ours_values, ref_values = paired[f"{metric}_ours"].astype(float), paired[f"{metric}_ref"].astype(float)
    paired = paired.assign(**{f"{metric}_ours": ours_values, f"{metric}_ref": ref_values})
    paired = paired[np.isfinite(ours_values) & np.isfinite(ref_values)]
    paired = paired.assign(gain=paired[f"{metric}_ref"] - paired[f"{metric}_ours"])
    paired = paired.assign(relative=paired["gain"] / paired[f"{metric}_ref"])
    by = [k for k in pair_on if k != "seed"] + ["group"]
    rows = []
    for key, part in paired.groupby(by, dropna=False, sort=False):
        mean, half, n = mean_ci(part["gain"])
        rows.append({**dict(zip(by, key)), "gain": mean, "gain_ci95": half,
                     "relative_gain": float(part["relative"].mean()), "pairs": n})
    out = pd.DataFrame(rows, columns=[*by, "gain", "gain_ci95", "relative_gain", "pairs"])
    if not out.empty:  # rates in order; speed bins in speed order, other groups as found
        order = out.assign(_key=out["group"].map(speed_label_key) if prefix == SPEED else 0)
        out = order.sort_values([*by[:-1], "_key"], kind="stable").drop(columns="_key").reset_index(drop=True)
    return out


def one_run_per_seed(frame: pd.DataFrame) -> pd.DataFrame:
    """The latest run (``results.collect``'s path order) of each dataset, AV penetration, model
    and seed; says how many repeats it dropped."""
    keys = ["dataset", "av_penetration", "model", "seed"]
    kept = frame.drop_duplicates(subset=keys, keep="last")
    if len(kept) < len(frame):
        print(f"{len(frame) - len(kept)} repeated run(s) of the same model, data and seed: the latest kept")
    return kept.reset_index(drop=True)
