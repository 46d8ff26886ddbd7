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
# # Fig. 1: the speed-adaptive visual sector, how much it acts on the data, and what training learns
#
# Liao et al. (ICRA 2024, Fig. 1 and Sec. III-C) divide the driver's view into central, fringe
# and peripheral fields; the central sector is wide and short at low speed (r = 30 m, 90°) and
# narrow and long at high speed (r = 90 m, 45°), with speed thresholds at 30, 60 and 90 km/h.
# Here the sectors of our `AdaptiveVisualMatrix` are drawn over a real scene of a sample store
# (the target and its neighbours at the present frame, top view, ahead up), once per speed
# bin, with the lanes and the detection area (the neighbours the store holds) drawn; V on the
# detection area's cells is shown as a heat map. Every V value is computed by the module itself
# (`gava_lab.reporting.sector.visual_weights` calls its `forward`). Then: the share of
# neighbours per field and speed bin and the speed sensitivity (what `gava-lab sector-stats`
# prints), the sector a `visual_matrix=learned` run learned, beside the hand-set one, and how it
# moved over training, and what a trained GAVA does with V: its test error with V, the speed bin or a field's neighbours changed.

# %% tags=["parameters"]
RESULTS_ROOT = None  # searched for runs (their stores; learned visual sectors), one folder or a list; None: ../results and ../logs together
QUICK = False  # coarser raster, fewer samples
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
STORE_DIR = None  # a sample store to draw the scene from; None: DATA_DIR's newest store of DETECTION_AREA
DATA_DIR = "../data"  # searched for cache/sumo-*
DETECTION_AREA = "wide"  # the detection area of the store to use when STORE_DIR is None (GAVA's default)
RUN_DIR = None  # a run with visual_matrix=learned; None: the newest such run under RESULTS_ROOT
SPLITS = ["test", "val", "train"]  # searched in this order for a scene with MIN_NEIGHBOURS neighbours
MIN_NEIGHBOURS = 8
LANE_WIDTH_M = None  # lane width for drawing; None: gava_lab.data.grid.LANE_WIDTH_M
STATS_SAMPLES = 20000  # samples of the test split for the field shares (seeded random subset)
PROBES_ROOT = None  # probe results (gava-lab probe <run> --out <dir>); None: probes/ in the first of RESULTS_ROOT
PROBE_RUN = None  # a GAVA run to probe here; None: only where PROBES_ROOT holds no result, the best GAVA run with a checkpoint under RESULTS_ROOT
PROBE_SAMPLES = 2000  # test samples of a probe run here (seeded random subset; QUICK: 256)
PROBE_RESAMPLES = 1000  # bootstrap resamples of a probe run here (QUICK: 200)

# %%
from pathlib import Path

from hydra.utils import instantiate
from IPython.display import display

from gava_lab.data import grid
from gava_lab.data.datamodule import store_detection_area
from gava_lab.data.store import SampleStore
from gava_lab.models.gava import compose_net_config
from gava_lab.reporting import experiments, probes, runinfo, scenes, sector, sector_seeds, sector_stats
from gava_lab.reporting.curves import sector_training_figure
from gava_lab.reporting.outputs import NotebookOutputs

ROOTS = runinfo.results_roots(RESULTS_ROOT)

LANE_WIDTH_M = LANE_WIDTH_M or grid.LANE_WIDTH_M

out = NotebookOutputs("01_visual_sector", Path(OUT_DIR), dpi=80 if QUICK else 150)
resolution, search = (90, 1024) if QUICK else (240, 8192)
stats_samples = 2000 if QUICK else STATS_SAMPLES

vm = instantiate(compose_net_config()["visual_matrix"])
parameters = sector.sector_parameters(vm)
out.table(parameters, "fig1_sector_parameters", floatfmt=".1f",
          title="Visual sector per speed bin (conf/model/net/visual_matrix/adaptive.yaml)")
display(parameters)

# %% [markdown]
# ## A scene from the data

# %%
stores = scenes.stores_by_area(DATA_DIR)
store_dir = Path(STORE_DIR) if STORE_DIR is not None else stores.get(DETECTION_AREA)
scene = area = None
if store_dir is None or not (store_dir / "meta.json").is_file():
    out.missing(f"a SUMO sample store with the {DETECTION_AREA} detection area", experiments.SAMPLE_STORE,
                f"None given (STORE_DIR) or cached in {DATA_DIR}/cache.")
