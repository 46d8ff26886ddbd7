"""DataModule throughput: training samples per second per worker at batch size 128.

    python benchmarks/loader_throughput.py --store data/cache/sumo-<key> [--batches 400]
    python benchmarks/loader_throughput.py --detection-area cslstm        # the default data's store
    python benchmarks/loader_throughput.py --synthetic                    # a generated NGSIM-format input

Iterates the training DataLoader in one process (num_workers=0) over random batches, for the
default features and for all seven state features. Each measurement runs in a fresh child
process, whose peak resident memory (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` after
it exits) is reported beside its samples/s, together with the load average.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import tempfile
import time
from pathlib import Path

from gava_lab.data.batch import DEFAULT_FEATURES, STATE_FEATURES
from gava_lab.data.datamodule import TrajectoryDataModule


def throughput(store_dir: Path, features, batch_size: int, batches: int, result) -> None:
    dm = TrajectoryDataModule(store_dir, batch_size=batch_size, features=features, num_workers=0)
    it = iter(dm.train_dataloader())
    for _ in range(20):  # warm-up: page in the memory map
        next(it)
    n = 0
    t0 = time.perf_counter()
    for _ in range(batches):
        n += next(it)["hist"].shape[0]
    result.put(n / (time.perf_counter() - t0))


def measure(store_dir: Path, features, batch_size: int, batches: int) -> dict:
    """samples/s and peak RSS (MB) of a fresh process that loads the store and iterates."""
    ctx = multiprocessing.get_context("spawn")
    result = ctx.Queue()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = ctx.Process(target=throughput, args=(store_dir, tuple(features), batch_size, batches, result))
    proc.start()
    rate = result.get()
    proc.join()
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # max over the children so far
    return {"samples_per_second": round(rate), "peak_rss_mb": round(max(peak, before) / 1024),
            "load_1min": round(os.getloadavg()[0], 2)}


def default_store(detection_area: str, data_dir: str) -> Path:
    from gava_lab.config import compose
    from gava_lab.data.pipeline import prepare_store

    cfg = compose("train", overrides=[f"preprocessing/detection_area={detection_area}", f"paths.data_dir={data_dir}"])
    return prepare_store(cfg, progress=False)


def synthetic_store(directory: Path, vehicles: int, frames: int) -> Path:
    from gava_lab.data.preprocess import build_store
    from gava_lab.data.readers.ngsim import ngsim_to_tracks
    from gava_lab.data.synthetic import synthetic_ngsim

    return build_store(ngsim_to_tracks(synthetic_ngsim(vehicles, track_frames=frames, seed=0), recording=1),
                       progress=False).save(directory / "store")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", type=Path, default=None)
    parser.add_argument("--detection-area", choices=("cslstm", "wide"), default="wide",
                        help="preset of the default data's store when --store is not given")
    parser.add_argument("--data-dir", default="./data")
    parser.add_argument("--synthetic", action="store_true", help="generated NGSIM-format input instead")
    parser.add_argument("--vehicles", type=int, default=6700)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--batches", type=int, default=400)
    parser.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        if args.synthetic:
            store_dir = synthetic_store(Path(tmp), args.vehicles, args.frames)
        else:
            store_dir = args.store or default_store(args.detection_area, args.data_dir)
        meta = json.loads((store_dir / "meta.json").read_text())
        load = os.getloadavg()
        result = {
            "store": str(store_dir),
            "detection_area": meta.get("settings", {}).get("detection_area", {}).get("name", "cslstm"),
            "batch_size": args.batch_size,
            "store_on_disk_mb": round(sum(f.stat().st_size for f in store_dir.iterdir()) / 1e6, 1),
            "load_before": [round(x, 2) for x in load],
            "default_features": measure(store_dir, DEFAULT_FEATURES, args.batch_size, args.batches),
            "all_7_features": measure(store_dir, STATE_FEATURES, args.batch_size, args.batches),
            "load_after": [round(x, 2) for x in os.getloadavg()],
        }
    print(json.dumps(result, indent=2))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
