"""Speeds: the unit conversion and the speed bins shared by the visual sectors (their
thresholds) and the per-speed metrics and figures.

A bin is cut by ascending thresholds in km/h; a speed equal to a threshold is in the upper bin.
The default thresholds are the paper's (Liao et al. 2024, Sec. IV-C, "Vision-aware Module": 30, 60 and 90 km/h), also
the default of ``conf/model/net/visual_matrix/adaptive.yaml``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

KMH_PER_MS = 3.6
DEFAULT_SPEED_THRESHOLDS_KMH = (30.0, 60.0, 90.0)


def speed_bin(speed_ms: torch.Tensor | float, thresholds_kmh: torch.Tensor | Sequence[float]) -> torch.Tensor:
    """(B,) long bin index of speeds in m/s (a tensor or one float) against ascending thresholds
    in km/h."""
    speed = torch.as_tensor(speed_ms, dtype=torch.float32)
    thresholds = torch.as_tensor(thresholds_kmh, dtype=speed.dtype, device=speed.device)
    return torch.bucketize(speed * KMH_PER_MS, thresholds, right=True)


def speed_bin_labels(thresholds_kmh: Sequence[float]) -> list[str]:
    """Names of the bins cut by the thresholds, e.g. ``['<30 km/h', '30-60 km/h', '60-90 km/h',
    '>=90 km/h']``."""
    t = [f"{float(v):g}" for v in thresholds_kmh]
    return [f"<{t[0]} km/h"] + [f"{a}-{b} km/h" for a, b in zip(t[:-1], t[1:])] + [f">={t[-1]} km/h"]
