"""SUMO FCD (Parquet) -> the raw NGSIM trajectory table (:mod:`gava_lab.data.ngsim_format`).

Vectorised with numpy/pandas. The mapping:

- ``Local_Y`` = (x - x_study_start) ft, ``Local_X`` = -y ft: FCD x/y are the centre of the
  front bumper and the network's y = 0 is the left (median) border, lanes stacked towards -y.
- ``Lane_ID`` = 1 + floor(Local_X / lane width), clipped to the study lanes: from the
  position, as NGSIM's video-derived lanes, so SUMO's lane index 0 (rightmost) becomes
  ``Lane_ID`` = number of lanes and the on-ramp's auxiliary lane is the highest ``Lane_ID``.
- ``Preceding``/``Following``/``Space_Headway``/``Time_Headway`` from the vehicles of the
  same frame and ``Lane_ID`` inside the study area, ordered by ``Local_Y``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv

from gava_lab.data.ngsim_format import (
    AUTOMATION_COLUMN,
    FEET_PER_METRE,
    FRAME_RATE_HZ,
    INTEGER_COLUMNS,
    NGSIM_COLUMNS,
)
from gava_lab.data.sumo.measurement import measure
from gava_lab.data.sumo.network import TypeInfo
from gava_lab.data.sumo.scenario import Scenario
from gava_lab.files import atomic_path

OUTPUT_COLUMNS = NGSIM_COLUMNS + (AUTOMATION_COLUMN,)
NO_SPEED_TIME_HEADWAY = 9999.99  # what NGSIM writes when the follower stands still
STANDSTILL_FT_S = 0.01
FLOAT_DECIMALS = 3
FCD_COLUMNS = {
    "timestep_time": "time",
    "vehicle_id": "sumo_id",
    "vehicle_x": "x",
    "vehicle_y": "y",
    "vehicle_speed": "speed",
    "vehicle_acceleration": "accel",
    "vehicle_type": "type",
}


class EmptyStudyAreaError(RuntimeError):
    """No vehicle entered the study area while it was recorded."""


def read_fcd(path: Path) -> pd.DataFrame:
    """Read SUMO's FCD Parquet output into columns ``time, sumo_id, x, y, speed, accel, type``."""
    frame = pd.read_parquet(path)
    missing = sorted(set(FCD_COLUMNS) - set(frame.columns))
    if missing and len(frame):
        raise ValueError(f"{path}: FCD output lacks columns {missing}; has {sorted(frame.columns)}")
    if missing:
        return pd.DataFrame({v: pd.Series(dtype=float) for v in FCD_COLUMNS.values()})
    return frame[list(FCD_COLUMNS)].rename(columns=FCD_COLUMNS)


def fcd_to_ngsim(fcd: pd.DataFrame, sc: Scenario, types: dict[str, TypeInfo]) -> tuple[pd.DataFrame, int]:
    """Convert FCD rows to NGSIM rows; return the table (sorted by vehicle, frame) and the
    number of rows dropped because a vehicle re-entered the study area after a gap."""
    width = sc.road.lane_width_m
    keep = (
        (fcd["x"].to_numpy() >= sc.x_study_start)
        & (fcd["x"].to_numpy() <= sc.x_study_end)
        & (fcd["time"].to_numpy() >= sc.record_start_s - 1e-6)
    )
    fcd = fcd.loc[keep]
    if fcd.empty:
        raise EmptyStudyAreaError(
            f"simulation '{sc.name}': no vehicle was inside the study area between record_start_s="
            f"{sc.record_start_s} and duration_s={sc.duration_s}; raise the demand or the duration"
        )
    fcd = fcd.sort_values("time", kind="stable")  # FCD is time-ordered; keep SUMO's order within a step
    unknown = sorted(set(fcd["type"].unique()) - set(types))
    if unknown:
        raise ValueError(f"FCD has vehicle types {unknown} that the generated route file does not define")

    codes, _ = pd.factorize(fcd["sumo_id"], sort=False)  # ids by first appearance in the study area
    vehicle = codes.astype(np.int64) + 1
    frame_origin = int(round(sc.record_start_s * FRAME_RATE_HZ))
    time_s = fcd["time"].to_numpy(np.float64)
    frame = np.rint(time_s * FRAME_RATE_HZ).astype(np.int64) - frame_origin + 1
    x = fcd["x"].to_numpy(np.float64)
    y = fcd["y"].to_numpy(np.float64)
    lateral_m = -y
    lane = np.clip(np.floor(lateral_m / width).astype(np.int64), 0, sc.road.study_lanes - 1) + 1

    type_ids = list(types)
    type_code = pd.Categorical(fcd["type"], categories=type_ids).codes
    info = np.array([(t.ngsim_class, t.automation, t.length_m, t.width_m) for t in types.values()])

    out = pd.DataFrame(
        {
            "Vehicle_ID": vehicle,
            "Frame_ID": frame,
            "Global_Time": sc.global_time_origin_ms + np.rint(time_s * 1000.0).astype(np.int64),
            "Local_X": lateral_m * FEET_PER_METRE,
            "Local_Y": (x - sc.x_study_start) * FEET_PER_METRE,
            "Global_X": x * FEET_PER_METRE,
            "Global_Y": y * FEET_PER_METRE,
            "v_Length": info[type_code, 2] * FEET_PER_METRE,
            "v_Width": info[type_code, 3] * FEET_PER_METRE,
            "v_Class": info[type_code, 0].astype(np.int64),
            "v_Vel": fcd["speed"].to_numpy(np.float64) * FEET_PER_METRE,
            "v_Acc": fcd["accel"].to_numpy(np.float64) * FEET_PER_METRE,
            "Lane_ID": lane,
            AUTOMATION_COLUMN: info[type_code, 1].astype(np.int64),
        }
    )

    # A track must be one consecutive run of frames: keep each vehicle's first run only.
    out = out.sort_values(["Vehicle_ID", "Frame_ID"], kind="stable", ignore_index=True)
    vid = out["Vehicle_ID"].to_numpy()
    frm = out["Frame_ID"].to_numpy()
    new_vehicle = np.r_[True, vid[1:] != vid[:-1]]
    breaks = ~new_vehicle & np.r_[False, np.diff(frm) != 1]
    run = np.cumsum(breaks) - np.maximum.accumulate(np.where(new_vehicle, np.cumsum(breaks), 0))
    dropped = int(np.count_nonzero(run > 0))
    if dropped:
        out = out.loc[run == 0].reset_index(drop=True)

    if sc.measurement.enabled:
        out = _measured(out, sc)
    out["Total_Frames"] = out.groupby("Vehicle_ID", sort=False)["Frame_ID"].transform("size").astype(np.int64)
    out = _add_neighbours(out)
    out = out[list(OUTPUT_COLUMNS)]
    for column in OUTPUT_COLUMNS:
        if column in INTEGER_COLUMNS or column == AUTOMATION_COLUMN:
            out[column] = out[column].astype(np.int64)
        else:  # the file's precision, so that the table is exactly what write_ngsim writes
            out[column] = np.round(out[column].to_numpy(np.float64), FLOAT_DECIMALS) + 0.0  # no -0.0
    return out, dropped


