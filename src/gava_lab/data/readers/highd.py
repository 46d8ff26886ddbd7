"""Reader for the highD drone dataset (Krajewski et al., ITSC 2018): three CSV files per recording.

A recording ``XX`` is ``XX_recordingMeta.csv`` (one row), ``XX_tracksMeta.csv`` (one row per
vehicle) and ``XX_tracks.csv`` (one row per vehicle and frame), with these columns (the highD
format; :func:`gava_lab.data.synthetic.write_highd_recording` writes the same layout for
fixtures and benchmarks):

- recordingMeta: :data:`RECORDING_META_COLUMNS`; ``upperLaneMarkings`` / ``lowerLaneMarkings`` are
  ``;``-separated image y coordinates (metres, increasing downwards) of the lane markings of the
  upper and lower carriageway, road edges included;
- tracksMeta: :data:`TRACKS_META_COLUMNS`; ``class`` is ``Car`` or ``Truck``, ``drivingDirection``
  1 for the upper carriageway (driving leftwards, towards -x) and 2 for the lower (rightwards);
- tracks: :data:`TRACKS_COLUMNS`; ``x, y`` is the upper left corner of the bounding box in image
  coordinates (metres; x to the right, y downwards), ``width`` its extent along x (the vehicle's
  length), ``height`` its extent along y (the vehicle's width); velocities and accelerations are
  signed along the image axes; ``laneId`` counts lanes from the top of the image (the lanes of the
  upper carriageway are 2 .. n_upper, the median is n_upper + 1, the lower lanes follow).

Conversion to the track table of :mod:`gava_lab.data.tracks` (metres, front centre, 10 Hz):

- **One direction of travel.** Each carriageway becomes its own recording,
  ``recording = 2 * file_id - 2 + drivingDirection`` (file 01 gives recordings 1 and 2, file 60
  gives 119 and 120; :func:`highd_recording` / :func:`highd_file_and_direction`), so that the
  lane-based neighbour grid never mixes the two directions (both count lanes from the median).
  ``y`` is the longitudinal position of the front bumper in the direction of travel: the image x
  of the front (``x + width`` driving rightwards, ``x`` driving leftwards), negated and shifted by
  the largest ``x + width`` of the file for the leftwards carriageway so that it stays positive.
  ``x`` is the lateral position of the box centre (``y + height / 2``) measured from the
  median-side edge marking (``lowerLaneMarkings[0]`` / ``upperLaneMarkings[-1]``), increasing to
  the right of the direction of travel, as NGSIM's ``Local_X``.
- **Lanes** are computed from that centre and the lane markings, 1 = the lane next to the median
  (the leftmost in the direction of travel); centres outside the carriageway take the nearest lane.
  highD's ``laneId`` is mapped to the same numbering and compared; more than
  ``max_lane_mismatch`` disagreeing rows raises (the markings do not belong to the tracks).
- **Speed** is the norm of (xVelocity, yVelocity); **accel** the acceleration along the velocity
  (a . v / |v|; the direction-signed xAcceleration when standing).
- **10 Hz resampling (exact linear interpolation).** The 10 Hz frame ``k`` is the instant
  ``k / 10`` s, i.e. highD frame ``s = k * frameRate / 10`` (frame ``f`` is taken at ``f /
  frameRate`` s). Every numeric field is linearly interpolated between frames ``floor(s)`` and
  ``floor(s) + 1`` of the same track; at 25 Hz, even ``k`` fall exactly on a highD frame (weight
  0) and odd ``k`` exactly half-way between two (the mean of the two). Only instants inside a
  track's first and last frame are produced; tracks must have consecutive frames. The half-way
  instants use the highD frame 0.02 s later, which lies within the same 10 Hz frame's
  measurement interval, never a later 10 Hz frame.
- ``vehicle_class`` 2 (car) or 3 (truck) from tracksMeta; ``automation`` 0; ``length`` / ``width``
  from the bounding box.
"""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from gava_lab.data.checks import (
    MAX_ID,
    MAX_LANE_ID,
    check_text,
    field_count_line,
    first_position_outlier,
    raise_outlier,
    ragged_csv_line,
    undecodable_line,
)
from gava_lab.data.errors import DataFormatError
from gava_lab.data.tracks import as_track_table

