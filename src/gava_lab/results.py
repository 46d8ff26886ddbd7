"""Results registry: every run directory under a root as one tidy DataFrame, and Table I /
Table II style summaries over distinct training seeds.

A run directory is any directory holding ``metrics.json`` and ``config.yaml``, read through
:class:`gava_lab.runs.RunDir`; Hydra multiruns simply nest them. Rules:

- training runs only by default; evaluations (``gava-lab eval``) with ``include_evals``, then
  with the seed and experiment of the run they tested and the dataset they tested on; sweep
  trials (hyperparameter search, ``kind: trial``) with ``include_trials``;
- a deterministic baseline (constant velocity) tested inside several runs on the same test
  split (dataset, store, test samples) is ONE measurement: no seed, and :func:`summarize`
  (or :func:`dedupe_baselines`) keeps one row of it, so it counts n = 1;
- ``n`` counts distinct training seeds (runs repeated with one seed are averaged first); with
  n = 1 there is no confidence interval and tables say so;
- runs below the campaign budget (:func:`gava_lab.record.campaign_budget`, ``conf/budget/campaign.yaml``) are flagged and tables
  carry a note with their budget;
- runs that trained no step (:attr:`gava_lab.runs.RunDir.trained_no_step`) are left out, and
  ``gava-lab results`` says so;
- the thread count of each run is a column (``threads``): the same seed at another thread count
  gives other last digits, up to about 1%, and tables mixing thread counts carry a warning;
- intervals are Student-t over the seeds; a share in [0, 1] (:func:`is_share`: coverages,
  accuracies, base rates, ECE) gets the t-interval of its logits mapped back
  (:func:`share_ci`), which stays inside [0, 1].

``gava-lab results <root>`` prints the summaries: RMSE, and in a second panel the ellipse
coverage and mixture NLL (:func:`uncertainty_panel`).
"""

from __future__ import annotations

import argparse
import logging
import math
import re
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pandas as pd
from scipy import special, stats

from gava_lab.data.prediction import HORIZONS_S, RMSE_COLUMNS, column_horizon, horizon_column, horizon_label
from gava_lab.record import below_campaign_budget, describe_budget, describe_campaign
from gava_lab.runs import EVAL, TRIAL, RunDir

ID_COLUMNS = ("run_dir", "kind", "run_kind", "model", "variant", "experiment", "dataset", "seed", "av_penetration")
RECORD_COLUMNS = ("store_dir", "evaluated_run", "commit", "dirty", "epochs", "train_batches", "tested_step",
                  "global_step", "test_samples", "below_budget", "threads")
log = logging.getLogger(__name__)
BASELINE_KEY = ("model", "dataset", "store_dir", "test_samples", "av_penetration")


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}/{k}" if prefix else str(k), v, out)
    elif isinstance(value, (int, float)) and not isinstance(value, bool) or value is None:
        out[prefix] = np.nan if value is None else float(value)


def read_run(run: RunDir | Path | str, include_baselines: bool = False) -> list[dict]:
    """The rows of one run directory: its model, and the baselines tested in it on request."""
    run = run if isinstance(run, RunDir) else RunDir(run)
    summary, cfg = run.metrics, run.config
    dataset = summary.get("dataset") if run.kind == EVAL and summary.get("dataset") else run.dataset
    simulation = cfg.get("simulation") or {}
    budget = run.budget
    store = run.store_dir
    base = {
        "run_dir": str(run.path),
        "run_kind": run.kind,
        "variant": cfg.get("task_name") or summary.get("task_name"),
        "experiment": run.experiment,
        "dataset": dataset,
        "seed": run.seed,
        "av_penetration": (simulation.get("vehicles") or {}).get("av_penetration") if dataset == "sumo" else None,
        "store_dir": str(store) if store is not None else summary.get("store_dir"),
        "evaluated_run": str(run.evaluated.path) if run.evaluated is not None else summary.get("evaluated_run"),
        "commit": run.git.get("commit"),
        "dirty": run.git.get("dirty"),
        "epochs": budget.get("epochs"),
        "train_batches": budget.get("train_batches"),
        "tested_step": (summary.get("tested") or {}).get("global_step"),
        "global_step": summary.get("global_step"),
        "below_budget": below_campaign_budget(budget),
        "threads": run.threads,
    }
    rows = []
    trained = summary.get("model")
    for name, metrics in (summary.get("models") or {}).items():
        kind = "trained" if name == trained else "baseline"
        if kind == "baseline" and not include_baselines:
            continue
        row = {**base, "kind": kind, "model": name, "test_samples": (metrics or {}).get("num_samples")}
        if kind == "baseline":
            row["seed"] = None  # no training, no seed
            row["epochs"] = row["train_batches"] = row["tested_step"] = row["global_step"] = None
        _flatten("", metrics, row)
        if kind == "trained":
            row["train_time_s"] = summary.get("train_time_s")
        rows.append(row)
    return rows


