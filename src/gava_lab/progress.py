"""Progress reporting that reads well both in a terminal and in a log file.

``progress_bar(refresh_rate)`` (the ``callbacks.progress_bar`` target) gives Lightning's tqdm bar
when standard error is a terminal, and otherwise :class:`LineProgress`: one plain log line
every ``refresh_rate`` training batches and one per finished epoch / test, never a carriage
return or a cursor code, so ``gava-lab train > train.log 2>&1`` stays readable.
``refresh_rate: 0`` turns progress reporting off.
"""

from __future__ import annotations

import logging
from typing import Any

from lightning.pytorch.callbacks import TQDMProgressBar
from lightning.pytorch.callbacks.progress import ProgressBar

from gava_lab.config import is_terminal

log = logging.getLogger(__name__)


class LineProgress(ProgressBar):
    """Line-based progress: ``epoch 2: batch 50/300, train/loss 1.234`` every ``every_n_batches``
    training batches, the validation metrics at each epoch's end, and a line per test."""

    def __init__(self, every_n_batches: int = 25):
        super().__init__()
        self.every_n_batches = max(int(every_n_batches), 0)
        self._enabled = self.every_n_batches > 0
        self._before: dict[str, dict[str, Any]] = {"val/": {}, "train/": {}}

    def disable(self) -> None:
        self._enabled = False

    def enable(self) -> None:
        self._enabled = self.every_n_batches > 0

    def _scalars(self, metrics: dict[str, Any], prefix: str) -> str:
        """``'val/loss 0.43, val/rmse_5s 1.56'``: epoch values of the scalars logged since the
        stage started (``callback_metrics`` keeps earlier epochs' keys, e.g. the pre-training
        phase's ``val/mse``, whose values are stale)."""
        values: dict[str, float] = {}
        before = self._before[prefix]
        for key, value in sorted(metrics.items()):
            if not key.startswith(prefix) or key.endswith("_step") or before.get(key) is value:
                continue
            try:
                values.setdefault(key.removesuffix("_epoch"), float(value))
            except (TypeError, ValueError):
                continue
        return ", ".join(f"{k} {v:.4g}" for k, v in values.items())

    def on_validation_epoch_start(self, trainer, pl_module) -> None:
        self._before["val/"] = dict(trainer.callback_metrics)

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._before["train/"] = dict(trainer.callback_metrics)

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx: int) -> None:
        if not self._enabled or (batch_idx + 1) % self.every_n_batches:
            return
        loss = trainer.callback_metrics.get("train/loss_step")
        tail = f", train/loss {float(loss):.4g}" if loss is not None else ""
        log.info("epoch %d: batch %d/%s%s", trainer.current_epoch, batch_idx + 1,
                 _count(self.total_train_batches), tail)

    def on_validation_end(self, trainer, pl_module) -> None:  # after the module has logged its epoch
        if self._enabled and not trainer.sanity_checking:
            log.info("epoch %d: validation %s", trainer.current_epoch,
                     self._scalars(trainer.callback_metrics, "val/") or "done")

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        if self._enabled:
            log.info("epoch %d: training %s", trainer.current_epoch,
                     self._scalars(trainer.callback_metrics, "train/") or "done")

    def on_test_epoch_end(self, trainer, pl_module) -> None:
        if self._enabled:
            log.info("tested %s on %s batch(es)", getattr(pl_module, "name", "the model"),
                     _count(sum(trainer.num_test_batches)))


def _count(value) -> str:
    try:
        return str(int(value))
    except (TypeError, ValueError, OverflowError):
        return "?"


def progress_bar(refresh_rate: int = 25) -> ProgressBar:
    """tqdm in a terminal, :class:`LineProgress` otherwise (every ``refresh_rate`` batches)."""
    if refresh_rate and is_terminal():
        return TQDMProgressBar(refresh_rate=refresh_rate)
    return LineProgress(every_n_batches=refresh_rate)


class _DropTips(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return "💡 Tip" not in str(record.msg)


def silence_lightning_tips() -> None:
    """Drop Lightning's advertising tips (litlogger, litmodels), printed once per trainer."""
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, _DropTips) for f in logger.filters):
            logger.addFilter(_DropTips())
