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

Future, labels and indices are never read. Every scene is checked first
(:func:`gava_lab.data.scene_checks.check_scene`): float64 arrays and 0/1 masks are converted,
anything the model cannot answer meaningfully (NaN, inf or absurd values at a valid step, an
invalid present step, positions not relative to the present, a speed outside [0, 90] m/s,
integer positions, lengths other than the run's) raises a one-line
:class:`~gava_lab.data.scene_checks.SceneError`. Example::

    predictor = Predictor.from_run("outputs/2026-01-01/12-00-00")
    prediction = predictor.predict(scene)   # prediction.traj (6, 25, 5), prediction.mode_prob (6,)

Raw by default. ``Predictor.from_run(run_dir, calibrated=True)`` answers with the run's post-hoc
calibration (``calibration.json``, ``gava-lab calibrate``; docs/calibration.md): every mode's
sigmas scaled per future step and axis, both maneuver heads tempered, and
``prediction.radius(level)`` the radius of each mode's calibrated level region (the isotonic
map; ``conformal=True``: the split-conformal region at 0.8 or 0.95). ``predict(scene,
calibrated=False)`` gives one raw answer from a calibrated predictor (and the reverse).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
from torch import nn

from gava_lab.data.prediction import mode_name, mode_probabilities
from gava_lab.data.scene_checks import OPTIONAL_KEYS, SCENE_KEYS, SceneError, SceneSpec, check_scene
from gava_lab.metrics.recalibration import Calibration, chi2_quantile

__all__ = ["OPTIONAL_KEYS", "SCENE_KEYS", "Prediction", "Predictor", "SceneError", "SceneSpec"]


@dataclass
class Prediction:
    """One scene's prediction: ``traj`` (M, T_f, 5) mu_x, mu_y, sigma_x, sigma_y, rho per mode
    (metres, relative to the target's present position; mode order of
    :mod:`gava_lab.data.prediction`), ``mode_prob`` (M,) summing to 1, ``lat_prob`` (3,),
    ``lon_prob`` (n_lon,); ``calibration``: the calibration applied, None for a raw answer."""

    traj: torch.Tensor
    mode_prob: torch.Tensor
    lat_prob: torch.Tensor
    lon_prob: torch.Tensor
    calibration: Calibration | None = None

    def radius(self, level: float, conformal: bool = False) -> torch.Tensor:
        """(T_f,) Mahalanobis radius of each mode's ``level`` region per future step: the ellipse
        of its (sigma_x, sigma_y, rho) at that radius. Raw: a Gaussian's, ``sqrt(-2 ln(1 - level))``
        (1 at 39.3%); calibrated: the isotonic map's, or with ``conformal`` the split-conformal
        region's (levels 0.8 and 0.95)."""
        if self.calibration is None:
            if conformal:
                raise ValueError("Prediction.radius: conformal regions need a calibrated prediction "
                                 "(Predictor.from_run(run_dir, calibrated=True))")
            if not 0.0 < level < 1.0:
                raise ValueError(f"region level must be in (0, 1), got {level}")
            return chi2_quantile(level).sqrt().expand(self.traj.shape[1]).clone()
        bound = self.calibration.conformal_threshold(level) if conformal else self.calibration.threshold(level)
        return bound.sqrt()

    @property
    def mode_names(self) -> list[str]:
        return [mode_name(m, self.traj.shape[0]) for m in range(self.traj.shape[0])]


class Predictor:
    """A model (the run's LightningModule or a bare network following the batch contract) in
    eval mode, called under ``torch.inference_mode``; ``spec``: the scene it takes (T_h, F, G),
    checked on every scene (without it, a scene's keys need only agree with each other);
    ``calibration``: the model's fitted calibration (default: the one ``load_run`` attached),
    applied to every answer when ``calibrated``."""

    def __init__(self, model: nn.Module, spec: SceneSpec | None = None, calibration: Calibration | None = None,
                 calibrated: bool = False) -> None:
        self.model = model.eval()
        self.spec = spec
        self.calibration = calibration if calibration is not None else getattr(model, "calibration", None)
        if calibrated and self.calibration is None:
            raise ValueError("Predictor: calibrated=True needs a calibration of the model (gava-lab calibrate "
                             "run_dir=<run> writes <run>/calibration.json)")
        self.calibrated = calibrated

    @classmethod
    def from_run(cls, run_dir: str | os.PathLike, checkpoint: str | os.PathLike = "best",
                 calibrated: bool = False) -> "Predictor":
        """The model of a run directory (``gava_lab.runs.load_run``: config + checkpoint), raw or
        ``calibrated`` with the run's ``calibration.json`` (an error says why there is none)."""
        from gava_lab.runs import load_run, run_calibration

        model, cfg = load_run(run_dir, checkpoint)
        calibration = run_calibration(run_dir, model, required=True) if calibrated else None
        return cls(model, SceneSpec.from_config(cfg), calibration, calibrated)

    @staticmethod
    def as_batch(scene: dict, spec: SceneSpec | None = None) -> dict[str, torch.Tensor]:
        """A scene (tensors, numpy arrays or lists, with or without a batch axis of 1) checked and
        converted into a batch of one (:func:`~gava_lab.data.scene_checks.check_scene`)."""
        return check_scene(scene, spec)

    def predict(self, scene: dict, calibrated: bool | None = None) -> Prediction:
        """All modes of one scene with their probabilities, calibrated as the predictor is unless
        ``calibrated`` says otherwise; a :class:`SceneError` (one line naming the key) for a
        scene the model must not answer."""
        calibrated = self.calibrated if calibrated is None else calibrated
        if calibrated and self.calibration is None:
            raise ValueError("Predictor.predict: calibrated=True needs a calibration of the model (gava-lab "
                             "calibrate run_dir=<run> writes <run>/calibration.json)")
        batch = self.as_batch(scene, self.spec)
        with torch.inference_mode():
            output = self.model(batch)
            if calibrated:
                output = self.calibration.apply(output)
            probs = mode_probabilities(output)
        return Prediction(output["traj"][0], probs[0], output["lat_prob"][0], output["lon_prob"][0],
                          self.calibration if calibrated else None)