def dedupe_baselines(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per deterministic baseline and test split (:data:`BASELINE_KEY`), the first."""
    if frame.empty or "kind" not in frame:
        return frame
    baseline = frame["kind"] == "baseline"
    keys = [k for k in BASELINE_KEY if k in frame.columns]
    candidates = frame[baseline].astype({k: object for k in keys})
    if "run_kind" in candidates:  # the measurement made by a training run, before any eval's
        candidates = candidates.sort_values("run_kind", key=lambda s: s.ne("train"), kind="stable")
    kept = candidates.drop_duplicates(subset=keys, keep="first")
    return pd.concat([frame[~baseline], frame.loc[kept.index]]).sort_index().reset_index(drop=True)


def split_settings(frame: pd.DataFrame, by: Sequence[str] = ("dataset", "model")) -> pd.DataFrame:
    """``frame`` with ``model`` suffixed by the overrides that set its runs apart, in each ``by``
    group whose runs were trained with different settings (their overrides besides experiment
    and seed, :meth:`gava_lab.runs.RunDir.setting`), so that a summary never averages
    them as seeds of one model: e.g. GAVA at two AV penetration rates becomes
    ``GAVA [simulation.vehicles.av_penetration=0.0]`` and ``GAVA [...=0.6]``. Overrides shared
    by the whole group are not repeated; a run without an override record reads ``[?]``."""
    if frame.empty or "run_dir" not in frame:
        return frame
    out = frame.copy()
    setting_of = {d: RunDir(d).setting() for d in out["run_dir"].unique()}
    out["setting"] = out["run_dir"].map(setting_of)
    for _, group in out.groupby(list(by), dropna=False, sort=False):
        settings = group["setting"].drop_duplicates().tolist()
        if len(settings) < 2:
            continue
        known = [set(s.split()) for s in settings if s is not None]
        shared = set.intersection(*known) if known else set()
        for setting in settings:
            rows = group.index[group["setting"].isna() if setting is None else group["setting"] == setting]
            apart = "?" if setting is None else " ".join(o for o in setting.split() if o not in shared) or "no override"
            out.loc[rows, "model"] = [f"{m} [{apart}]" for m in out.loc[rows, "model"]]
    return out


def collect(root: str | Path, include_baselines: bool = False, include_evals: bool = False,
            include_trials: bool = False) -> pd.DataFrame:
    """One row per training run (plus, with ``include_baselines``, one per baseline and test
    split; with ``include_evals``, one per evaluation, ``run_kind == 'eval'``; with
    ``include_trials``, one per sweep trial, ``run_kind == 'trial'``)."""
    root = Path(root)
    if not root.exists():
        raise FileNotFoundError(f"{root}: no such results root")
    rows = []
    for run in RunDir.find(root):
        if (run.kind == EVAL and not include_evals) or (run.kind == TRIAL and not include_trials):
            continue
        if run.trained_no_step:
            log.warning("%s trained no step: left out of the results", run.path)
            continue
        rows.extend(read_run(run, include_baselines))
    frame = pd.DataFrame(rows)
    if frame.empty:
        return pd.DataFrame(columns=list(ID_COLUMNS) + list(RECORD_COLUMNS) + list(RMSE_COLUMNS))
    front = [c for c in (*ID_COLUMNS, *RECORD_COLUMNS) if c in frame.columns]
    return frame[front + [c for c in frame.columns if c not in front]]


def mean_ci(values: Iterable[float], confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean, half-width of the Student-t confidence interval, and count (NaNs dropped)."""
    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], dtype=float)
    if x.size == 0:
        return math.nan, math.nan, 0
    if x.size == 1:
        return float(x[0]), math.nan, 1
    half = stats.t.ppf(0.5 + confidence / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half), int(x.size)


