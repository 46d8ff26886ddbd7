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
# # Mixed autonomy: error by target speed, automation type and AV penetration
#
# Analyses the paper does not report, from the test metrics every run already holds
# (`metrics.json`, flattened by `gava_lab.results.collect`):
#
# - RMSE per bin of the target's present speed (`rmse_by_speed/<bin>/rmse_<h>s`; the bins are
#   the visual-sector thresholds, default `<30`, `30-60`, `60-90`, `>=90` km/h);
# - RMSE per automation type of the target (`rmse_by_automation/{human,ACC,CACC}/...`);
# - RMSE against the AV penetration rate of the simulated traffic (SUMO runs at several
#   `simulation.vehicles.av_penetration`);
# - where the visual matrix helps: GAVA against GAVA (-VM) on the same data and seed, per speed
#   bin and automation type (`gain = RMSE(-VM) - RMSE(GAVA)`, positive when the matrix helps);
# - the same pair trained on shares of the training vehicles (issue 35, data efficiency).

# %% tags=["parameters"]
RESULTS_ROOT = None  # run directories (metrics.json + config.yaml) under one folder or a list; None: ../results (the tables' rows), with the runs under ../logs beside them as rows of their own
QUICK = False  # smaller figures
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
EXPERIMENTS = None  # runs compared per speed bin / automation type, paired for the VM gain; None: Table II's
# SUMO runs at several AV penetration rates: the av_penetration preset's (gava_sumo) and the
# mixed_autonomy campaign's (GAVA and GAVA (-VM); 30% is the default data's Table I/II runs)
PENETRATION_EXPERIMENTS = ["gava_sumo", "table1_gava", "table2_no_vm"]
HORIZON_S = 5  # horizon of the figures
OURS = "GAVA"
REFERENCE = "GAVA (-VM)"  # the variant without the visual matrix
SCENARIO = None  # the SUMO scenario (simulation.name) of the runs on shares of the training vehicles; None: the main job's, as in the claims ledger

# %%
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import display

from gava_lab import results
from gava_lab.reporting import claims, compare, data_efficiency, experiments, groups, plots, runinfo
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)

VM_PAIR = experiments.table_command(2, [OURS, REFERENCE])
EXPERIMENTS = EXPERIMENTS or list(experiments.table_experiments(2).values())
AV_PENETRATION = experiments.preset_command("av_penetration")
out = NotebookOutputs("06_mixed_autonomy", Path(OUT_DIR), dpi=80 if QUICK else 150)
metric = plots.horizon_metric(HORIZON_S)
# the trained runs, and the baselines tested inside them (one row per baseline and test split);
# the runs of the other roots (../logs: the demo, runs trained here) are models of their own,
# named by where they ran, their steps and seeds
collected, beside = runinfo.own_and_beside(runinfo.with_av_penetration(
    runinfo.collect_runs(ROOTS, out, VM_PAIR, include_baselines=True)))
every_run = collected[collected["kind"] != "baseline"]
tested_baselines = collected[collected["kind"] == "baseline"]
ignore = (*runinfo.NOT_A_SETTING, runinfo.AV_PENETRATION_KEY)


runs, left_out = runinfo.comparable_runs(compare.select_runs(every_run, EXPERIMENTS), ignore=ignore)
runs = pd.concat([runs, compare.select_runs(beside, EXPERIMENTS)], ignore_index=True)
runs = groups.one_run_per_seed(runs)
runinfo.say_left_out(left_out)
print(f"{len(runs)} runs of {EXPERIMENTS}; models {sorted(set(runs['model']))}")
note = results.budget_note(runs)
if note:
    print(note)
if runs.empty:
    out.missing(f"runs of {EXPERIMENTS}", VM_PAIR)
elif not np.isfinite(runs[metric].astype(float)).any():
    print(f"note: no run has a {HORIZON_S} s test step (e.g. limit_test_batches cut the test split); "
          "set HORIZON_S lower to see the shorter horizons")


