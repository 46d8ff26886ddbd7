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
# # Table I: GAVA and the baselines, measured beside reported
#
# Our RMSE (m) at 1-5 s, mean and 95% confidence interval over training seeds
# (`gava_lab.results`; with one seed: the value alone, "n = 1, no CI"), and in a second panel the
# uncertainty of the same rows (the share of test positions inside the 1- and 2-sigma ellipses of
# the evaluated mode and the mixture NLL at 1, 3 and 5 s, which the paper does not report; a
# share's interval is the t-interval of its logits, inside [0, 1]), for the training runs of
# the Table I experiments (`report.table: 1` in `conf/experiment/`; the main job `gava-lab train`
# / `make demo` is `table1_gava`), beside the numbers reported in Liao et al., ICRA 2024,
# Table I (`gava_lab.reporting.paper`, marked *reported*). The 5 s improvement is computed as the
# paper states it: the relative reduction of the 5 s RMSE against the best baseline,
# `(best_baseline - ours) / best_baseline`, for our runs and, recomputed from Table I, for the
# paper's own numbers (next to the percentages the paper's text claims).

# %% tags=["parameters"]
RESULTS_ROOT = None  # run directories (metrics.json + config.yaml) under one folder or a list; None: ../results (the tables' rows), with the runs under ../logs beside them as rows of their own
QUICK = False  # smaller figures
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
EXPERIMENTS = None  # fnmatch patterns on the experiment; None: Table I's (report.tables in conf/experiment/)
OURS = "GAVA"  # the model whose improvement is computed
HORIZON_S = 5  # horizon of the improvement (the paper: 5 s)
INCLUDE_CONSTANT_VELOCITY = True  # the constant-velocity baseline tested inside every run
IMPROVEMENT_EXCLUDE = []  # models left out of the best baseline of OUR runs (none by default)
REPORTED_EXCLUDE = []  # models left out of the best baseline when recomputing the PAPER's numbers
PUBLISHED_FORM = "model/output_form=published"  # the override of the "as published" runs

# %%
from pathlib import Path

import pandas as pd
from IPython.display import Markdown, display

from gava_lab import results
from gava_lab.reporting import compare, experiments, paper, plots, runinfo
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)

TABLE1 = experiments.table_experiments(1)  # {row: experiment}, from conf/experiment/
EXPERIMENTS = EXPERIMENTS or list(TABLE1.values())

out = NotebookOutputs("02_main_results", Path(OUT_DIR), dpi=80 if QUICK else 150)
metric = plots.horizon_metric(HORIZON_S)
where = " or ".join(map(str, ROOTS))
kinds = ("trained", "baseline") if INCLUDE_CONSTANT_VELOCITY else ("trained",)
runs = compare.select_runs(runinfo.collect_runs(ROOTS, out, experiments.table_command(1),
                                                include_baselines=INCLUDE_CONSTANT_VELOCITY), EXPERIMENTS, kinds=kinds)
# the runs of the other roots (../logs: the demo, runs trained here) are rows of their own,
# named by where they ran, their steps and seeds
runs, beside = runinfo.own_and_beside(runs)
# one setting only: runs that differ from the others in more than experiment, seed and
# model-specific overrides (the rows are different models) are left out, and so are the runs
# of a row's variants (GAVA at other speed thresholds: experiment table1_gava plus model.net.*);
# the "as published" runs (the same setting plus PUBLISHED_FORM) get their own table below
runs, left_out, variants = runinfo.table1_runs(runs)
table_setting = runs["setting"].iloc[0] if len(runs) else ""
published = runinfo.runs_of_variant(left_out, table_setting, PUBLISHED_FORM)
left_out = left_out[~left_out["run_dir"].isin(published["run_dir"])]
runinfo.say_left_out(left_out)
runinfo.say_left_out(variants, "of variants of a row's model")
# (the registry already keeps one row per deterministic baseline and test split, and leaves
# gava-lab eval runs out)
note = results.budget_note(runs)
if note:
    display(Markdown(note))
runs = pd.concat([runs, beside], ignore_index=True)
print(f"{len(runs)} Table I rows under {where} (experiments {EXPERIMENTS})")
runs[["source", "experiment", "model", "dataset", "seed", "epochs", "test_samples", *results.RMSE_COLUMNS]]

