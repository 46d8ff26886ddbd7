"""``calibrate(cfg)``: fit a finished training run's post-hoc calibration on its validation split
and write it beside ``metrics.json`` (``calibration.json``, atomically).

The validation split is the only one read (the test split is never loaded), whole unless
``samples`` draws a subset. Its vehicles are split in two halves (``half_seed``): one fits the
temperatures and the variance scales, the other the isotonic map and the conformal thresholds
(:func:`gava_lab.metrics.recalibration.fit_calibration`). The file records the weights it was
fitted for (:func:`gava_lab.runs.weights_digest`), the store, split and samples, the commit,
and what the fit saw on validation; ``docs/calibration.md`` describes it field by field.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, open_dict

from gava_lab.data.prediction import HORIZONS_S, horizon_index
from gava_lab.files import write_atomic
from gava_lab.metrics.recalibration import (
    CALIBRATION_FORMAT,
    HEADS,
    VALIDATION_SPLIT,
    ModeResiduals,
    ValidationOutputs,
    fit_calibration,
)
from gava_lab.record import git_state
from gava_lab.runs import CALIBRATION_FILE, EVAL, RunDir, find_checkpoint, load_run, read_checkpoint, weights_digest

log = logging.getLogger(__name__)
# calibrate.yaml's own settings: (check, what is expected)
OPTIONS = {
    "samples": (lambda v: v is None or (_integer(v) and v >= 1), "null or an integer >= 1"),
    "sample_seed": (lambda v: _integer(v) and v >= 0, "an integer >= 0"),
    "half_seed": (lambda v: _integer(v) and v >= 0, "an integer >= 0"),
    "batch_size": (lambda v: _integer(v) and v >= 1, "an integer >= 1"),
}


def _integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def validation_outputs(model: torch.nn.Module, dataset, positions: np.ndarray,
                       batch_size: int) -> tuple[ValidationOutputs, np.ndarray]:
    """The model's outputs on the samples ``positions`` of ``dataset`` (a store split) as the
    fits read them, and the vehicle of each sample (N,)."""
    parts: list[ValidationOutputs] = []
    with torch.inference_mode():
        for start in range(0, len(positions), batch_size):
            batch = dataset[positions[start:start + batch_size].tolist()]
            output = model(batch)
            parts.append(ValidationOutputs(ModeResiduals.of(output, batch["fut"], batch["fut_mask"]),
                                           output["lat_prob"].double(), output["lon_prob"].double(),
                                           batch["lat_label"], batch["lon_label"]))
    residuals = ModeResiduals(*(torch.cat([getattr(p.residuals, f) for p in parts])
                                for f in ("zx", "zy", "rho", "log_norm", "mask", "mode")))
    outputs = ValidationOutputs(residuals, *(torch.cat([getattr(p, f) for p in parts])
                                             for f in ("lat_prob", "lon_prob", "lat_label", "lon_label")))
    vehicles = np.asarray(dataset.store.sample_vehicle)[dataset.indices[positions]]
    return outputs, vehicles


def split_by_vehicle(vehicles: np.ndarray, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Rows of (density half, regions half): the vehicles in a random order (``seed``), the first
    ceil(V / 2) fit the density, the rest the regions."""
    unique = np.unique(vehicles)
    if len(unique) < 2:
        raise ValueError(f"calibrate: the validation samples come from {len(unique)} vehicle(s); expected at least 2 "
                         "(one half fits the density, the other the regions)")
    order = np.random.default_rng(seed).permutation(unique)
    density = np.isin(vehicles, order[: (len(unique) + 1) // 2])
    return torch.from_numpy(np.flatnonzero(density)), torch.from_numpy(np.flatnonzero(~density))


def _store(run: RunDir, run_cfg: DictConfig, cfg: DictConfig) -> Path:
    """The store the run was tested on, else the one its config builds (this invocation's paths)."""
    if run.store_dir is not None:
        return run.store_dir
    from gava_lab.tasks import build_datamodule

    data_cfg = run_cfg.copy()
    with open_dict(data_cfg):
        data_cfg.paths = cfg.paths
    datamodule = build_datamodule(data_cfg)
    datamodule.prepare_data()
    return Path(datamodule.store_dir)


def calibrate(cfg: DictConfig) -> Path:
    for key, (valid, expected) in OPTIONS.items():
        if not valid(cfg.get(key)):
            raise ValueError(f"calibrate: {key}={cfg.get(key)!r}; expected {expected}")
    if cfg.get("run_dir") is None:
        raise ValueError("calibrate: set run_dir=<training run directory>")
    run_dir = Path(cfg.run_dir)
    if not RunDir.is_run_dir(run_dir):
        raise FileNotFoundError(f"{run_dir}: not a finished run directory (expected config.yaml and metrics.json)")
    run = RunDir(run_dir)
    if run.kind == EVAL:
        evaluated = run.metrics.get("evaluated_run")
        raise ValueError(f"calibrate: {run_dir} is a gava-lab eval directory; expected a training run (calibrate the "
                         f"run it evaluated, {evaluated}, on that run's validation split)")
    checkpoint = str(cfg.checkpoint)
    model, run_cfg = load_run(run_dir, checkpoint)
    store = _store(run, run_cfg, cfg)
    from gava_lab.data.datamodule import TrajectoryDataModule

    dataset = TrajectoryDataModule(store, features=list(run_cfg.data.features),
                                   lon_classes=int(run_cfg.data.lon_classes)).dataset(VALIDATION_SPLIT)
    if len(dataset) == 0:
        raise ValueError(f"calibrate: {store}: the {VALIDATION_SPLIT} split has no samples; a calibration is fitted "
                         "on the run's validation split")
    positions = np.arange(len(dataset))
    if cfg.samples is not None and cfg.samples < len(dataset):
        positions = np.sort(np.random.default_rng(cfg.sample_seed).choice(len(dataset), cfg.samples, replace=False))
    outputs, vehicles = validation_outputs(model, dataset, positions, cfg.batch_size)
    density_rows, region_rows = split_by_vehicle(vehicles, cfg.half_seed)
    calibration, fit = fit_calibration(outputs.rows(density_rows), outputs.rows(region_rows))

    used = find_checkpoint(run_dir, checkpoint)
    ckpt = read_checkpoint(used) if used is not None else {}
    record = {
        "format": CALIBRATION_FORMAT,
        "model": run.model,
        "experiment": run.experiment,
        "seed": run.seed,
        "checkpoint": used.relative_to(run_dir).as_posix() if used is not None and used.is_relative_to(run_dir)
        else (str(used) if used is not None else None),
        "global_step": ckpt.get("global_step"),
        "weights_sha256": weights_digest(model.state_dict()),
        "git": git_state(),
        "fitted_on": {
            "split": VALIDATION_SPLIT, "store": str(store), "samples": int(len(positions)),
            "vehicles": int(len(np.unique(vehicles))), "sample_seed": cfg.sample_seed if cfg.samples else None,
            "half_seed": cfg.half_seed,
            "halves": {"density": {"samples": len(density_rows), "vehicles": int(len(np.unique(vehicles[density_rows])))},
                       "regions": {"samples": len(region_rows), "vehicles": int(len(np.unique(vehicles[region_rows])))}},
        },
        "validation": fit,
        **calibration.to_dict(),
    }
    path = write_atomic(run_dir / CALIBRATION_FILE, json.dumps(record, indent=2, allow_nan=False) + "\n")
    log.info("calibration of %s on %d validation samples (%d vehicles):\n%s", run_dir, len(positions),
             record["fitted_on"]["vehicles"], fit_table(record))
    print(f"calibration: {path}")
    return path


def fit_table(record: dict) -> str:
    """What a ``calibration.json`` says of its fit, per horizon: the variance scales, the
    validation mixture NLL raw and calibrated, the regions' coverage on the density half, and per
    head the temperature and validation ECE."""
    scale, fit = record["variance_scaling"]["sigma_scale"], record["validation"]
    lines = ["horizon  sigma_x x  sigma_y x  val NLL raw / tempered heads / calibrated"]
    for s in HORIZONS_S:
        t = horizon_index(s)
        lines.append(f"{s} s      {scale[t][0]:9.3f}  {scale[t][1]:9.3f}  {fit['nll_mixture_raw'][t]:7.3f} / "
                     f"{fit['nll_mixture_tempered'][t]:7.3f} / {fit['nll_mixture'][t]:7.3f}")
    held_out = fit["held_out_coverage"]
    regions = [("isotonic 1-sigma (39.3%)", held_out["isotonic"]["coverage_1sigma"]),
               ("isotonic 2-sigma (86.5%)", held_out["isotonic"]["coverage_2sigma"])]
    regions += [(f"conformal {key.removeprefix('coverage_')}%", v) for key, v in held_out["conformal"].items()]
    for name, values in regions:
        shares = " / ".join(f"{100 * values[horizon_index(s)]:.1f}" for s in HORIZONS_S)
        lines.append(f"density half, {name} at 1-5 s: {shares}%")
    for head in HEADS:
        ece = fit["ece"][head]
        kept = "kept" if ece["kept"] else "not kept: it does not lower the ECE of the half it was not fitted on"
        lines.append(f"{head} head: temperature {ece['fitted_temperature']:.3f} "
                     f"({kept}), val ECE {ece['raw']:.4f} -> {ece['tempered']:.4f}")
    return "\n".join(lines)

