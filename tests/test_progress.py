"""The line-based progress output prints what the epoch logged, never stale values."""

import logging
from types import SimpleNamespace

import torch

from gava_lab.progress import LineProgress


def test_validation_lines_leave_out_keys_of_earlier_epochs(caplog):
    progress = LineProgress(every_n_batches=1)
    trainer = SimpleNamespace(callback_metrics={}, sanity_checking=False, current_epoch=0)
    with caplog.at_level(logging.INFO, logger="gava_lab.progress"):
        progress.on_validation_epoch_start(trainer, None)
        trainer.callback_metrics.update({"val/mse": torch.tensor(9.0), "val/rmse_5s": torch.tensor(8.0)})
        progress.on_validation_end(trainer, None)
        trainer.current_epoch = 1  # the NLL phase logs val/nll, not val/mse
        progress.on_validation_epoch_start(trainer, None)
        trainer.callback_metrics.update({"val/nll": torch.tensor(2.0), "val/rmse_5s": torch.tensor(7.0)})
        progress.on_validation_end(trainer, None)
    first, second = [r.getMessage() for r in caplog.records]
    assert first == "epoch 0: validation val/mse 9, val/rmse_5s 8"
    assert second == "epoch 1: validation val/nll 2, val/rmse_5s 7"
