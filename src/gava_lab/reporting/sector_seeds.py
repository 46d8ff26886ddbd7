"""The learned visual sector across the training seeds of one experiment: where it started
(:func:`initial_learned_sector`), the finished seeds beside a run (:func:`learned_seeds_beside`)
and whether it moved beyond the seeds' spread (:func:`learned_sector_across_seeds`). Reads run
records only (``config.yaml``, ``metrics.json``' ``learned_sector``), no checkpoint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from gava_lab.runs import METRICS_FILE, RunDir

VISUAL_MATRIX_TARGET_KEY = "model.net.visual_matrix._target_"
LEARNED_VISUAL_MATRIX = "gava_lab.modules.vision.LearnedVisualMatrix"
VISUAL_MATRIX_KEY = "model.net.visual_matrix"

LEARNED_SECTOR_MOVEMENT_QUANTITIES = ("central_radius_m", "central_half_angle_deg")  # the fringe follows them
MOVED = "moved"
WITHIN_SPREAD = "not beyond the seeds' spread"


def initial_learned_sector(run_dir) -> pd.DataFrame:
    """The sector a learned run started from (its configured knots, before any step), per speed
    bin: :func:`~gava_lab.modules.vision.sector_geometry` of the visual matrix its config builds."""
    from hydra.utils import instantiate

    from gava_lab.modules.vision import sector_geometry

    run = RunDir(run_dir)
    if run.value(VISUAL_MATRIX_TARGET_KEY) != LEARNED_VISUAL_MATRIX:
        raise ValueError(f"{run_dir}: model.net.visual_matrix is {run.value(VISUAL_MATRIX_TARGET_KEY)!r}, "
                         f"not the learned sector ({LEARNED_VISUAL_MATRIX})")
    return pd.DataFrame(sector_geometry(instantiate(run.value(VISUAL_MATRIX_KEY))))


def learned_seeds_beside(run_dir) -> list[Path]:
    """The finished seeds of a learned run's experiment: the ``seed<k>`` folders beside ``run_dir``
    (itself included) whose ``metrics.json`` records the learned sector, in seed order."""
    found = [d for d in Path(run_dir).parent.glob("seed*") if (d / METRICS_FILE).is_file() and RunDir(d).learned_sector]
    return sorted(found, key=lambda d: int(d.name.removeprefix("seed")) if d.name[4:].isdigit() else 0)


def learned_sector_across_seeds(run_dirs, confidence: float = 0.95) -> pd.DataFrame:
    """Whether the learned sector moved from where it started by more than its training seeds
    disagree. ``run_dirs``: finished runs of one learned-sector experiment (one per seed, at least
    two, all started from the same sector). One row per speed bin and quantity (central radius and
    half-angle): ``initial``, each seed's value at its best checkpoint (``seed<k>``, from
    ``metrics.json``'s ``learned_sector``), ``mean``, ``sd`` across seeds, ``shift`` (mean minus
    initial) with its t interval (``shift_low``, ``shift_high``), and ``verdict``: ``moved`` where
    the interval excludes 0, else ``not beyond the seeds' spread``."""
    from gava_lab.results import mean_ci

    runs = [RunDir(d) for d in run_dirs]
    if len(runs) < 2:
        raise ValueError(f"{len(runs)} run(s): the spread across seeds needs at least two learned-sector runs")
    initial = initial_learned_sector(runs[0].path)
    finals = {}
    for run in runs:
        if not run.learned_sector:
            raise FileNotFoundError(f"{run.path / 'metrics.json'}: no learned_sector record (an unfinished run, "
                                    f"or one trained without visual_matrix=learned)")
        if run.value(VISUAL_MATRIX_KEY) != runs[0].value(VISUAL_MATRIX_KEY):
            raise ValueError(f"{run.path}: starts from another sector than {runs[0].path}; "
                             f"compare the seeds of one experiment")
        finals[f"seed{run.value('seed')}"] = pd.DataFrame(run.learned_sector).set_index("speed_bin")
    rows = []
    for _, start in initial.iterrows():
        for quantity in LEARNED_SECTOR_MOVEMENT_QUANTITIES:
            values = {seed: float(frame.loc[start["speed_bin"], quantity]) for seed, frame in finals.items()}
            mean, half, _ = mean_ci(values.values(), confidence)
            sd = float(np.std(list(values.values()), ddof=1))
            shift = mean - float(start[quantity])
            rows.append({"speed_bin": start["speed_bin"], "speed_kmh": float(start["speed_kmh"]), "quantity": quantity,
                         "initial": float(start[quantity]), **values, "mean": mean, "sd": sd, "shift": shift,
                         "shift_low": shift - half, "shift_high": shift + half,
                         "verdict": MOVED if shift - half > 0 or shift + half < 0 else WITHIN_SPREAD})
    return pd.DataFrame(rows)
