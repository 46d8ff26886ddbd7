"""Speed of the Table I networks on CPU: training samples/s and single-scene inference latency.

Same method as ``benchmarks/model_speed.py`` (its timing helpers are imported): training is
forward + backward + Adam step on a synthetic batch with the stand-in loss over all outputs;
inference is one scene, eval mode, every maneuver mode decoded. Medians over repeats. Each
network is built from its Table I experiment config (``conf/experiment/table1_*.yaml``). Example::

    python benchmarks/baseline_speed.py --threads 1
    python benchmarks/baseline_speed.py table1_cslstm_m table1_stdan --lon-classes 3
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import torch
from hydra.utils import instantiate
from model_speed import median_seconds, stand_in_loss

from gava_lab.config import compose
from gava_lab.data.batch import LAT_CLASSES
from gava_lab.reporting.experiments import table_experiments

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers import synthetic_batch  # noqa: E402  (random contract batches, shared with the tests)

TABLE1_EXPERIMENTS = tuple(table_experiments(1).values())  # from conf/experiment/ (report.table: 1)


def build(experiment: str, lon_classes: int) -> tuple[str, torch.nn.Module, int]:
    cfg = compose("train", overrides=[f"experiment={experiment}", f"data.lon_classes={lon_classes}"])
    return str(cfg.model.name), instantiate(cfg.model.net), len(cfg.data.features)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", nargs="*", default=list(TABLE1_EXPERIMENTS), help="table1_* experiment names")
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--lon-classes", type=int, default=2, help="data.lon_classes (modes = 3 x this)")
    parser.add_argument("--threads", type=int, default=os.cpu_count(),
                        help="torch.set_num_threads (default: all cores)")
    parser.add_argument("--train-repeats", type=int, default=10)
    parser.add_argument("--infer-repeats", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    load = os.getloadavg()
    print(f"threads: {args.threads}; torch {torch.__version__}; batch {args.batch_size}; "
          f"modes {LAT_CLASSES * args.lon_classes}; load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"{'model':<12} {'params':>8} {'train ms/step':>14} {'samples/s':>10} {'infer ms':>9}")
    for experiment in args.experiments:
        torch.manual_seed(args.seed)
        name, net, n_features = build(experiment, args.lon_classes)
        batch = synthetic_batch(args.batch_size, n_features, n_lon=args.lon_classes, seed=args.seed)
        optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)

        def train_step() -> None:
            optimizer.zero_grad(set_to_none=True)
            stand_in_loss(net(batch)).backward()
            optimizer.step()

        net.train()
        train_s = median_seconds(train_step, args.train_repeats, args.warmup)
        scene = synthetic_batch(1, n_features, n_lon=args.lon_classes, seed=args.seed + 1)
        net.eval()

        def infer() -> None:
            with torch.inference_mode():
                net(scene)

        infer_s = median_seconds(infer, args.infer_repeats, args.warmup * 5)
        n_params = sum(p.numel() for p in net.parameters())
        print(f"{name:<12} {n_params:>8} {train_s * 1e3:>14.1f} {args.batch_size / train_s:>10.0f} "
              f"{infer_s * 1e3:>9.2f}", flush=True)
    load = os.getloadavg()
    print(f"load average after (1/5/15 min): {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