# %% [markdown]
# ## Measured Table I

# %%
table_metrics = [*results.RMSE_COLUMNS, *results.UNCERTAINTY_COLUMNS]  # RMSE, then the second panel
summary = results.summarize(runs, table_metrics) if len(runs) else pd.DataFrame()
if summary.empty:
    out.missing("Table I runs", experiments.table_command(1), f"No run of {EXPERIMENTS} under {where}.")
else:
    title = "Table I, measured: " + results.ci_title(summary) + (f". {note}" if note else "")
    # every Table I row, those without a run marked "not run" (never left out silently)
    order = list(TABLE1) + sorted(set(summary["model"]) - set(TABLE1))
    layout = compare.table1_layout(summary, order, absent="not run")
    out.table(summary, "table1_measured", title=title, display=layout)
    display(Markdown(f"**{title}**"))
    display(layout)
    uncertainty_title = "Table I, measured, second panel. " + results.uncertainty_title(summary)
    uncertainty = compare.table1_layout(summary, order, list(results.uncertainty_panel(summary).values()),
                                        absent="not run", decimals=3)
    out.table(summary, "table1_uncertainty", title=uncertainty_title, display=uncertainty)
    display(Markdown(f"**{uncertainty_title}**"))
    display(uncertainty)
    # the recipe each row trained with, read from its runs' configs (issue 35: the baselines'
    # screen, docs/training.md); the shared recipe's other settings (CE weight 3, 0.1 x MSE) are
    # every row's
    recipes = runinfo.recipe_labels(runs)
    recipe_table = pd.DataFrame({"model": [m for m in order if m in recipes],
                                 "recipe": [recipes[m] for m in order if m in recipes]})
    out.table(recipe_table, "table1_recipes", title="Table I, the recipe of each row")
    display(Markdown("**Table I, the recipe of each row**"))
    display(recipe_table)
    measured_datasets = set(summary["dataset"])
    for dataset, part in summary.groupby("dataset", sort=False):
        paper_name = experiments.paper_dataset(dataset)
        absent = [m for m in TABLE1 if m not in set(part["model"])]
        if absent:
            out.missing(f"Table I models {absent} on {dataset}", experiments.table_command(1, absent, paper_name))
    have = {experiments.paper_dataset(d) for d in measured_datasets}
    for paper_name in paper.PAPER_DATASETS:
        if paper_name not in have:
            out.missing(f"Table I runs on {paper_name}", experiments.table_command(1, dataset=paper_name),
                        f"No measured {paper_name} rows; the paper's numbers are shown alone.")

# %% [markdown]
# ## Table I "as published": the models predicting positions themselves
#
# Our learned models predict offsets from a constant-velocity rollout of the target's own
# history (`docs/model.md`, "Output parametrisation"); the papers' models predict the positions
# themselves. `model/output_form=published` trains them that way, with the same data, budget and
# seeds (`conf/multirun/table1_published.yaml`; on the simulated data, the `tables_extra`
# campaign's `*_published` rows). Each model beside its "as published" form; a form without
# runs is listed as "not run".

# %%
published_experiments = experiments.preset_params("table1_published")["experiment"].split(",")
published_rows = [m for m, e in TABLE1.items() if e in published_experiments]
as_published = published[published["kind"] == "trained"].assign(model=lambda f: f["model"] + " (as published)")
forms = pd.concat([runs[(runs["kind"] == "trained") & runs["model"].isin(published_rows)], as_published],
                  ignore_index=True)
forms_summary = results.summarize(forms) if len(forms) else pd.DataFrame()
if as_published.empty:
    out.missing('Table I "as published" runs', experiments.preset_command("table1_published"),
                f"No run of {published_experiments} with {PUBLISHED_FORM} in the setting of the Table I runs.")
if not forms_summary.empty:
    forms_title = ('Table I, our output form beside "as published" (no constant-velocity prior): '
                   + results.ci_title(forms_summary))
    forms_layout = compare.table1_layout(forms_summary, [n for m in published_rows for n in (m, f"{m} (as published)")],
                                         absent="not run")
    out.table(forms_summary, "table1_published", title=forms_title, display=forms_layout)
    display(Markdown(f"**{forms_title}**"))
    display(forms_layout)

# %% [markdown]
# ## Beside the paper (reported: Liao et al., ICRA 2024, Table I)

