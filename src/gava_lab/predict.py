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

Backends (docs/deploy.md): ``from_run(run_dir)`` runs the network in torch as it was trained;
``from_run(run_dir, static=True[, capacity=N])`` on its static-shape path
(:mod:`gava_lab.models.static`); ``from_run(run_dir, backend="onnx")`` or ``from_onnx(path)``
the file ``gava-lab export`` wrote, under ONNX Runtime, without this package's model code. A
static model with fewer neighbour slots than cells refuses a scene with more present neighbours.

Every vehicle of a live scene: ``predict_scene(tracks, time)`` builds the inputs of every
vehicle with a full history from the recent tracks of the vehicles around
(:class:`gava_lab.data.live.SceneBuilder`, exactly as preprocessing builds a sample) and
returns their modes in world coordinates (:class:`ScenePrediction`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from gava_lab.data.batch import neighbours_present
from gava_lab.data.live import SceneBuilder
from gava_lab.data.prediction import mode_name, mode_probabilities
from gava_lab.data.scene_checks import OPTIONAL_KEYS, SCENE_KEYS, SceneError, SceneSpec, check_scene
from gava_lab.metrics.recalibration import Calibration, chi2_quantile

__all__ = ["OPTIONAL_KEYS", "SCENE_KEYS", "Prediction", "Predictor", "SceneError", "ScenePrediction", "SceneSpec"]
BACKENDS = ("torch", "onnx")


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


@dataclass
class ScenePrediction:
    """Every target of a live scene at ``time`` (s): ``ids`` (B,) vehicle ids, ``traj`` (B, M,
    T_f, 5) float64 with mu_x, mu_y in world coordinates (the tracks' x, y in metres), sigma_x,
    sigma_y (m) and rho; ``mode_prob`` (B, M), ``lat_prob`` (B, 3), ``lon_prob`` (B, n_lon).
    ``vehicle(id)`` is one target's :class:`Prediction`, its means in world coordinates."""

    ids: np.ndarray
    traj: torch.Tensor
    mode_prob: torch.Tensor
    lat_prob: torch.Tensor
    lon_prob: torch.Tensor
    time: float
    calibration: Calibration | None = None

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    def vehicle(self, vehicle_id: int) -> Prediction:
        rows = np.flatnonzero(self.ids == vehicle_id)
        if rows.size == 0:
            raise KeyError(f"vehicle {vehicle_id} is no target of this scene (targets: {self.ids.tolist()})")
        i = int(rows[0])
        return Prediction(self.traj[i], self.mode_prob[i], self.lat_prob[i], self.lon_prob[i], self.calibration)


class Predictor:
    """A model (the run's LightningModule or a bare network following the batch contract) in
    eval mode, called under ``torch.inference_mode``; ``spec``: the scene it takes (T_h, F, G),
    checked on every scene (without it, a scene's keys need only agree with each other);
    ``calibration``: the model's fitted calibration (default: the one ``load_run`` attached),
    applied to every answer when ``calibrated``; ``builder``: the run's live-scene builder
    (:meth:`predict_scene`); ``capacity``: the most present neighbours a scene may have (a static
    model's neighbour slots; None: no limit). ``model`` may be an
    :class:`~gava_lab.export.OnnxNetwork`."""

    def __init__(self, model: nn.Module, spec: SceneSpec | None = None, calibration: Calibration | None = None,
                 calibrated: bool = False, builder: SceneBuilder | None = None, capacity: int | None = None) -> None:
        self.model = model.eval()
        self.spec = spec
        self.builder = builder
        self.capacity = capacity
        self.calibration = calibration if calibration is not None else getattr(model, "calibration", None)
        if calibrated and self.calibration is None:
            raise ValueError("Predictor: calibrated=True needs a calibration of the model (gava-lab calibrate "
                             "run_dir=<run> writes <run>/calibration.json)")
        self.calibrated = calibrated

    @classmethod
    def from_run(cls, run_dir: str | os.PathLike, checkpoint: str | os.PathLike = "best",
                 calibrated: bool = False, backend: str = "torch", static: bool = False,
                 capacity: int | None = None) -> "Predictor":
        """The model of a run directory (``gava_lab.runs.load_run``: config + checkpoint), raw or
        ``calibrated`` with the run's ``calibration.json`` (an error says why there is none).
        ``backend="torch"``: the network in torch, on its training path or, with ``static``, on
        its static-shape path with ``capacity`` neighbour slots (default: one per cell);
        ``backend="onnx"``: the run's export (``<run>/export/model.onnx``, ``gava-lab export``)
        under ONNX Runtime, refused when it holds other weights than ``checkpoint``."""
        from gava_lab.runs import load_run, run_calibration

        if backend not in BACKENDS:
            raise ValueError(f"backend: {backend!r}; expected one of {list(BACKENDS)}")
        if capacity is not None and not static:
            raise ValueError("capacity: the neighbour slots of the static path; expected static=True (or, for "
                             "backend='onnx', gava-lab export capacity=N)")
        if backend == "onnx":
            if static:
                raise ValueError("static: an ONNX export is always on the static path; expected backend='onnx' alone")
            return cls._from_export(Path(run_dir), str(checkpoint), calibrated)
        model, cfg = load_run(run_dir, checkpoint)
        calibration = run_calibration(run_dir, model, required=True) if calibrated else None
        slots = None
        if static:
            from gava_lab.models.static import neighbour_capacity, static_shapes

            slots = neighbour_capacity(static_shapes(model, capacity))
        return cls(model, SceneSpec.from_config(cfg), calibration, calibrated, SceneBuilder.from_config(cfg), slots)

    @classmethod
    def from_onnx(cls, path: str | os.PathLike, threads: int | None = None,
                  calibration: Calibration | None = None, calibrated: bool = False) -> "Predictor":
        """An export of ``gava-lab export`` (its ``model.onnx``, with ``model.json`` beside it)
        under ONNX Runtime with ``threads`` intra-op threads (default: torch's); the scene spec,
        the live-scene builder and the capacity come from the JSON. An export of several
        capacity tiers runs each scene on the smallest tier that holds it (``TieredNetwork``)."""
        from gava_lab.data.grid import DetectionArea
        from gava_lab.data.pipeline import settings_from_config
        from gava_lab.export import OnnxNetwork, TieredNetwork, export_tiers, read_record

        path = Path(path)
        record = read_record(path)
        features = tuple(record["features"])
        spec = SceneSpec(record["hist_steps"], features, DetectionArea.from_config(record["detection_area"]).n_cells)
        builder = SceneBuilder(settings_from_config(record["preprocessing"]), features)
        tiers = [(t["capacity"], OnnxNetwork(path.with_name(t["file"]), threads)) for t in export_tiers(record)]
        network = tiers[0][1] if len(tiers) == 1 else TieredNetwork(tiers)
        return cls(network, spec, calibration, calibrated, builder, record["capacity"])

    @classmethod
    def _from_export(cls, run_dir: Path, checkpoint: str, calibrated: bool) -> "Predictor":
        """:meth:`from_onnx` on ``<run_dir>/export/model.onnx``, checked against the run's weights."""
        from gava_lab.export import EXPORT_DIR, MODEL_FILE, checkpoint_digest, read_record
        from gava_lab.runs import CALIBRATION_FILE, read_calibration

        path = run_dir / EXPORT_DIR / MODEL_FILE
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no export of this run; expected the file gava-lab export "
                                    f"run_dir={run_dir} writes")
        digest = read_record(path)["run"]["weights_sha256"]
        if digest != checkpoint_digest(run_dir, checkpoint):
            raise ValueError(f"{path}: exported from other weights than the run's {checkpoint} checkpoint; expected "
                             f"an export of them (gava-lab export run_dir={run_dir} checkpoint={checkpoint})")
        calibration = None
        if calibrated:
            calibration, data = read_calibration(run_dir / CALIBRATION_FILE)
            if data.get("weights_sha256") != digest:
                raise ValueError(f"{run_dir / CALIBRATION_FILE}: fitted for other weights than the export's; "
                                 "expected a calibration of these weights (gava-lab calibrate)")
        return cls.from_onnx(path, calibration=calibration, calibrated=calibrated)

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
        self._check_capacity(batch)
        with torch.inference_mode():
            output = self.model(batch)
            if calibrated:
                output = self.calibration.apply(output)
            probs = mode_probabilities(output)
        return Prediction(output["traj"][0], probs[0], output["lat_prob"][0], output["lon_prob"][0],
                          self.calibration if calibrated else None)

    def _check_capacity(self, batch: dict[str, torch.Tensor], ids: np.ndarray | None = None) -> None:
        """A :class:`SceneError` for a scene with more present neighbours than the model's slots."""
        if self.capacity is None:
            return
        counts = neighbours_present(batch).sum(1)
        over = torch.nonzero(counts > self.capacity).flatten()
        if over.numel():
            who = f"vehicle {ids[int(over[0])]}: " if ids is not None else ""
            raise SceneError("nbrs_cell_mask", f"{who}{int(counts[over[0]])} neighbours present",
                             f"at most {self.capacity}, the neighbour slots of this static model (a larger "
                             "capacity, or the training path)")

    def predict_scene(self, tracks: Any, time: float, ids=None, calibrated: bool | None = None,
                      batch_size: int | None = None) -> ScenePrediction:
        """Every vehicle of a live scene with a full history at ``time`` (s), or ``ids``, from
        the recent ``tracks`` of the vehicles around (:mod:`gava_lab.data.live`: columns id,
        time, x, y, lane, speed and the run's features, metres), in one batch (``batch_size``:
        at most that many vehicles per model call, for a static GAVA with many slots, whose
        pairs grow with their square); their modes in world coordinates."""
        calibrated = self.calibrated if calibrated is None else calibrated
        if self.builder is None:
            raise ValueError("Predictor.predict_scene needs the run's preprocessing: expected a predictor of "
                             "Predictor.from_run or Predictor.from_onnx")
        if calibrated and self.calibration is None:
            raise ValueError("Predictor.predict_scene: calibrated=True needs a calibration of the model")
        scene = self.builder.build(tracks, time, ids)
        self._check_capacity(scene.batch, scene.ids)
        b = len(scene.ids)
        if b == 0:
            empty = torch.zeros(0)
            return ScenePrediction(scene.ids, empty.reshape(0, 0, 0, 5).double(), empty.reshape(0, 0), empty,
                                   empty, scene.time)
        step = batch_size or b
        with torch.inference_mode():
            parts = [self.model({k: v[i:i + step] for k, v in scene.batch.items()}) for i in range(0, b, step)]
            output = {k: torch.cat([part[k] for part in parts]) for k in parts[0]}
            if calibrated:
                output = self.calibration.apply(output)
            probs = mode_probabilities(output)
        traj = output["traj"].to(torch.float64, copy=True)
        traj[..., :2] += torch.from_numpy(scene.origin)[:, None, None, :]
        return ScenePrediction(scene.ids, traj, probs, output["lat_prob"], output["lon_prob"], scene.time,
                               self.calibration if calibrated else None)
