"""A callback for tests that kill training from outside: it blocks before a given step so that
the killer knows that every checkpoint up to that step is on disk."""

import sys
import time

import lightning as L


class PauseBeforeStep(L.Callback):
    def __init__(self, step: int) -> None:
        self.step = step

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        if trainer.global_step == self.step:
            print(f"PAUSED at step {self.step}, batch {batch_idx} of epoch {trainer.current_epoch}", flush=True)
            sys.stdout.flush()
            time.sleep(600)
