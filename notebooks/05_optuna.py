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
from dataclasses import replace
from pathlib import Path

import pandas as pd
from IPython.display import display

from gava_lab.reporting import claims, experiments, runinfo, study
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

# %% [markdown]
# ## The best trial at the campaign budget
#
# A study ranks sectors by single runs at the demo budget, so its best trial is a lead, not a
# result. `gava-lab campaign sector_confirm` trains the best trial of the visual-sector study (its
# exported `experiment=best/visual_sector`) at the campaign budget, seeds 1-3; here it is set
# beside GAVA's default sector (`table1_core`'s GAVA), paired by seed, at every horizon, as the
# claims ledger's row "the paper's speed thresholds are as good as the best found" does at 5 s
# (`gava_lab.reporting.claims`; difference = tuned minus default, m, with its 95% t interval).

# %%
confirm_runs = claims.default_runs(ROOTS[0])  # the first root's runs, as the ledger reads them
at_5s = claims.Comparison("GAVA", claims.TUNED_SECTOR)
by_seed = claims.paired_seeds(confirm_runs, at_5s)  # at 5 s
if by_seed[claims.TUNED_SECTOR].notna().any():
    out.table(by_seed, "sector_confirm_seeds", floatfmt=".3f",
              title=f"5 s test RMSE (m) by seed: GAVA's default sector and {claims.TUNED_SECTOR}")
    display(by_seed)
    horizons = pd.DataFrame([claims.comparison_row(confirm_runs, replace(at_5s, horizon_s=h)) for h in (1, 2, 3, 4, 5)])
    horizons = horizons[["horizon_s", "seeds", "paired", "difference_m", "difference_ci95", "effect",
                         "effect_ci95", "detectable_m", "detectable", "p_value", "verdict"]]
    out.table(horizons, "sector_confirm", floatfmt=".3g",
              title=f"{claims.TUNED_SECTOR} against GAVA's default sector: the difference (tuned minus default, m; "
                    "above 0: the default sector is better) and the relative effect over the tuned sector's mean, "
                    "with 95% t intervals over the seeds (paired by seed where both have the same seeds, "
                    "Welch's otherwise); verdict as the ledger's: holds where the default sector is better, "
                    "does not hold where the tuned one is")
    display(horizons)
else:
    out.missing(f"runs of {claims.TUNED_SECTOR}", "gava-lab campaign sector_confirm",
                f"No finished run of {claims.TUNED_SECTOR} under {ROOTS[0]}.")

# %%
manifest = out.finish()
