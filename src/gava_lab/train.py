"""``train(cfg)``: prepare the data, fit the model, test it and the baselines, record the run.

Everything lands in the Hydra run directory ``cfg.paths.output_dir`` (see :mod:`gava_lab.runs`).
``ckpt_path=last`` resumes from ``<run_dir>/checkpoints/last.ckpt`` (point ``hydra.run.dir`` at
the run to continue); ``ckpt_path=auto`` resumes from it when it exists and starts afresh
otherwise (what ``gava-lab campaign`` runs); any other value is a checkpoint path. A resume with
other settings than the checkpoint's is refused first (:mod:`gava_lab.resume`).
``test=false`` skips testing (a study on the validation split: ``metrics.json`` then holds no
test metrics, and ``tested`` is null). A network with a learned visual sector also records its
geometry per speed bin, at every validation in the logs and ``validation_history``
(``sector/*``) and for the best checkpoint's weights in ``metrics.json``'s ``learned_sector``.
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

from gava_lab.callbacks import RandomStateInCheckpoint, RunConfigInCheckpoint, ValidationHistory, validation_at_step
from gava_lab.models.lit import TrajectoryPredictor
from gava_lab.record import git_state, run_record, trainer_budget
from gava_lab.resume import check_resume, resolve_ckpt_path
from gava_lab.runs import LEARNED_SECTOR, TRAIN, read_checkpoint, save_config, save_metrics
from gava_lab.settings import check_train_settings, check_training_budget
from gava_lab.tasks import build_datamodule, instantiate_group, report, route_lightning_logs_to_root, test_baselines

log = logging.getLogger(__name__)


def has_trainable_parameters(model: L.LightningModule) -> bool:
    return any(p.requires_grad for p in model.parameters())


def run_relative(path: str, run_dir: Path) -> str:
    """``path`` relative to the run directory when inside it (the run can move), else absolute."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(run_dir.resolve())) if resolved.is_relative_to(run_dir.resolve()) else str(resolved)


def tested_checkpoint(checkpoint: ModelCheckpoint | None) -> str | None:
    """The best checkpoint to test: None when there is none to test (no checkpoint callback, or
    validation never ran: the final weights are tested); a recorded one that is gone is an error."""
    if checkpoint is None or not checkpoint.best_model_path:
        return None
    if not Path(checkpoint.best_model_path).is_file():
        raise FileNotFoundError(f"{checkpoint.best_model_path}: the best checkpoint of this run is missing; expected "
                                f"it in the run's checkpoints/ (it is tested, never silently replaced)")
    return checkpoint.best_model_path


def tested_sector(model: TrajectoryPredictor, best: str | None) -> list[dict[str, float | str]] | None:
    """The learned sector per speed bin of the weights the run stands for (the best checkpoint's,
    else the final ones); None for a network without a learned sector."""
    if model.learned_visual_matrix() is None:
        return None
    if best:  # after the fit the model holds the final weights (test=false) or testing's
        model.load_state_dict(read_checkpoint(best)["state_dict"])
    return model.learned_sector()


def build_trainer(cfg: DictConfig, callbacks: list[Any]) -> L.Trainer:
    """The trainer of ``cfg`` with ``callbacks``, the run config and the random states in every
    checkpoint (a resume is exact), and the configured loggers, as :func:`train` fits with it."""
    recorders = [RunConfigInCheckpoint(OmegaConf.to_container(cfg, resolve=True)), RandomStateInCheckpoint()]
    return instantiate(cfg.trainer, callbacks=[*callbacks, *recorders], logger=instantiate_group(cfg.get("logger")))