log = logging.getLogger(__name__)

RECORDING_META_COLUMNS = (
    "id",
    "frameRate",
    "locationId",
    "speedLimit",
    "month",
    "weekDay",
    "startTime",
    "duration",
    "totalDrivenDistance",
    "totalDrivenTime",
    "numVehicles",
    "numCars",
    "numTrucks",
    "upperLaneMarkings",
    "lowerLaneMarkings",
)
TRACKS_META_COLUMNS = (
    "id",
    "width",
    "height",
    "initialFrame",
    "finalFrame",
    "numFrames",
    "class",
    "drivingDirection",
    "traveledDistance",
    "minXVelocity",
    "maxXVelocity",
    "meanXVelocity",
    "minDHW",
    "minTHW",
    "minTTC",
    "numLaneChanges",
)
TRACKS_COLUMNS = (
    "frame",
    "id",
    "x",
    "y",
    "width",
    "height",
    "xVelocity",
    "yVelocity",
    "xAcceleration",
    "yAcceleration",
    "frontSightDistance",
    "backSightDistance",
    "dhw",
    "thw",
    "ttc",
    "precedingXVelocity",
    "precedingId",
    "followingId",
    "leftPrecedingId",
    "leftAlongsideId",
    "leftFollowingId",
    "rightPrecedingId",
    "rightAlongsideId",
    "rightFollowingId",
    "laneId",
)

# The columns the conversion reads; the others may be absent.
USED_RECORDING_META = ("id", "frameRate", "upperLaneMarkings", "lowerLaneMarkings")
USED_TRACKS_META = ("id", "class", "drivingDirection")
USED_TRACKS = ("frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity",
               "xAcceleration", "yAcceleration", "laneId")
INTERPOLATED = ("x", "y", "width", "height", "xVelocity", "yVelocity", "xAcceleration", "yAcceleration")

CLASS_CODES = {"car": 2, "truck": 3}
LEFTWARDS, RIGHTWARDS = 1, 2  # highD drivingDirection: upper carriageway, lower carriageway
OUTPUT_RATE_HZ = 10
ROAD_MARGIN_M = 20.0  # boxes may lie this far beyond the outer lane markings
# Largest plausible change of x (along the road) and y between two rows of a track: m per second
# of frames between them plus a margin (twice highD's fastest speeds; lateral 10 m/s).
POSITION_STEP_M = {"x": (150.0, 2.0), "y": (10.0, 1.0)}
FILE_PATTERN = re.compile(r"^(\d+)_(recordingMeta|tracksMeta|tracks)\.csv$")


def highd_recording(file_id: int, driving_direction: int) -> int:
    """Our recording id of one carriageway of highD file ``file_id``."""
    return 2 * int(file_id) - 2 + int(driving_direction)


def highd_file_and_direction(recording: int) -> tuple[int, int]:
    """Inverse of :func:`highd_recording`: (highD file id, drivingDirection)."""
    return (int(recording) + 1) // 2, 2 - int(recording) % 2


@dataclass(frozen=True)
class HighDFiles:
    file_id: int
    recording_meta: Path
    tracks_meta: Path
    tracks: Path