# %% [markdown]
# ## Error by the target's speed bin

# %%
by = ("dataset", "av_penetration", "model")
speed = groups.summarize_by_group(groups.long_by_group(runs, groups.SPEED), by=by)
if speed.empty and not runs.empty:
    out.missing("rmse_by_speed in the runs' metrics.json", VM_PAIR, "Rerun or re-evaluate them (gava-lab eval).")
elif not speed.empty:
    out.table(speed, "speed_bins", title="RMSE (m) by the target's speed bin, " + plots.ci_phrase(speed),
              display=compare.format_summary(speed, [*by, "group", "num_samples"]))
    display(compare.format_summary(speed, [*by, "group", "num_samples"]))
    title = f"RMSE at {HORIZON_S} s by the target's speed ({plots.ci_phrase(speed)})"
    out.figure(plots.add_note(plots.per_group_figure(speed, metric, title), note), "speed_bins")

# %% [markdown]
# ## Error for human-driven and automated targets

# %%
automation = groups.summarize_by_group(groups.long_by_group(runs, groups.AUTOMATION), by=by)
if automation.empty and not runs.empty:
    out.missing("rmse_by_automation in the runs' metrics.json", VM_PAIR,
                "Rerun or re-evaluate them (gava-lab eval).")
elif not automation.empty:
    out.table(automation, "automation", title="RMSE (m) by the target's automation type, " + plots.ci_phrase(automation),
              display=compare.format_summary(automation, [*by, "group", "num_samples"]))
    display(compare.format_summary(automation, [*by, "group", "num_samples"]))
    without = [g for g in groups.AUTOMATION_NAMES if g not in set(automation["group"])]
    valued = set(automation.loc[automation[metric].notna(), "group"])
    no_value = [g for g in groups.AUTOMATION_NAMES if g in set(automation["group"]) and g not in valued]
    caption = "".join([f"; no test samples of {', '.join(without)}" if without else "",
                       f"; no {HORIZON_S} s future for {', '.join(no_value)}" if no_value else ""])
    if without or no_value:
        print(f"no bar (absent, not zero) for {without + no_value}: no test target of that type, "
              f"or none with a {HORIZON_S} s future")
    title = f"RMSE at {HORIZON_S} s by the target's automation type ({plots.ci_phrase(automation)}{caption})"
    out.figure(plots.add_note(plots.per_group_figure(automation, metric, title), note), "automation")
    if set(automation["group"]) <= {"human"}:
        out.missing("automated targets (ACC/CACC)", AV_PENETRATION,
                    "Every tested target is human-driven; simulated mixed traffic has automated ones.")

# %% [markdown]
# ## Error against the AV penetration rate
#
# Each penetration rate is its own simulation, so its test set differs: the curve mixes the
# model's behaviour with how the traffic itself changes.

# %%
sumo_runs = every_run[every_run["dataset"] == "sumo"]
pen_runs, pen_left_out = runinfo.comparable_runs(compare.select_runs(sumo_runs, PENETRATION_EXPERIMENTS),
                                                 spread="av_penetration", ignore=ignore)
pen_runs = pd.concat([pen_runs, compare.select_runs(beside[beside["dataset"] == "sumo"], PENETRATION_EXPERIMENTS)],
                     ignore_index=True)
pen_runs = groups.one_run_per_seed(pen_runs)
rates = sorted(set(pen_runs["av_penetration"].dropna()))
if len(rates) < 2:
    out.missing("SUMO runs at several AV penetration rates", AV_PENETRATION,
                f"Found {len(rates)} rate(s) {rates} among runs of {PENETRATION_EXPERIMENTS}.")
