"""Constant velocity on the campaigns' validation subset: the reference for validation-only runs
(the recipe screens), whose metrics.json hold no baseline.

The predicted-mode RMSE at 1-5 s of ``model/constant_velocity.yaml`` on the fixed validation
subset of ``data.val_subset`` samples (seed ``data.val_subset_seed``) of a store, as the
trainer's validation computes it for a model::

    python benchmarks/constant_velocity_validation.py data/cache/<store> [--val-subset 10240]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from gava_lab.data.datamodule import TrajectoryDataModule
from gava_lab.data.prediction import HORIZONS_S, horizon_index, most_probable_mode, select_mode
from gava_lab.models.constant_velocity import ConstantVelocity


def validation_rmse(store: Path, val_subset: int, val_subset_seed: int) -> dict[int, float]:
    """{horizon s: RMSE (m)} of constant velocity (last-step velocity) on the validation subset."""
    datamodule = TrajectoryDataModule(store, val_subset=val_subset, val_subset_seed=val_subset_seed)
    net = ConstantVelocity(window=1, acceleration=False, sigma_m=1.0, n_lon=2)
    squared = {s: [0.0, 0] for s in HORIZONS_S}
    with torch.inference_mode():
        for batch in datamodule.val_dataloader():
            out = net(batch)
            traj = select_mode(out["traj"], most_probable_mode(out["lat_prob"], out["lon_prob"]))
            for s in HORIZONS_S:
                t = horizon_index(s)
                valid = batch["fut_mask"][:, t]
                error = ((traj[:, t, :2] - batch["fut"][:, t]) ** 2).sum(-1)[valid]
                squared[s][0] += float(error.sum())
                squared[s][1] += int(valid.sum())
    return {s: (total / count) ** 0.5 for s, (total, count) in squared.items()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("store", type=Path)
    parser.add_argument("--val-subset", type=int, default=10240)
    parser.add_argument("--val-subset-seed", type=int, default=0)
    args = parser.parse_args(argv)
    rmse = validation_rmse(args.store, args.val_subset, args.val_subset_seed)
    print("constant velocity, validation subset, predicted-mode RMSE (m): "
          + "  ".join(f"{s} s {v:.3f}" for s, v in rmse.items()))


if __name__ == "__main__":
    main()
