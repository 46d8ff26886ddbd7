"""Statistics of a trajectory table that say how "human" its driving and measurement look
(issue 33; ``docs/simulation.md``, "Checked against real rows"; notebook 09).

Every statistic is computed the same way for every source, on the track table of
:mod:`gava_lab.data.tracks` (SI units, 10 Hz), resampled to ``rate_hz`` (2 Hz by default, the
rate at which the real NGSIM minute was measured: its 10 Hz rows are linear interpolations, so a
derivative at 10 Hz would measure the interpolation, not the traffic):

- ``lateral_spread_m``: per lane-keeping stint (one vehicle in one lane for at least
  ``min_stint_s``, the ``lane_change_margin_s`` around every lane change left out), the standard
  deviation of the lateral position; the median over stints;
- ``lateral_speed_*``: |dx/dt| on lane-keeping rows (finite differences at ``rate_hz``);
- ``speed_*``, ``accel_*``: the file's own speed and acceleration columns;
- ``jerk_*``: d accel / dt at ``rate_hz``;
- ``time_headway_*``: same-lane, same-frame leader gap (front to front) over the follower's
  speed, at 10 Hz, for followers faster than 1 m/s and gaps below 150 m;
- ``lane_change_duration_*``: the 10-90% lateral transition time of a lane change, between the
  median lateral positions of the 4 s before and after the lane crossing (changes with 4 s of
  track on both sides and no other change within them).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from gava_lab.data.ngsim_format import FRAME_RATE_HZ

MIN_STINT_S = 5.0
LANE_CHANGE_MARGIN_S = 2.0
LANE_CHANGE_WINDOW_S = 4.0
HEADWAY_MIN_SPEED_MPS = 1.0
HEADWAY_MAX_GAP_M = 150.0
CONGESTED_MPS = 10.0


def resample(tracks: pd.DataFrame, rate_hz: float) -> pd.DataFrame:
    """Every ``FRAME_RATE_HZ / rate_hz``-th row of each vehicle, from its first row."""
    step = int(round(FRAME_RATE_HZ / rate_hz))
    if step < 1 or not np.isclose(FRAME_RATE_HZ / step, rate_hz):
        raise ValueError(f"rate_hz: expected {FRAME_RATE_HZ} Hz divided by an integer, got {rate_hz}")
    first = tracks.groupby("vehicle_id")["frame"].transform("min")
    return tracks.loc[((tracks["frame"] - first) % step) == 0].reset_index(drop=True)


def _per_vehicle_diff(values: np.ndarray, vehicle: np.ndarray, frame: np.ndarray, dt: float) -> np.ndarray:
    """Backward difference / dt within a vehicle's consecutive samples (NaN at a vehicle's first
    sample or across a gap)."""
    out = np.full(len(values), np.nan)
    same = (vehicle[1:] == vehicle[:-1]) & np.isclose(np.diff(frame) / FRAME_RATE_HZ, dt)
    out[1:][same] = np.diff(values)[same] / dt
    return out


def _summary(values: np.ndarray, name: str) -> dict[str, float]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {f"{name}_n": 0}
    return {
        f"{name}_n": int(v.size),
        f"{name}_mean": float(np.mean(v)),
        f"{name}_std": float(np.std(v)),
        f"{name}_p05": float(np.percentile(v, 5)),
        f"{name}_p50": float(np.percentile(v, 50)),
        f"{name}_p95": float(np.percentile(v, 95)),
    }


def _near_lane_change(lane: np.ndarray, vehicle: np.ndarray, frame: np.ndarray, margin_frames: int) -> np.ndarray:
    """Rows within ``margin_frames`` of a lane change of the same vehicle."""
    change = np.r_[False, (vehicle[1:] == vehicle[:-1]) & (lane[1:] != lane[:-1])]
    near = np.zeros(len(lane), dtype=bool)
    for i in np.flatnonzero(change):
        near |= (vehicle == vehicle[i]) & (np.abs(frame - frame[i]) <= margin_frames)
    return near


def lane_change_durations(tracks: pd.DataFrame) -> np.ndarray:
    """10-90% lateral transition times (s) of the lane changes of a 10 Hz track table."""
    window = int(LANE_CHANGE_WINDOW_S * FRAME_RATE_HZ)
    durations = []
    for _, track in tracks.groupby("vehicle_id", sort=False):
        lane, x = track["lane"].to_numpy(), track["x"].to_numpy()
        frame = track["frame"].to_numpy()
        changes = np.flatnonzero(lane[1:] != lane[:-1]) + 1
        for k, i in enumerate(changes):
            if i < window or i + window > len(lane):
                continue
            if (k > 0 and i - changes[k - 1] < window) or (k + 1 < len(changes) and changes[k + 1] - i < window):
                continue
            if np.any(np.diff(frame[i - window:i + window]) != 1):
                continue
            start, end = np.median(x[i - window:i]), np.median(x[i:i + window])
            if abs(end - start) < 1.0:
                continue
            share = (x[i - window:i + window] - start) / (end - start)
            inside = np.flatnonzero((share > 0.1) & (share < 0.9))
            if inside.size:
                durations.append((inside[-1] - inside[0] + 1) / FRAME_RATE_HZ)
    return np.asarray(durations, dtype=float)


def time_headways(tracks: pd.DataFrame, humans_only: bool = False) -> np.ndarray:
    """Same-lane leader time headways (s) of every row of a 10 Hz track table (of human-driven
    followers only, behind leaders of any kind, with ``humans_only``)."""
    t = tracks.sort_values(["recording", "frame", "lane", "y"], kind="stable")
    same = ((t["recording"].to_numpy()[1:] == t["recording"].to_numpy()[:-1])
            & (t["frame"].to_numpy()[1:] == t["frame"].to_numpy()[:-1])
            & (t["lane"].to_numpy()[1:] == t["lane"].to_numpy()[:-1]))
    gap = np.diff(t["y"].to_numpy())
    speed = t["speed"].to_numpy()[:-1].astype(float)
    keep = same & (speed > HEADWAY_MIN_SPEED_MPS) & (gap < HEADWAY_MAX_GAP_M)
    if humans_only:
        keep &= t["automation"].to_numpy()[:-1] == 0
    return gap[keep] / speed[keep]


STATISTICS = ("lateral_spread", "lateral_speed", "speed", "accel", "jerk", "time_headway", "lane_change_duration")
UNITS = {"lateral_spread": "m", "lateral_speed": "m/s", "speed": "m/s", "accel": "m/s²", "jerk": "m/s³",
         "time_headway": "s", "lane_change_duration": "s"}


def statistic_samples(
    tracks: pd.DataFrame, rate_hz: float = 2.0, humans_only: bool = False, max_speed_mps: float | None = None
) -> dict[str, np.ndarray]:
    """The samples of each of :data:`STATISTICS` (module docstring) of a 10 Hz track table.

    ``humans_only`` keeps human-driven targets (``automation == 0``; headway leaders of any
    kind); ``max_speed_mps`` keeps the samples whose vehicle is slower than it (e.g.
    :data:`CONGESTED_MPS`, to compare with congested real traffic), on the whole tracks."""
    full = tracks.sort_values(["recording", "vehicle_id", "frame"], kind="stable").reset_index(drop=True)
    full = full.assign(vehicle_id=full["recording"].astype(np.int64) * 10**9 + full["vehicle_id"])
    subject = full.loc[full["automation"] == 0] if humans_only else full
    coarse = resample(subject, rate_hz)
    dt = 1.0 / rate_hz
    vehicle, frame = coarse["vehicle_id"].to_numpy(), coarse["frame"].to_numpy()
    lane, x = coarse["lane"].to_numpy(), coarse["x"].to_numpy()
    speed = coarse["speed"].to_numpy().astype(float)
    slow = speed < max_speed_mps if max_speed_mps is not None else np.ones(len(speed), dtype=bool)
    near = _near_lane_change(lane, vehicle, frame, int(LANE_CHANGE_MARGIN_S * FRAME_RATE_HZ))
    lateral_speed = np.abs(_per_vehicle_diff(x, vehicle, frame, dt))
    accel = coarse["accel"].to_numpy().astype(float)
    jerk = _per_vehicle_diff(accel, vehicle, frame, dt)

    boundary = np.r_[True, (vehicle[1:] != vehicle[:-1]) | (lane[1:] != lane[:-1]) | (near[1:] != near[:-1])]
    keeping = pd.DataFrame({"stint": np.cumsum(boundary)[~near], "x": x[~near], "slow": slow[~near]}).groupby("stint")
    stints = pd.DataFrame({"rows": keeping.size(), "spread": keeping["x"].std(ddof=0), "slow": keeping["slow"].mean()})
    stints = stints[(stints["rows"] * dt >= MIN_STINT_S) & (stints["slow"] > 0.5)]

    slow_full = full["speed"].to_numpy() < max_speed_mps if max_speed_mps is not None else None
    headway_rows = full if slow_full is None else full.assign(speed=np.where(slow_full, full["speed"], 0.0))
    changes = subject if max_speed_mps is None else subject.loc[subject["speed"] < max_speed_mps]
    samples = {
        "lateral_spread": stints["spread"].to_numpy(),
        "lateral_speed": lateral_speed[~near & slow],
        "speed": speed[slow],
        "accel": accel[slow],
        "jerk": jerk[slow],
        "time_headway": time_headways(headway_rows, humans_only),
        "lane_change_duration": lane_change_durations(changes),
    }
    return {name: values[np.isfinite(values)] for name, values in samples.items()}


def trajectory_statistics(
    tracks: pd.DataFrame, rate_hz: float = 2.0, humans_only: bool = False, max_speed_mps: float | None = None
) -> dict[str, float]:
    """Counts and a summary (n, mean, std, p05, p50, p95) of each of :data:`STATISTICS` of
    :func:`statistic_samples`; ``lateral_spread_m`` is the median stint's spread."""
    subject = tracks.loc[tracks["automation"] == 0] if humans_only else tracks
    samples = statistic_samples(tracks, rate_hz, humans_only, max_speed_mps)
    spreads = samples["lateral_spread"]
    out: dict[str, float] = {
        "rows": int(len(subject)),
        "vehicles": int(subject["vehicle_id"].nunique()),
        "congested_share": float(np.mean(subject["speed"].to_numpy() < CONGESTED_MPS)),
        "lateral_spread_m": float(np.median(spreads)) if spreads.size else float("nan"),
        "lateral_spread_stints": int(spreads.size),
    }
    for name, values in samples.items():
        out.update(_summary(values, name))
    return out