# the last part of a share's name (a metric in [0, 1]): ellipse and region coverages, accuracies,
# base rates, expected calibration errors, the mean |coverage - level| of a calibration
SHARE_NAME = re.compile(r"coverage_\w+|(balanced_|base_)?accuracy|base_rate|ece|lat_acc|lon_acc|level_gap_\w+")
SHARE_EPS = 1e-6  # a share of exactly 0 or 1 counts as this far inside before the logit


def is_share(metric: str) -> bool:
    """Whether ``metric`` is a share in [0, 1], by the last part of its name:
    ``'calibration/coverage_1sigma_1s'``, ``'calibration/lat/ece'``, ``'lat_acc'``; not ``'rmse_1s'``."""
    return SHARE_NAME.fullmatch(metric.rsplit("/", 1)[-1]) is not None


def share_ci(values: Iterable[float], confidence: float = 0.95) -> tuple[float, float, float, int]:
    """Mean of shares in [0, 1], the bounds of a confidence interval inside (0, 1) and the count
    (NaNs dropped): the Student-t interval of the logits (shares at 0 or 1 moved
    :data:`SHARE_EPS` inside) mapped back, asymmetric about the mean. It holds the mean of the
    logits mapped back and, with up to 4 values, the mean itself. One value: NaN bounds."""
    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], dtype=float)
    if x.size == 0:
        return math.nan, math.nan, math.nan, 0
    if x.size == 1:
        return float(x[0]), math.nan, math.nan, 1
    centre, half, n = mean_ci(special.logit(np.clip(x, SHARE_EPS, 1 - SHARE_EPS)), confidence)
    return float(x.mean()), float(special.expit(centre - half)), float(special.expit(centre + half)), n


def summarize(
    frame: pd.DataFrame, metrics: Sequence[str] = RMSE_COLUMNS, by: Sequence[str] = ("dataset", "model")
) -> pd.DataFrame:
    """Mean, 95% CI half-width (Student t) and ``n`` for each metric, per group; for a share
    (:func:`is_share`) also ``<metric>_lo``, ``<metric>_hi``: the bounds of :func:`share_ci`,
    which tables and figures show instead of the half-width.

    ``n`` counts distinct training seeds: runs of one seed are averaged first, then the
    interval is taken over the seeds. Rows without a seed (baselines) are one measurement per
    test split (:func:`dedupe_baselines`).
    """
    frame = dedupe_baselines(frame)
    rows = []
    for key, group in frame.groupby(list(by), dropna=False, sort=False):
        row = dict(zip(by, key if isinstance(key, tuple) else (key,)))
        if "seed" in group and group["seed"].notna().any():
            seeded = group[group["seed"].notna()]
            per_seed = seeded.groupby("seed", sort=True)[[m for m in metrics if m in seeded]].mean(numeric_only=True)
            samples = pd.concat([per_seed, group[group["seed"].isna()][[m for m in metrics if m in group]]])
        else:
            samples = group
        for m in metrics:
            values = samples[m] if m in samples else []
            mean, half, n = mean_ci(values)
            row[m], row[f"{m}_ci95"], row["n"] = mean, half, max(row.get("n", 0), n)
            if is_share(m):
                _, row[f"{m}_lo"], row[f"{m}_hi"], _ = share_ci(values)
        if "below_budget" in group:
            row["below_budget"] = bool(group["below_budget"].fillna(False).astype(bool).any())
        rows.append(row)
    return pd.DataFrame(rows)


NO_CI = "n = 1, no CI"  # the wording of every table and figure for a single seed


def ci_scope(n: Iterable[int]) -> str:
    """How the intervals of groups with seed counts ``n`` read: ``'95% CI over seeds'`` when every
    group has several seeds, :data:`NO_CI` when none has (or no group), else ``'95% CI over seeds
    where n > 1'``."""
    n = [int(v) for v in n]
    if not n or all(v <= 1 for v in n):
        return NO_CI
    return "95% CI over seeds" if all(v > 1 for v in n) else "95% CI over seeds where n > 1"


SHARE_CI = "t-interval of the logits"  # how a share's interval is made (:func:`share_ci`)


