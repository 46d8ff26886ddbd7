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
# # Optuna studies: history, parameter importances, parallel coordinates
#
# The studies `gava-lab sweep` runs (`gava_lab.sweep`) live in a journal file,
# `<sweep_dir>/study.journal` (default sweep dir `logs/sweeps/<study>`), or in an RDB given with
# `--storage`. This notebook reads every study it finds and draws Optuna's own matplotlib
# figures. Parameter importances (fANOVA) need at least two complete trials; where a figure
# cannot be drawn the reason is printed instead.

# %% tags=["parameters"]
RESULTS_ROOT = "../logs"  # searched for study.journal files
QUICK = False  # fewer fANOVA trees (fANOVA needs scikit-learn; without it PED-ANOVA is used)
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
STORAGE_PATH = None  # one journal file or RDB URL instead of searching RESULTS_ROOT
STUDIES = None  # study names to show (None: all in each storage)

# %%
from pathlib import Path

from IPython.display import display

from gava_lab.reporting import experiments, study
from gava_lab.reporting.outputs import NotebookOutputs

SWEEP = experiments.sweep_command()
out = NotebookOutputs("05_optuna", Path(OUT_DIR), dpi=80 if QUICK else 150)
storages = [STORAGE_PATH] if STORAGE_PATH is not None else study.find_journals(RESULTS_ROOT)
print("storages:", [str(s) for s in storages])
if not storages:
    out.missing("an Optuna study", SWEEP, f"No {study.JOURNAL_FILE} under {RESULTS_ROOT}.")

# %%
found = []
for location in storages:
    names = None if STUDIES is None else list(STUDIES)
    try:
        found += study.load_studies(location, names)
    except ValueError as err:  # the storage lacks a requested study
        print(err)
if storages and not found:
    out.missing("the requested studies", SWEEP, f"STUDIES={STUDIES} not in {storages}.")

for s in found:
    sweep_file = s.user_attrs.get("sweep_file")
    resume = f"gava-lab sweep {sweep_file}   # reruns resume the study" if sweep_file else SWEEP
    trials = study.trials_frame(s)
    out.table(trials, f"optuna_{s.study_name}_trials", floatfmt=".4g",
              title=f"Trials of study {s.study_name} ({s.direction.name.lower()} {s.user_attrs.get('sweep_file', '')})")
    display(trials)
    drawn = study.study_figures(s, importance_trees=16 if QUICK else 64)
    for name, fig in drawn.figures.items():
        out.figure(fig, f"optuna_{s.study_name}_{name}")
    for name, reason in drawn.skipped.items():
        print(f"{s.study_name}: {name} not drawn: {reason}")
        if name == "history":
            out.missing(f"complete trials of study {s.study_name}", resume, reason)

# %%
manifest = out.finish()