def train(cfg: DictConfig, extra_callbacks: list[Any] | None = None, kind: str = TRAIN) -> dict[str, Any]:
    """Fit ``cfg.model`` on ``cfg.data``, test the best checkpoint and the baselines, and write
    ``config.yaml`` and ``metrics.json`` into the run directory. Returns the metrics summary.

    ``extra_callbacks`` (e.g. an Optuna pruning callback) join the configured callbacks. The
    summary's ``validation`` holds the val metrics of the tested weights (the best checkpoint,
    whichever invocation saved it; {} for final weights that validation never scored).
    ``kind`` is recorded (``trial`` for sweep trials, which the results registry leaves out).
    """
    route_lightning_logs_to_root()
    check_train_settings(cfg)
    run_dir = Path(cfg.paths.output_dir)
    ckpt_path = resolve_ckpt_path(cfg.get("ckpt_path"), run_dir)
    if ckpt_path:
        check_resume(cfg, ckpt_path)  # before the run's config.yaml is rewritten or any data is made
    L.seed_everything(cfg.seed, workers=True)
    code = git_state()  # the code this invocation runs, before anyone can commit during the fit
    resumed_step = int(read_checkpoint(ckpt_path).get("global_step", 0)) if ckpt_path else 0
    model: TrajectoryPredictor = instantiate(cfg.model)
    trainable = has_trainable_parameters(model)
    if trainable:
        check_training_budget(cfg)
    callbacks = instantiate_group(cfg.get("callbacks"))  # their settings checked before the run directory
    datamodule = build_datamodule(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    save_config(cfg, run_dir)

    history = ValidationHistory()
    trainer = build_trainer(cfg, [*callbacks, history, *(extra_callbacks or [])])

    start = time.perf_counter()
    if trainable:
        trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path)
    else:
        log.info("model %s has no trainable parameters: testing only", model.name)
    train_time = time.perf_counter() - start
    if trainable and trainer.global_step == 0:
        raise ValueError(f"the run trained no step (trainer.max_epochs={cfg.trainer.get('max_epochs')}, "
                         f"limit_train_batches={cfg.trainer.get('limit_train_batches')}); nothing is recorded")

    # every validation of the fit: testing the best checkpoint restores the callbacks' states as
    # they were when it was saved, which would cut the history at the best step
    validations = list(history.history)
    checkpoint = next((c for c in trainer.checkpoint_callbacks if isinstance(c, ModelCheckpoint)), None)
    best = tested_checkpoint(checkpoint) if trainable else None
    tested_step = read_checkpoint(best)["global_step"] if best else trainer.global_step
    results = {}
    if cfg.get("test", True):
        if trainable and best is None:
            log.warning("no best checkpoint (no validation or no checkpoint callback): testing the final weights")
        trainer.test(model, datamodule=datamodule, ckpt_path=best, verbose=False)
        results = {model.name: model.test_results}
        test_baselines(cfg, datamodule, results)

    budget = trainer_budget(cfg.trainer, epochs=trainer.current_epoch,
                            train_batches=trainer.num_training_batches if trainable else None,
                            test_samples=(model.test_results or {}).get("num_samples"))
    sector = tested_sector(model, best)
    summary = run_record(
        kind, cfg, experiment=cfg.get("task_name"), seed=cfg.seed, git=code, budget=budget, model=model.name,
        datamodule=datamodule, results=results,
        best_checkpoint=run_relative(best, run_dir) if best else None,
        tested={"checkpoint": run_relative(best, run_dir) if best else "final weights",
                "global_step": tested_step} if trainable and results else None,
        epochs=trainer.current_epoch,
        global_step=trainer.global_step,
        train_time_s=round(train_time, 2),  # this invocation's: its trained_steps, validation included
        trained_steps=trainer.global_step - resumed_step,
        resumed_from_step=resumed_step,
        validation=validation_at_step(validations, tested_step) if trainable else {},
        validation_history=validations if trainable else [],
        detection_area=datamodule.dataset("test").detection_area.to_dict() if hasattr(datamodule, "dataset") else None,
        **({LEARNED_SECTOR: sector} if sector is not None else {}),
    )
    if trainer.is_global_zero:
        save_metrics(summary, run_dir)
        if results:
            report(results)
        log.info("run directory: %s", run_dir)
    return summary