def ci_title(summary: pd.DataFrame, what: str = "RMSE (m)", shares: bool = False) -> str:
    """``'RMSE (m), mean ± 95% CI over seeds'`` (see :func:`ci_scope`), ``'RMSE (m), n = 1, no CI'``;
    for ``shares``, ``'coverage, mean [95% CI over seeds, t-interval of the logits]'``."""
    scope = ci_scope(summary["n"] if "n" in summary else [])
    if scope == NO_CI:
        return f"{what}, {scope}"
    return f"{what}, mean [{scope}, {SHARE_CI}]" if shares else f"{what}, mean ± {scope}"


def seeds_cell(n) -> str:
    """A table's seed count: ``'3'``, ``'1 (no CI)'``; ``'-'`` without a value."""
    if n is None or (isinstance(n, float) and math.isnan(n)):
        return "-"
    return "1 (no CI)" if int(n) == 1 else str(int(n))


def mean_ci_cell(mean: float, half: float, decimals: int = 2) -> str:
    """``'1.23 ± 0.04'``; ``'1.23'`` without an interval (one seed); ``'-'`` without a value."""
    if _missing(mean):
        return "-"
    if _missing(half):
        return f"{mean:.{decimals}f}"
    return f"{mean:.{decimals}f} ± {half:.{decimals}f}"


def interval_cell(mean: float, lo: float, hi: float, decimals: int = 2) -> str:
    """``'0.38 [0.21, 0.57]'``; ``'0.38'`` without bounds (one seed); ``'-'`` without a value."""
    if _missing(mean):
        return "-"
    if _missing(lo) or _missing(hi):
        return f"{mean:.{decimals}f}"
    return f"{mean:.{decimals}f} [{lo:.{decimals}f}, {hi:.{decimals}f}]"


def summary_cell(row: pd.Series | dict, metric: str, decimals: int = 2) -> str:
    """The cell of ``metric`` in a :func:`summarize` row: a share's mean and bounds
    (:func:`interval_cell`), any other metric's mean ± half-width (:func:`mean_ci_cell`);
    ``'-'`` where the row has no value."""
    if f"{metric}_lo" in row:
        return interval_cell(row.get(metric), row.get(f"{metric}_lo"), row.get(f"{metric}_hi"), decimals)
    return mean_ci_cell(row.get(metric), row.get(f"{metric}_ci95"), decimals)


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def budget_note(frame: pd.DataFrame) -> str | None:
    """A note on the runs of ``frame`` (a :func:`collect` frame) below the campaign budget:
    their epochs x batches and test samples; None when every run meets it."""
    if frame.empty or "below_budget" not in frame:
        return None
    below = frame[frame["below_budget"].fillna(False).astype(bool) & (frame.get("kind", "trained") == "trained")]
    if below.empty:
        return None
    budgets = []
    for _, r in below.iterrows():
        text = describe_budget({"epochs": _int(r.get("epochs")), "train_batches": _int(r.get("train_batches")),
                                "test_samples": _int(r.get("test_samples"))})
        if text not in budgets:
            budgets.append(text)
    return (f"Note: {below['run_dir'].nunique()} run(s) below the campaign budget ({describe_campaign()}): "
            + "; ".join(budgets) + ".")


def provenance_note(frame: pd.DataFrame) -> str | None:
    """Where the trained runs of ``frame`` come from, for a table's caption: how many, their
    budget (:func:`budget_note`, or the campaign budget they all meet), the commits they ran at
    (with how many runs each) and how many ran from a tree with uncommitted changes."""
    trained = frame[frame["kind"] == "trained"] if "kind" in frame else frame
    if trained.empty:
        return None
    budget = budget_note(trained) or f"Every run at the campaign budget ({describe_campaign()})."
    commits = trained.get("commit", pd.Series(index=trained.index, dtype=object)).fillna("unknown")
    counts = commits.map(lambda c: str(c)[:7]).value_counts(sort=False)
    dirty = int(trained.get("dirty", pd.Series(False, index=trained.index)).fillna(False).astype(bool).sum())
    steps = checkpoint_steps_note(trained)
    return (f"{len(trained)} trained runs. {budget} Commits: "
            + ", ".join(f"{c} ({n} run{'s' if n > 1 else ''})" for c, n in counts.items())
            + (f"; {dirty} from a tree with uncommitted changes" if dirty else "; every tree clean") + "."
            + (f" {steps}" if steps else ""))


