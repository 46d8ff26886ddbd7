"""``TrajectoryPredictor``: the LightningModule that trains and evaluates any network.

The network is any ``nn.Module`` with ``forward(batch) -> {"traj", "lat_prob", "lon_prob"}``
(:mod:`gava_lab.data.batch`); optimizer and scheduler come as ``functools.partial`` objects
from Hydra (``_partial_: true``). Validation logs ``val/rmse_1s``..``val/rmse_5s`` (the sweep
objective is ``val/rmse_5s``) and, for a network with a learned visual sector, its geometry per
speed bin (``sector/central_radius_m/45kmh``, ...: :func:`gava_lab.modules.vision.sector_metrics`);
testing fills :attr:`test_results` with the full metric set of
:class:`gava_lab.metrics.TrajectoryMetrics`.

``kinematic_prior`` makes the network's means offsets from a constant-velocity rollout of the
target's own history (:class:`~gava_lab.models.constant_velocity.ConstantVelocity`, causal):
training starts from the kinematic guess and learns the deviations, which a few CPU epochs
can do where learning the whole 5 s motion cannot (docs/model.md, "Output parametrisation").

``output_scale`` reads the network's means and sigmas in units of ``output_scale`` metres (the
targets stay in metres): a network whose last layer is a plain ``Linear`` then needs weights of
order 10 instead of 100 to reach 5 s horizons of ~100 m, which Adam at lr 1e-3 does ~10x sooner.
It is part of the module, so every stage (train, val, test, predict) and ``load_run`` agree.

A fitted post-hoc calibration (:mod:`gava_lab.metrics.recalibration`) attached with
:meth:`TrajectoryPredictor.attach_calibration` is scored at test time beside the raw outputs
(``test_results['calibrated']``); the outputs themselves stay raw.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import lightning as L
import torch
from omegaconf import DictConfig, OmegaConf
from torch import nn

from gava_lab.data.prediction import READING_PREFIXES, RMSE_COLUMNS, best_mode_xy
from gava_lab.losses import TrajectoryLoss, masked_mse, mixture_step_nll
from gava_lab.metrics import ManeuverHeads, ModeReadings, TrajectoryMetrics, horizon_values
from gava_lab.metrics.recalibration import CalibratedScores, Calibration
from gava_lab.models.constant_velocity import ConstantVelocity
from gava_lab.modules.vision import LearnedVisualMatrix, sector_geometry, sector_metrics

SCALAR_TEST_KEYS = ("ade", "fde", "nll_best", "nll_mixture", "lat_acc", "lon_acc")
# ManeuverScores key -> the suffix of its val/<head>_<suffix> log
VAL_MANEUVER_KEYS = {"accuracy": "acc", "balanced_accuracy": "bacc", "cross_entropy": "ce",
                     "base_accuracy": "acc_base", "base_cross_entropy": "ce_base"}


def _plain(value: Any) -> Any:
    return OmegaConf.to_container(value, resolve=True) if isinstance(value, DictConfig) else value


class TrajectoryPredictor(L.LightningModule):
    def __init__(
        self,
        net: nn.Module,
        optimizer: Callable[..., torch.optim.Optimizer] | None = None,
        scheduler: Callable[..., Any] | None = None,
        scheduler_monitor: str = "val/rmse_5s",
        scheduler_interval: str = "epoch",
        loss: Mapping | None = None,
        metrics: Mapping | None = None,
        name: str = "model",
        output_scale: float = 1.0,
        kinematic_prior: bool = False,
        lr_scales: Mapping[str, float] | None = None,
    ):
        super().__init__()
        if scheduler_interval not in ("epoch", "step"):
            raise ValueError(f"scheduler_interval must be 'epoch' or 'step', got {scheduler_interval!r}")
        if output_scale <= 0:
            raise ValueError(f"output_scale must be > 0, got {output_scale}")
        loss, metrics = dict(_plain(loss) or {}), dict(_plain(metrics) or {})
        # the network and the partials are rebuilt from the run's config.yaml (gava_lab.runs)
        self.save_hyperparameters(
            {
                "scheduler_monitor": scheduler_monitor,
                "scheduler_interval": scheduler_interval,
                "loss": loss,
                "metrics": metrics,
                "name": name,
                "output_scale": output_scale,
                "kinematic_prior": kinematic_prior,
                "lr_scales": dict(_plain(lr_scales) or {}),
            },
            logger=False,
        )
        self.net = net
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.name = name
        self.output_scale = float(output_scale)
        self.prior = ConstantVelocity() if kinematic_prior else None
        self.loss_fn = TrajectoryLoss(**loss)
        self.val_readings = ModeReadings()
        self.val_maneuver = ManeuverHeads()
        self.test_metrics = TrajectoryMetrics(**metrics)
        self.test_results: dict | None = None  # the full metric set of the last test epoch
        self.calibration: Calibration | None = None
        self.calibrated_metrics: CalibratedScores | None = None

    def attach_calibration(self, calibration: Calibration | None) -> None:
        """Score ``calibration`` beside the raw outputs in every later test (None: raw only)."""
        self.calibration = calibration
        self.calibrated_metrics = CalibratedScores(calibration).to(self.device) if calibration is not None else None

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The network's output with means and sigmas in metres."""
        output = self.net(batch)
        if self.output_scale == 1.0 and self.prior is None:
            return output
        traj = output["traj"]
        means, rest = traj[..., :2] * self.output_scale, traj[..., 2:]
        if self.prior is not None:
            means = means + self.prior(batch)["traj"][:, :1, :, :2]
        sigmas = rest[..., :2] * self.output_scale
        return {**output, "traj": torch.cat([means, sigmas, rest[..., 2:]], dim=-1)}

    def _log_losses(self, stage: str, losses: dict[str, torch.Tensor], batch_size: int) -> None:
        on_step = stage == "train"
        self.log_dict(
            {f"{stage}/{k}": v.detach() for k, v in losses.items()},
            on_step=on_step,
            on_epoch=True,
            prog_bar=False,
            batch_size=batch_size,
            sync_dist=not on_step,
        )

    def on_fit_start(self) -> None:
        datamodule = getattr(self.trainer, "datamodule", None)
        if self.loss_fn.ce_balance > 0 and hasattr(datamodule, "dataset"):
            self.loss_fn.set_class_frequencies(*datamodule.dataset("train").maneuver_counts())

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        losses = self.loss_fn(self(batch), batch, self.current_epoch)
        self._log_losses("train", losses, batch["fut"].shape[0])
        self.log("train/pretraining", float(self.loss_fn.is_pretraining(self.current_epoch)), on_epoch=True,
                 on_step=False, batch_size=batch["fut"].shape[0])
        return losses["loss"]

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        output = self(batch)
        losses = self.loss_fn(output, batch, self.current_epoch)
        xy = best_mode_xy(output)
        fut, fut_mask = batch["fut"], batch["fut_mask"]
        nll = mixture_step_nll(output["traj"], output["lat_prob"], output["lon_prob"], fut, fut_mask)
        losses["mse_best"] = masked_mse(xy, fut, fut_mask)
        losses["nll_mixture"] = nll.sum() / fut_mask.sum().clamp_min(1)
        self._log_losses("val", losses, fut.shape[0])
        self.val_readings.update(output, batch)
        self.val_maneuver.update(output, batch)

    def on_validation_epoch_end(self) -> None:
        values = {}
        for reading, rmse in self.val_readings.compute().items():
            values.update({f"val/{k}": v for k, v in horizon_values(rmse, READING_PREFIXES[reading]).items()
                           if v is not None})
        for head, scores in self.val_maneuver.compute().items():
            for key, name in VAL_MANEUVER_KEYS.items():
                if scores[key] is not None:
                    values[f"val/{head}_{name}"] = scores[key]
        if "val/rmse_5s" in values:
            self.log("val/rmse_5s", values.pop("val/rmse_5s"), prog_bar=True)
        self.log_dict(values)
        learned = self.learned_visual_matrix()
        if learned is not None:
            self.log_dict(sector_metrics(learned))
        self.val_readings.reset()
        self.val_maneuver.reset()

    def learned_visual_matrix(self) -> LearnedVisualMatrix | None:
        """The network's learned visual sector, or None where it has none."""
        return next((m for m in self.net.modules() if isinstance(m, LearnedVisualMatrix)), None)

    def learned_sector(self) -> list[dict[str, float | str]] | None:
        """The learned sector of the present weights per speed bin (:func:`sector_geometry`), or None."""
        learned = self.learned_visual_matrix()
        return sector_geometry(learned) if learned is not None else None

    def test_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        output = self(batch)
        self.test_metrics.update(output, batch)
        if self.calibrated_metrics is not None:
            self.calibrated_metrics.update(output, batch)

    def on_test_epoch_end(self) -> None:
        results = self.test_metrics.compute()
        if self.calibrated_metrics is not None:
            results["calibrated"] = self.calibrated_metrics.compute()
            self.calibrated_metrics.reset()
        self.test_results = results
        scalars = {f"test/{c}": results[c] for c in RMSE_COLUMNS}
        scalars.update({f"test/{k}": results[k] for k in SCALAR_TEST_KEYS})
        self.log_dict({k: v for k, v in scalars.items() if v is not None})
        self.test_metrics.reset()

    def on_before_optimizer_step(self, optimizer: torch.optim.Optimizer) -> None:
        """Every ``log_every_n_steps``: the gradient norm of each part of the network (its
        top-level modules) and in all, before any clipping (``train/grad_norm/<part>``)."""
        if self.trainer.global_step % max(self.trainer.log_every_n_steps, 1):
            return
        squares = {}
        for name, param in self.net.named_parameters():
            if param.grad is not None:
                part = name.split(".", 1)[0]
                squares[part] = squares.get(part, 0.0) + param.grad.detach().double().pow(2).sum()
        if squares:
            norms = {f"train/grad_norm/{part}": value.sqrt() for part, value in squares.items()}
            norms["train/grad_norm/total"] = torch.stack(list(squares.values())).sum().sqrt()
            self.log_dict(norms, on_step=True, on_epoch=False)

    def predict_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> dict[str, torch.Tensor]:
        return self(batch)

    def parameter_groups(self) -> list[dict[str, Any]]:
        """The optimizer's parameter groups: one per ``lr_scales`` entry (a module path such as
        ``net.vision.visual_matrix`` -> a factor on the learning rate of its parameters), then
        the rest at the base rate. A path that names no module with parameters is an error."""
        scales = self.hparams.get("lr_scales") or {}
        claimed: set[int] = set()
        groups = []
        base_lr = getattr(self.optimizer_factory, "keywords", {}).get("lr")
        for path, factor in scales.items():
            try:
                params = [p for p in self.get_submodule(path).parameters() if id(p) not in claimed]
            except AttributeError:
                params = []
            if not params or factor <= 0:
                raise ValueError(f"model.lr_scales: {path!r} -> {factor}: expected a module of the model with "
                                 f"parameters (e.g. net.vision.visual_matrix) and a factor > 0")
            if base_lr is None:
                raise ValueError("model.lr_scales needs model.optimizer.lr to scale")
            claimed.update(id(p) for p in params)
            groups.append({"params": params, "lr": base_lr * float(factor)})
        rest = [p for p in self.parameters() if id(p) not in claimed]
        return [*groups, {"params": rest}] if groups else [{"params": rest}]

    def configure_optimizers(self) -> Any:
        if self.optimizer_factory is None:
            raise ValueError(f"model '{self.name}' has no optimizer configured (model.optimizer is null)")
        optimizer = self.optimizer_factory(params=self.parameter_groups())
        if self.scheduler_factory is None:
            return optimizer
        return {
            "optimizer": optimizer,
            "lr_scheduler": {
                "scheduler": self.scheduler_factory(optimizer=optimizer),
                "monitor": self.hparams.scheduler_monitor,
                "interval": self.hparams.scheduler_interval,
                "frequency": 1,
            },
        }
