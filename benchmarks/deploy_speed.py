"""Prediction in a planner's loop on CPU: one scene, and every vehicle of a real frame, in torch
eager and under ONNX Runtime (issue 36), on the default data.

For a run (default: the committed GAVA, ``results/table1_core/gava/seed1``), exported with each
``--capacities`` (neighbour slots of the static path; 0 stands for one per cell of the detection
area) into ``--export-dir`` (exported there when missing, ``gava_lab.export.export_onnx``):

- one scene: the median latency over ``--scenes`` real test scenes (each one sample's batch of
  one), for torch on the training path (``Predictor.from_run``), torch on the static path and
  ONNX Runtime (``Predictor.from_onnx``), every mode decoded; scenes with more neighbours than a
  capacity are left out of that capacity's rows and counted;
- a frame: ``--frames`` frames of the raw rows the store was built from (every vehicle of the
  recording, not only the test split's), each with at least ``--min-vehicles`` vehicles that have
  a 3 s history; the time of ``Predictor.predict_scene`` on the rows of the last 3 s (what a
  planner holds): the live-scene builder plus the model on all of them in one batch (batches of
  ``--frame-batch`` for a static model with more than 64 slots); the median, the builder's share
  and the vehicle counts;
- ``--tiers``: one export of several capacities under ONNX Runtime, each scene (and each vehicle
  of a frame) run on the smallest tier that holds its neighbours (``gava_lab.export.TieredNetwork``);
- correctness: the largest difference of ONNX Runtime and of the static path from the training
  path over the timed scenes and frames (the tolerance of ``tests/test_export.py`` is 1e-4).

Single thread by default (``--threads``: torch and ONNX Runtime intra-op threads). The load
average is printed before and after and with every row: other processes slow every figure, so
report figures only from an idle machine. Example::

    python benchmarks/deploy_speed.py --threads 1 --capacities 0 48 --out deploy_speed.json
    python benchmarks/deploy_speed.py --capacities 32 --tiers 8 12 16 20 24 28 32   # capacity tiers
    python benchmarks/deploy_speed.py --scenes 5 --frames 2 --capacities 48   # a quick correctness run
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

from gava_lab.data.batch import neighbours_present
from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.ngsim_format import FRAME_RATE_HZ
from gava_lab.data.store import SampleStore
from gava_lab.export import MODEL_FILE, checkpoint_digest, export_onnx, read_record
from gava_lab.predict import Predictor
from gava_lab.record import git_state
from gava_lab.runs import RunDir

REPO = Path(__file__).resolve().parents[1]
DEFAULT_RUN = REPO / "results" / "table1_core" / "gava" / "seed1"


def repo_relative(path: Path) -> str:
    """``path`` relative to the repository where it lies inside it (records name no machine path)."""
    path = Path(path).resolve()
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else path.name


def load_line(label: str) -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {label} (1/5/15 min): {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def exported(run: Path, export_dir: Path, capacity: int | list[int] | None) -> Path:
    """The run's export at ``capacity`` (None: one slot per cell; a list: those tiers) under
    ``export_dir``, exported when missing or of other weights."""
    name = "cells" if capacity is None else "-".join(map(str, capacity)) if isinstance(capacity, list) else capacity
    out = export_dir / (f"tiers-{name}" if isinstance(capacity, list) else f"capacity-{name}")
    if (out / MODEL_FILE).is_file() and read_record(out / MODEL_FILE)["run"]["weights_sha256"] == checkpoint_digest(run):
        return out / MODEL_FILE
    print(f"  exporting {run} with capacity {capacity or 'one per cell'} into {out} ...", flush=True)
    return export_onnx(run, out, capacity=capacity)


def live_tracks(tracks):
    """The raw track table in the live-scene builder's columns (time in seconds)."""
    out = tracks.rename(columns={"vehicle_id": "id"}).drop(columns=["recording"])
    out["time"] = tracks["frame"].to_numpy() / FRAME_RATE_HZ
    return out


def busy_frames(tracks, t_h: int, count: int, min_vehicles: int, seed: int) -> list[tuple[int, object, int]]:
    """``count`` frames (drawn with ``seed``) with at least ``min_vehicles`` vehicles that have a
    full history, each with the rows of its last ``t_h`` frames and that vehicle count."""
    frame = tracks["frame"].to_numpy()
    first = tracks.groupby("id")["frame"].transform("min").to_numpy()  # (gaps aside: the builder decides)
    full = frame - first >= t_h
    counts = np.bincount(frame[full], minlength=int(frame.max()) + 1)
    candidates = np.flatnonzero(counts >= min_vehicles)
    if candidates.size == 0:
        raise SystemExit(f"no frame has {min_vehicles} vehicles with a full history")
    chosen = np.sort(np.random.default_rng(seed).choice(candidates, min(count, candidates.size), replace=False))
    return [(int(f), tracks[(frame >= f - t_h) & (frame <= f)], int(counts[f])) for f in chosen]


def timed(call, items: list, warmup: int) -> tuple[list[float], list]:
    for item in items[:warmup]:
        call(item)
    times, outputs = [], []
    for item in items:
        start = time.perf_counter()
        outputs.append(call(item))
        times.append(time.perf_counter() - start)
    return times, outputs