def checkpoint_steps_note(frame: pd.DataFrame) -> str | None:
    """The step of the checkpoint each trained run of ``frame`` was tested at (its best
    validation step), by model and seed, and the steps the runs trained; None without a record."""
    trained = frame[frame["kind"] == "trained"] if "kind" in frame else frame
    if trained.empty or "tested_step" not in trained or trained["tested_step"].isna().all():
        return None
    trained = trained.drop_duplicates("run_dir") if "run_dir" in trained else trained
    parts = []
    for model, runs in trained.groupby("model", sort=False):
        runs = runs.sort_values("seed", na_position="last")
        parts.append(f"{model} " + ", ".join(f"s{_step(r.seed)} {_step(r.tested_step)}" for r in runs.itertuples()))
    final = sorted({s for s in trained.get("global_step", pd.Series(dtype=float)).map(_int) if s is not None})
    of = (f" of {final[0]:,} trained steps each" if len(final) == 1
          else f" of {', '.join(f'{s:,}' for s in final)} trained steps" if final else "")
    return f"Tested at the best validation step (by seed){of}: " + "; ".join(parts) + "."


def _step(value) -> str:
    step = _int(value)
    return "?" if step is None else f"{step:,}"


def untrained_note(root: str | Path) -> str | None:
    """A note naming the runs under ``root`` left out because they trained no step."""
    left_out = [run for run in RunDir.find(root) if run.trained_no_step]
    if not left_out:
        return None
    return (f"Note: {len(left_out)} run(s) that trained no step left out: "
            + ", ".join(str(run.path) for run in left_out) + ".")


def thread_warning(frame: pd.DataFrame) -> str | None:
    """A warning when the trained runs of ``frame`` computed at different thread counts (or some
    did not record theirs): their last digits differ, by up to about 1% (docs/training.md)."""
    if frame.empty or "threads" not in frame:
        return None
    trained = frame[frame.get("kind", "trained") == "trained"].drop_duplicates("run_dir")
    counts = trained["threads"].map(lambda t: "unrecorded" if t is None or (isinstance(t, float) and math.isnan(t))
                                    else str(int(t))).value_counts(sort=False)
    if len(counts) <= 1:
        return None
    listed = ", ".join(f"{n} run(s) at {t} thread(s)" if t != "unrecorded" else f"{n} run(s) unrecorded"
                       for t, n in sorted(counts.items()))
    return (f"Warning: the runs of this table mix thread counts ({listed}); the same seed at another thread "
            f"count differs by up to about 1% (docs/training.md), so compare runs at one OMP_NUM_THREADS.")


def _int(value):
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else int(value)


def format_table1(summary: pd.DataFrame, metrics: Sequence[str] = RMSE_COLUMNS) -> str:
    """Rows: dataset, model; columns: RMSE (m) at 1-5 s, mean ± 95% CI over seeds; below it, for a
    summary over :data:`UNCERTAINTY_COLUMNS`, the same rows in the uncertainty panel
    (:func:`uncertainty_panel`)."""
    tables = [_by_model(summary, {horizon_label(m): m for m in metrics}, ci_title(summary))]
    panel = uncertainty_panel(summary)
    if panel:
        tables.append(_by_model(summary, panel, uncertainty_title(summary), decimals=3))
    return "\n\n".join(tables)


def format_table2(summary: pd.DataFrame, metrics: Sequence[str] = RMSE_COLUMNS) -> str:
    """Rows: horizon (s); columns: model variants, as the paper's Table II (the dataset is
    named in the column when the summary holds several); below it, for a summary over
    :data:`UNCERTAINTY_COLUMNS`, the uncertainty panel's rows (:func:`uncertainty_panel`)."""
    several = "dataset" in summary and summary["dataset"].nunique(dropna=False) > 1
    names = [f"{r['model']} [{r['dataset']}]" if several else str(r["model"]) for _, r in summary.iterrows()]
    tables = [_by_variant(summary, names, "time (s)", {str(column_horizon(m)): m for m in metrics}, ci_title(summary))]
    panel = uncertainty_panel(summary)
    if panel:
        tables.append(_by_variant(summary, names, "metric", panel, uncertainty_title(summary), decimals=3))
    return "\n\n".join(tables)


def _by_model(summary: pd.DataFrame, columns: dict[str, str], title: str, decimals: int = 2) -> str:
    """Rows dataset, model; one column per ``{header: metric}`` of ``columns``, then the seeds."""
    lines = [["dataset", "model", *columns, "seeds"]]
    for _, r in summary.iterrows():
        lines.append([str(r.get("dataset")), str(r["model"]), *[summary_cell(r, m, decimals) for m in columns.values()],
                      seeds_cell(r["n"])])
    return _render(lines, title)


