"""How a visual matrix acts on the neighbours of a sample store (``gava-lab sector-stats``,
notebook 01): the share of neighbours in each field per speed bin of the target, and how much
the field changes between the lowest and the highest speed's sector."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import torch

from gava_lab.data.batch import neighbours_present
from gava_lab.data.speed import speed_bin, speed_bin_labels
from gava_lab.data.store import SPLITS


@dataclass(frozen=True)
class SectorStatistics:
    """How the visual matrix acts on the neighbours of a store's samples.

    ``per_bin``: one row per speed bin of the target (samples, neighbours, neighbours per
    sample, share in the central / fringe / peripheral field at the target's real speed);
    ``speed_sensitivity``: the share of neighbours whose V differs (by more than 0.05) between the sector of the
    lowest and of the highest speed bin (each neighbour at its real position);
    ``farthest_m``: the largest neighbour distance seen."""

    per_bin: pd.DataFrame
    speed_sensitivity: float
    samples: int
    neighbours: int
    farthest_m: float

    def format(self, header: str = "") -> str:
        table = self.per_bin.to_string(index=False, float_format=lambda v: f"{v:.3f}")
        return "\n".join(
            ([header] if header else [])
            + [f"{self.samples:,} samples, {self.neighbours:,} neighbours, farthest {self.farthest_m:.1f} m", table,
               f"speed sensitivity: {100 * self.speed_sensitivity:.1f}% of neighbours change V between the lowest "
               "and highest speed bin"]
        )


def check_sample_options(split: object, samples: object, sample_seed: object) -> None:
    """Refuse a split, sample count or sampling seed (``gava-lab sector-stats +split=...
    +samples=... +sample_seed=...``) that cannot give statistics, naming the setting."""
    if split not in SPLITS:
        raise ValueError(f"split: expected one of {', '.join(SPLITS)}, got {split!r}")
    for key, value, low in (("samples", samples, 1), ("sample_seed", sample_seed, 0)):
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ValueError(f"{key}: expected an integer >= {low}, got {value!r}")


@torch.no_grad()
def sector_statistics(dataset, vm, thresholds_kmh, max_samples: int = 20000, seed: int = 0,
                      batch_size: int = 4096) -> SectorStatistics:
    """:class:`SectorStatistics` of ``vm`` (a visual matrix with ``fields`` and
    ``extreme_speeds_ms``) over a seeded random subset of ``max_samples`` samples of
    ``dataset`` (a :class:`~gava_lab.data.datamodule.StoreBatches` split); speed bins cut at
    ``thresholds_kmh``."""
    if len(dataset) == 0:
        raise ValueError("the split has no samples")
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(dataset), size=min(max_samples, len(dataset)), replace=False))
    thresholds = torch.tensor([float(v) for v in thresholds_kmh])
    low, high = vm.extreme_speeds_ms()
    labels = speed_bin_labels([float(v) for v in thresholds_kmh])
    counts = np.zeros((len(labels), 3), dtype=np.int64)
    samples = np.zeros(len(labels), dtype=np.int64)
    changed = total = 0
    farthest = 0.0
    for start in range(0, pick.size, batch_size):
        batch = dataset[pick[start:start + batch_size].tolist()]
        present = neighbours_present(batch)
        positions = torch.cat([torch.zeros_like(batch["nbrs"][:, :1, -1, :2]), batch["nbrs"][:, :, -1, :2]], 1)
        bins = speed_bin(batch["speed"], thresholds)
        field = vm.fields(positions, batch["speed"])[:, 1:]
        v_low = vm(positions, torch.full_like(batch["speed"], low))[:, 1:]
        v_high = vm(positions, torch.full_like(batch["speed"], high))[:, 1:]
        changed += int(((v_low - v_high).abs() > 0.05)[present].sum())  # soft edges: ignore slivers
        total += int(present.sum())
        if present.any():
            farthest = max(farthest, float(positions[:, 1:].norm(dim=-1)[present].max()))
        samples += np.bincount(bins.numpy(), minlength=len(labels))
        neighbour_bin = bins[:, None].expand_as(present)[present].numpy()
        counts += np.bincount(neighbour_bin * 3 + field[present].numpy(), minlength=3 * len(labels)).reshape(-1, 3)
    n_per_bin = counts.sum(1)
    share = counts / np.maximum(n_per_bin, 1)[:, None]
    per_bin = pd.DataFrame({
        "speed_bin": labels, "samples": samples, "neighbours": n_per_bin,
        "per_sample": n_per_bin / np.maximum(samples, 1),
        "central": share[:, 0], "fringe": share[:, 1], "peripheral": share[:, 2],
    })
    return SectorStatistics(per_bin, changed / max(total, 1), int(pick.size), total, farthest)