def find_recordings(paths: str | os.PathLike | Sequence[str | os.PathLike]) -> list[HighDFiles]:
    """The recordings named by ``paths``: folders (every ``XX_tracks.csv`` inside) or any of the
    three files of a recording; sorted by file id."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    found: dict[int, tuple[Path, str]] = {}
    for p in map(Path, paths):
        if p.is_dir():
            candidates = sorted(p.glob("*_tracks.csv"))
            if not candidates:
                raise FileNotFoundError(f"{p}: no highD recording (no XX_tracks.csv) in this folder")
        elif p.is_file():
            candidates = [p]
        else:
            raise FileNotFoundError(f"{p}: no such highD file or folder (dataset.paths)")
        for c in candidates:
            m = FILE_PATTERN.match(c.name)
            if not m:
                raise DataFormatError(
                    c, "not a highD file name; expected XX_recordingMeta.csv, XX_tracksMeta.csv or XX_tracks.csv"
                )
            file_id = int(m.group(1))
            if file_id in found and found[file_id][0] != c.parent:
                raise ValueError(f"highD recording {m.group(1)} given twice: in {found[file_id][0]} and {c.parent}")
            found[file_id] = (c.parent, m.group(1))
    if not found:
        raise ValueError("dataset.paths is empty: name highD folders or files")
    out = []
    for file_id, (folder, prefix) in sorted(found.items()):
        files = [folder / f"{prefix}_{kind}.csv" for kind in ("recordingMeta", "tracksMeta", "tracks")]
        for f in files:
            if not f.is_file():
                raise FileNotFoundError(f"{f}: missing file of highD recording {prefix}")
        out.append(HighDFiles(file_id, *files))
    return out


def _read_csv(path: Path, needed: Sequence[str], numeric: Sequence[str]) -> pd.DataFrame:
    if path.stat().st_size == 0:
        raise DataFormatError(path, "the file is empty; expected a header line")
    check_text(path)
    ragged = field_count_line(path)  # pandas drops extra fields silently when reading some columns
    if ragged is not None:
        line, found, expected = ragged
        raise DataFormatError(path, f"expected {expected} comma-separated fields as in the header, found {found}",
                              row=line)
    try:
        return _parse_csv(path, needed, numeric)
    except UnicodeDecodeError:
        found = undecodable_line(path)
        if found is None:
            raise
        raise DataFormatError(path, f"not ASCII/UTF-8 text: {found[1]}", row=found[0]) from None
    except pd.errors.ParserError as err:
        ragged = ragged_csv_line(path)
        if ragged is None:
            raise DataFormatError(path, f"malformed CSV ({err})") from None
        line, found, expected = ragged
        raise DataFormatError(path, f"expected {expected} comma-separated fields as in the header, found {found}",
                              row=line) from None


def _parse_csv(path: Path, needed: Sequence[str], numeric: Sequence[str]) -> pd.DataFrame:
    try:
        header = pd.read_csv(path, nrows=0).columns
    except pd.errors.EmptyDataError:
        raise DataFormatError(path, "the file is empty; expected a header line") from None
    raw_name = {str(c).strip(): c for c in header}
    missing = [c for c in needed if c not in raw_name]
    if missing:
        raise DataFormatError(path, f"missing column(s) {missing} in the header", row=1, field=missing[0])
    usecols = [raw_name[c] for c in needed]
    rename = {raw_name[c]: c for c in needed}
    try:
        frame = pd.read_csv(path, usecols=usecols, dtype={raw_name[c]: np.float64 for c in numeric}, engine="c")
    except ValueError as err:  # a non-numeric value in a numeric column: find it
        frame = pd.read_csv(path, usecols=usecols, dtype=str, engine="c").rename(columns=rename)
        for name in numeric:
            values = pd.to_numeric(frame[name], errors="coerce")
            bad = np.flatnonzero(values.isna().to_numpy())
            if bad.size:
                raise DataFormatError(
                    path, f"expected a number, found {frame[name].iloc[bad[0]]!r}", row=int(bad[0]) + 2, field=name
                ) from None
        raise DataFormatError(path, f"unreadable CSV ({err})") from None
    frame = frame.rename(columns=rename)
    if len(frame) == 0:
        raise DataFormatError(path, "no data rows after the header")
    for name in numeric:
        values = frame[name].to_numpy()
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise DataFormatError(
                path, f"expected a finite number, found {values[bad[0]]}", row=int(bad[0]) + 2, field=name
            )
    return frame


def _integer_column(path: Path, frame: pd.DataFrame, name: str, minimum: int, maximum: int = MAX_ID) -> np.ndarray:
    values = frame[name].to_numpy()
    bad = np.flatnonzero((values != np.round(values)) | (values < minimum) | (values > maximum))
    if bad.size:
        raise DataFormatError(
            path, f"expected an integer {minimum}..{maximum}, found {values[bad[0]]:.6g}", row=int(bad[0]) + 2,
            field=name,
        )
    return values.astype(np.int64)


def _lane_markings(path: Path, text: object, field: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in str(text).split(";") if v.strip()])
    except ValueError:
        raise DataFormatError(path, f"expected ';'-separated numbers, found {text!r}", row=2, field=field) from None
    if values.size < 2 or not np.all(np.isfinite(values)) or np.any(np.diff(values) <= 0):
        raise DataFormatError(
            path, f"expected at least two increasing lane marking positions, found {text!r}", row=2, field=field
        )
    return values


def read_recording_meta(files: HighDFiles) -> tuple[float, np.ndarray, np.ndarray]:
    """(frameRate, upper markings, lower markings) of one recording, checked."""
    path = files.recording_meta
    meta = _read_csv(path, USED_RECORDING_META, ("id", "frameRate"))
    if len(meta) != 1:
        raise DataFormatError(path, f"expected exactly one data row, found {len(meta)}")
    if int(meta["id"].iloc[0]) != files.file_id:
        raise DataFormatError(
            path, f"recording id {meta['id'].iloc[0]:g} disagrees with the file name ({files.file_id})",
            row=2, field="id",
        )
    rate = float(meta["frameRate"].iloc[0])
    if rate <= 0 or rate != round(rate):
        raise DataFormatError(path, f"expected a positive integer frame rate, found {rate}", row=2, field="frameRate")
    upper = _lane_markings(path, meta["upperLaneMarkings"].iloc[0], "upperLaneMarkings")
    lower = _lane_markings(path, meta["lowerLaneMarkings"].iloc[0], "lowerLaneMarkings")
    if upper[-1] >= lower[0]:
        raise DataFormatError(
            path, f"upper carriageway markings (up to {upper[-1]}) must lie above the lower ones (from {lower[0]})",
            row=2, field="lowerLaneMarkings",
        )
    return rate, upper, lower


def read_tracks_meta(files: HighDFiles) -> pd.DataFrame:
    """Per vehicle: ``id``, ``vehicle_class`` (2 car, 3 truck), ``direction`` (1 or 2)."""
    path = files.tracks_meta
    meta = _read_csv(path, USED_TRACKS_META, ("id", "drivingDirection"))
    ids = _integer_column(path, meta, "id", 0)
    dup = np.flatnonzero(pd.Series(ids).duplicated().to_numpy())
    if dup.size:
        raise DataFormatError(path, f"duplicate vehicle id {ids[dup[0]]}", row=int(dup[0]) + 2, field="id")
    direction = _integer_column(path, meta, "drivingDirection", 1)
    bad = np.flatnonzero(~np.isin(direction, (LEFTWARDS, RIGHTWARDS)))
    if bad.size:
        raise DataFormatError(
            path, f"expected drivingDirection 1 or 2, found {direction[bad[0]]}",
            row=int(bad[0]) + 2, field="drivingDirection",
        )
    names = meta["class"].astype(str).str.strip().str.lower()
    codes = names.map(CLASS_CODES)
    bad = np.flatnonzero(codes.isna().to_numpy())
    if bad.size:
        raise DataFormatError(
            path, f"expected class Car or Truck, found {meta['class'].iloc[bad[0]]!r}",
            row=int(bad[0]) + 2, field="class",
        )
    return pd.DataFrame({"id": ids, "vehicle_class": codes.to_numpy().astype(np.int8), "direction": direction})


def _lane_from_centre(centre: np.ndarray, direction: np.ndarray, upper: np.ndarray, lower: np.ndarray):
    """Lane (1 = next to the median) of each box centre, and whether it lies on the carriageway."""
    n_up, n_low = upper.size - 1, lower.size - 1
    lane_low = np.searchsorted(lower, centre, side="right")  # 1 .. n_low inside
    lane_up = upper.size - np.searchsorted(upper, centre, side="left")  # 1 .. n_up inside
    rightwards = direction == RIGHTWARDS
    lane = np.where(rightwards, lane_low, lane_up)
    n_lanes = np.where(rightwards, n_low, n_up)
    on_road = (lane >= 1) & (lane <= n_lanes)
    return np.clip(lane, 1, n_lanes), on_road


def _highd_lane_to_ours(lane_id: np.ndarray, direction: np.ndarray, upper: np.ndarray) -> np.ndarray:
    n_markings = upper.size
    return np.where(direction == RIGHTWARDS, lane_id - (n_markings + 1), n_markings + 1 - lane_id)


def _check_positions(path: Path, raw: pd.DataFrame, rate: float, upper: np.ndarray, lower: np.ndarray) -> None:
    """Boxes on the road's plausible extent, and no single-row jump along a track."""
    y = raw["y"].to_numpy()
    lo, hi = upper[0] - ROAD_MARGIN_M, lower[-1] + ROAD_MARGIN_M
    off = np.flatnonzero((y < lo) | (y > hi))
    if off.size:
        i = int(off[0])
        raise DataFormatError(path, f"y {y[i]:.6g} m lies off the road (expected {lo:.1f}..{hi:.1f} m: the lane "
                              f"markings +-{ROAD_MARGIN_M:g} m)", row=i + 2, field="y")
    vid, frame = raw["id"].to_numpy(), raw["frame"].to_numpy()
    order = np.lexsort((frame, vid))
    for name, (step_rate, margin) in POSITION_STEP_M.items():
        values = raw[name].to_numpy()[order]
        hit = first_position_outlier(vid[order], frame[order], values, step_rate, margin, rate_hz=rate)
        if hit is not None:
            raise_outlier(path, hit, values, frame[order].astype(np.int64), vid[order].astype(np.int64),
                          lambda i: int(order[i]) + 2, name, "m", step_rate, margin)