else:
    area = store_detection_area(SampleStore.load(store_dir))
    best = None
    for split in SPLITS:
        dataset = scenes.load_split(store_dir, split)
        if len(dataset) == 0:
            continue
        batch = scenes.first_samples(dataset, search)
        i = sector.busiest_scene(batch)
        count = int(scenes.neighbour_counts(batch)[i])
        if best is None or count > best[0]:
            best = (count, split, sector.scene_from_batch(batch, i))
        if count >= MIN_NEIGHBOURS:
            break
    if best is None:
        out.missing(f"samples in the store {store_dir}", experiments.SAMPLE_STORE, f"Its splits {SPLITS} are empty.")
    else:
        count, split, scene = best
        print(f"{split} sample {scene.index}: {count} neighbours in the {area.name} detection area "
              f"({area.n_lanes} lanes, {area.reach_ahead_m:.0f} m ahead, {area.reach_behind_m:.0f} m behind), "
              f"target at {scene.speed * 3.6:.1f} km/h")

# %% [markdown]
# ## Sectors per speed bin and V on the detection area
#
# Each column evaluates the module at a representative speed of one bin (the bin's midpoint),
# with the scene's positions held fixed: the same neighbours fall into other fields as the
# sector narrows and reaches further. Background: V over the road (central 1.0, fringe 0.6,
# peripheral 0.3); red: central sector, white dashed: fringe sector; gold dotted: the detection
# area, whose vehicles are all the model sees; lanes in grey. The lateral axis is stretched.

# %%
if scene is not None:
    fig, grid = sector.sector_figure(vm, scene, LANE_WIDTH_M, resolution, area=area,
                                     scene_label=f"{split} sample {scene.index}")
    out.figure(fig, "fig1_visual_sector")
    out.table(grid, "fig1_visual_matrix_grid", floatfmt=".2f",
              title=f"V at the {area.name} detection area's cell centres per speed bin (lane 0 leftmost, row 0 behind)")

# %% [markdown]
# ## How much the sector acts on the data
#
# For a seeded random subset of the test split: the share of neighbours in each field at the
# target's real speed, per speed bin, and the speed sensitivity, the share of neighbours whose V
# differs between the lowest and the highest bin's sector (each at its real position). On
# CS-LSTM's 13 x 3 grid (+-27 m) nearly every neighbour sits inside even the smallest sector,
# so V barely depends on speed; the wide area reaches the fringe of the largest sector. The same
# numbers: `gava-lab sector-stats [preprocessing/detection_area=cslstm]`.

# %%
import pandas as pd

sensitivity = []
for name, path in sorted(stores.items()):
    stats = sector_stats.sector_statistics(scenes.load_split(path, "test"), vm, [float(v) for v in vm.thresholds_kmh],
                                     max_samples=stats_samples)
    table = stats.per_bin.assign(detection_area=name)
    out.table(table, f"fig1_fields_{name}", floatfmt=".3f",
              title=f"Neighbours per field and speed bin, {name} detection area ({stats.samples:,} test samples, "
                    f"farthest neighbour {stats.farthest_m:.0f} m)")
    display(table)
    sensitivity.append({"detection_area": name, "speed_sensitivity_pct": 100 * stats.speed_sensitivity,
                        "neighbours": stats.neighbours, "samples": stats.samples})
if sensitivity:
    sensitivity = pd.DataFrame(sensitivity)
    out.table(sensitivity, "fig1_speed_sensitivity", floatfmt=".1f",
              title="Share of neighbours whose V changes between the lowest and highest speed bin (%)")
    display(sensitivity)

# %% [markdown]
# ## The learned sector
#
# `visual_matrix=learned` makes the radius and half-angle smooth functions of speed, initialised
# at the hand-set values and trained with the rest of the network. Does the data make the
# driver's focus narrow and lengthen with speed? The curves below answer it for one run
# (`gava-lab train experiment=table2_learned_vm`): the module of its best checkpoint where the
# run holds it, else the per-bin record of those weights in its `metrics.json`
# (`learned_sector`, drawn as points).

# %%
learned_run = Path(RUN_DIR) if RUN_DIR is not None else runinfo.newest_learned_run(ROOTS)
curves = {"hand-set (paper at the ends, linear between)": vm}
if learned_run is None:
    out.missing("a run with the learned visual sector", "gava-lab train experiment=table2_learned_vm",
                f"No run under {' or '.join(map(str, ROOTS))} has visual_matrix=learned and a checkpoint "
                f"or a learned_sector record.")
else:
    learned_table, learned = runinfo.learned_sector(learned_run)
    source = "best checkpoint" if learned is not None else "metrics.json record"
    curves[f"learned ({learned_run.name})"] = learned if learned is not None else learned_table
    out.table(learned_table, "fig1_learned_sector", floatfmt=".1f",
              title=f"Learned visual sector per speed bin (run {learned_run.name}, its {source})")
    display(learned_table)