def _by_variant(summary: pd.DataFrame, names: list[str], corner: str, rows: dict[str, str], title: str,
                decimals: int = 2) -> str:
    """One column per row of ``summary`` (headed ``names``), one row per ``{label: metric}`` of
    ``rows``, then the seeds."""
    lines = [[corner, *names]]
    for label, m in rows.items():
        lines.append([label, *[summary_cell(r, m, decimals) for _, r in summary.iterrows()]])
    lines.append(["seeds", *[seeds_cell(n) for n in summary["n"]]])
    return _render(lines, title)


def _per_horizon(prefix: str, horizons: Sequence[int] = HORIZONS_S) -> dict[str, str]:
    """``{'1 s': '<prefix>_1s', ...}``: a table block's column headers and metric names."""
    return {horizon_label(horizon_column(h, prefix)): horizon_column(h, prefix) for h in horizons}


CALIBRATION_BLOCKS = {
    "inside the 1-sigma ellipse of the evaluated mode (calibrated: 0.393)": _per_horizon("calibration/coverage_1sigma"),
    "inside the 2-sigma ellipse (calibrated: 0.865)": _per_horizon("calibration/coverage_2sigma"),
    "NLL of the evaluated mode (nats)": _per_horizon("nll_best"),
    "NLL of the mixture (nats)": _per_horizon("nll_mixture"),
    "maneuver heads: accuracy, majority-class base rate, expected calibration error": {
        f"{head} {name}": f"calibration/{head}/{key}" for head in ("lat", "lon")
        for name, key in (("acc", "accuracy"), ("base", "base_rate"), ("ECE", "ece"))},
}
CALIBRATION_COLUMNS = tuple(c for block in CALIBRATION_BLOCKS.values() for c in block.values())

PANEL_HORIZONS_S = (1, 3, 5)  # the horizons of the uncertainty panel of Tables I and II


def _panel(label: str, prefix: str) -> dict[str, str]:
    """``{'<label> 1 s': '<prefix>_1s', ...}`` over :data:`PANEL_HORIZONS_S`."""
    return {f"{label} {header}": metric for header, metric in _per_horizon(prefix, PANEL_HORIZONS_S).items()}


# beside RMSE in Tables I and II: the evaluated mode's ellipse coverage and the mixture NLL
UNCERTAINTY_PANEL = {**_panel("1-sigma", "calibration/coverage_1sigma"),
                     **_panel("2-sigma", "calibration/coverage_2sigma"), **_panel("NLL", "nll_mixture")}
# the same after a post-hoc calibration (docs/calibration.md), in the metrics of a gava-lab eval of
# a calibrated run: the isotonic map's 39.3% and 86.5% regions, the calibrated density's NLL
CALIBRATED_PANEL = {**_panel("calibrated 1-sigma", "calibrated/isotonic/coverage_1sigma"),
                    **_panel("calibrated 2-sigma", "calibrated/isotonic/coverage_2sigma"),
                    **_panel("calibrated NLL", "calibrated/variance_scaling/nll_mixture")}
UNCERTAINTY_COLUMNS = (*UNCERTAINTY_PANEL.values(), *CALIBRATED_PANEL.values())
PANEL_LABELS = {metric: label for label, metric in {**UNCERTAINTY_PANEL, **CALIBRATED_PANEL}.items()}


def uncertainty_panel(summary: pd.DataFrame) -> dict[str, str]:
    """The uncertainty panel's ``{label: metric}`` for a :func:`summarize` frame: raw coverage and
    mixture NLL (:data:`UNCERTAINTY_PANEL`, ``'-'`` in a row without them), then the calibrated
    ones where a row has them; empty for a summary taken without the raw columns."""
    if not any(m in summary for m in UNCERTAINTY_PANEL.values()):
        return {}
    calibrated = {label: m for label, m in CALIBRATED_PANEL.items() if m in summary and summary[m].notna().any()}
    return {**UNCERTAINTY_PANEL, **calibrated}