def _read_tracks(
    files: HighDFiles, meta: pd.DataFrame, rate: float, upper: np.ndarray, lower: np.ndarray
) -> tuple[pd.DataFrame, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The checked tracks file: its used columns, (n,) vehicle ids, frames and laneIds, the order
    by (id, frame), and each sorted row's row of ``meta`` (:func:`read_tracks_meta`)."""
    path = files.tracks
    raw = _read_csv(path, USED_TRACKS, USED_TRACKS)
    vid = _integer_column(path, raw, "id", 0)
    frame = _integer_column(path, raw, "frame", 0)
    lane_id = _integer_column(path, raw, "laneId", 0, 2 * MAX_LANE_ID)
    _check_positions(path, raw, rate, upper, lower)
    order = np.lexsort((frame, vid))
    sv, sf = vid[order], frame[order]
    step = np.diff(sf)
    bad = np.flatnonzero((sv[1:] == sv[:-1]) & (step != 1))
    if bad.size:
        i = int(order[bad[0] + 1])
        what = "duplicate" if step[bad[0]] == 0 else f"gap before (previous frame {sf[bad[0]]})"
        raise DataFormatError(
            path, f"vehicle {vid[i]}: frames must be consecutive, {what} frame {frame[i]}", row=i + 2, field="frame"
        )
    meta_row = pd.Index(meta["id"]).get_indexer(sv)
    unknown = np.flatnonzero(meta_row < 0)
    if unknown.size:
        i = int(order[unknown[0]])
        raise DataFormatError(
            path, f"vehicle {vid[i]} is not listed in {files.tracks_meta.name}", row=i + 2, field="id"
        )
    small = np.flatnonzero((raw["width"].to_numpy() <= 0) | (raw["height"].to_numpy() <= 0))
    if small.size:
        i = int(small[0])
        raise DataFormatError(path, f"expected a positive box size, found width {raw['width'].iloc[i]}, "
                              f"height {raw['height'].iloc[i]}", row=i + 2, field="width")
    return raw, vid, frame, lane_id, order, meta_row


def _check_directions(
    files: HighDFiles, raw: pd.DataFrame, vid: np.ndarray, order: np.ndarray, direction_rows: np.ndarray
) -> None:
    """At most 1 % of the rows (sorted by ``order``; ``direction_rows`` their vehicles'
    drivingDirection) may move against their direction."""
    x_velocity = raw["xVelocity"].to_numpy()[order]
    wrong_way = ((direction_rows == LEFTWARDS) & (x_velocity > 0.5)) | (
        (direction_rows == RIGHTWARDS) & (x_velocity < -0.5)
    )
    if wrong_way.mean() > 0.01:
        i = int(order[np.flatnonzero(wrong_way)[0]])
        raise DataFormatError(
            files.tracks,
            f"{wrong_way.sum()} rows move against their vehicle's drivingDirection in {files.tracks_meta.name} "
            f"(e.g. vehicle {vid[i]}, xVelocity {raw['xVelocity'].iloc[i]}); are the files of one recording?",
            row=i + 2, field="xVelocity",
        )


def _resample_10hz(
    sv: np.ndarray, sf: np.ndarray, rate: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 10 Hz instants inside each track (rows with ids ``sv`` and consecutive frames ``sf``,
    sorted by id then frame): per output row its 10 Hz frame ``k``, the sorted rows ``lo`` and
    ``hi`` it lies between and the weight of ``hi``, each (N,)."""
    starts = np.flatnonzero(np.r_[True, sv[1:] != sv[:-1]])
    ends = np.r_[starts[1:], sv.size] - 1
    first, last = sf[starts], sf[ends]
    r = int(rate)
    k_first = -((-first * OUTPUT_RATE_HZ) // r)  # ceil(first * 10 / rate)
    k_last = (last * OUTPUT_RATE_HZ) // r
    n_out = np.maximum(k_last - k_first + 1, 0)
    track = np.repeat(np.arange(starts.size), n_out)
    k = np.arange(n_out.sum()) - np.repeat(np.cumsum(n_out) - n_out, n_out) + k_first[track]
    source = k * r  # highD frame times 10
    lo_frame, rem = source // OUTPUT_RATE_HZ, source % OUTPUT_RATE_HZ
    weight = rem / OUTPUT_RATE_HZ
    lo = starts[track] + (lo_frame - first[track])
    hi = np.where(rem > 0, lo + 1, lo)
    return k, lo, hi, weight


def _check_lane_ids(
    files: HighDFiles, lane: np.ndarray, on_road: np.ndarray, theirs: tuple[np.ndarray, np.ndarray],
    raw_row: np.ndarray, ids: tuple[np.ndarray, np.ndarray], max_lane_mismatch: float,
) -> None:
    """Our lanes (N,) against highD's laneId of the two rows each is interpolated from (``theirs``,
    in our numbering; compared where both agree): more than ``max_lane_mismatch`` disagreeing rows
    raise, naming the first (``raw_row``: its tracks row; ``ids``: the rows' vehicle ids and frames)."""
    theirs_lo, theirs_hi = theirs
    vid, frame = ids
    comparable = theirs_lo == theirs_hi
    mismatch = comparable & (theirs_lo != lane)
    if comparable.any():
        share = mismatch.sum() / comparable.sum()
        if share > max_lane_mismatch:
            i = int(raw_row[np.flatnonzero(mismatch)[0]])
            raise DataFormatError(
                files.tracks,
                f"lane ids computed from {files.recording_meta.name}'s lane markings disagree with laneId on "
                f"{share:.1%} of rows (more than {max_lane_mismatch:.1%}; e.g. vehicle {vid[i]} at frame {frame[i]})",
                row=i + 2, field="laneId",
            )
        log.info("%s: lane from markings disagrees with laneId on %d of %d rows; %d rows off the carriageway",
                 files.tracks.name, int(mismatch.sum()), int(comparable.sum()), int((~on_road).sum()))


def _speed_and_accel(v: dict[str, np.ndarray], rightwards: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speed |v| and acceleration along the velocity (the direction-signed xAcceleration when
    standing), each (N,)."""
    speed = np.hypot(v["xVelocity"], v["yVelocity"])
    sign = np.where(rightwards, 1.0, -1.0)
    moving = speed > 1e-3
    along = (v["xVelocity"] * v["xAcceleration"] + v["yVelocity"] * v["yAcceleration"]) / np.where(moving, speed, 1.0)
    return speed, np.where(moving, along, sign * v["xAcceleration"])


def read_highd_recording(files: HighDFiles, max_lane_mismatch: float = 0.01) -> pd.DataFrame:
    """One highD recording as the 10 Hz SI track table (both carriageways, see the module doc)."""
    rate, upper, lower = read_recording_meta(files)
    meta = read_tracks_meta(files)
    raw, vid, frame, lane_id, order, meta_row = _read_tracks(files, meta, rate, upper, lower)
    direction_rows = meta["direction"].to_numpy()[meta_row]
    _check_directions(files, raw, vid, order, direction_rows)
    cols = {name: raw[name].to_numpy()[order] for name in INTERPOLATED}
    x_ref = float(np.max(cols["x"] + cols["width"]))

    sv = vid[order]
    k, lo, hi, weight = _resample_10hz(sv, frame[order], rate)
    v = {name: values[lo] * (1.0 - weight) + values[hi] * weight for name, values in cols.items()}
    direction = direction_rows[lo]
    rightwards = direction == RIGHTWARDS
    centre = v["y"] + 0.5 * v["height"]
    lane, on_road = _lane_from_centre(centre, direction, upper, lower)
    theirs = (_highd_lane_to_ours(lane_id[order][lo], direction, upper),
              _highd_lane_to_ours(lane_id[order][hi], direction, upper))
    _check_lane_ids(files, lane, on_road, theirs, order[lo], (vid, frame), max_lane_mismatch)

    speed, accel = _speed_and_accel(v, rightwards)
    out = pd.DataFrame(
        {
            "recording": 2 * files.file_id - 2 + direction,  # highd_recording, per row
            "vehicle_id": sv[lo],
            "frame": k,
            "x": np.where(rightwards, centre - lower[0], upper[-1] - centre),
            "y": np.where(rightwards, v["x"] + v["width"], x_ref - v["x"]),
            "speed": speed,
            "accel": accel,
            "lane": lane,
            "vehicle_class": meta["vehicle_class"].to_numpy()[meta_row[lo]],
            "automation": 0,
            "length": v["width"],
            "width": v["height"],
        }
    )
    return out


@dataclass
class HighDSource:
    """highD recordings as a track source (see the module doc for the conversion).

    ``paths``: folders holding ``XX_*.csv`` files, or files of the recordings to read (any of a
    recording's three files names the recording). ``max_lane_mismatch``: the largest share of rows
    whose highD ``laneId`` may disagree with the lane computed from the lane markings.
    """

    paths: Sequence[str] | str
    max_lane_mismatch: float = 0.01
    name: str = "highd"

    def recordings(self) -> list[HighDFiles]:
        return find_recordings(self.paths)

    def files(self) -> list[Path]:
        return [f for rec in self.recordings() for f in (rec.recording_meta, rec.tracks_meta, rec.tracks)]

    def read(self) -> pd.DataFrame:
        tables = [read_highd_recording(rec, self.max_lane_mismatch) for rec in self.recordings()]
        return as_track_table(pd.concat(tables, ignore_index=True))
