"""Speed of GAVA and the Table I baselines on CPU, on real batches of a sample store.

For each network (built from its Table I experiment, ``conf/experiment/table1_*.yaml``, on the
store's detection area), in one run and on the same batches:

- training: forward + backward + Adam step, batch 128, with a stand-in scalar loss over all
  outputs (the real losses in ``gava_lab.losses`` cost little next to the networks);
  samples/s = samples / time over ``--train-steps`` steps cycling ``--batches`` train batches;
- batch inference: eval mode under ``torch.inference_mode``, the same batches;
- single-scene latency: median over ``--scenes`` scenes drawn from the test split, each one
  sample's batch dict (what :class:`gava_lab.predict.Predictor` takes), every mode decoded;
- operators per scene: how many ATen operators one single-scene call dispatches (median over
  the scenes, counted with a ``TorchDispatchMode``), which sets a floor on its latency;
- the ratio of each figure to our own CS-LSTM in the same run (machine-independent).

The store: ``--store DIR``, else the default data's store for ``--detection-area`` (built
through the pipeline when it is not cached under ``--data-dir``). The load average is printed
before and after: other processes on the machine slow every figure. Example::

    python benchmarks/model_speed.py --store data/cache/sumo-<key> --threads 2
    python benchmarks/model_speed.py --detection-area cslstm --models table1_gava table1_cslstm
    python benchmarks/model_speed.py --models table1_gava table1_gava@model.net.interaction.time_stride=2
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate
from torch.utils._python_dispatch import TorchDispatchMode

from gava_lab.config import compose
from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.store import SampleStore
from gava_lab.reporting.experiments import table_experiments

TABLE1_EXPERIMENTS = tuple(table_experiments(1).values())  # from conf/experiment/ (report.tables)
REFERENCE_MODEL = "CS-LSTM"


def stand_in_loss(out: dict[str, torch.Tensor]) -> torch.Tensor:
    return out["traj"].square().mean() - out["lat_prob"].log().mean() - out["lon_prob"].log().mean()


def default_store(detection_area: str, data_dir: str) -> Path:
    from gava_lab.data.pipeline import prepare_store

    cfg = compose("train", overrides=[f"preprocessing/detection_area={detection_area}", f"paths.data_dir={data_dir}"])
    return prepare_store(cfg, progress=False)


def build(spec: str, area_name: str, lon_classes: int) -> tuple[str, torch.nn.Module, list[str]]:
    """Network of ``spec``: an experiment name, optionally followed by Hydra overrides joined with
    ``@`` (``table1_gava@model.net.interaction.time_stride=2``); the overrides name the model."""
    experiment, *overrides = spec.split("@")
    cfg = compose("train", overrides=[f"experiment={experiment}", f"preprocessing/detection_area={area_name}",
                                      f"data.lon_classes={lon_classes}", *overrides])
    name = " ".join([str(cfg.model.name), *(o.rsplit(".", 1)[-1] for o in overrides)])
    return name, instantiate(cfg.model.net), list(cfg.data.features)


class OperatorCount(TorchDispatchMode):
    """Counts the ATen operators dispatched inside the ``with`` block (in ``.count``)."""

    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        self.count += 1
        return func(*args, **(kwargs or {}))


def operators_per_call(call, inputs: list) -> int:
    """Median number of ATen operators ``call(x)`` dispatches over ``inputs``."""
    counts = []
    for x in inputs:
        with OperatorCount() as counter:
            call(x)
        counts.append(counter.count)
    return int(statistics.median(counts))


def timed(step, repeats: int, warmup: int) -> list[float]:
    for i in range(warmup):
        step(i)
    times = []
    for i in range(repeats):
        start = time.perf_counter()
        step(i)
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", type=Path, default=None, help="sample store directory (default: the default data's)")
    parser.add_argument("--detection-area", choices=("cslstm", "wide"), default=None,
                        help="preset of the default store to build/find; with --store it must match the store")
    parser.add_argument("--data-dir", default="./data", help="paths.data_dir for the default store")
    parser.add_argument("--models", nargs="*", default=list(TABLE1_EXPERIMENTS),
                        help="table1_* experiment names, each optionally with @-joined overrides "
                             "(table1_gava@model.net.interaction.time_stride=2)")
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--lon-classes", type=int, default=2)
    parser.add_argument("--threads", type=int, default=os.cpu_count(), help="torch.set_num_threads")
    parser.add_argument("--batches", type=int, default=10, help="distinct real train batches")
    parser.add_argument("--train-steps", type=int, default=20)
    parser.add_argument("--infer-batches", type=int, default=20)
    parser.add_argument("--scenes", type=int, default=300, help="real test scenes for the latency (>= 200)")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="also write the figures as JSON here")
    args = parser.parse_args()

    store_dir = args.store or default_store(args.detection_area or "wide", args.data_dir)
    store = SampleStore.load(store_dir)
    area = store.meta.get("settings", {}).get("detection_area", {}).get("name", "cslstm")
    if args.detection_area and args.detection_area != area:
        raise SystemExit(f"--detection-area {args.detection_area}: the store {store_dir} holds the {area!r} area")
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    load_before = os.getloadavg()
    print(f"store {store_dir} (detection area {area}); threads {args.threads}; torch {torch.__version__}; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; batch {args.batch_size}")
    print(f"load average before (1/5/15 min): {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}")

    results = []
    datasets: dict[tuple[str, ...], tuple[list, list]] = {}
    for experiment in args.models:
        torch.manual_seed(args.seed)
        name, net, features = build(experiment, area, args.lon_classes)
        if tuple(features) not in datasets:  # the same samples for every model with these features
            train = StoreBatches(store, "train", features, args.lon_classes)
            test = StoreBatches(store, "test", features, args.lon_classes)
            pick = np.random.default_rng(args.seed)
            batches = [train[pick.choice(len(train), args.batch_size, replace=False)] for _ in range(args.batches)]
            scenes = [test[[int(i)]] for i in pick.choice(len(test), args.scenes, replace=False)]
            datasets[tuple(features)] = (batches, scenes)
        batches, scenes = datasets[tuple(features)]
        optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)

        def train_step(i: int) -> None:
            optimizer.zero_grad(set_to_none=True)
            stand_in_loss(net(batches[i % len(batches)])).backward()
            optimizer.step()

        def infer_batch(i: int) -> None:
            with torch.inference_mode():
                net(batches[i % len(batches)])

        def infer_scene(i: int) -> None:
            with torch.inference_mode():
                net(scenes[i % len(scenes)])

        net.train()
        train_s = timed(train_step, args.train_steps, args.warmup)
        net.eval()
        infer_s = timed(infer_batch, args.infer_batches, args.warmup)
        scene_s = timed(infer_scene, len(scenes), 20)
        with torch.inference_mode():
            scene_ops = operators_per_call(net, scenes[:20])
        results.append({
            "model": name, "experiment": experiment, "params": sum(p.numel() for p in net.parameters()),
            "train_samples_per_s": args.batch_size * len(train_s) / sum(train_s),
            "infer_samples_per_s": args.batch_size * len(infer_s) / sum(infer_s),
            "scene_latency_ms": 1e3 * statistics.median(scene_s),
            "scene_operators": scene_ops,
            "load_1min": os.getloadavg()[0],
        })
        r = results[-1]
        print(f"  {name:<20} train {r['train_samples_per_s']:7.0f}/s  infer {r['infer_samples_per_s']:7.0f}/s  "
              f"scene {r['scene_latency_ms']:6.2f} ms, {scene_ops} operators  (load {r['load_1min']:.2f})", flush=True)

    reference = next((r for r in results if r["model"] == REFERENCE_MODEL), None)
    neighbours = float(np.mean([b["nbrs_cell_mask"].sum(1).float().mean().item() for b in batches]))
    print(f"\n{'model':<20} {'params':>8} {'train/s':>8} {'x CS-LSTM':>9} {'infer/s':>8} {'x CS-LSTM':>9} "
          f"{'scene ms':>8} {'x CS-LSTM':>9} {'ops':>5}")
    for r in results:
        ratios = [r[k] / reference[k] if reference else float("nan")
                  for k in ("train_samples_per_s", "infer_samples_per_s", "scene_latency_ms")]
        r["ratio_to_cslstm"] = dict(zip(("train", "infer", "scene_latency"), ratios))
        print(f"{r['model']:<20} {r['params']:>8} {r['train_samples_per_s']:>8.0f} {ratios[0]:>9.2f} "
              f"{r['infer_samples_per_s']:>8.0f} {ratios[1]:>9.2f} {r['scene_latency_ms']:>8.2f} {ratios[2]:>9.2f} {r['scene_operators']:>5}")
    load_after = os.getloadavg()
    print(f"full-history neighbours per sample in the train batches: {neighbours:.1f}; scenes: {len(scenes)}")
    print(f"load average after (1/5/15 min): {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f} "
          f"on {os.cpu_count()} cores")
    if args.out:
        args.out.write_text(json.dumps({"store": str(store_dir), "detection_area": area, "threads": args.threads,
                                        "load_before": load_before, "load_after": load_after,
                                        "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