def _measured(out: pd.DataFrame, sc: Scenario) -> pd.DataFrame:
    """The table as a video-tracking data set records it (:mod:`gava_lab.data.sumo.measurement`):
    noisy, smoothed positions, speeds and accelerations derived from them, lanes from the
    measured lateral position."""
    vehicle = out["Vehicle_ID"].to_numpy()
    lon, lat, speed, accel = measure(
        vehicle, out["Local_Y"].to_numpy() / FEET_PER_METRE, out["Local_X"].to_numpy() / FEET_PER_METRE, sc.measurement
    )
    lane = np.clip(np.floor(lat / sc.road.lane_width_m).astype(np.int64), 0, sc.road.study_lanes - 1) + 1
    return out.assign(
        Local_X=lat * FEET_PER_METRE, Local_Y=lon * FEET_PER_METRE,
        Global_X=(lon + sc.x_study_start) * FEET_PER_METRE, Global_Y=-lat * FEET_PER_METRE,
        v_Vel=speed * FEET_PER_METRE, v_Acc=accel * FEET_PER_METRE, Lane_ID=lane,
    )


def _add_neighbours(out: pd.DataFrame) -> pd.DataFrame:
    """Preceding/Following vehicle, front-to-front Space_Headway (ft) and Time_Headway (s)."""
    order = np.lexsort((out["Local_Y"].to_numpy(), out["Lane_ID"].to_numpy(), out["Frame_ID"].to_numpy()))
    frame = out["Frame_ID"].to_numpy()[order]
    lane = out["Lane_ID"].to_numpy()[order]
    pos = out["Local_Y"].to_numpy()[order]
    vid = out["Vehicle_ID"].to_numpy()[order]
    speed = out["v_Vel"].to_numpy()[order]

    has_leader = np.r_[(frame[1:] == frame[:-1]) & (lane[1:] == lane[:-1]), False]
    has_follower = np.r_[False, has_leader[:-1]]
    preceding = np.where(has_leader, np.r_[vid[1:], 0], 0)
    following = np.where(has_follower, np.r_[0, vid[:-1]], 0)
    spacing = np.where(has_leader, np.r_[pos[1:], 0.0] - pos, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        headway = np.where(speed > STANDSTILL_FT_S, spacing / speed, NO_SPEED_TIME_HEADWAY)
    headway = np.where(has_leader, np.minimum(headway, NO_SPEED_TIME_HEADWAY), 0.0)

    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    out["Preceding"] = preceding[inverse]
    out["Following"] = following[inverse]
    out["Space_Headway"] = spacing[inverse]
    out["Time_Headway"] = headway[inverse]
    return out


def write_ngsim(table: pd.DataFrame, path: Path) -> Path:
    """Write the table of :func:`fcd_to_ngsim` as raw NGSIM text, atomically: single-space
    separated, no header, integers as integers, floats (already rounded to 3 decimals) in their
    shortest form (``42.028``, ``0``), by Arrow's C++ CSV writer (6x faster than
    ``DataFrame.to_csv`` with a float format)."""
    if list(table.columns) != list(OUTPUT_COLUMNS):
        raise ValueError(f"expected columns {list(OUTPUT_COLUMNS)}, got {list(table.columns)}")
    with atomic_path(path) as tmp:
        pa_csv.write_csv(
            pa.Table.from_pandas(table, preserve_index=False),
            tmp,
            pa_csv.WriteOptions(include_header=False, delimiter=" ", quoting_style="none"),
        )
    return path
