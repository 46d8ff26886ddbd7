"""Vectorised preprocessing of a track table into a :class:`~gava_lab.data.store.SampleStore`.

The conventions are those of CS-LSTM's ``preprocess_data.m`` (Deo & Trivedi 2018), which STDAN
and GAVA inherit, so that results can sit beside the published ones (settings:
:class:`~gava_lab.data.settings.PreprocessSettings`; the store's counts:
:func:`~gava_lab.data.summary.summarize`):

- a sample is every row of a vehicle with at least ``t_h`` earlier rows (3 s) and a later frame
  beyond ``frame + d_s - 1`` (at least one future step); histories are ``t_h`` frames back and
  futures ``t_f`` frames ahead, downsampled by ``d_s`` (16 history steps with the present, 25
  future steps at 5 Hz);
- lateral maneuver from the lane ``lat_window`` rows ahead and behind: right (2) if the lane
  ahead is larger or the lane behind smaller, else left (1) if the opposite, else keep (0);
- longitudinal maneuver from the mean speed over the next ``lon_future`` rows and the past
  ``lon_past`` rows (from Local_Y displacements): braking (1) if their ratio < 0.8, else
  normal (0); ``sample_lon3`` adds STDAN's accelerating (2) for a ratio > 1.25;
- a neighbour grid over the detection area (:mod:`gava_lab.data.grid`; CS-LSTM's 13 x 3 grid
  of 15 ft cells over +-90 ft in the left, own and right lanes by default, ``wide`` for GAVA's
  sectors); row ``cells_behind + round(dy / cell)`` within each lane block (CS-LSTM's
  ``round((dy + 90 ft) / 15 ft)``), the target's own cell left empty
  (CS-LSTM only skips the target itself; another vehicle within 7.5 ft in the same lane would be
  an overlap in real data, and SUMO's or NGSIM's tracks have none); when two
  vehicles fall in one cell the larger vehicle id wins (as the MATLAB loop's last write does);
- splits (``split``): ``vehicle_id`` (default, CS-LSTM): by vehicle id within each recording, ids
  up to ``round(0.7 * max id)`` train, up to ``round(0.8 * max id)`` validation, the rest test;
  neighbours are restricted to the sample's own split (CS-LSTM builds each split's ``tracks``
  from that split's vehicles only). ``rows`` (STDAN): consecutive 70/10/20 of the sample rows of
  each recording in (vehicle id, frame) order, tracks shared by all splits (neighbours of any
  split stay visible); a vehicle whose rows straddle a boundary appears once per split.
  ``test_only``: every vehicle in test, for evaluation only (``gava-lab eval use_run_data=false``
  on files the model never saw: a small file or one with sparse vehicle ids, whose id bands
  would leave a split empty, is scored whole).

A track with missing frames is split at each gap into pieces that are preprocessed as tracks
of their own (same vehicle id, so the same split): a sample's history, future and labels never
reach across a gap, where the MATLAB code's row offsets would compare the lane or speed of
moments further apart than the windows say. Within a piece, row and frame offsets agree, as
they do on every SUMO track and almost every NGSIM one. Labels are training targets only:
nothing here feeds them to a model as input.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from gava_lab.data.grid import DetectionArea
from gava_lab.data.settings import SPLIT_CONVENTIONS, PreprocessSettings
from gava_lab.data.store import FEAT_COLUMNS, SPLITS, SampleStore
from gava_lab.data.summary import summarize
from gava_lab.data.tracks import TRACK_COLUMNS


def matlab_round(x: np.ndarray) -> np.ndarray:
    """Round half away from zero, as MATLAB's ``round`` (numpy rounds half to even)."""
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


def _vehicle_table(tracks: pd.DataFrame) -> dict[str, np.ndarray]:
    """One entry per track piece: a vehicle's rows up to a missing frame, where a new piece
    starts (histories, futures and labels never span a gap)."""
    rec = tracks["recording"].to_numpy()
    vid = tracks["vehicle_id"].to_numpy()
    frame = tracks["frame"].to_numpy()
    new = np.ones(len(tracks), dtype=bool)
    new[1:] = (rec[1:] != rec[:-1]) | (vid[1:] != vid[:-1]) | (frame[1:] != frame[:-1] + 1)
    start = np.flatnonzero(new)
    count = np.diff(np.append(start, len(tracks)))
    vehicle_of_row = np.repeat(np.arange(start.size), count)
    return {"start": start, "count": count, "row_vehicle": vehicle_of_row, "rec": rec, "vid": vid, "frame": frame}


