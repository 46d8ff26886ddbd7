"""torch.profiler table of one GAVA training step (fwd + bwd + Adam) on real batches.

    python benchmarks/profile_gava.py --store data/cache/sumo-<key> [--threads 1 --steps 5 --row-limit 30]

Operators are sorted by self CPU time; ``record_function`` scopes name the modules.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch
from torch.profiler import ProfilerActivity, profile, record_function

from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.store import SampleStore
from model_speed import build, stand_in_loss


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", type=Path, required=True)
    parser.add_argument("--experiment", default="table1_gava")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--row-limit", type=int, default=30)
    parser.add_argument("--inference", action="store_true", help="profile eval-mode inference instead")
    parser.add_argument("--depth", type=int, default=1, help="name the modules down to this depth")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    store = SampleStore.load(args.store)
    area = store.meta.get("settings", {}).get("detection_area", {}).get("name", "cslstm")
    torch.manual_seed(0)
    _, net, features = build(args.experiment, area, 2)
    ds = StoreBatches(store, "train", features)
    rng = np.random.default_rng(0)
    batches = [ds[rng.choice(len(ds), args.batch_size, replace=False)] for _ in range(args.steps + 2)]
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)

    def step(batch) -> None:
        if args.inference:
            with torch.inference_mode():
                net(batch)
            return
        optimizer.zero_grad(set_to_none=True)
        with record_function("forward"):
            loss = stand_in_loss(net(batch))
        with record_function("backward"):
            loss.backward()
        with record_function("adam"):
            optimizer.step()

    net.eval() if args.inference else net.train()
    for batch in batches[:2]:
        step(batch)
    def enter(name):
        def hook(module, args) -> None:
            module._profile_scope = record_function(name)
            module._profile_scope.__enter__()
        return hook

    def leave(module, args, output) -> None:
        module._profile_scope.__exit__(None, None, None)

    scoped = [(n, m) for n, m in net.named_modules() if n and n.count(".") < args.depth]
    hooks = [h for n, m in scoped for h in (m.register_forward_pre_hook(enter(n)), m.register_forward_hook(leave))]
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for batch in batches[2:]:
            step(batch)
    for h in hooks:
        h.remove()
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.row_limit))
    names = ["forward", "backward", "adam"] + [n for n, _ in scoped]
    totals = {e.key: e.cpu_time_total / args.steps / 1e3 for e in prof.key_averages() if e.key in names}
    print("forward scopes, ms per step (CPU total, children included):")
    for name in names:
        if name in totals:
            print(f"  {name:<45} {totals[name]:7.1f}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
