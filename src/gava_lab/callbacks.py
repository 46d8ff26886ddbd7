"""Callbacks that carry what a run records out of the LightningModule: the run's resolved
config and the random states into every checkpoint, the validation metrics of every epoch, and
the resume point."""

from __future__ import annotations

import os
import random
import uuid
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import Checkpoint

from gava_lab.modules.vision import SECTOR_METRIC_PREFIX


class RunConfigInCheckpoint(L.Callback):
    """Stores ``config`` (the resolved run config, a plain dict) as ``checkpoint['run_config']``,
    so that a checkpoint file alone rebuilds its model (``gava_lab.runs.load_run``)."""

    def __init__(self, config: dict[str, Any]):
        self.config = config

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        checkpoint["run_config"] = self.config


class RandomStateInCheckpoint(L.Callback):
    """Stores the global torch, numpy and Python random states in every checkpoint and restores
    them when a fit resumes, so that a resumed fit continues the random streams (dropout, ...) of
    the checkpointed one: a resume is exact."""

    def __init__(self) -> None:
        self._to_restore: dict[str, Any] | None = None

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        checkpoint[RNG_STATE_KEY] = rng_states()

    def on_load_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        self._to_restore = checkpoint.get(RNG_STATE_KEY)

    def on_train_start(self, trainer, pl_module) -> None:
        if self._to_restore is not None:
            set_rng_states(self._to_restore)
            self._to_restore = None


RNG_STATE_KEY = "rng_states"


def rng_states() -> dict[str, Any]:
    """The global torch, numpy and Python random states, in types ``torch.load(weights_only=True)``
    accepts."""
    name, keys, pos, has_gauss, gauss = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        "numpy": [name, torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss), float(gauss)],
        "python": random.getstate(),
    }


def set_rng_states(states: dict[str, Any]) -> None:
    torch.set_rng_state(states["torch"])
    name, keys, pos, has_gauss, gauss = states["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))
    version, internal, gauss_next = states["python"]
    random.setstate((version, tuple(internal), gauss_next))


def validation_at_step(history: list[dict[str, float]], step: int) -> dict[str, float]:
    """The entry of a :class:`ValidationHistory` history that scored the weights of global step
    ``step`` ({} when none did)."""
    return next((h for h in reversed(history) if h.get("step") == step), {})


class ValidationHistory(L.Callback):
    """``history``: one entry per validation epoch (the sanity check excluded), its epoch, the
    global step of the weights it scored and every ``val/*`` scalar that validation logged, with
    the learned sector's ``sector/*`` geometry where the network has one. The history is part
    of every checkpoint, so a resumed run still knows the scores of the epochs before the kill."""

    PREFIXES = ("val/", SECTOR_METRIC_PREFIX)

    def __init__(self) -> None:
        self.history: list[dict[str, float]] = []
        self._before: dict[str, Any] = {}

    def on_validation_epoch_start(self, trainer, pl_module) -> None:
        self._before = dict(trainer.callback_metrics)

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking:
            return
        # only what this validation logged: callback_metrics keeps keys of earlier epochs (e.g.
        # the pre-training phase's val/mse), whose values belong to other weights
        values = {k: float(v) for k, v in trainer.callback_metrics.items()
                  if k.startswith(self.PREFIXES) and self._before.get(k) is not v}
        self.history.append({"epoch": trainer.current_epoch, "step": trainer.global_step, **values})

    def state_dict(self) -> dict[str, Any]:
        return {"history": list(self.history)}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.history = list(state_dict.get("history", []))


class LastCheckpoint(Checkpoint):
    """``<dirpath>/last.ckpt``, the resume point: rewritten after every ``every_n_train_steps``
    training steps and at the end of every epoch, whatever validation says. Written to a
    temporary file and renamed, so a kill during the write leaves the previous one intact.

    A step checkpoint on an epoch's last batch is left to the end-of-epoch one, which follows
    validation and so holds its scores and the best checkpoint's state."""

    def __init__(self, dirpath: str, every_n_train_steps: int | None = None, filename: str = "last.ckpt"):
        if every_n_train_steps is not None and (not isinstance(every_n_train_steps, int) or every_n_train_steps < 1):
            raise ValueError(f"callbacks.last_checkpoint.every_n_train_steps: expected an integer >= 1 or null, "
                             f"got {every_n_train_steps!r}")
        self.path = Path(dirpath) / filename
        self.every_n_train_steps = every_n_train_steps
        self._saved_at: int | None = None

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx: int) -> None:
        step = trainer.global_step
        if not self.every_n_train_steps or step == 0 or step % self.every_n_train_steps:
            return
        if batch_idx + 1 >= trainer.num_training_batches:
            return
        self.save(trainer)

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        self.save(trainer)

    def save(self, trainer: L.Trainer) -> None:
        if self._saved_at == trainer.global_step and self.path.is_file():
            return
        tmp = self.path.with_name(f".{self.path.name}.tmp-{uuid.uuid4().hex[:8]}")
        if trainer.is_global_zero:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        trainer.save_checkpoint(str(tmp))
        if trainer.is_global_zero:
            os.replace(tmp, self.path)
        self._saved_at = trainer.global_step
