"""Callbacks that carry what a run records out of the LightningModule: the run's resolved
config into every checkpoint, and the validation metrics of every epoch."""

from __future__ import annotations

from typing import Any

import lightning as L


class RunConfigInCheckpoint(L.Callback):
    """Stores ``config`` (the resolved run config, a plain dict) as ``checkpoint['run_config']``,
    so that a checkpoint file alone rebuilds its model (``gava_lab.runs.load_run``)."""

    def __init__(self, config: dict[str, Any]):
        self.config = config

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        checkpoint["run_config"] = self.config


class ValidationHistory(L.Callback):
    """``history``: one entry per validation epoch (the sanity check excluded), the epoch and
    every logged ``val/*`` scalar."""

    def __init__(self) -> None:
        self.history: list[dict[str, float]] = []

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking:
            return
        values = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("val/")}
        self.history.append({"epoch": trainer.current_epoch, **values})

    def best(self, monitor: str | None, mode: str = "min") -> dict[str, float]:
        """The entry with the best ``monitor`` value (the last entry without a monitor)."""
        history = [h for h in self.history if monitor is None or monitor in h]
        if not history:
            return {}
        if monitor is None:
            return history[-1]
        return (min if mode == "min" else max)(history, key=lambda h: h[monitor])
