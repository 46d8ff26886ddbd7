"""Helpers shared by the tests: random batches that satisfy the batch contract of
``gava_lab.data.batch``, the tiny training overrides, and one way to start the CLI
(``pause.py``: a callback for the tests that kill a run)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import torch

from gava_lab.data.batch import DEFAULT_FEATURES, FUT_STEPS, HIST_STEPS, LAT_CLASSES, LON_CLASSES
from gava_lab.data.grid import CSLSTM_AREA, DetectionArea


def synthetic_batch(
    batch_size: int = 8,
    n_features: int = len(DEFAULT_FEATURES),
    n_lon: int = LON_CLASSES,
    seed: int = 0,
    area: DetectionArea | None = None,
) -> dict[str, torch.Tensor]:
    """A random batch that satisfies the contract, for unit tests of models and losses
    (``area``: the detection area, CS-LSTM's 13 x 3 grid by default)."""
    area = area or CSLSTM_AREA
    g = torch.Generator().manual_seed(seed)
    b, th, tf, gc = batch_size, HIST_STEPS, FUT_STEPS, area.n_cells
    t = torch.arange(-th + 1, 1, dtype=torch.float32) * 0.2
    speed = 5 + 25 * torch.rand(b, generator=g)
    hist = torch.randn(b, th, n_features, generator=g) * 0.1
    hist[..., 1] += speed[:, None] * t  # moving ahead
    if n_features > 2:
        hist[..., 2] += speed[:, None]
    nbr_cell = torch.rand(b, gc, generator=g) < 0.3
    nbr_cell[:, area.ego_cell] = False
    nbrs = torch.randn(b, gc, th, n_features, generator=g)
    centres = torch.as_tensor(area.cell_centres(), dtype=torch.float32)
    nbrs[..., 0] += centres[None, :, 0, None]
    nbrs[..., 1] += centres[None, :, 1, None]
    nbrs = nbrs * nbr_cell[..., None, None]
    fut_t = torch.arange(1, tf + 1, dtype=torch.float32) * 0.2
    fut = torch.stack([0.05 * torch.randn(b, tf, generator=g), speed[:, None] * fut_t], -1)
    return {
        "hist": hist,
        "hist_mask": torch.ones(b, th, dtype=torch.bool),
        "nbrs": nbrs,
        "nbrs_mask": nbr_cell[..., None].expand(b, gc, th).clone(),
        "nbrs_cell_mask": nbr_cell,
        "nbrs_automation": torch.where(nbr_cell, torch.randint(0, 3, (b, gc), generator=g), -1),
        "fut": fut,
        "fut_mask": torch.ones(b, tf, dtype=torch.bool),
        "lat_label": torch.randint(0, LAT_CLASSES, (b,), generator=g),
        "lon_label": torch.randint(0, n_lon, (b,), generator=g),
        "speed": speed,
        "automation": torch.randint(0, 3, (b,), generator=g),
        "vehicle_class": torch.full((b,), 2, dtype=torch.long),
        "index": torch.arange(b),
    }


TINY = ["+debug=tiny"]  # conf/debug/tiny.yaml: the tiny simulation, one epoch of 2 batches
TINY_GAVA = [*TINY, "model.net.d_model=16"]  # GAVA (and its variants) at a small width


def run_cli(*args: str, timeout: int = 600, cwd=None, env: dict | None = None, check: bool = False):
    """``gava-lab <args>`` in a subprocess of this interpreter at one thread; ``check``: assert it
    succeeded (the end of stderr in the message)."""
    result = subprocess.run([sys.executable, "-m", "gava_lab.cli", *map(str, args)], capture_output=True, text=True,
                            timeout=timeout, cwd=cwd, env={**os.environ, "OMP_NUM_THREADS": "1", **(env or {})})
    if check:
        assert result.returncode == 0, f"gava-lab {' '.join(map(str, args[:3]))} failed:\n{result.stderr[-3000:]}"
    return result


def untrained_run(run: Path, overrides: list[str]) -> Path:
    """A run directory as training leaves it (config.yaml + checkpoints/best.ckpt) for the train
    config with ``overrides``, with untrained weights (seed 0)."""
    from hydra.utils import instantiate

    from gava_lab.config import compose
    from gava_lab.runs import BEST_CHECKPOINT, CHECKPOINT_DIR, save_config

    cfg = compose("train", [*overrides, f"paths.output_dir={run}"])
    torch.manual_seed(0)
    model = instantiate(cfg.model)
    save_config(cfg, run)
    (run / CHECKPOINT_DIR).mkdir()
    torch.save({"state_dict": model.state_dict()}, run / CHECKPOINT_DIR / BEST_CHECKPOINT)
    return run