if rates:
    # the baselines tested inside these runs, one per test split: how hard each rate's traffic is
    pen_baselines = results.dedupe_baselines(tested_baselines[tested_baselines["run_dir"].isin(pen_runs["run_dir"])])
    penetration = results.summarize(pd.concat([pen_runs, pen_baselines], ignore_index=True),
                                    by=("model", "av_penetration")).sort_values(["model", "av_penetration"])
    out.table(penetration, "av_penetration", title="RMSE (m) against the AV penetration rate (SUMO), " + plots.ci_phrase(penetration),
              display=compare.format_summary(penetration, ["model", "av_penetration"]))
    display(compare.format_summary(penetration, ["model", "av_penetration"]))
    pen_auto = groups.summarize_by_group(groups.long_by_group(pen_runs, groups.AUTOMATION), by=("model", "av_penetration"))
    fig = plots.penetration_figure(penetration, pen_auto, metric, ours=OURS)
    out.figure(plots.add_note(fig, results.budget_note(pen_runs)), "av_penetration")

# %% [markdown]
# ## Where the visual matrix helps: GAVA against GAVA (-VM)

# %%
gain_tables = []
for prefix, name in ((None, "overall"), (groups.SPEED, "speed bin"), (groups.AUTOMATION, "automation type")):
    gain = groups.paired_gain(runs, prefix, OURS, REFERENCE, metric)
    if not gain.empty:
        gain_tables.append(gain.assign(by=name))
if not gain_tables and not runs.empty:
    out.missing(f"paired {OURS} and {REFERENCE} runs with a {HORIZON_S} s RMSE", VM_PAIR,
                "Both variants on the same data and seeds are needed.")
elif gain_tables:
    gains = pd.concat(gain_tables, ignore_index=True)[["by", "dataset", "av_penetration", "group", "gain", "gain_ci95",
                                                      "relative_gain", "pairs"]]
    out.table(gains, "vm_gain", title=f"RMSE({REFERENCE}) - RMSE({OURS}) at {HORIZON_S} s (m), paired by seed; "
              "positive: the visual matrix helps")
    display(gains)
    fig = plots.paired_gain_figure(gains, f"RMSE(-VM) - RMSE(GAVA) at {HORIZON_S} s (m)", what="visual-matrix gain")
    out.figure(plots.add_note(fig, note), "vm_gain")

# %% [markdown]
# ## The visual matrix against the share of training vehicles
#
# GAVA and GAVA (-VM) trained on 5% and 20% of the training vehicles (`data.train_fraction`, the
# smaller share inside the larger for one seed) at the same budget in steps, beside the whole
# split (the Table I and II runs), each tested on the whole test split: the runs the claims
# ledger judges for "the visual matrix helps most when data is scarce" (notebook 03,
# `results/README.md`). A cell with one seed is a point without an interval; each says how many
# of the campaign's seeds it has, and a share not run yet stays empty.

# %%
share_runs = data_efficiency.pair_runs(claims.default_runs(ROOTS[0], scenario=SCENARIO))
share_summary = data_efficiency.share_summary(share_runs, metric)
share_gains = data_efficiency.paired_by_share(share_runs, metric)
unfinished = data_efficiency.unfinished(share_summary)
if unfinished:
    out.missing(f"runs of campaign {data_efficiency.CAMPAIGN}", data_efficiency.COMMAND, "; ".join(unfinished) + ".")
if len(share_summary):
    out.table(share_summary, "data_efficiency", title=f"RMSE (m) at {HORIZON_S} s against the share of the training "
              "vehicles, " + plots.ci_phrase(share_summary),
              display=compare.format_summary(share_summary, ["model", "train_fraction"], [metric]))
    display(compare.format_summary(share_summary, ["model", "train_fraction"], [metric]))
    out.table(share_gains, "data_efficiency_gain", title=f"RMSE({data_efficiency.REFERENCE}) - "
              f"RMSE({data_efficiency.OURS}) at {HORIZON_S} s (m), paired by seed within a share; positive: the "
              "visual matrix helps")
    display(share_gains)
    fig = data_efficiency.figure(share_summary, share_gains, metric)
    out.figure(plots.add_note(fig, results.budget_note(share_runs)), "data_efficiency")

# %%
manifest = out.finish()
