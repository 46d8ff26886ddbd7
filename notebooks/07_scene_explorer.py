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
# # Scene explorer: one scene at a time, two runs side by side
#
# Why does GAVA beat or lose to GAVA (-VM) on a scene? Step through the scenes of a split with
# the slider or the previous/next buttons, or jump to a sample id; filter by the target's speed
# bin (the visual-sector thresholds), its maneuver labels, its automation type, its number of
# neighbours and whether run A called the lateral or longitudinal maneuver wrong; order the
# scenes by run A's error ("5% worst of A") or by the gap between the runs ("5% largest A-B
# gap"). The explorer opens at run A's worst scene by 5 s error among the scenes with
# neighbours. Both runs are drawn on one road at road scale (plotly: zoom, pan, hover; each run
# in its own colour): lanes, the detection area, the target (yellow) and its neighbours coloured
# by automation type, the 3 s histories, the ground truth (red dashed), each run's visual sector
# at the target's speed, lines to the 8 neighbours the target attends to most in the
# vision-aware module's last GAT layer (width: the attention), and every predicted mode with
# its 1-sigma ellipses at 1-5 s. Hover a neighbour for its id, speed, automation type and each
# run's V and attention; hover a mode for its probability, RMSE and FDE. The time slider below
# the road (or ▶) replays the 3 s history and the 5 s future. `INTERACTIVE = False` shows the
# static PNG instead (what `save_scenes` writes). Every change of scene runs the models on that
# one scene (`gava_lab.predict.Predictor`), nothing retrains. The scenes are a fixed,
# evenly spread subset of the split (`MAX_SCENES`); the errors used for ranking are the
# evaluated (most probable) mode's ADE over the scene's future. By default run A is the best
# GAVA run and run B the best GAVA (-VM) run under `RESULTS_ROOT`, by 5 s RMSE, each labelled by
# its model, experiment, seed and where it comes from. The logic is `gava_lab.reporting.explorer`,
# usable from scripts too.

# %% tags=["parameters"]
RESULTS_ROOT = None  # run directories under one folder or a list; None: ../results and ../logs together (a run reached twice is one run)
QUICK = False  # fewer scenes in the pool, fewer PNGs
OUT_DIR = "../outputs/notebooks"  # PNGs of the worst scenes, their table and the default scene's HTML go here
MODELS = ["GAVA", "GAVA (-VM)"]  # the defaults of run A and run B: the best run of each
RUN_A = None  # a run directory instead of the default
RUN_B = None
SPLIT = "test"
MAX_SCENES = 2048  # scenes in the pool (spread evenly over the split)
CHECKPOINT = "best"
WORST_PERCENT = 5.0  # the scenes written as PNGs: this share of run A's worst
SAVE_SCENES = 6
INTERACTIVE = True  # the plotly figure; False: the static PNG

# %%
from pathlib import Path

from IPython.display import display

from gava_lab.reporting import experiments, runinfo
from gava_lab.reporting import explorer as ex
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)

out = NotebookOutputs("07_scene_explorer", Path(OUT_DIR), dpi=80 if QUICK else 120)
candidates = ex.find_runs(ROOTS)
runs = ex.labelled_runs(candidates, extra=(RUN_A, RUN_B))
by_dir = {Path(d).resolve(): label for label, d in runs.items()}
defaults = ex.best_runs(candidates, MODELS)
chosen = [RUN_A or defaults[0], RUN_B or defaults[1]]
labels = [by_dir.get(Path(d).resolve()) if d is not None else None for d in chosen]
for model, label in zip(MODELS, labels):
    if label is None:
        name = experiments.table_experiments(2).get(model, "table1_gava")
        out.missing(f"a {model} run with a checkpoint", f"{experiments.MAIN_JOB} experiment={name}",
                    f"None under {' or '.join(map(str, ROOTS))}.")
print(f"{len(runs)} runs with a checkpoint; run A: {labels[0]}; run B: {labels[1]}")

# %%
explorer = None
if labels[0] is not None:
    explorer = ex.SceneExplorer(runs, labels[0], labels[1], split=SPLIT,
                                max_scenes=min(MAX_SCENES, 256) if QUICK else MAX_SCENES, checkpoint=CHECKPOINT,
                                interactive=INTERACTIVE)
    explorer.filter(ex.SceneFilter(rank="worst first", top_percent=WORST_PERCENT))
    out.table(explorer.selection_table(), "explorer_worst_scenes", floatfmt=".2f",
              title=f"The {WORST_PERCENT:g}% worst {SPLIT} scenes of the pool for {labels[0]} (ADE, m)")
    for path in explorer.save_scenes(out.out_dir, 2 if QUICK else SAVE_SCENES, stem="explorer_worst", dpi=out.dpi):
        out.written.append(path.name)
    explorer.filter(ex.SceneFilter())
    out.html(explorer.show_interactive(explorer.default_position()), "explorer_default_scene")  # a plain browser

# %% [markdown]
# ## The explorer
#
# Run A and run B (`(none)`: one run), the split, the filters, the order and the share kept,
# then the scene (or a sample id and "go to sample"). The status line gives the scene, each
# run's ADE on it with its percentile in the pool, and how long the answer took.

# %%
if explorer is not None:
    display(explorer.widget())

# %%
manifest = out.finish()
