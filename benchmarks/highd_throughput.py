"""highD reader throughput: raw 25 Hz rows per second, read + checks + 10 Hz conversion (+ build_store).

    python benchmarks/highd_throughput.py [--vehicles 2000 --frames 500]

Generates one highD-size recording in highD's exact three-file layout (kinematic traffic on three
lanes per carriageway, a tenth of the vehicles changing lane once; never real highD rows) in a
temporary directory, then times each stage once (after a warm-up on a small recording).
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from gava_lab.data.preprocess import build_store
from gava_lab.data.readers.highd import HighDSource
from gava_lab.data.synthetic import write_highd_recording

UPPER = (2.0, 5.75, 9.5, 13.25)
LOWER = (16.0, 19.75, 23.5, 27.25)
LANE_WIDTH = 3.75
ROAD_END = 420.0


def synthetic_highd_tracks(n_vehicles: int, frames: int, seed: int = 0) -> tuple[pd.DataFrame, dict]:
    """highD ``tracks`` columns for ``n_vehicles`` tracks of ``frames`` frames each (25 Hz)."""
    rng = np.random.default_rng(seed)
    vid = np.arange(1, n_vehicles + 1)
    direction = rng.integers(1, 3, n_vehicles)
    start = np.sort(rng.integers(1, max(2, n_vehicles * 12), n_vehicles))
    lane0 = rng.integers(1, 4, n_vehicles)
    speed = rng.uniform(18, 36, n_vehicles)
    changes = rng.random(n_vehicles) < 0.1
    step = np.where(lane0 == 1, 1, np.where(lane0 == 3, -1, rng.choice([-1, 1], n_vehicles)))
    lane1 = lane0 + np.where(changes, step, 0)
    t_change = rng.uniform(4, frames / 25 - 4, n_vehicles)
    truck = rng.random(n_vehicles) < 0.2
    length = np.where(truck, 15.0, 4.5)

    veh = np.repeat(np.arange(n_vehicles), frames)
    t = np.tile(np.arange(frames) / 25.0, n_vehicles)
    s = 5.0 + speed[veh] * t
    p = np.clip((t - t_change[veh] + 1.0) / 2.0, 0, 1)
    lateral = (lane0[veh] - 0.5 + (lane1 - lane0)[veh] * (0.5 - 0.5 * np.cos(np.pi * p))) * LANE_WIDTH
    rightwards = direction[veh] == 2
    centre = np.where(rightwards, LOWER[0] + lateral, UPPER[-1] - lateral)
    markings = np.array(UPPER + LOWER)
    tracks = pd.DataFrame(
        {
            "frame": start[veh] + np.tile(np.arange(frames), n_vehicles),
            "id": vid[veh],
            "x": np.where(rightwards, s - length[veh], ROAD_END - s),
            "y": centre - 1.0,
            "width": length[veh],
            "height": 2.0,
            "xVelocity": np.where(rightwards, speed[veh], -speed[veh]),
            "yVelocity": 0.0,
            "xAcceleration": 0.05 * rng.standard_normal(veh.size),
            "yAcceleration": 0.0,
            "laneId": 1 + np.searchsorted(markings, centre),
        }
    )
    classes = dict(zip(vid.tolist(), np.where(truck, "Truck", "Car").tolist()))
    return tracks, classes


def write_recording(folder: Path, file_id: int, n_vehicles: int, frames: int, seed: int):
    tracks, classes = synthetic_highd_tracks(n_vehicles, frames, seed)
    files = write_highd_recording(folder, file_id, tracks, classes, UPPER, LOWER)
    return files, len(tracks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", type=int, default=2000)
    parser.add_argument("--frames", type=int, default=500, help="25 Hz frames per track (500 = 20 s)")
    parser.add_argument("--no-build", action="store_true", help="time the reader only")
    parser.add_argument("--out", type=Path, default=None, help="write the result as JSON here")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        warm, _ = write_recording(tmp / "warm", 1, 40, 300, seed=1)
        build_store(HighDSource([str(warm.tracks)]).read(), progress=False)

        t0 = time.perf_counter()
        files, rows = write_recording(tmp / "data", 1, args.vehicles, args.frames, seed=0)
        generate_s = time.perf_counter() - t0
        file_mb = files.tracks.stat().st_size / 1e6

        t0 = time.perf_counter()
        tracks = HighDSource([str(files.tracks)]).read()
        read_s = time.perf_counter() - t0
        build_s, samples = None, None
        if not args.no_build:
            t0 = time.perf_counter()
            store = build_store(tracks, progress=False)
            build_s = time.perf_counter() - t0
            samples = store.num_samples

    result = {
        "raw_rows_25hz": rows,
        "tracks_csv_mb": round(file_mb, 1),
        "rows_10hz": len(tracks),
        "samples": samples,
        "seconds": {"read_check_resample": round(read_s, 2),
                    "build_store": None if build_s is None else round(build_s, 2)},
        "read_raw_rows_per_second": round(rows / read_s),
        "read_and_build_raw_rows_per_second": None if build_s is None else round(rows / (read_s + build_s)),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "generate_input_seconds": round(generate_s, 1),
    }
    print(json.dumps(result, indent=2))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
