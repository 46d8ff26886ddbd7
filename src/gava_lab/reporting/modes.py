"""Where the evaluated mode's error comes from: a trained run's RMSE at one horizon with the
protocol's mode (the most probable maneuver pair), with the true maneuver's mode, with one head
right and the other as predicted, and with the best of the modes; and the error split by which
head picked the wrong maneuver. It says how much of the gap between the predicted and the true
maneuver's mode each head costs (docs/training.md, "Recipe study").

    gava-lab mode-gap <run dir> [--split val] [--samples 10240] [--horizon 5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from gava_lab.data.prediction import horizon_index, mode_index, most_probable_mode, oracle_mode, select_mode

READING_LABELS = {
    "predicted": "predicted mode (the protocol)",
    "lateral_true": "true lateral, predicted longitudinal",
    "longitudinal_true": "predicted lateral, true longitudinal",
    "true": "true maneuver's mode",
    "oracle": "best of the modes",
}


def _split(cfg, store_dir: Path | None, split: str, samples: int | None, seed: int):
    """The split's dataset as the run saw it (validation: the run's fixed subset when ``samples``
    is None) and the sample positions to score."""
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.data.pipeline import prepare_store

    data = cfg.data
    module = TrajectoryDataModule(store_dir or prepare_store(cfg), features=list(data.features),
                                  lon_classes=int(data.lon_classes), val_subset=data.get("val_subset"),
                                  val_subset_seed=int(data.get("val_subset_seed", 0)))
    dataset = module.dataset(split)
    positions = np.arange(len(dataset))
    if samples is not None and samples < len(dataset):
        positions = np.sort(np.random.default_rng(seed).choice(len(dataset), samples, replace=False))
    return dataset, positions


def squared_errors(model, dataset, positions: np.ndarray, horizon_s: int = 5,
                   batch_size: int = 512) -> pd.DataFrame:
    """Per sample with a valid future at the horizon: the squared displacement error (m^2) of each
    reading, whether each head's most probable maneuver is right, and the labels."""
    step = horizon_index(horizon_s)
    parts = []
    with torch.inference_mode():
        for start in range(0, len(positions), batch_size):
            batch = dataset[positions[start:start + batch_size].tolist()]
            out = model(batch)
            traj, lat_prob, lon_prob = out["traj"], out["lat_prob"], out["lon_prob"]
            n_lat = lat_prob.shape[1]
            lat_hat, lon_hat = lat_prob.argmax(1), lon_prob.argmax(1)
            lat, lon = batch["lat_label"], batch["lon_label"]
            modes = {
                "predicted": most_probable_mode(lat_prob, lon_prob),
                "lateral_true": mode_index(lat, lon_hat, n_lat),
                "longitudinal_true": mode_index(lat_hat, lon, n_lat),
                "true": mode_index(lat, lon, n_lat),
                "oracle": oracle_mode(traj, batch["fut"], batch["fut_mask"]),
            }
            valid = batch["fut_mask"][:, step].bool()
            target = batch["fut"][:, step, :2]
            row = {name: ((select_mode(traj, mode)[:, step, :2] - target) ** 2).sum(-1)[valid].numpy()
                   for name, mode in modes.items()}
            row.update(lat_right=(lat_hat == lat)[valid].numpy(), lon_right=(lon_hat == lon)[valid].numpy(),
                       lat_label=lat[valid].numpy(), lon_label=lon[valid].numpy())
            parts.append(pd.DataFrame(row))
    return pd.concat(parts, ignore_index=True)


def reading_table(errors: pd.DataFrame) -> pd.DataFrame:
    """RMSE of each reading and its gap to the true maneuver's mode (a fraction)."""
    rmse = {name: float(np.sqrt(errors[name].mean())) for name in READING_LABELS}
    return pd.DataFrame([{"reading": label, "rmse": rmse[name], "above_true": rmse[name] / rmse["true"] - 1}
                         for name, label in READING_LABELS.items()])


def head_table(errors: pd.DataFrame) -> pd.DataFrame:
    """The samples by which heads are right: their share, their share of the predicted mode's
    squared error, and the RMSE of the predicted and of the true maneuver's mode among them."""
    rows = []
    total = errors["predicted"].sum()
    for (lat_ok, lon_ok), part in errors.groupby(["lat_right", "lon_right"]):
        rows.append({"lateral head": "right" if lat_ok else "wrong", "longitudinal head": "right" if lon_ok else "wrong",
                     "samples": len(part), "share": len(part) / len(errors),
                     "share_of_squared_error": float(part["predicted"].sum() / total),
                     "rmse_predicted": float(np.sqrt(part["predicted"].mean())),
                     "rmse_true": float(np.sqrt(part["true"].mean()))})
    return pd.DataFrame(rows).sort_values(["lateral head", "longitudinal head"]).reset_index(drop=True)


def mode_gap(run_dir: str | Path, split: str = "val", samples: int | None = None, horizon_s: int = 5,
             checkpoint: str = "best", seed: int = 0) -> tuple[pd.DataFrame, pd.DataFrame, int]:
    """(reading table, head table, samples scored) of a run on ``split`` (validation: the run's
    own fixed subset unless ``samples`` draws another; ``seed`` draws that subset)."""
    from gava_lab.runs import METRICS_FILE, RunDir, load_run

    model, cfg = load_run(run_dir, checkpoint)
    finished = (Path(run_dir) / METRICS_FILE).is_file()  # an unfinished run: the store of its config
    dataset, positions = _split(cfg, RunDir(run_dir).store_dir if finished else None, split, samples, seed)
    errors = squared_errors(model, dataset, positions, horizon_s)
    return reading_table(errors), head_table(errors), len(errors)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab mode-gap", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("--split", default="val", choices=["train", "val", "test"])
    parser.add_argument("--samples", type=int, default=None, help="score a random subset of this many samples")
    parser.add_argument("--horizon", type=int, default=5)
    parser.add_argument("--checkpoint", default="best")
    args = parser.parse_args(argv)
    from gava_lab.reporting.outputs import to_markdown

    readings, heads, n = mode_gap(args.run_dir, args.split, args.samples, args.horizon, args.checkpoint)
    print(f"{args.run_dir} ({args.checkpoint} checkpoint), {args.split} split, {n} samples with a "
          f"{args.horizon} s future; RMSE at {args.horizon} s (m)")
    print(to_markdown(readings))
    print()
    print(to_markdown(heads))
