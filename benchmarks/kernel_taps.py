"""How often the interaction module's 3 x 3 kernel reads a vehicle off its centre, on real scenes.

For each present vehicle of a scene (a row i of D), the kernel's off-centre taps read the rows
of the vehicle behind and the vehicle ahead of it (``InteractionAwareModule.kernel_neighbours``).
With ``adjacency: cell`` those are the 4.57 m cells directly behind and ahead, nearly always
empty; with ``adjacency: lane_rank`` they are the follower and the leader in the lane. This
prints, for both, the share of rows with at least one off-centre tap on a vehicle and the mean
number of such taps per row, over samples of a split of the default data's store::

    python benchmarks/kernel_taps.py [--detection-area wide] [--split test] [--samples 20000]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.grid import DETECTION_AREAS
from gava_lab.data.store import SampleStore
from gava_lab.modules.interaction import KERNEL_ADJACENCY
from gava_lab.modules.nodes import SceneNodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--detection-area", default="wide", choices=sorted(DETECTION_AREAS))
    parser.add_argument("--split", default="test")
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data-dir", default="./data")
    args = parser.parse_args()
    from model_speed import default_store

    store_dir = default_store(args.detection_area, args.data_dir)
    dataset = StoreBatches(SampleStore.load(store_dir), args.split)
    area = dataset.detection_area
    chosen = np.sort(np.random.default_rng(args.seed).choice(len(dataset), min(args.samples, len(dataset)), replace=False))
    rows = 0
    touched = {name: 0 for name in KERNEL_ADJACENCY}
    taps = {name: 0 for name in KERNEL_ADJACENCY}
    for start in range(0, len(chosen), 512):
        batch = dataset[chosen[start:start + 512].tolist()]
        nodes = SceneNodes.from_batch(batch, area)
        p = nodes.slots.shape[1]
        rows += int(nodes.node_mask.sum())
        for name, neighbours in KERNEL_ADJACENCY.items():
            off_centre = neighbours(nodes.slots, nodes.node_mask, area)[..., [0, 2]] < p  # (B, P, 2)
            touched[name] += int((off_centre.any(-1) & nodes.node_mask).sum())
            taps[name] += int(off_centre.sum())
    print(f"store {store_dir.name}, {args.split} split, {len(chosen)} samples, {rows} rows of D "
          f"(present vehicles, targets included); detection area {area.name}")
    print("| adjacency | rows with an off-centre tap on a vehicle | off-centre taps per row |")
    print("| --- | --- | --- |")
    for name in KERNEL_ADJACENCY:
        print(f"| {name} | {100 * touched[name] / rows:.2f}% | {taps[name] / rows:.2f} |")


if __name__ == "__main__":
    torch.set_grad_enabled(False)
    main()
