"""Predicted sigma against the actual error spread of trained runs, per future step and axis.

For each run: its best checkpoint on a seeded random subset of a split of the store it was
tested on, and three modes of every sample: ``evaluated`` (the most probable maneuver pair, the
protocol's), ``true`` (the true maneuver's, the mode the teacher-forced NLL trains) and ``best``
(the means nearest the truth, a diagnostic). Per mode, future step and axis (``x`` lateral,
``y`` longitudinal), over the samples with that step:

- ``sigma_q10`` / ``sigma_median`` / ``sigma_q90``: the predicted sigma (m);
- ``error_rms`` and ``error_mean``: of the error ``e = truth - mu`` (m);
- ``z_rms``, ``z_mean``, ``z_robust`` (1.4826 times the median absolute deviation) of the
  normalised error ``z = e / sigma``: 1 when the sigmas are right;
- ``z_q68``: the 68.27% quantile of ``|z|``, the factor on this axis' sigmas that gives it its
  nominal 1-sigma coverage; ``coverage_1sigma``: the share with ``|z| <= 1`` (nominal 68.27%).

and jointly (``joint``): the share inside the 1- and 2-sigma ellipses as the model states them
(39.35% and 86.47% when calibrated), with rho set to 0, and with the sigmas of x alone, of y
alone or of both scaled by their ``z_q68``; the median of rho and of ``|rho|``. With the run's
validation log (``csv/``): validation RMSE at 1 and 5 s and NLL at every validation, and the one
the best checkpoint was chosen at.

    python benchmarks/sigma_diagnostics.py results/imperfect/gava/seed1 [...] [--split test]
        [--samples 4096] [--seed 0] [--batch-size 512] [--out results/sigma_diagnostics/x.json]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from gava_lab.data.prediction import STEPS_PER_SECOND, evaluated_modes, select_mode

READINGS = {"evaluated": "predicted", "true": "true", "best": "oracle"}  # ours -> evaluated_modes' key
AXES = ("x", "y")
NOMINAL_AXIS_1SIGMA = math.erf(1 / math.sqrt(2))  # 0.6827
NOMINAL_JOINT = {1: 1 - math.exp(-0.5), 2: 1 - math.exp(-2.0)}  # 0.3935, 0.8647
MAD_TO_SIGMA = 1.4826
PRINTED_STEPS = (*range(1, 11), 15, 20, 25)  # 1-based future steps: 0.2-2.0 s, then 3, 4, 5 s
VALIDATION_COLUMNS = ("val/rmse_1s", "val/rmse_5s", "val/nll", "val/nll_mixture")


def _d2(ex: np.ndarray, ey: np.ndarray, sx: np.ndarray, sy: np.ndarray, rho: np.ndarray) -> np.ndarray:
    zx, zy = ex / sx, ey / sy
    return (zx * zx + zy * zy - 2 * rho * zx * zy) / np.clip(1 - rho * rho, 1e-6, None)


def step_statistics(error: np.ndarray, sigma: np.ndarray, rho: np.ndarray) -> dict:
    """The statistics of one future step: error, sigma (n, 2) in metres (x, y), rho (n,)."""
    z = error / sigma
    out = {}
    for a, axis in enumerate(AXES):
        za = z[:, a]
        out[axis] = {
            "sigma_q10": float(np.quantile(sigma[:, a], 0.1)), "sigma_median": float(np.median(sigma[:, a])),
            "sigma_q90": float(np.quantile(sigma[:, a], 0.9)),
            "error_rms": float(np.sqrt(np.mean(error[:, a] ** 2))), "error_mean": float(np.mean(error[:, a])),
            "z_rms": float(np.sqrt(np.mean(za ** 2))), "z_mean": float(np.mean(za)),
            "z_robust": float(MAD_TO_SIGMA * np.median(np.abs(za - np.median(za)))),
            "z_q68": float(np.quantile(np.abs(za), NOMINAL_AXIS_1SIGMA)),
            "coverage_1sigma": float(np.mean(np.abs(za) <= 1)),
        }
    scale_x, scale_y = out["x"]["z_q68"], out["y"]["z_q68"]
    variants = {"": (1, 1, rho), "_rho0": (1, 1, 0 * rho), "_x_rescaled": (scale_x, 1, rho),
                "_y_rescaled": (1, scale_y, rho), "_both_rescaled": (scale_x, scale_y, rho)}
    joint = {"rho_median": float(np.median(rho)), "abs_rho_median": float(np.median(np.abs(rho)))}
    for suffix, (fx, fy, r) in variants.items():
        d2 = _d2(error[:, 0], error[:, 1], fx * sigma[:, 0], fy * sigma[:, 1], r)
        for k in NOMINAL_JOINT:
            joint[f"coverage_{k}sigma{suffix}"] = float(np.mean(d2 <= k * k))
    out["joint"] = joint
    return out


def sigma_tables(mu: np.ndarray, sigma: np.ndarray, rho: np.ndarray, target: np.ndarray,
                 mask: np.ndarray) -> dict:
    """Per-step statistics of one mode per sample: mu, sigma, target (N, T, 2) in metres, rho
    (N, T), mask (N, T) valid steps -> ``{"x"|"y"|"joint": {statistic: [T values]}, "samples":
    [T counts]}`` (None at a step without samples)."""
    steps = []
    for t in range(mu.shape[1]):
        rows = mask[:, t]
        steps.append(step_statistics(target[rows, t] - mu[rows, t], sigma[rows, t], rho[rows, t])
                     if rows.any() else None)
    tables = {"samples": [int(n) for n in mask.sum(0)]}
    template = next(s for s in steps if s is not None)
    for part, stats in template.items():
        tables[part] = {k: [None if s is None else s[part][k] for s in steps] for k in stats}
    return tables


def mode_outputs(model: torch.nn.Module, dataset, positions: np.ndarray, batch_size: int) -> dict:
    """Every reading's mode of the samples ``positions``: ``{reading: (mu, sigma, rho)}`` with
    mu, sigma (N, T, 2) and rho (N, T), plus ``target`` (N, T, 2) and ``mask`` (N, T)."""
    parts: dict[str, list] = {r: [] for r in READINGS}
    parts.update(target=[], mask=[])
    with torch.inference_mode():
        for start in range(0, len(positions), batch_size):
            batch = dataset[positions[start:start + batch_size].tolist()]
            output = model(batch)
            modes = evaluated_modes(output, batch)
            for reading, key in READINGS.items():
                parts[reading].append(select_mode(output["traj"], modes[key]).double().numpy())
            parts["target"].append(torch.where(batch["fut_mask"][..., None], batch["fut"], 0).double().numpy())
            parts["mask"].append(batch["fut_mask"].numpy())
    out = {k: np.concatenate(v) for k, v in parts.items()}
    for reading in READINGS:
        traj = out[reading]
        out[reading] = (traj[..., :2], traj[..., 2:4], traj[..., 4])
    return out


def validation_log(run_dir: Path, monitor: str) -> list[dict] | None:
    """The run's validations (step, epoch, ``VALIDATION_COLUMNS``) from ``csv/``, the best by
    ``monitor`` marked; None without a log."""
    import pandas as pd

    logs = sorted(run_dir.glob("csv/version_*/metrics.csv"))
    if not logs:
        return None
    frame = pd.read_csv(logs[-1])
    if monitor not in frame:
        return None
    rows = frame[frame[monitor].notna()]
    best = rows[monitor].idxmin()
    return [{"epoch": int(r["epoch"]), "step": int(r["step"]) + 1, "chosen": bool(i == best),
             **{c: (None if c not in r or np.isnan(r[c]) else round(float(r[c]), 4)) for c in VALIDATION_COLUMNS}}
            for i, r in rows.iterrows()]


def diagnose(run_dir: Path, split: str = "test", samples: int = 4096, seed: int = 0, batch_size: int = 512) -> dict:
    """The tables of one run (``sigma_tables`` per reading) and what they were computed on."""
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.record import git_state
    from gava_lab.runs import RunDir, find_checkpoint, load_run, read_checkpoint

    started = time.perf_counter()
    model, cfg = load_run(run_dir, "best")
    run = RunDir(run_dir)
    dataset = TrajectoryDataModule(run.store_dir, features=list(cfg.data.features),
                                   lon_classes=int(cfg.data.lon_classes)).dataset(split)
    positions = np.sort(np.random.default_rng(seed).choice(len(dataset), min(samples, len(dataset)), replace=False))
    outputs = mode_outputs(model, dataset, positions, batch_size)
    readings = {r: sigma_tables(*outputs[r], outputs["target"], outputs["mask"]) for r in READINGS}
    monitor = cfg.callbacks.model_checkpoint.monitor
    return {"run": run_dir.as_posix(), "model": run.model, "training_seed": run.seed,
            "checkpoint_step": read_checkpoint(find_checkpoint(run_dir, "best")).get("global_step"),
            "store": run.store_dir.name, "split": split, "split_samples": int(len(dataset)),
            "samples": int(len(positions)), "subset_seed": seed, "batch_size": batch_size,
            "step_s": [round((t + 1) / STEPS_PER_SECOND, 1) for t in range(outputs["mask"].shape[1])],
            "checkpoint_monitor": monitor, "validations": validation_log(run_dir, monitor),
            "readings": readings, "git": git_state(), "threads": torch.get_num_threads(),
            "wall_s": round(time.perf_counter() - started, 1)}


def table(result: dict, reading: str) -> str:
    """One reading of a run as text: per printed step, each axis' sigma median, error RMS, z RMS,
    z_q68 and coverage, and the joint 1-sigma coverage raw / rho 0 / x / y / both rescaled."""
    tables = result["readings"][reading]
    lines = [f"{result['run']} ({result['model']}, step {result['checkpoint_step']}), {reading} mode, "
             f"{result['split']} {result['samples']} of {result['split_samples']} (seed {result['subset_seed']})",
             "   t |  x: sigma  err_rms  z_rms  z_q68  cov68 |  y: sigma  err_rms  z_rms  z_q68  cov68 "
             "| 1-sigma cov: raw  rho0  x-fix  y-fix  both"]
    joint = tables["joint"]
    for step in PRINTED_STEPS:
        t = step - 1
        if tables["samples"][t] == 0:
            continue
        cells = [f"{result['step_s'][t]:4.1f}"]
        for axis in AXES:
            s = tables[axis]
            cells.append(f"{s['sigma_median'][t]:9.3f} {s['error_rms'][t]:8.3f} {s['z_rms'][t]:6.2f} "
                         f"{s['z_q68'][t]:6.2f} {100 * s['coverage_1sigma'][t]:5.1f}")
        cells.append(" ".join(f"{100 * joint[f'coverage_1sigma{k}'][t]:5.1f}"
                              for k in ("", "_rho0", "_x_rescaled", "_y_rescaled", "_both_rescaled")))
        lines.append(" | ".join(cells))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="training run directories (paths relative to the repo)")
    parser.add_argument("--split", default="test", choices=("test", "val"))
    parser.add_argument("--samples", type=int, default=4096, help="size of the seeded random subset of the split")
    parser.add_argument("--seed", type=int, default=0, help="seed of the subset")
    parser.add_argument("--batch-size", type=int, default=512)
    parser.add_argument("--out", type=Path, help="JSON file of every run's tables")
    args = parser.parse_args()
    if args.samples < 1 or args.batch_size < 1:
        parser.error(f"--samples and --batch-size must be >= 1, got {args.samples}, {args.batch_size}")
    results = []
    for run_dir in args.runs:
        results.append(diagnose(run_dir, args.split, args.samples, args.seed, args.batch_size))
        for reading in READINGS:
            print(table(results[-1], reading), end="\n\n", flush=True)
        if args.out is not None:  # after every run, so that a long invocation keeps what it did
            args.out.parent.mkdir(parents=True, exist_ok=True)
            partial = args.out.with_suffix(".json.tmp")
            partial.write_text(json.dumps(results, indent=1, allow_nan=False) + "\n")
            partial.replace(args.out)


if __name__ == "__main__":
    main()
