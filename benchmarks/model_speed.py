"""Speed of the GAVA network on CPU: training samples/s and single-scene inference latency.

Training: forward + backward + Adam step on a synthetic batch (``gava_lab.data.batch``) with a
stand-in scalar loss over all outputs (the real loss lives in ``gava_lab.losses``; its cost is
negligible next to the network). Inference: one scene, eval mode, all modes decoded.
Medians over repeats. Example::

    python benchmarks/model_speed.py --threads 2 --batch-size 128
    python benchmarks/model_speed.py visual_matrix=uniform d_model=32   # net-group overrides
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
import statistics
import time

import torch
from hydra.utils import instantiate

from gava_lab.data.batch import DEFAULT_FEATURES
from gava_lab.models.gava import compose_net_config

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers import synthetic_batch  # noqa: E402  (random contract batches, shared with the tests)


def stand_in_loss(out: dict[str, torch.Tensor]) -> torch.Tensor:
    return out["traj"].square().mean() - out["lat_prob"].log().mean() - out["lon_prob"].log().mean()


def median_seconds(step, repeats: int, warmup: int) -> float:
    for _ in range(warmup):
        step()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        step()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="overrides of conf/model/net/gava.yaml, e.g. d_model=32")
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--threads", type=int, default=os.cpu_count(), help="torch.set_num_threads (default: all cores)")
    parser.add_argument("--train-repeats", type=int, default=10)
    parser.add_argument("--infer-repeats", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    load_before = os.getloadavg()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    cfg = compose_net_config(args.overrides, DEFAULT_FEATURES)
    net = instantiate(cfg)
    n_params = sum(p.numel() for p in net.parameters())
    batch = synthetic_batch(args.batch_size, len(DEFAULT_FEATURES), n_lon=net.n_lon, seed=args.seed)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)

    def train_step() -> None:
        optimizer.zero_grad(set_to_none=True)
        stand_in_loss(net(batch)).backward()
        optimizer.step()

    net.train()
    train_s = median_seconds(train_step, args.train_repeats, args.warmup)

    scene = synthetic_batch(1, len(DEFAULT_FEATURES), n_lon=net.n_lon, seed=args.seed + 1)
    net.eval()

    def infer() -> None:
        with torch.inference_mode():
            net(scene)

    infer_s = median_seconds(infer, args.infer_repeats, args.warmup * 5)
    load_after = os.getloadavg()
    print(f"overrides: {' '.join(args.overrides) or '(none)'}; params: {n_params}; threads: {args.threads}; "
          f"torch {torch.__version__}")
    print(f"train (fwd+bwd+Adam), batch {args.batch_size}: {train_s * 1e3:.1f} ms/step, "
          f"{args.batch_size / train_s:.0f} samples/s")
    print(f"inference, 1 scene, {net.priority.generator.n_modes} modes: {infer_s * 1e3:.2f} ms (median)")
    print(f"1-min load average before/after: {load_before[0]:.2f}/{load_after[0]:.2f} "
          f"on {os.cpu_count()} cores (other processes slow both figures)")


if __name__ == "__main__":
    main()