def uncertainty_title(summary: pd.DataFrame) -> str:
    """The uncertainty panel's title: what its figures are and their intervals (:func:`ci_title`)."""
    calibrated = any(m in summary and summary[m].notna().any() for m in CALIBRATED_PANEL.values())
    return ("Uncertainty: "
            + ci_title(summary, "share of test positions inside the 1- and 2-sigma ellipses of the evaluated mode "
                       "(nominal 0.393, 0.865)", shares=True)
            + "; " + ci_title(summary, "NLL of the mixture (nats)")
            + ("; calibrated: after gava-lab calibrate, the isotonic regions and the variance-scaled density"
               if calibrated else ""))


def metric_label(metric: str) -> str:
    """A table's header of ``metric``: ``'5 s'`` for ``'rmse_5s'``, the panel's label for a metric
    of :data:`UNCERTAINTY_COLUMNS` (``'1-sigma 1 s'``)."""
    return PANEL_LABELS.get(metric) or horizon_label(metric)


def format_calibration(summary: pd.DataFrame) -> str:
    """The calibration figures of a :func:`summarize` frame over :data:`CALIBRATION_COLUMNS`:
    one block per quantity, rows dataset and model, mean and 95% CI over seeds (shares: the
    bounds of :func:`share_ci`)."""
    blocks = []
    for title, columns in CALIBRATION_BLOCKS.items():
        shares = all(is_share(c) for c in columns.values())
        blocks.append(_by_model(summary, columns, f"{title}; {ci_title(summary, 'calibration', shares)}", decimals=3))
    return "\n\n".join(blocks)


def _render(lines: list[list[str]], title: str) -> str:
    widths = [max(len(row[i]) for row in lines) for i in range(len(lines[0]))]
    out = [title]
    for j, row in enumerate(lines):
        out.append("  ".join(cell.ljust(w) for cell, w in zip(row, widths)))
        if j == 0:
            out.append("  ".join("-" * w for w in widths))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab results", description="Summaries over run directories.")
    parser.add_argument("root", help="a directory holding run directories (e.g. logs/ or one multirun folder)")
    parser.add_argument("--table", choices=("1", "2"), default="1", help="1: models x horizons; 2: horizons x "
                        "variants; each with a second panel: ellipse coverage and mixture NLL at 1, 3, 5 s")
    parser.add_argument("--baselines", action="store_true", help="also list the baselines tested inside the runs "
                        "(one row per baseline and test split)")
    parser.add_argument("--evals", action="store_true", help="include gava-lab eval runs (with the seed of the "
                        "run they tested)")
    parser.add_argument("--calibration", action="store_true", help="calibration instead of RMSE: ellipse coverage, "
                        "NLL by horizon, maneuver accuracy beside the base rate, ECE")
    parser.add_argument("--csv", type=Path, default=None, help="write the tidy per-run table here")
    args = parser.parse_args(argv)
    if not Path(args.root).is_dir():
        raise SystemExit(f"gava-lab results: {args.root}: no such directory")
    frame = collect(args.root, include_baselines=args.baselines, include_evals=args.evals)
    if frame.empty:
        untrained = untrained_note(args.root)
        found = RunDir.find(args.root)
        untested = [r for r in found if not r.metrics.get("models")]
        if untested:
            raise SystemExit(f"gava-lab results: the {len(untested)} run director{'y' if len(untested) == 1 else 'ies'} "
                             f"under {args.root} hold no test metrics (trained with test=false, validation only: "
                             "their learning curves are gava-lab curves <run>)")
        raise SystemExit(f"gava-lab results: no run directories (metrics.json + config.yaml) under {args.root}"
                         + (f"\n{untrained}" if untrained else ""))
    frame = split_settings(dedupe_baselines(frame))
    if args.csv:
        frame.to_csv(args.csv, index=False)
    by = ("dataset", "model", "run_kind") if args.evals else ("dataset", "model")
    metrics = CALIBRATION_COLUMNS if args.calibration else (*RMSE_COLUMNS, *UNCERTAINTY_COLUMNS)
    summary = summarize(frame, metrics=metrics, by=by)
    if args.evals:
        summary["model"] = [m if k != EVAL else f"{m} (eval)" for m, k in zip(summary["model"], summary["run_kind"])]
    if args.calibration:
        print(format_calibration(summary))
    else:
        print(format_table1(summary) if args.table == "1" else format_table2(summary))
    for note in (budget_note(frame), thread_warning(frame), untrained_note(args.root)):
        if note:
            print(note)