def largest_difference(reference: list, other: list) -> float:
    return max(float((a.traj.double() - b.traj.double()).abs().max()) for a, b in zip(reference, other))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=DEFAULT_RUN, help="run directory (default: the committed GAVA)")
    parser.add_argument("--store", type=Path, default=None, help="its test store (default: the run's own)")
    parser.add_argument("--capacities", type=int, nargs="+", default=[0, 48],
                        help="neighbour slots of the static path; 0: one per cell of the detection area")
    parser.add_argument("--tiers", type=int, nargs="*", default=[],
                        help="also time one export of these capacity tiers (each scene on the smallest that holds it)")
    parser.add_argument("--export-dir", type=Path, default=Path("logs") / "deploy_speed",
                        help="where the exports are (made when missing)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--scenes", type=int, default=300, help="real test scenes for the one-scene latency")
    parser.add_argument("--frames", type=int, default=20, help="real frames for the all-vehicles latency")
    parser.add_argument("--min-vehicles", type=int, default=20)
    parser.add_argument("--frame-batch", type=int, default=8,
                        help="vehicles per model call of a frame for a static model with more than 64 slots "
                             "(GAVA's pairs over 191 slots: ~40 MB a vehicle)")
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="also write the figures as JSON here")
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    store_dir = args.store or RunDir(args.run).store_dir
    if store_dir is None:
        raise SystemExit(f"{args.run}: its sample store is not here; give --store or run gava-lab preprocess")
    store = SampleStore.load(store_dir)
    load_before = os.getloadavg()
    print(f"run {args.run}; store {store_dir}; threads {args.threads}; torch {torch.__version__}; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print(load_line("before"))

    from gava_lab.data.readers.ngsim import NGSIMSource

    torch_path = Predictor.from_run(args.run)
    features = list(torch_path.spec.features)
    test = StoreBatches(store, "test", features)
    pick = np.random.default_rng(args.seed).choice(len(test), min(args.scenes, len(test)), replace=False)
    scenes = [{k: v[0] for k, v in test[[int(i)]].items()} for i in pick]
    counts = [int(neighbours_present({k: v[None] for k, v in s.items()}).sum()) for s in scenes]
    raw = store_dir.parent.parent / "sumo" / store.meta["inputs"][0]["file"]
    tracks = live_tracks(NGSIMSource([str(raw)]).read())
    frames = busy_frames(tracks, torch_path.builder.settings.t_h, args.frames, args.min_vehicles, args.seed)
    print(f"{len(scenes)} test scenes (neighbours: median {statistics.median(counts):.0f}, most {max(counts)}); "
          f"{len(frames)} frames with {min(f[2] for f in frames)}-{max(f[2] for f in frames)} vehicles")

    def scene_rows(name: str, predictor: Predictor, reference: tuple | None) -> tuple[dict, tuple]:
        """One backend's row of figures, and its outputs (scenes, frames)."""
        fits = [s for s, c in zip(scenes, counts) if predictor.capacity is None or c <= predictor.capacity]
        scene_s, scene_out = timed(predictor.predict, fits, args.warmup)
        batch = args.frame_batch if (predictor.capacity or 0) > 64 else None
        frame_s, frame_out = timed(lambda f: predictor.predict_scene(f[1], f[0] / FRAME_RATE_HZ, batch_size=batch),
                                   frames, 2)
        build_s, _ = timed(lambda f: predictor.builder.build(f[1], f[0] / FRAME_RATE_HZ), frames, 2)
        row = {"backend": name, "capacity": predictor.capacity, "scenes": len(fits), "frame_batch": batch,
               "scene_ms": 1e3 * statistics.median(scene_s), "frame_ms": 1e3 * statistics.median(frame_s),
               "build_ms": 1e3 * statistics.median(build_s),
               "vehicles": statistics.median(len(p) for p in frame_out), "load_1min": os.getloadavg()[0]}
        if reference is not None:
            kept = [r for r, c in zip(reference[0], counts) if predictor.capacity is None or c <= predictor.capacity]
            row["max_difference_m"] = max(largest_difference(kept, scene_out), largest_difference(reference[1], frame_out))
        print(f"  {name:<22} capacity {str(row['capacity']):>4}  scene {row['scene_ms']:7.2f} ms ({row['scenes']} scenes)  "
              f"frame {row['frame_ms']:7.2f} ms ({row['vehicles']:.0f} vehicles, building {row['build_ms']:.2f} ms)"
              + (f"  max |diff| {row['max_difference_m']:.1e} m" if "max_difference_m" in row else "")
              + f"  (load {row['load_1min']:.2f})", flush=True)
        return row, (scene_out, frame_out)

    row, reference = scene_rows("torch, training path", torch_path, None)
    results = [row]
    for capacity in args.capacities:
        slots = capacity or None
        results.append(scene_rows("torch, static path", Predictor.from_run(args.run, static=True, capacity=slots),
                                  reference)[0])
        onnx = Predictor.from_onnx(exported(args.run, args.export_dir, slots), threads=args.threads)
        results.append(scene_rows("ONNX Runtime", onnx, reference)[0])
    if args.tiers:
        tiered = Predictor.from_onnx(exported(args.run, args.export_dir, sorted(set(args.tiers))), threads=args.threads)
        row = scene_rows(f"ONNX Runtime, tiers {'/'.join(map(str, sorted(set(args.tiers))))}", tiered, reference)[0]
        results.append({**row, "tiers": sorted(set(args.tiers))})
    load_after = os.getloadavg()
    print(load_line("after"))
    if args.out:
        import onnxruntime

        record = {"run": repo_relative(args.run), "store": repo_relative(store_dir), "git": git_state(REPO),
                  "torch": torch.__version__, "onnxruntime": onnxruntime.__version__,
                  "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
                  "threads": args.threads, "load_before": load_before, "load_after": load_after,
                  "scene_neighbours": {"median": statistics.median(counts), "most": max(counts)},
                  "frame_vehicles": {"least": min(f[2] for f in frames), "most": max(f[2] for f in frames)},
                  "results": results}
        partial = args.out.with_name(args.out.name + ".partial")
        partial.write_text(json.dumps(record, indent=2) + "\n")
        partial.replace(args.out)


if __name__ == "__main__":
    main()
