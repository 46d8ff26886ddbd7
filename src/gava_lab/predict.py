"""Prediction for a planner in the loop: a trained run's network on one scene, no Lightning
trainer, no DataModule.

A scene is one sample's entry of the batch contract (:mod:`gava_lab.data.batch`), without the
batch axis or with a batch axis of 1. The keys a model reads:

==================  ================  =====================================================
key                 shape / dtype     meaning
==================  ================  =====================================================
hist                (T_h,F) f32       target history, oldest first, the present last; x, y in
                                      metres relative to the target's present position
                                      (x lateral to the right, y ahead); F = the run's
                                      ``data.features``
hist_mask           (T_h,) bool       valid history steps
nbrs                (G,T_h,F) f32     neighbour histories per cell of the run's detection
                                      area, same frame; 0 where invalid
nbrs_mask           (G,T_h) bool      valid neighbour steps
nbrs_cell_mask      (G,) bool         cell holds a neighbour with the full history
speed               () f32            target speed at the present, m/s
automation          () long           optional: target automation type (0 human, 1 ACC, 2 CACC)
nbrs_automation     (G,) long         optional: neighbours' automation types, -1 for none
==================  ================  =====================================================

Future, labels and indices are never read. Example::

    predictor = Predictor.from_run("outputs/2026-01-01/12-00-00")
    prediction = predictor.predict(scene)   # prediction.traj (6, 25, 5), prediction.mode_prob (6,)
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from gava_lab.data.prediction import mode_name, mode_probabilities

SCENE_KEYS = ("hist", "hist_mask", "nbrs", "nbrs_mask", "nbrs_cell_mask", "speed")
OPTIONAL_KEYS = ("automation", "nbrs_automation")


@dataclass
class Prediction:
    """One scene's prediction: ``traj`` (M, T_f, 5) mu_x, mu_y, sigma_x, sigma_y, rho per mode
    (metres, relative to the target's present position; mode order of
    :mod:`gava_lab.data.prediction`), ``mode_prob`` (M,) summing to 1, ``lat_prob`` (3,),
    ``lon_prob`` (n_lon,)."""

    traj: torch.Tensor
    mode_prob: torch.Tensor
    lat_prob: torch.Tensor
    lon_prob: torch.Tensor

    @property
    def mode_names(self) -> list[str]:
        return [mode_name(m, self.traj.shape[0]) for m in range(self.traj.shape[0])]


class Predictor:
    """A model (the run's LightningModule or a bare network following the batch contract) in
    eval mode, called under ``torch.inference_mode``."""

    def __init__(self, model: nn.Module) -> None:
        self.model = model.eval()

    @classmethod
    def from_run(cls, run_dir: str | os.PathLike, checkpoint: str | os.PathLike = "best") -> "Predictor":
        """The model of a run directory (``gava_lab.runs.load_run``: config + checkpoint)."""
        from gava_lab.runs import load_run

        model, _ = load_run(run_dir, checkpoint)
        return cls(model)

    @staticmethod
    def as_batch(scene: dict) -> dict[str, torch.Tensor]:
        """A scene (tensors or numpy arrays, with or without a batch axis of 1) as a batch of one."""
        missing = [k for k in SCENE_KEYS if k not in scene]
        if missing:
            raise KeyError(f"scene: missing {missing}; a scene needs {list(SCENE_KEYS)} (see gava_lab.predict)")
        unbatched = np.ndim(scene["hist"]) == 2
        batch = {}
        for key in SCENE_KEYS + OPTIONAL_KEYS:
            if key in scene:
                value = torch.as_tensor(scene[key])
                batch[key] = value[None] if unbatched else value
        if batch["hist"].shape[0] != 1:
            raise ValueError(f"scene: hist has shape {tuple(batch['hist'].shape)}; give one scene, (T_h, F) or (1, T_h, F)")
        return batch

    def predict(self, scene: dict) -> Prediction:
        """All modes of one scene with their probabilities."""
        with torch.inference_mode():
            output = self.model(self.as_batch(scene))
            probs = mode_probabilities(output)
        return Prediction(output["traj"][0], probs[0], output["lat_prob"][0], output["lon_prob"][0])
