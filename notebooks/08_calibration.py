# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.7
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Calibration of the predicted modes (not in the paper)
#
# A multimodal Gaussian predictor is judged by its RMSE and also by whether its uncertainty
# means what it says. From the test metrics every train and eval run writes
# (`metrics.json`, the `calibration` block of `gava_lab.metrics.calibration`), for every
# Table I model found (the constant-velocity baseline, fixed 1 m sigmas, included):
#
# - **ellipse coverage**: the share of ground-truth positions inside the 1-sigma and 2-sigma
#   ellipses of the evaluated (most probable) mode at 1-5 s. A calibrated bivariate Gaussian
#   puts 39.3% and 86.5% there; above: the sigmas are too wide, below: too narrow;
# - **NLL by horizon** of the evaluated mode and of the maneuver mixture (nats);
# - **maneuver heads**: accuracy beside the base rate of the most frequent true class (always
#   guessing it scores that much), and the expected calibration error (ECE, 10 equal-width bins
#   of the top-class probability) with the reliability diagram.
#
# Means and 95% CIs are over distinct training seeds (the shares, coverage, accuracy, base rate and
# ECE, with the t-interval of their logits mapped back, which stays inside [0, 1]; the NLL with
# the t-interval itself); with one seed the tables and figures say "n = 1". Reliability bins are
# pooled over the runs of a model. `gava-lab results <root> --calibration` prints the same numbers. The last section sets the raw figures beside those of
# a post-hoc calibration fitted on validation data (`gava-lab calibrate`).

# %% tags=["parameters"]
RESULTS_ROOT = None  # run directories (metrics.json + config.yaml) under one folder or a list; None: ../results (the tables' rows), with the runs under ../logs beside them as rows of their own
QUICK = False  # smaller figures
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
EXPERIMENTS = None  # fnmatch patterns on the experiment; None: Table I's (report.tables in conf/experiment/)
INCLUDE_CONSTANT_VELOCITY = True  # the constant-velocity baseline tested inside every run

# %%
from pathlib import Path

import pandas as pd
from IPython.display import Markdown, display

from gava_lab import results
from gava_lab.reporting import calibration, compare, experiments, runinfo
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)
EXPERIMENTS = EXPERIMENTS or list(experiments.table_experiments(1).values())

out = NotebookOutputs("08_calibration", Path(OUT_DIR), dpi=80 if QUICK else 150)
where = " or ".join(map(str, ROOTS))
kinds = ("trained", "baseline") if INCLUDE_CONSTANT_VELOCITY else ("trained",)
runs = compare.select_runs(runinfo.collect_runs(ROOTS, out, experiments.table_command(1),
                                                include_baselines=INCLUDE_CONSTANT_VELOCITY), EXPERIMENTS, kinds=kinds)
# the runs of notebook 02's Table I: one setting (not GAVA at other AV penetrations, budgets or
# output forms, nor a row's variants); those of the other roots (../logs: the demo, runs trained
# here) rows of their own, named by where they ran, their steps and seeds
runs, beside = runinfo.own_and_beside(runs)
runs, left_out, variants = runinfo.table1_runs(runs)
runinfo.say_left_out(left_out)
runinfo.say_left_out(variants, "of variants of a row's model")
runs = pd.concat([runs, beside], ignore_index=True)
runs = runs[runs.get("calibration/coverage_1sigma_1s", pd.Series(dtype=float)).notna()] if len(runs) else runs
summary = results.summarize(runs, metrics=results.CALIBRATION_COLUMNS) if len(runs) else pd.DataFrame()
if summary.empty:
    out.missing("Table I runs with calibration metrics", experiments.table_command(1),
                f"No run of {EXPERIMENTS} under {where} records the calibration block (runs older than it: "
                "re-test them with gava-lab eval run_dir=<run>).")
else:
    title = ("Calibration of the Table I models: " + results.ci_title(summary, "shares", shares=True) + "; "
             + results.ci_title(summary, "NLL (nats)"))
    note = results.budget_note(runs)
    display(Markdown(f"**{title}**" + (f"\n\n{note}" if note else "")))
    out.table(summary, "calibration_summary", title=title,
              display=compare.format_summary(summary, ["dataset", "model"], results.CALIBRATION_COLUMNS))
    for block, columns in results.CALIBRATION_BLOCKS.items():
        shown = compare.format_summary(summary, ["dataset", "model"], list(columns.values()))
        display(Markdown(f"*{block}*"))
        display(shown.rename(columns={v: k for k, v in columns.items()}))

# %% [markdown]
# ## Coverage against horizon

# %%
if not summary.empty:
    out.figure(calibration.coverage_figure(summary), "calibration_coverage")

# %% [markdown]
# ## Reliability of the maneuver probabilities

# %%
if not summary.empty:
    pooled = calibration.reliability(runs)
    out.table(pooled, "calibration_reliability", title="Reliability bins, pooled over the runs of each model")
    out.figure(calibration.reliability_figure(pooled), "calibration_reliability")

# %% [markdown]
# ## Post-hoc calibration: raw against calibrated
#
# `gava-lab calibrate run_dir=<run>` fits four calibrations on the run's validation split, never
# on test (`docs/calibration.md`): temperature scaling of both maneuver heads, variance scaling
# of every mode's sigmas per future step and axis (the mixture NLL's optimum), isotonic
# recalibration of the chi-square CDF of the evaluated mode's squared Mahalanobis distance, and
# split-conformal regions at 80% and 95%. `gava-lab eval` of a run with `calibration.json`
# scores them on test beside the raw model; every such eval under the roots (`RESULTS_ROOT`) is shown (the
# default and imperfect runs on their own test splits, and zero-shot on the real I-80 minute),
# one colour per eval. "gap": the mean |coverage - level| over the levels 0.05, ..., 0.95.

# %%
recalibrated = calibration.calibrated_runs(runinfo.collect_roots(ROOTS, include_evals=True))
if recalibrated.empty:
    out.missing("evals with a post-hoc calibration", "gava-lab calibrate run_dir=<run>\ngava-lab eval run_dir=<run>",
                f"No eval under {where} scores a calibration (docs/calibration.md has the commands of the committed ones).")
else:
    table = calibration.recalibration_table(recalibrated)
    out.table(table, "recalibration", title="Raw against post-hoc calibrated (fitted on validation, scored on test)")
    out.figure(calibration.recalibration_figure(recalibrated), "recalibration_coverage")

# %%
manifest = out.finish()
