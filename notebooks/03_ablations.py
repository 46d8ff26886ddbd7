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
# # Table II: ablations, and a sweep of the visual-sector speed thresholds
#
# GAVA against its variants -IaM (no Interaction-aware module), -VM (no visual matrix) and +NVM
# (unfiltered interaction features added to the nodes), from the training runs of the Table II
# experiments (`report.table: 2` in `conf/experiment/`), mean and 95% CI over training seeds
# ("n = 1, no CI" with one seed), beside Liao et al., ICRA 2024, Table II (NGSIM, *reported*),
# in the paper's layout: horizons as rows, variants as columns, with a second panel: the share of
# test positions inside the 1- and 2-sigma ellipses of the evaluated mode and the mixture NLL at
# 1, 3 and 5 s (a share's interval is the t-interval of its logits, inside [0, 1]). Then GAVA
# runs that differ only in `model.net.visual_matrix.speed_thresholds_kmh` (read from each run's
# `config.yaml`): a sensitivity analysis the paper does not report.

# %% tags=["parameters"]
RESULTS_ROOT = None  # run directories (metrics.json + config.yaml) under one folder or a list; None: ../results (the tables' rows), with the runs under ../logs beside them as rows of their own
QUICK = False  # smaller figures
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
EXPERIMENTS = None  # fnmatch patterns on the experiment; None: Table II's (report.tables in conf/experiment/)
THRESHOLD_EXPERIMENTS = ["table1_gava"]  # GAVA runs compared across speed thresholds
HORIZON_S = 5  # horizon of the bar charts

# %%
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
from IPython.display import Markdown, display

from gava_lab import results
from gava_lab.reporting import claims, compare, experiments, paper, plots, runinfo
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)

TABLE2 = experiments.table_experiments(2)  # {variant: experiment} in the paper's column order
EXPERIMENTS = EXPERIMENTS or list(TABLE2.values())
SPEED_THRESHOLDS = experiments.preset_command("speed_thresholds")

out = NotebookOutputs("03_ablations", Path(OUT_DIR), dpi=80 if QUICK else 150)
metric = plots.horizon_metric(HORIZON_S)
where = " or ".join(map(str, ROOTS))
# the runs of the other roots (../logs: the demo, runs trained here) are columns of their own,
# named by where they ran, their steps and seeds
every_run, beside = runinfo.own_and_beside(runinfo.collect_runs(ROOTS, out, experiments.table_command(2)))
# one setting only: runs that differ from the others in more than experiment and seed (such as
# the threshold sweep below) are left out of Table II
runs, left_out = runinfo.comparable_runs(compare.select_runs(every_run, EXPERIMENTS))
runinfo.say_left_out(left_out, "of Table II, with other overrides")
runs = pd.concat([runs, compare.select_runs(beside, EXPERIMENTS)], ignore_index=True)
note = results.budget_note(runs)
if note:
    display(Markdown(note))
print(f"{len(runs)} Table II runs under {where} (experiments {EXPERIMENTS})")
runs[["source", "experiment", "model", "dataset", "seed", "epochs", "test_samples", *results.RMSE_COLUMNS]]

# %% [markdown]
# ## Measured Table II

# %%
order = list(TABLE2)
table_metrics = [*results.RMSE_COLUMNS, *results.UNCERTAINTY_COLUMNS]  # RMSE, then the second panel
summary = results.summarize(runs, table_metrics) if len(runs) else pd.DataFrame()
if summary.empty:
    out.missing("Table II runs", experiments.table_command(2), f"No run of {EXPERIMENTS} under {where}.")
else:
    rank = {m: i for i, m in enumerate(order)}
    summary = summary.sort_values(["dataset", "model"], key=lambda s: s.map(rank) if s.name == "model" else s,
                                  kind="stable").reset_index(drop=True)
    title = "Table II, measured: " + results.ci_title(summary) + (f". {note}" if note else "")
    out.table(summary, "table2_measured", title=title, display=compare.format_summary(summary, ["dataset", "model"]))
    uncertainty_title = "Table II, measured, second panel. " + results.uncertainty_title(summary)
    panel = list(results.uncertainty_panel(summary).values())
    out.table(summary, "table2_uncertainty", title=uncertainty_title,
              display=compare.format_summary(summary, ["dataset", "model"], panel).rename(columns=results.PANEL_LABELS))
    for dataset, part in summary.groupby("dataset", sort=False):
        # every Table II column, those without a run marked "not run" (never left out silently)
        columns = order + [m for m in part["model"] if m not in rank]
        display(Markdown(f"**{dataset}**: {title}"))
        display(compare.table2_layout(part, columns, absent="not run"))
        display(Markdown(f"**{dataset}**: {uncertainty_title}"))
        display(compare.table2_layout(part, columns, panel, absent="not run", decimals=3))
        absent = [m for m in order if m not in set(part["model"])]
        if absent:
            out.missing(f"Table II variants {absent} on {dataset}",
                        experiments.table_command(2, absent, experiments.paper_dataset(dataset)))
    if "NGSIM" not in {experiments.paper_dataset(d) for d in summary["dataset"]}:
        out.missing("Table II runs on NGSIM (the paper's setting)", experiments.table_command(2, dataset="NGSIM"),
                    "The paper's Table II is on NGSIM; the measured rows are on other data.")

# %% [markdown]
# ## Beside the paper (reported: Liao et al., ICRA 2024, Table II)

# %%
reported = paper.table2()
reported_layout = compare.table2_layout(reported, order)
out.table(reported, "table2_reported", title=f"Table II as reported ({paper.CITATION_TABLE2}); RMSE (m)",
          display=reported_layout)