fig = sector.sector_parameter_figure(curves)
out.figure(fig, "fig1_sector_vs_speed")

# %% [markdown]
# ### The learned sector over training
#
# The central radius and half-angle at each bin's representative speed, as training logged them
# at every validation (`sector/*` in the run's `metrics.json` `validation_history` and in its
# CSV log; `gava-lab curves <run>` draws the same beside the learning curves).

# %%
if learned_run is not None:
    history = runinfo.learned_sector_history(learned_run)
    if len(history):
        out.figure(sector_training_figure(history, f"Learned visual sector over training (run {learned_run.name})"),
                   "fig1_learned_sector_training")
        out.table(history, "fig1_learned_sector_training", floatfmt=".2f",
                  title=f"Learned visual sector at each validation (run {learned_run.name})")
    else:
        out.missing("the learned sector over training", "gava-lab train experiment=table2_learned_vm",
                    f"{learned_run}: its validation_history holds no sector/* values (recorded before "
                    f"training logged them).")

# %% [markdown]
# ### The learned sector across seeds
#
# One run's sector may have moved by chance. Its sibling seeds (the other `seed<k>` folders beside
# it, e.g. the `tables_extra` campaign's `learned_vm` row) say whether the move is beyond what the
# training seeds disagree on: per bin, each seed's radius and half-angle at its best checkpoint,
# their shift from the initial sector and its 95% t interval; "moved" where the interval excludes
# no shift (`gava-lab curves <seed dirs> --table` prints the same).

# %%
if learned_run is not None:
    siblings = sector_seeds.learned_seeds_beside(learned_run)
    if len(siblings) >= 2:
        movement = sector_seeds.learned_sector_across_seeds(siblings)
        out.table(movement, "fig1_learned_sector_seeds", floatfmt=".2f",
                  title=f"Learned visual sector across {len(siblings)} seeds of {learned_run.parent.name}")
        display(movement)
    else:
        out.missing("the learned sector across seeds", "gava-lab campaign tables_extra --only learned_vm",
                    f"{learned_run.parent}: {len(siblings)} finished seed(s) with a learned_sector record; "
                    f"the spread across seeds needs two or more.")

# %% [markdown]
# ## What a trained GAVA does with V: probes
#
# `gava-lab probe <run>` (`gava_lab.reporting.probes`) changes one input of a trained run at test
# time, weights untouched: V set to 1 (what GAVA (-VM) is given), V shuffled among each scene's
# neighbours, V of the lowest or the highest speed bin whatever the target's speed, and the scene
# without its leader, without its other central vehicles, its fringe or its peripheral ones
# (fields at the target's speed). Each row is the change in RMSE against the unprobed network on
# the same samples, with a 95% interval from a paired bootstrap over target vehicles; "touched"
# is the share of samples whose input the probe changes. A positive change means the network
# uses what the probe took away. Shown: the results under `PROBES_ROOT` (written by `gava-lab
# probe <run> --out <dir>`), or, where there are none, a probe of `PROBE_SAMPLES` test samples run
# here on the best GAVA run with a checkpoint.

# %%
from IPython.display import Markdown

probe_root = Path(PROBES_ROOT) if PROBES_ROOT is not None else ROOTS[0] / "probes"
probed = {d.name: probes.read(d) for d in probes.find_results(probe_root)}
probe_run = PROBE_RUN or (None if probed else runinfo.best_run_with_checkpoint(ROOTS, None, "GAVA"))
if probe_run is not None:
    probed["live"] = probes.probe_run(probe_run, samples=256 if QUICK else PROBE_SAMPLES,
                                      resamples=200 if QUICK else PROBE_RESAMPLES)
if not probed:
    out.missing("a GAVA run with a checkpoint to probe", "gava-lab campaign table1_core --only gava",
                f"No probe result under {probe_root} and no GAVA run with a checkpoint under {' or '.join(map(str, ROOTS))}.")
for name, (changes, facts) in probed.items():
    caption = probes.markdown(changes, facts).split("\n\n")[0]
    table = probes.probe_table(changes)
    out.table(changes, f"probes_{name}", title=caption, display=table)
    display(Markdown(caption))
    display(table)
    fig = probes.probe_figure(changes, f"{facts['run']} ({facts['model']}), {facts['split']} split, "
                                       f"{facts['samples']:,} samples")
    out.figure(fig, f"probes_{name}")

# %%
manifest = out.finish()
