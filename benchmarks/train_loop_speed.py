"""The real training loop against the bare model step, on the default data (or any config).

``gava-lab train`` wraps the network in Lightning: the loader, the loss, logging, gradient
clipping, callbacks, checkpoints and validation. This script runs that loop exactly as
``gava-lab train`` builds it (``gava_lab.train.build_trainer``: same config, callbacks, loggers
and trainer) for ``--train-batches`` batches of one NLL epoch (``loss.pretrain_epochs=0``, the phase
that dominates a run) and validates on ``--val-batches`` batches of the fixed validation subset,
timing each part with a callback. Then, on the same model and the same batches, it times the
bare step (forward + a stand-in loss + backward + Adam, what ``benchmarks/model_speed.py``
measures) and bare batch inference under ``torch.inference_mode``::

    python benchmarks/train_loop_speed.py --threads 1 [--train-batches 60] [-- hydra overrides ...]

Figures: training samples/s over the epoch (data loading, loss, logging, clipping and
callbacks included; the first ``--warmup`` batches left out), validation samples/s over the
validation loop, and the ratio of each to the bare figure. The load average is printed before
and after.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import lightning as L
import torch

from model_speed import stand_in_loss


class LoopTimer(L.Callback):
    """Wall time of the training batches after ``warmup`` and of each validation loop."""

    def __init__(self, warmup: int) -> None:
        self.warmup = warmup
        self.train_start: float | None = None
        self.train_end: float | None = None
        self.train_samples = 0
        self.val_times: list[float] = []
        self.val_samples = 0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        if batch_idx == self.warmup:
            self.train_start = time.perf_counter()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if batch_idx >= self.warmup:
            self.train_samples += batch["fut"].shape[0]
            self.train_end = time.perf_counter()

    def on_validation_epoch_start(self, trainer, pl_module) -> None:
        self._val_start = time.perf_counter()
        self._val_samples = 0

    def on_validation_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        self._val_samples += batch["fut"].shape[0]

    def on_validation_epoch_end(self, trainer, pl_module) -> None:
        if not trainer.sanity_checking:
            self.val_times.append(time.perf_counter() - self._val_start)
            self.val_samples = self._val_samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--train-batches", type=int, default=60)
    parser.add_argument("--val-batches", type=int, default=8, help="validation batches (data.eval_batch_size each)")
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the train config")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from hydra.utils import instantiate

    from gava_lab.config import compose
    from gava_lab.tasks import build_datamodule, instantiate_group
    from gava_lab.train import build_trainer

    out_dir = tempfile.mkdtemp(prefix="train-loop-speed-")
    cfg = compose("train", overrides=[
        f"paths.output_dir={out_dir}", "trainer.max_epochs=1", f"trainer.limit_train_batches={args.train_batches}",
        f"trainer.limit_val_batches={args.val_batches}", "trainer.num_sanity_val_steps=0", "model.loss.pretrain_epochs=0",
        *args.overrides,
    ])
    load_before = os.getloadavg()
    print(f"threads {args.threads}; torch {torch.__version__}; {os.cpu_count()} cores; "
          f"batch {cfg.data.batch_size}, eval batch {cfg.data.eval_batch_size}; model {cfg.model.name}")
    print(f"load average before (1/5/15 min): {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}")

    timer = LoopTimer(args.warmup)
    datamodule, model = build_datamodule(cfg), instantiate(cfg.model)
    trainer = build_trainer(cfg, [*instantiate_group(cfg.get("callbacks")), timer])
    trainer.fit(model, datamodule=datamodule)
    loop_train = timer.train_samples / (timer.train_end - timer.train_start)
    loop_val = timer.val_samples / timer.val_times[-1]

    # The bare step and bare inference, same model, same batches (drawn again from the loaders).
    net = model.net
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    train_batches = [b for _, b in zip(range(args.train_batches), datamodule.train_dataloader())][args.warmup:]
    val_batches = [b for _, b in zip(range(args.val_batches), datamodule.val_dataloader())]
    samples = sum(b["fut"].shape[0] for b in train_batches)

    def bare_steps(loss_of) -> float:
        start = time.perf_counter()
        for batch in train_batches:
            optimizer.zero_grad(set_to_none=True)
            loss_of(batch).backward()
            optimizer.step()
        return samples / (time.perf_counter() - start)

    model.train()
    bare_train = bare_steps(lambda batch: stand_in_loss(net(batch)))
    # the module's own forward (output form) and training loss, without Lightning around it
    real_loss = bare_steps(lambda batch: model.loss_fn(model(batch), batch, epoch=1)["loss"])
    net.eval()
    start = time.perf_counter()
    with torch.inference_mode():
        for batch in val_batches:
            net(batch)
    bare_val = sum(b["fut"].shape[0] for b in val_batches) / (time.perf_counter() - start)

    load_after = os.getloadavg()
    print(f"\n{'':<12} {'loop /s':>9} {'bare /s':>9} {'bare/loop time':>15}")
    print(f"{'training':<12} {loop_train:9.0f} {bare_train:9.0f} {bare_train / loop_train:15.2f}"
          f"   (bare step with the real loss: {real_loss:.0f}/s)")
    print(f"{'validation':<12} {loop_val:9.0f} {bare_val:9.0f} {bare_val / loop_val:15.2f}")
    print(f"\nload average after (1/5/15 min): {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}")


if __name__ == "__main__":
    main()
