# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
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
# # Do the simulated humans drive like real ones? The scenarios beside a real NGSIM minute
#
# Issue 33. The default SUMO scenario's human drivers keep their lane exactly, sense perfectly and
# are recorded without noise; `simulation=imperfect` adds SL2015 lane-keeping wander (`lcSigma`),
# SUMO's driver state device (perception errors) and a video-tracking measurement (position noise,
# then smoothing; speeds and accelerations derived from the smoothed positions). Here both
# scenarios' human drivers stand beside every vehicle of one real minute of NGSIM I-80
# (`../shared/data/ngsim-i80-first-minute/`, 77 vehicles, 97% of rows below 10 m/s), with every
# statistic computed the same way at 2 Hz, the real minute's measured rate
# (`gava_lab.data.traffic_stats`). The congested rows (< 10 m/s) are the like-for-like
# comparison. Distances to the real samples: 1-Wasserstein (W1, in the statistic's unit) and the
# Kolmogorov-Smirnov statistic (KS). The numbers are committed under `results/realism/`
# (`gava-lab realism` recomputes them where `../shared` exists); this notebook only reads them.
#
# One real minute is a small sample (8 lane changes, 72 lane-keeping stints in the congested
# rows): the comparison says which scenario is nearer, not that either matches NGSIM as a whole.

# %% tags=["parameters"]
REALISM_DIR = "../results/realism"  # statistics.csv, histograms.json, provenance.json (gava-lab realism)
QUICK = False  # smaller figures
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
RESULTS_ROOT = "../results"  # holds the campaigns of SCENARIO_ROOTS and ZERO_SHOT_ROOT
SCENARIO_ROOTS = {"default": ["table1_core", "table2_core"], "imperfect": ["imperfect"]}  # campaigns under RESULTS_ROOT
MODELS = ["GAVA", "GAVA (-VM)", "STDAN"]  # the models of campaign imperfect
ZERO_SHOT_ROOT = "zero_shot"  # under RESULTS_ROOT: gava-lab eval ... use_run_data=false on the real minute

# %%
from pathlib import Path

from IPython.display import Markdown, display

from gava_lab import results
from gava_lab.reporting import experiments, realism, scenarios
from gava_lab.reporting.outputs import NotebookOutputs

out = NotebookOutputs("09_realism", Path(OUT_DIR), dpi=80 if QUICK else 150)
table, hist, provenance = realism.read_realism(REALISM_DIR)
sources = ", ".join(f"{name}: `{f['file']}`" for name, f in provenance["files"].items())
display(Markdown(f"Sources: {sources}; computed at commit `{(provenance['git'] or {}).get('commit', '?')[:7]}`."))

# %% [markdown]
# ## Medians, spreads and distances to the real minute (every row; congested rows)

# %%
for regime in realism.REGIMES:
    shown = realism.summary_table(table, regime)
    display(Markdown(f"*{regime}: median (standard deviation) per source, and distances to the real minute*"), shown)
    out.table(shown, f"realism_{'congested' if 'congested' in regime else 'all'}",
              title=f"{regime}: median (std) per source and distances to the real minute")
nearer = {regime: realism.nearer_than(table, "SUMO imperfect", "SUMO default", regime) for regime in realism.REGIMES}
display(Markdown("**Where `imperfect` is nearer the real minute than `default` (W1):** " + "; ".join(
    f"{regime}: " + ", ".join(s for s, yes in flags.items() if yes) for regime, flags in nearer.items())))

# %% [markdown]
# ## The distributions

# %%
for regime in realism.REGIMES:
    fig = realism.plot_histograms(hist, regime)
    out.figure(fig, f"realism_{'congested' if 'congested' in regime else 'all'}")

# %% [markdown]
# ## The models trained on each scenario, tested on its own test split
#
# RMSE (m) and the share of true positions inside the evaluated mode's 1- and 2-sigma ellipses
# (a calibrated Gaussian: 39.3% and 86.5%), mean over training seeds with its 95% CI (`n` seeds;
# one seed has no interval). The two settings have different test sets, so a difference in RMSE
# between them is a difference of data as much as of models; the coverage is comparable.

# %%
summary = scenarios.scenario_summary(
    {setting: [Path(RESULTS_ROOT) / r for r in roots] for setting, roots in SCENARIO_ROOTS.items()}, MODELS)
if summary.empty or "imperfect" not in set(summary["setting"]):
    out.missing("runs of campaign imperfect", experiments.campaign_command("imperfect")[0] or "gava-lab campaign imperfect",
                f"No finished run under {Path(RESULTS_ROOT) / SCENARIO_ROOTS['imperfect'][0]} yet.")
if not summary.empty:
    display(Markdown(f"*{results.ci_title(summary)}*"), summary.round(3))
    out.table(summary, "scenarios_summary", title="Trained and tested on each scenario: RMSE and coverage")
    out.figure(scenarios.coverage_figure(summary), "scenarios_coverage")
    gap = scenarios.coverage_gap(scenarios.scenario_runs(
        {setting: [Path(RESULTS_ROOT) / r for r in roots] for setting, roots in SCENARIO_ROOTS.items()}, MODELS))
    display(gap.round(1))
    out.table(gap, "scenarios_coverage_gap", title="Per run: the largest distance of the coverage from nominal over 1-5 s")

# %% [markdown]
# ## Zero-shot on the real minute
#
# Each model scored on every vehicle of the real I-80 minute (`preprocessing.split=test_only`,
# 18,578 samples of the 72 vehicles with a 3 s history), beside constant velocity on the same
# samples. One minute of congested traffic on another road: a check of transfer, not a benchmark.

# %%
ZERO_SHOT_ROOT = Path(RESULTS_ROOT) / ZERO_SHOT_ROOT
zero_shot = scenarios.zero_shot_summary(ZERO_SHOT_ROOT) if ZERO_SHOT_ROOT.is_dir() else None
if zero_shot is None or zero_shot.empty:
    out.missing("zero-shot evaluations", "gava-lab eval run_dir=<run> use_run_data=false dataset=ngsim "
                "'dataset.paths=[../shared/data/ngsim-i80-first-minute/i80-0400-first-minute-interp10hz.txt]'",
                f"No evaluation under {ZERO_SHOT_ROOT}.")
else:
    display(zero_shot.round(3))
    out.table(zero_shot, "zero_shot_real_minute", title="Zero-shot on the real I-80 minute")

# %%
manifest = out.finish()
