"""Test data for tests and benchmarks: fast kinematic NGSIM-format traffic (not a traffic model:
the default dataset comes from SUMO, :mod:`gava_lab.data.sumo`) and writers of the NGSIM text
and highD CSV layouts.

In :func:`synthetic_ngsim`, vehicles enter a straight road at random times, keep a
lane-dependent speed with small fluctuations, brake now and then, and some change lane once,
smoothly over 4 s. :func:`write_highd_recording` writes given highD tracks as the three files
of a recording, read back by :mod:`gava_lab.data.readers.highd`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from gava_lab.data.grid import LANE_WIDTH_M
from gava_lab.data.ngsim_format import AUTOMATION_COLUMN, FEET_PER_METRE, NGSIM_COLUMNS
from gava_lab.data.readers.highd import (
    LEFTWARDS,
    RECORDING_META_COLUMNS,
    RIGHTWARDS,
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    HighDFiles,
)
from gava_lab.files import atomic_path


def synthetic_ngsim(
    n_vehicles: int = 200,
    n_lanes: int = 5,
    track_frames: int = 300,
    seed: int = 0,
    lane_change_share: float = 0.3,
    braking_share: float = 0.3,
    av_share: float = 0.3,
) -> pd.DataFrame:
    """NGSIM columns (plus ``Automation_Type``) in NGSIM units, sorted by vehicle and frame."""
    rng = np.random.default_rng(seed)
    lane_width = LANE_WIDTH_M
    v = np.arange(n_vehicles)
    start = np.sort(rng.integers(1, max(2, n_vehicles * 4), n_vehicles))
    lane0 = rng.integers(1, n_lanes + 1, n_vehicles)
    speed0 = 12 + 3 * lane0 * 0 + rng.uniform(0, 14, n_vehicles) + 2.0 * (n_lanes - lane0)
    t = np.arange(track_frames) / 10.0
    veh = np.repeat(v, track_frames)
    tt = np.tile(t, n_vehicles)
    brake_t = rng.uniform(3, t[-1], n_vehicles)
    brakes = rng.random(n_vehicles) < braking_share
    decel = np.where(brakes, rng.uniform(1.0, 3.0, n_vehicles), 0.0)
    in_brake = (tt >= brake_t[veh]) & (tt < brake_t[veh] + 3.0)
    acc = np.where(in_brake, -decel[veh], 0.0) + 0.05 * rng.standard_normal(tt.size)
    speed = np.maximum(speed0[veh] + np.cumsum(acc.reshape(n_vehicles, -1), axis=1).ravel() * 0.1, 0.5)
    y = np.cumsum(speed.reshape(n_vehicles, -1), axis=1).ravel() * 0.1 + rng.uniform(0, 30, n_vehicles)[veh]
    changes = rng.random(n_vehicles) < lane_change_share
    direction = np.where(lane0 == 1, 1, np.where(lane0 == n_lanes, -1, rng.choice([-1, 1], n_vehicles)))
    direction = np.where(changes, direction, 0)
    lc_t = rng.uniform(4, max(5, t[-1] - 5), n_vehicles)
    progress = np.clip((tt - lc_t[veh]) / 4.0, 0, 1)
    smooth = 0.5 - 0.5 * np.cos(np.pi * progress)
    x_centre = (lane0[veh] - 0.5 + direction[veh] * smooth) * lane_width
    x = x_centre + 0.1 * rng.standard_normal(tt.size)
    lane = np.clip(np.floor(x_centre / lane_width) + 1, 1, n_lanes)
    frame = start[veh] + np.tile(np.arange(track_frames), n_vehicles)
    cls = np.where(rng.random(n_vehicles) < 0.08, 3, 2)
    length = np.where(cls == 3, 12.0, 4.6) + rng.uniform(-0.3, 0.3, n_vehicles)
    automation = np.where(rng.random(n_vehicles) < av_share, rng.integers(1, 3, n_vehicles), 0)
    out = pd.DataFrame(
        {
            "Vehicle_ID": veh + 1,
            "Frame_ID": frame,
            "Total_Frames": track_frames,
            "Global_Time": 1113433135300 + frame * 100,
            "Local_X": x * FEET_PER_METRE,
            "Local_Y": y * FEET_PER_METRE,
            "Global_X": 6042000 + x * FEET_PER_METRE,
            "Global_Y": 2133000 + y * FEET_PER_METRE,
            "v_Length": length[veh] * FEET_PER_METRE,
            "v_Width": 6.0,
            "v_Class": cls[veh],
            "v_Vel": speed * FEET_PER_METRE,
            "v_Acc": acc * FEET_PER_METRE,
            "Lane_ID": lane.astype(int),
            "Preceding": 0,
            "Following": 0,
            "Space_Headway": 0.0,
            "Time_Headway": 0.0,
            AUTOMATION_COLUMN: automation[veh],
        }
    )
    return out[list(NGSIM_COLUMNS) + [AUTOMATION_COLUMN]]


def write_ngsim_txt(frame: pd.DataFrame, path) -> None:
    """Write NGSIM columns as the whitespace text layout (integers as integers)."""
    ints = {"Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "v_Class", "Lane_ID", "Preceding",
            "Following", AUTOMATION_COLUMN}
    fmt = ["%d" if c in ints else "%.3f" for c in frame.columns]
    np.savetxt(path, frame.to_numpy(dtype=np.float64), fmt=fmt, delimiter=" ")


def _highd_tracks_meta(t: pd.DataFrame, classes: dict[int, str] | pd.Series) -> pd.DataFrame:
    """tracksMeta of tracks ``t`` (sorted by id and frame): one row per vehicle, statistics
    computed from ``t``; the headway and TTC minima are -1."""
    g = t.groupby("id", sort=True)
    classes = pd.Series(classes)
    lane_changes = g["laneId"].agg(lambda s: int((s.to_numpy()[1:] != s.to_numpy()[:-1]).sum()))
    step = np.hypot(t["x"].diff(), t["y"].diff()).where(t["id"].eq(t["id"].shift()), 0.0)
    return pd.DataFrame(
        {
            "id": g.size().index.astype(np.int64),
            "width": g["width"].first().to_numpy(),
            "height": g["height"].first().to_numpy(),
            "initialFrame": g["frame"].min().to_numpy(),
            "finalFrame": g["frame"].max().to_numpy(),
            "numFrames": g.size().to_numpy(),
            "class": classes.reindex(g.size().index).to_numpy(),
            "drivingDirection": np.where(g["xVelocity"].mean().to_numpy() < 0, LEFTWARDS, RIGHTWARDS),
            "traveledDistance": step.groupby(t["id"]).sum().to_numpy(),
            "minXVelocity": g["xVelocity"].min().abs().to_numpy(),
            "maxXVelocity": g["xVelocity"].max().abs().to_numpy(),
            "meanXVelocity": g["xVelocity"].mean().abs().to_numpy(),
            "minDHW": -1.0,
            "minTHW": -1.0,
            "minTTC": -1.0,
            "numLaneChanges": lane_changes.to_numpy(),
        }
    )[list(TRACKS_META_COLUMNS)]


def _highd_recording_meta(
    file_id: int, frame_rate: int, t: pd.DataFrame, meta: pd.DataFrame,
    upper_markings: Sequence[float], lower_markings: Sequence[float],
) -> pd.DataFrame:
    """The one-row recordingMeta of tracks ``t`` and their tracksMeta ``meta``."""
    n_cars = int((meta["class"].str.lower() == "car").sum())
    return pd.DataFrame(
        [
            {
                "id": int(file_id),
                "frameRate": int(frame_rate),
                "locationId": 1,
                "speedLimit": -1.0,
                "month": "01.2000",
                "weekDay": "Mon",
                "startTime": "00:00",
                "duration": float((t["frame"].max() - t["frame"].min() + 1) / frame_rate),
                "totalDrivenDistance": float(meta["traveledDistance"].sum()),
                "totalDrivenTime": float(meta["numFrames"].sum() / frame_rate),
                "numVehicles": len(meta),
                "numCars": n_cars,
                "numTrucks": len(meta) - n_cars,
                "upperLaneMarkings": ";".join(f"{m:.2f}" for m in upper_markings),
                "lowerLaneMarkings": ";".join(f"{m:.2f}" for m in lower_markings),
            }
        ]
    )[list(RECORDING_META_COLUMNS)]


def write_highd_recording(
    directory: str | os.PathLike,
    file_id: int,
    tracks: pd.DataFrame,
    classes: dict[int, str] | pd.Series,
    upper_markings: Sequence[float],
    lower_markings: Sequence[float],
    frame_rate: int = 25,
) -> HighDFiles:
    """Write one recording in the exact highD layout (all columns of the three files).

    ``tracks`` holds the columns ``frame, id, x, y, width, height, xVelocity, yVelocity,
    xAcceleration, yAcceleration, laneId`` in highD's conventions; the neighbour ids, headways and
    sight distances that the reader ignores are written as 0, the per-vehicle statistics of
    tracksMeta are computed from ``tracks``. ``classes`` maps vehicle id to ``Car``/``Truck``.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    prefix = f"{int(file_id):02d}"
    t = tracks.sort_values(["id", "frame"], kind="stable").reset_index(drop=True)
    full = pd.DataFrame({c: (t[c] if c in t else 0.0) for c in TRACKS_COLUMNS})
    for c in ("frame", "id", "laneId", "precedingId", "followingId", "leftPrecedingId", "leftAlongsideId",
              "leftFollowingId", "rightPrecedingId", "rightAlongsideId", "rightFollowingId"):
        full[c] = full[c].astype(np.int64)
    meta = _highd_tracks_meta(t, classes)
    recording = _highd_recording_meta(file_id, frame_rate, t, meta, upper_markings, lower_markings)
    files = HighDFiles(
        int(file_id),
        directory / f"{prefix}_recordingMeta.csv",
        directory / f"{prefix}_tracksMeta.csv",
        directory / f"{prefix}_tracks.csv",
    )
    for table, path in ((recording, files.recording_meta), (meta, files.tracks_meta), (full, files.tracks)):
        with atomic_path(path) as tmp:
            table.to_csv(tmp, index=False)
    return files