# %%
reported = paper.table1()
reported_layout = compare.table1_layout(reported)
out.table(reported, "table1_reported", title=f"Table I as reported ({paper.CITATION_TABLE1}); RMSE (m)",
          display=reported_layout)
display(Markdown(f"**Table I as reported** ({paper.CITATION_TABLE1}); RMSE (m)"))
display(reported_layout)
if not summary.empty:
    sbs = compare.side_by_side(summary, reported)
    sbs_title = f"Ours ({results.ci_title(summary, 'RMSE (m)')}) beside reported ({paper.CITATION_TABLE1})"
    out.table(sbs, "table1_side_by_side", title=sbs_title, display=compare.format_side_by_side(sbs))
    display(Markdown(f"**{sbs_title}**"))
    display(compare.format_side_by_side(sbs))
    same_models = [m for m in order if m in set(reported["model"])]
    fig = plots.table_figure([(title, layout), (f"Table I as reported ({paper.CITATION_TABLE1}), the same models; "
                                                "RMSE (m)", compare.table1_layout(reported, same_models))],
                             note=results.provenance_note(runs))
    out.figure(fig, "table1_measured")
    fig = plots.rmse_vs_horizon(summary, reported, panel_map=experiments.paper_datasets(),
                                title=f"Table I: ours (solid, {plots.ci_phrase(summary)}) and reported (dashed)")
    out.figure(plots.add_note(fig, note), "table1_rmse_vs_horizon")

# %%
fig = plots.reported_vs_horizon(reported, list(TABLE1),
                                title=f"Reported RMSE of the models we train ({paper.CITATION_TABLE1})")
out.figure(fig, "table1_reported_rmse")

# %% [markdown]
# ## Improvement at the horizon over the best baseline
#
# `improvement = (best_baseline - ours) / best_baseline` per dataset; a negative value means a
# baseline is better. "Best baseline" is the lowest RMSE among all other rows of the dataset,
# minus the excluded models (parameters `IMPROVEMENT_EXCLUDE`, `REPORTED_EXCLUDE`; none by
# default, so nothing is cherry-picked).

# %%
tables = []
if not summary.empty:
    # over the table's own rows: a row of another root is no baseline
    mine = compare.improvement_over_best_baseline(summary, OURS, metric,
                                                  exclude=[*IMPROVEMENT_EXCLUDE, *set(beside["model"])])
    tables.append(mine.assign(source="measured", n_seeds=[
        int(summary.loc[(summary["dataset"] == d) & (summary["model"] == OURS), "n"].iloc[0]) for d in mine["dataset"]]))
    if mine.empty:
        out.missing(f"{OURS} runs", experiments.table_command(1, [OURS]), "No measured row of the model to compare.")
recomputed = compare.improvement_over_best_baseline(reported, OURS, metric, exclude=REPORTED_EXCLUDE)
if HORIZON_S == 5:
    recomputed = recomputed.merge(paper.claimed_improvements()[["dataset", "claimed_improvement"]], on="dataset", how="left")
tables.append(recomputed.assign(source=f"recomputed from {paper.CITATION_TABLE1}"))
improvement = pd.concat(tables, ignore_index=True)
if "n_seeds" in improvement:
    improvement["n_seeds"] = improvement["n_seeds"].astype("Int64")
shown = improvement.copy()
for column in ("improvement", "claimed_improvement"):
    if column in shown:
        shown[column] = shown[column].map(lambda v: "-" if pd.isna(v) else f"{100 * v:.1f}%")
out.table(improvement, "table1_improvement",
          title=f"Relative RMSE reduction at {HORIZON_S} s against the best baseline: (best - ours) / best",
          display=shown)
display(shown)

# %%
if not recomputed.empty and "claimed_improvement" in recomputed:
    lines = []
    for _, r in recomputed.iterrows():
        lines.append(f"- {r['dataset']}: recomputed {100 * r['improvement']:.1f}% against {r['best_baseline']} "
                     f"({r['best_baseline_rmse']:.2f} m), claimed {100 * r['claimed_improvement']:.1f}% "
                     f"({paper.CITATION_CLAIMS}).")
    display(Markdown("The paper's claimed improvements against the same formula applied to its own Table I:\n\n"
                     + "\n".join(lines)))

# %%
manifest = out.finish()
