"""``train(cfg)``: prepare the data, fit the model, test it and the baselines, record the run.

Everything lands in the Hydra run directory ``cfg.paths.output_dir`` (see :mod:`gava_lab.runs`).
``ckpt_path=last`` resumes from ``<run_dir>/checkpoints/last.ckpt`` (point ``hydra.run.dir`` at
the run to continue); any other value is a checkpoint path.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import lightning as L
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from omegaconf import DictConfig, OmegaConf

from gava_lab.callbacks import RunConfigInCheckpoint, ValidationHistory
from gava_lab.models.lit import TrajectoryPredictor
from gava_lab.runs import TRAIN, git_state, last_checkpoint, save_config, save_metrics, store_record, trainer_budget
from gava_lab.tasks import build_datamodule, instantiate_group, report, route_lightning_logs_to_root, test_baselines

log = logging.getLogger(__name__)


def resolve_ckpt_path(ckpt_path: str | None, run_dir: Path) -> str | None:
    if ckpt_path is None:
        return None
    path = last_checkpoint(run_dir) if ckpt_path == "last" else Path(ckpt_path)
    if not path.is_file():
        hint = " (set hydra.run.dir to the run to resume)" if ckpt_path == "last" else ""
        raise FileNotFoundError(f"ckpt_path={ckpt_path}: checkpoint {path} does not exist{hint}")
    return str(path)


def has_trainable_parameters(model: L.LightningModule) -> bool:
    return any(p.requires_grad for p in model.parameters())


def run_relative(path: str, run_dir: Path) -> str:
    """``path`` relative to the run directory when inside it (the run can move), else absolute."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(run_dir.resolve())) if resolved.is_relative_to(run_dir.resolve()) else str(resolved)


def best_validation(history: ValidationHistory, checkpoint: ModelCheckpoint | None) -> dict[str, float]:
    """The validation metrics of the epoch the checkpoint callback ranks best (else the last)."""
    if checkpoint is None:
        return history.best(None)
    return history.best(checkpoint.monitor, checkpoint.mode)


def build_run(
    cfg: DictConfig, extra_callbacks: list[Any] | None = None
) -> tuple[L.LightningDataModule, TrajectoryPredictor, L.Trainer]:
    """The DataModule, the model and the trainer of ``cfg`` (its callbacks, the run config in
    every checkpoint, ``extra_callbacks``, and its loggers), as :func:`train` fits them."""
    datamodule = build_datamodule(cfg)
    model: TrajectoryPredictor = instantiate(cfg.model)
    recorders = [RunConfigInCheckpoint(OmegaConf.to_container(cfg, resolve=True))]
    trainer: L.Trainer = instantiate(
        cfg.trainer,
        callbacks=[*instantiate_group(cfg.get("callbacks")), *recorders, *(extra_callbacks or [])],
        logger=instantiate_group(cfg.get("logger")),
    )
    return datamodule, model, trainer


def train(cfg: DictConfig, extra_callbacks: list[Any] | None = None, kind: str = TRAIN) -> dict[str, Any]:
    """Fit ``cfg.model`` on ``cfg.data``, test the best checkpoint and the baselines, and write
    ``config.yaml`` and ``metrics.json`` into the run directory. Returns the metrics summary.

    ``extra_callbacks`` (e.g. an Optuna pruning callback) join the configured callbacks. The
    summary's ``validation`` holds the val metrics of the best epoch of this invocation.
    ``kind`` is recorded (``trial`` for sweep trials, which the results registry leaves out).
    """
    route_lightning_logs_to_root()
    L.seed_everything(cfg.seed, workers=True)
    run_dir = Path(cfg.paths.output_dir)
    ckpt_path = resolve_ckpt_path(cfg.get("ckpt_path"), run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    save_config(cfg, run_dir)

    history = ValidationHistory()
    datamodule, model, trainer = build_run(cfg, [history, *(extra_callbacks or [])])

    start = time.perf_counter()
    if has_trainable_parameters(model):
        trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path)
    else:
        log.info("model %s has no trainable parameters: testing only", model.name)
    train_time = time.perf_counter() - start

    checkpoint = trainer.checkpoint_callback if isinstance(trainer.checkpoint_callback, ModelCheckpoint) else None
    best = checkpoint.best_model_path if checkpoint is not None and checkpoint.best_model_path else None
    trainer.test(model, datamodule=datamodule, ckpt_path=best, verbose=False)
    results = {model.name: model.test_results}
    test_baselines(cfg, datamodule, results)

    summary = {
        "kind": kind,
        "task_name": cfg.get("task_name"),
        "experiment": cfg.get("task_name"),
        "seed": cfg.seed,
        "git": git_state(),
        "budget": trainer_budget(cfg.trainer, epochs=trainer.current_epoch,
                                 train_batches=trainer.num_training_batches if has_trainable_parameters(model) else None,
                                 test_samples=(model.test_results or {}).get("num_samples")),
        "model": model.name,
        "best_checkpoint": run_relative(best, run_dir) if best else None,
        "epochs": trainer.current_epoch,
        "global_step": trainer.global_step,
        "train_time_s": round(train_time, 2),
        "validation": best_validation(history, checkpoint),
        **store_record(getattr(datamodule, "store_dir", None), cfg.paths.get("root_dir")),
        "detection_area": datamodule.dataset("test").detection_area.to_dict() if hasattr(datamodule, "dataset") else None,
        "models": results,
    }
    if trainer.is_global_zero:
        save_metrics(summary, run_dir)
        report(results)
        log.info("run directory: %s", run_dir)
    return summary