def _check_sorted(tracks: pd.DataFrame) -> None:
    rec = tracks["recording"].to_numpy()
    vid = tracks["vehicle_id"].to_numpy()
    frame = tracks["frame"].to_numpy()
    same = (rec[1:] == rec[:-1]) & (vid[1:] == vid[:-1])
    ok = (rec[1:] > rec[:-1]) | ((rec[1:] == rec[:-1]) & (vid[1:] > vid[:-1])) | (same & (frame[1:] > frame[:-1]))
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0]) + 1
        raise ValueError(
            f"track table row {i}: rows must be sorted by (recording, vehicle_id, frame) without duplicates "
            f"(found recording {rec[i]}, vehicle {vid[i]}, frame {frame[i]} after frame {frame[i - 1]})"
        )


def _labels(
    y: np.ndarray, lane: np.ndarray, pos: np.ndarray, count: np.ndarray, s: PreprocessSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral, 2-class and 3-class longitudinal labels for every row (row offsets, as MATLAB)."""
    i = np.arange(y.size)
    last = i - pos + count - 1
    first = i - pos
    ub = np.minimum(last, i + s.lat_window)
    lb = np.maximum(first, i - s.lat_window)
    right = (lane[ub] > lane) | (lane > lane[lb])
    left = (lane[ub] < lane) | (lane < lane[lb])
    lat = np.where(right, 2, np.where(left, 1, 0)).astype(np.int8)

    ub = np.minimum(last, i + s.lon_future)
    lb = np.maximum(first, i - s.lon_past)
    edge = (ub == i) | (lb == i)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_hist = (y - y[lb]) / (i - lb)
        v_fut = (y[ub] - y) / (ub - i)
        ratio = v_fut / v_hist
    braking = ~edge & (ratio < s.braking_ratio)
    accelerating = ~edge & (ratio > s.accelerating_ratio)
    lon = braking.astype(np.int8)
    lon3 = np.where(braking, 1, np.where(accelerating, 2, 0)).astype(np.int8)
    return lat, lon, lon3


def _grid(
    rec: np.ndarray,
    frame: np.ndarray,
    lane: np.ndarray,
    y: np.ndarray,
    row_vehicle: np.ndarray,
    samples: np.ndarray,
    area: DetectionArea,
) -> np.ndarray:
    """(S, area.n_cells) vehicle index of each grid cell's occupant for the sample rows, -1 if empty."""
    cell, n_cells, n_rows = area.cell_m, area.n_cells, area.n_rows
    behind, ahead = area.reach_behind_m, area.reach_ahead_m
    k = area.lanes_each_side
    lane_key = lane.astype(np.int64) - int(lane.min()) + k  # >= k: lane offsets never leave a frame's block
    lane_span = int(lane_key.max()) + k + 1
    frame_span = int(frame.max()) + 1
    gkey = (rec.astype(np.int64) * frame_span + frame) * lane_span + lane_key
    order = np.lexsort((y, gkey))
    gk, sy, sv = gkey[order], y[order], row_vehicle[order]
    groups, group_start = np.unique(gk, return_index=True)
    rank = np.repeat(np.arange(groups.size), np.diff(np.append(group_start, gk.size)))
    y0 = float(y.min())
    span = float(y.max()) - y0 + 2 * (behind + ahead) + 1.0
    combined = rank * span + (sy - y0)

    n = samples.size
    grid = np.full(n * n_cells, -1, dtype=np.int64)
    ys = y[samples]
    own = row_vehicle[samples]
    for block, offset in enumerate(range(-k, k + 1)):  # lanes from the leftmost to the rightmost
        qkey = gkey[samples] + offset
        r = np.searchsorted(groups, qkey)
        rc = np.minimum(r, groups.size - 1)
        present = groups[rc] == qkey
        base = rc * span + (ys - y0)
        lo = np.searchsorted(combined, base - behind, side="right")
        hi = np.searchsorted(combined, base + ahead, side="left")
        hi = np.where(present, hi, lo)
        n_cand = hi - lo
        targets, values = [], []
        for c in range(int(n_cand.max(initial=0))):
            sel = np.flatnonzero(n_cand > c)
            j = lo[sel] + c
            dy = sy[j] - ys[sel]
            keep = (dy > -behind) & (dy < ahead)
            if offset == 0:
                keep &= (dy != 0) & (sv[j] != own[sel])
            sel, j, dy = sel[keep], j[keep], dy[keep]
            idx = block * n_rows + matlab_round((dy + behind) / cell).astype(np.int64)
            if offset == 0:
                sel, j, idx = sel[idx != area.ego_cell], j[idx != area.ego_cell], idx[idx != area.ego_cell]
            targets.append(sel * n_cells + idx)
            values.append(sv[j])
        if targets:
            np.maximum.at(grid, np.concatenate(targets), np.concatenate(values))
    return grid.reshape(n, n_cells).astype(np.int32)


def _vehicle_splits(veh_rec: np.ndarray, veh_id: np.ndarray, fractions: tuple[float, float, float]) -> np.ndarray:
    split = np.full(veh_id.size, 2, dtype=np.int8)
    c1, c2 = fractions[0], fractions[0] + fractions[1]
    for r in np.unique(veh_rec):
        sel = veh_rec == r
        top = veh_id[sel].max()
        ul1, ul2 = matlab_round(c1 * top), matlab_round(c2 * top)
        ids = veh_id[sel]
        split[sel] = np.where(ids <= ul1, 0, np.where(ids <= ul2, 1, 2))
    return split


def _split_by_rows(store: SampleStore, fractions: tuple[float, float, float]) -> SampleStore:
    """Re-split ``store`` by consecutive sample rows per recording (STDAN's convention)."""
    veh = np.asarray(store.sample_vehicle).astype(np.int64)
    rec = np.asarray(store.veh_recording)[veh]
    split = np.empty(veh.size, dtype=np.int8)
    for r in np.unique(rec):
        sel = np.flatnonzero(rec == r)  # already in (vehicle, frame) order
        n = sel.size
        ul1, ul2 = matlab_round(fractions[0] * n), matlab_round((fractions[0] + fractions[1]) * n)
        pos = np.arange(n)
        split[sel] = np.where(pos < ul1, 0, np.where(pos < ul2, 1, 2))
    # one vehicle entry per (vehicle, split) with samples; vehicles without samples keep split 0
    pairs, sample_pair = np.unique(np.stack([veh, split.astype(np.int64)], 1), axis=0, return_inverse=True)
    idle = np.setdiff1d(np.arange(store.num_vehicles), pairs[:, 0])
    entries = np.concatenate([pairs, np.stack([idle, np.zeros_like(idle)], 1)])
    key = entries[:, 0] * len(SPLITS) + entries[:, 1]
    order = np.argsort(key, kind="stable")
    entries, key = entries[order], key[order]
    source, entry_split = entries[:, 0], entries[:, 1].astype(np.int8)
    entry_of_pair = np.searchsorted(key, pairs[:, 0] * len(SPLITS) + pairs[:, 1])
    first_entry = np.searchsorted(key, np.arange(store.num_vehicles) * len(SPLITS))
    grid = np.asarray(store.sample_grid)
    return SampleStore(
        veh_recording=np.asarray(store.veh_recording)[source],
        veh_id=np.asarray(store.veh_id)[source],
        veh_offset=np.asarray(store.veh_offset)[source],  # copies share the dense rows
        veh_first_frame=np.asarray(store.veh_first_frame)[source],
        veh_num_frames=np.asarray(store.veh_num_frames)[source],
        veh_split=entry_split,
        veh_class=np.asarray(store.veh_class)[source],
        veh_automation=np.asarray(store.veh_automation)[source],
        pos=store.pos, feat=store.feat, valid=store.valid,
        sample_vehicle=entry_of_pair[sample_pair.ravel()].astype(np.int32),
        sample_frame=store.sample_frame, sample_lat=store.sample_lat, sample_lon=store.sample_lon,
        sample_lon3=store.sample_lon3,
        sample_grid=np.where(grid >= 0, first_entry[np.maximum(grid, 0)], -1).astype(np.int32),
    )


def _dense_tracks(tracks: pd.DataFrame, v: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per track piece of ``v`` (:func:`_vehicle_table`): ``first_frame``, ``last_frame``,
    ``num_frames`` and ``offset`` (first dense row); and the R dense rows, ``pos`` (R, 2) float64,
    ``feat`` (R, len(FEAT_COLUMNS)) float32 and ``valid`` (R,) bool."""
    start, count, row_vehicle, frame = v["start"], v["count"], v["row_vehicle"], v["frame"]
    first_frame = frame[start]
    last_frame = frame[start + count - 1]
    num_frames = last_frame - first_frame + 1
    offset = np.concatenate([[0], np.cumsum(num_frames)[:-1]]).astype(np.int64)
    dense_row = offset[row_vehicle] + frame - first_frame[row_vehicle]
    n_dense = int(num_frames.sum())
    pos = np.zeros((n_dense, 2), dtype=np.float64)
    pos[dense_row, 0] = tracks["x"].to_numpy()
    pos[dense_row, 1] = tracks["y"].to_numpy()
    feat = np.zeros((n_dense, len(FEAT_COLUMNS)), dtype=np.float32)
    for j, name in enumerate(FEAT_COLUMNS):
        feat[dense_row, j] = tracks[name].to_numpy()
    valid = np.zeros(n_dense, dtype=bool)
    valid[dense_row] = True
    return {"first_frame": first_frame, "last_frame": last_frame, "num_frames": num_frames, "offset": offset,
            "pos": pos, "feat": feat, "valid": valid}


def _store_meta(s: PreprocessSettings, raw_rows: int, v: dict[str, np.ndarray], store: SampleStore) -> dict:
    """``meta`` of a built store: settings, units, split convention and counts."""
    start = v["start"]
    return {
        "settings": s.to_dict(),
        "units": "metres, seconds; frames at 10 Hz",
        "detection_area": s.detection_area.to_dict(),
        "split": {
            "convention": s.split,
            "description": SPLIT_CONVENTIONS[s.split],
            "restrict_neighbours_to_split": s.split == "vehicle_id",
        },
        "raw_rows": raw_rows,
        "track_gaps_split": int(start.size - np.unique(np.stack([v["rec"][start], v["vid"][start]]), axis=1).shape[1]),
        "summary": summarize(store),
    }


def build_store(tracks: pd.DataFrame, settings: PreprocessSettings | None = None, progress: bool = True) -> SampleStore:
    """Extract samples, labels, grids and splits from a sorted SI track table."""
    s = settings or PreprocessSettings.default()
    missing = [c for c in TRACK_COLUMNS if c not in tracks.columns]
    if missing:
        raise ValueError(f"track table lacks columns {missing}")
    if len(tracks) == 0:
        raise ValueError("track table is empty: nothing to preprocess")
    _check_sorted(tracks)
    bar = tqdm(total=4, desc="preprocess", unit="stage", disable=not progress)

    v = _vehicle_table(tracks)
    start, count, row_vehicle, frame = v["start"], v["count"], v["row_vehicle"], v["frame"]
    dense = _dense_tracks(tracks, v)
    bar.update()

    y = tracks["y"].to_numpy()
    lane = tracks["lane"].to_numpy().astype(np.int64)
    pos_in_vehicle = np.arange(len(tracks)) - start[row_vehicle]
    lat, lon, lon3 = _labels(y, lane, pos_in_vehicle, count[row_vehicle], s)
    is_sample = (pos_in_vehicle >= s.t_h) & (dense["last_frame"][row_vehicle] > frame + s.d_s - 1)
    samples = np.flatnonzero(is_sample)
    bar.update()

    rec = v["rec"]
    grid = _grid(rec, frame, lane, y, row_vehicle, samples, s.detection_area)
    bar.update()

    veh_rec = rec[start].astype(np.int16)
    veh_id = v["vid"][start].astype(np.int64)
    if s.split == "test_only":
        veh_split = np.full(veh_id.size, SPLITS.index("test"), dtype=np.int8)
    else:
        veh_split = _vehicle_splits(veh_rec, veh_id, s.split_fractions)

    store = SampleStore(
        veh_recording=veh_rec,
        veh_id=veh_id,
        veh_offset=dense["offset"],
        veh_first_frame=dense["first_frame"].astype(np.int64),
        veh_num_frames=dense["num_frames"].astype(np.int64),
        veh_split=veh_split,
        veh_class=tracks["vehicle_class"].to_numpy()[start].astype(np.int8),
        veh_automation=tracks["automation"].to_numpy()[start].astype(np.int8),
        pos=dense["pos"],
        feat=dense["feat"],
        valid=dense["valid"],
        sample_vehicle=row_vehicle[samples].astype(np.int32),
        sample_frame=frame[samples].astype(np.int64),
        sample_lat=lat[samples],
        sample_lon=lon[samples],
        sample_lon3=lon3[samples],
        sample_grid=grid,
    )
    if s.split == "rows":
        store = _split_by_rows(store, s.split_fractions)
    bar.update()
    bar.close()
    store.meta = _store_meta(s, int(len(tracks)), v, store)
    return store
