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
# # Fig. 3: predicted trajectories in test scenes
#
# As Liao et al. (ICRA 2024, Fig. 3): the target as a yellow rectangle, its neighbours as
# rectangles, the 3 s history, the ground truth and every predicted maneuver mode with its
# probability and 1-sigma ellipses (at 1-5 s). The model is rebuilt from a run directory
# (`gava_lab.runs.load_run`) and run forward on a few scenes only. Ahead is up and the target's
# right is right, as in notebooks 01 and 07. The scenes are chosen with
# the labels (a lane change: `lat_label != 0`; a braking event: `lon_label == 1`); the labels
# pick which scenes to show and never enter the model; every scene shows another vehicle. By
# default the run is the best GAVA training run under `RESULTS_ROOT` (the committed campaigns and
# `logs/` together; of the setting most runs share, so a committed run before the demo's). Vehicles are drawn 4.5 m x 1.8 m: the batches
# carry no vehicle sizes.

# %% tags=["parameters"]
RESULTS_ROOT = None  # run directories under one folder or a list; None: ../results and ../logs together
QUICK = False  # fewer scenes, fewer samples searched
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
RUN_DIR = None  # the run to show; None: the MODEL run of EXPERIMENTS with the lowest 5 s RMSE
MODEL = "GAVA"
EXPERIMENTS = ["table1_gava", "gava_sumo"]
CHECKPOINT = "best"  # best | last | a checkpoint path
SPLIT = "test"
EXTRA_SCENES = ["busiest", "keep lane"]  # after the lane change and the braking event

# %%
from pathlib import Path

from IPython.display import display

from gava_lab.reporting import experiments, runinfo, scenes
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)
from gava_lab.runs import RunDir, load_run

out = NotebookOutputs("04_qualitative", Path(OUT_DIR), dpi=80 if QUICK else 150)
search = 1024 if QUICK else 8192
extra = EXTRA_SCENES[:1] if QUICK else EXTRA_SCENES


run_dir = str(RUN_DIR) if RUN_DIR is not None else runinfo.best_run_with_checkpoint(ROOTS, EXPERIMENTS, MODEL)
model = cfg = store_dir = None
if run_dir is None:
    out.missing(f"a {MODEL} run with a checkpoint", experiments.MAIN_JOB + "   # or make demo",
                f"None of {EXPERIMENTS} under {' or '.join(map(str, ROOTS))}.")
else:
    model, cfg = load_run(run_dir, CHECKPOINT)
    run = RunDir(run_dir)
    store_dir = run.store_dir
    print(f"run {run_dir}: model {cfg.model.get('name')}, experiment {run.experiment}, seed {run.seed}, "
          f"store {store_dir}")
    if store_dir is None:
        out.missing(f"the sample store of {run_dir}", experiments.SAMPLE_STORE + " <the run's dataset overrides>",
                    "metrics.json names a store that no longer exists.")

# %% [markdown]
# ## Picking the scenes (labels choose, the model never sees them)

# %%
picked = []
if store_dir is not None:
    dataset = scenes.load_split(store_dir, SPLIT, list(cfg.data.features), int(cfg.data.lon_classes))
    candidates = scenes.first_samples(dataset, search)
    vehicles = scenes.sample_vehicles(dataset, candidates["index"])
    picked, absent = scenes.pick_scenes(candidates, extra, vehicles=vehicles)
    for kind in absent:
        out.missing(f"a {kind} scene", experiments.MAIN_JOB + "   # on the default simulation or a real dataset",
                    f"None among the first {len(candidates['index'])} {SPLIT} samples of {store_dir.name}.")
    print("scenes:", picked)

# %%
if picked:
    batch = scenes.subset(candidates, [i for _, i in picked])
    output = scenes.predict(model, batch)
    kinds = [kind for kind, _ in picked]
    table = scenes.scene_table(batch, output, kinds)
    titles = [f"{r.kind}: {SPLIT} sample {r.sample_index}\n{r.speed_kmh:.0f} km/h, labels {r.lat_label}/{r.lon_label}, "
              f"{r.neighbours} neighbours" for r in table.itertuples()]
    fig = scenes.qualitative_figure(batch, output, titles)
    fig_title = (f"{cfg.model.get('name')} ({run.experiment or 'no experiment'}, seed {run.seed}): "
                 "predicted modes with probabilities and 1-sigma ellipses")
    fig.suptitle(fig_title, fontsize=10, y=1.01)
    print("Fig. 3:", fig_title)
    out.figure(fig, "fig3_qualitative")
    out.table(table, "fig3_scenes", floatfmt=".2f", title="The scenes of Fig. 3 and the most probable mode's error")
    display(table)

# %%
manifest = out.finish()