display(Markdown(f"**Table II as reported** ({paper.CITATION_TABLE2}, NGSIM); RMSE (m)"))
display(reported_layout)
if not summary.empty:
    sbs = compare.side_by_side(summary, reported)
    sbs_title = f"Ours ({results.ci_title(summary)}) beside reported ({paper.CITATION_TABLE2})"
    out.table(sbs, "table2_side_by_side", title=sbs_title, display=compare.format_side_by_side(sbs))
    display(Markdown(f"**{sbs_title}**"))
    display(compare.format_side_by_side(sbs))
    measured = [(f"{dataset}: {title}", compare.table2_layout(part, order + [m for m in part["model"] if m not in rank],
                                                              absent="not run"))
                for dataset, part in summary.groupby("dataset", sort=False)]
    fig = plots.table_figure([*measured, (f"Table II as reported ({paper.CITATION_TABLE2}, NGSIM); RMSE (m)",
                                          reported_layout)], note=results.provenance_note(runs))
    out.figure(fig, "table2_measured")
    datasets = list(dict.fromkeys(summary["dataset"]))
    fig, axes = plt.subplots(1, len(datasets), figsize=(6.5 * len(datasets), 4), squeeze=False)
    for ax, dataset in zip(axes[0], datasets):
        is_ngsim = experiments.paper_dataset(dataset) == "NGSIM"
        plots.grouped_bars(plots.long_by_horizon(summary[summary["dataset"] == dataset]), x="horizon", hue="model",
                           metric="value", ax=ax, reported=plots.long_by_horizon(reported) if is_ngsim else None,
                           ylabel="RMSE (m)")
        ci = plots.ci_phrase(summary[summary["dataset"] == dataset])
        ax.set_title(f"{dataset}: ablations, ours (bars, {ci}) and reported NGSIM (◇)" if is_ngsim
                     else f"{dataset}: ablations ({ci})")
    fig.tight_layout()
    out.figure(plots.add_note(fig, note), "table2_ablations")

# %% [markdown]
# ## Speed thresholds of the adaptive visual sector
#
# Runs of `THRESHOLD_EXPERIMENTS` grouped by the thresholds in their config. Every other setting
# should be equal; the speed-bin metrics of these runs use each run's own bins, so compare bins
# in `06_mixed_autonomy` only between runs with the same thresholds.

# %%
gava_runs = runinfo.with_speed_thresholds(compare.select_runs(every_run, THRESHOLD_EXPERIMENTS))
gava_runs = gava_runs[gava_runs["speed_thresholds"].notna()]
gava_runs, left_out = runinfo.comparable_runs(gava_runs, spread="thresholds_label",
                                              ignore=(*runinfo.NOT_A_SETTING, runinfo.THRESHOLDS_KEY))
runinfo.say_left_out(left_out, "with other overrides besides the thresholds")
settings = gava_runs["thresholds_label"].nunique()
if settings == 0:
    out.missing("GAVA runs with an adaptive visual matrix", SPEED_THRESHOLDS,
                f"No run of {THRESHOLD_EXPERIMENTS} under {where}.")
else:
    thresholds = results.summarize(gava_runs, by=("dataset", "thresholds_label"))
    values = dict(zip(gava_runs["thresholds_label"], gava_runs["speed_thresholds"]))
    thresholds = thresholds.sort_values(["dataset", "thresholds_label"], kind="stable", key=lambda s: s.map(
        values) if s.name == "thresholds_label" else s).reset_index(drop=True)
    out.table(thresholds, "thresholds_sweep", title="GAVA by visual-sector speed thresholds: " + results.ci_title(thresholds),
              display=compare.format_summary(thresholds, ["dataset", "thresholds_label"]))
    display(compare.format_summary(thresholds, ["dataset", "thresholds_label"]))
    if settings < 2:
        out.missing("runs with other speed thresholds", SPEED_THRESHOLDS,
                    f"Only one setting ({thresholds['thresholds_label'].iloc[0]}) was found.")
    datasets = list(dict.fromkeys(thresholds["dataset"]))
    fig, axes = plt.subplots(1, len(datasets), figsize=(6 * len(datasets), 3.8), squeeze=False)
    for ax, dataset in zip(axes[0], datasets):
        long = plots.long_by_horizon(thresholds[thresholds["dataset"] == dataset])
        plots.metric_vs(long, x="thresholds_label", hue="horizon", metric="value", ax=ax,
                        xlabel="speed thresholds", categorical=True)
        ax.set_ylabel("RMSE (m)")
        ax.set_title(f"{dataset}: GAVA against the speed thresholds ({plots.ci_phrase(thresholds)})")
    fig.tight_layout()
    out.figure(plots.add_note(fig, results.budget_note(gava_runs)), "thresholds_sweep")

# %% [markdown]
# ## The claims ledger
#
# Each claim of the paper's experiments (Tables I and II and their text) against the runs on the
# default data at its default AV penetration: our effect with its 95% CI over seeds, whether
# that interval rejects the paper's effect size, the smallest effect these seeds would detect
# (80% power), the verdict and the verdict after Holm's correction over all the comparisons
# (`gava_lab.reporting.claims`; `results/README.md` holds the same table for the committed runs).

# %%
ledger_runs = claims.default_runs(ROOTS[0])  # the first root's runs: one comparison
ledger = claims.ledger(ledger_runs)
out.table(ledger, "claims_ledger", title="Claims ledger (gava-lab claims): effect = (B - A) / B of the test RMSE, "
          "mean ± 95% CI over seeds; " + " ".join(claims.ledger_notes(ledger_runs)))
display(ledger)
display(Markdown("\n\n".join(claims.ledger_notes(ledger_runs))))

# %%
manifest = out.finish()
