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
# `<sweep_dir>/study.journal`, or in an RDB given with `--storage`. By default this notebook reads
# the committed studies under `../results` first (the visual-sector study of issue 35,
# `results/optuna/visual_sector`), then those under `../logs` (default sweep dir
# `logs/sweeps/<study>`), and draws Optuna's own matplotlib figures for each. Every table and
# figure says how many of the study's trials have finished ("10 of 24"), so that a partial
# study never reads as a finished one; a partial study is also listed as a missing piece with the
# command that resumes it. Parameter importances (fANOVA) need at least two complete trials;
# where a figure cannot be drawn the reason is printed instead.

# %% tags=["parameters"]
RESULTS_ROOT = None  # searched for study.journal files: one folder or a list; None: ../results, then ../logs
QUICK = False  # fewer fANOVA trees (fANOVA needs scikit-learn; without it PED-ANOVA is used)
OUT_DIR = "../outputs/notebooks"  # figures (PNG) and tables (CSV + markdown) go here
STORAGE_PATH = None  # one journal file or RDB URL instead of searching RESULTS_ROOT
STUDIES = None  # study names to show (None: all in each storage)

# %%
from pathlib import Path

import pandas as pd
from IPython.display import display

from gava_lab.reporting import experiments, runinfo, study
from gava_lab.reporting.outputs import NotebookOutputs

SWEEP = experiments.sweep_command()
ROOTS = runinfo.results_roots(RESULTS_ROOT)
out = NotebookOutputs("05_optuna", Path(OUT_DIR), dpi=80 if QUICK else 150)
storages = [STORAGE_PATH] if STORAGE_PATH is not None else study.find_journals(ROOTS)
print("storages:", [str(s) for s in storages])
if not storages:
    out.missing("an Optuna study", SWEEP, f"No {study.JOURNAL_FILE} under {' or '.join(map(str, ROOTS))}.")

# %%
found = []  # (storage, study)
for location in storages:
    names = None if STUDIES is None else list(STUDIES)
    try:
        found += [(location, s) for s in study.load_studies(location, names)]
    except ValueError as err:  # the storage lacks a requested study
        print(err)
if storages and not found:
    out.missing("the requested studies", SWEEP, f"STUDIES={STUDIES} not in {storages}.")

rows, stems = [], set()
for location, s in found:
    done = study.progress(s)
    best = s.best_trial if done.complete else None
    rows.append({"study": s.study_name, "storage": str(location), "direction": s.direction.name.lower(),
                 "target": done.target, "finished": done.finished, "complete": done.complete, "pruned": done.pruned,
                 "failed": done.failed, "running": done.running, "state": "partial" if done.partial else "complete",
                 "best_trial": best.number if best else None, "best_value": best.value if best else None})
    print(f"{s.study_name} ({location}): {done.text}")
    sweep_file = s.user_attrs.get("sweep_file")
    resume = f"gava-lab sweep {sweep_file}   # reruns resume the study" if sweep_file else SWEEP
    if done.partial:
        out.missing(f"the unfinished trials of study {s.study_name}", resume, f"{done.text}.")
    stem = f"optuna_{s.study_name}"
    stem = stem if stem not in stems else f"{stem}_{len(stems)}"  # the same name in another storage
    stems.add(stem)
    trials = study.trials_frame(s)
    out.table(trials, f"{stem}_trials", floatfmt=".4g",
              title=f"Trials of study {s.study_name}, {done.text} ({s.direction.name.lower()} "
                    f"{s.user_attrs.get('sweep_file', '')})")
    display(trials)
    drawn = study.study_figures(s, importance_trees=16 if QUICK else 64)
    for name, fig in drawn.figures.items():
        out.figure(fig, f"{stem}_{name}")
    for name, reason in drawn.skipped.items():
        print(f"{s.study_name}: {name} not drawn: {reason}")
        if name == "history":
            out.missing(f"complete trials of study {s.study_name}", resume, reason)
if rows:
    studies = pd.DataFrame(rows)
    out.table(studies, "optuna_studies", floatfmt=".4g",
              title="Optuna studies: trials finished (complete + pruned) of the target each study recorded")
    display(studies)

# %%
manifest = out.finish()
