"""Export of a sample store to the peers' ``.mat`` layouts (see :mod:`gava_lab.data.readers.mat`).

Export (:func:`export_mat`) writes ``TrainSet.mat``, ``ValSet.mat``, ``TestSet.mat`` (v5) in
either layout, in feet, from a store: each file's ``traj`` rows are the samples of that split
(grid ids of every neighbour, as CS-LSTM writes them) and its ``tracks`` hold the split's
vehicles (all their valid frames), as CS-LSTM builds them, so the peers' loaders see exactly the
neighbours that our DataModule uses (STDAN's own files hold every vehicle in every file; ours
follow the store's split convention). Values are written in double precision (the peers'
scripts write single, whose 24-bit mantissa would lose ~1e-4 ft at 2000 ft).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from gava_lab.data.grid import CSLSTM_AREA
from gava_lab.data.ngsim_format import METRES_PER_FOOT
from gava_lab.data.readers.mat import LAYOUTS, MAT_V5_LIMIT, SPLIT_FILE_NAMES, Layout
from gava_lab.data.store import FEAT_COLUMNS, SPLITS, SampleStore
from gava_lab.files import atomic_path


def _savemat_atomic(path: Path, variables: dict) -> None:
    import scipy.io

    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        scipy.io.savemat(fh, variables, format="5", do_compression=False, oned_as="column")


def _checked_layout(store: SampleStore, layout: str) -> Layout:
    """The export layout, once the store's grid is CS-LSTM's 39 cells."""
    if layout not in ("cslstm", "stdan"):
        raise ValueError(f"layout must be 'cslstm' or 'stdan', got {layout!r}")
    grid_cells = np.asarray(store.sample_grid).shape[1]
    if grid_cells != CSLSTM_AREA.n_cells:
        area = store.meta.get("settings", {}).get("detection_area", {}).get("name", "?")
        raise ValueError(
            f"the store's detection area {area!r} has {grid_cells} cells per sample; the peers' .mat layouts "
            f"hold CS-LSTM's 13 x 3 grid ({CSLSTM_AREA.n_cells}): preprocess with preprocessing/detection_area=cslstm"
        )
    return LAYOUTS[layout]


def _sample_rows(store: SampleStore, layout: str) -> np.ndarray:
    """(S,) dense row of each sample, once ids are >= 1, every sample's row is valid and (for
    ``stdan``) the 3-class longitudinal labels are known."""
    rec = np.asarray(store.veh_recording, dtype=np.int64)
    vid = np.asarray(store.veh_id, dtype=np.int64)
    if rec.size and (rec.min() < 1 or vid.min() < 1):
        bad = int(np.flatnonzero((rec < 1) | (vid < 1))[0])
        raise ValueError(f"vehicle {vid[bad]} of recording {rec[bad]}: the .mat layouts index cells by "
                         "recording and vehicle id, which must be >= 1")
    sv = np.asarray(store.sample_vehicle, dtype=np.int64)
    sf = np.asarray(store.sample_frame, dtype=np.int64)
    row, ok = store.row_of(sv, sf)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"sample {i}: vehicle index {sv[i]} has no valid row at frame {sf[i]}")
    if layout == "stdan":
        lon3 = np.asarray(store.sample_lon3)
        if lon3.size and lon3.min() < 0:
            raise ValueError("the store has no 3-class longitudinal labels (sample_lon3 = -1, e.g. imported from "
                             "the CS-LSTM layout); it cannot be written in the STDAN layout")
    return row


def _row_labels(store: SampleStore, row: np.ndarray, layout: str) -> tuple[np.ndarray, np.ndarray]:
    """(R,) lateral and longitudinal maneuver of each dense row, 1-based as MATLAB's (0: no sample
    there); 3 longitudinal classes for ``stdan``, 2 for ``cslstm``."""
    valid = np.asarray(store.valid)
    lat_of_row = np.zeros(valid.size, dtype=np.float64)
    lon_of_row = np.zeros(valid.size, dtype=np.float64)
    lat_of_row[row] = np.asarray(store.sample_lat) + 1
    lon_of_row[row] = np.asarray(store.sample_lon3 if layout == "stdan" else store.sample_lon) + 1
    return lat_of_row, lon_of_row


def _split_traj(
    store: SampleStore, sel: np.ndarray, r: np.ndarray, g: np.ndarray, labels: tuple[np.ndarray, np.ndarray],
    lay: Layout,
) -> np.ndarray:
    """(n, traj_columns) float64 ``traj`` of the samples ``sel`` (dense rows ``r``, grid ``g`` (n, 39)),
    lengths in feet, grid cells as vehicle ids (0 empty)."""
    rec = np.asarray(store.veh_recording, dtype=np.int64)
    vid = np.asarray(store.veh_id, dtype=np.int64)
    sv = np.asarray(store.sample_vehicle, dtype=np.int64)
    sf = np.asarray(store.sample_frame, dtype=np.int64)
    feat = np.asarray(store.feat)
    cross = (g >= 0) & (rec[np.maximum(g, 0)] != rec[sv[sel]][:, None])
    if cross.any():
        i = int(sel[np.flatnonzero(cross.any(1))[0]])
        raise ValueError(f"sample {i}: a grid neighbour of another recording cannot be written as a vehicle id")
    xy_ft = store.pos[r] / METRES_PER_FOOT
    columns = [rec[sv[sel]], vid[sv[sel]], sf[sel], xy_ft[:, 0], xy_ft[:, 1]]
    lane = np.nan_to_num(feat[r, FEAT_COLUMNS.index("lane")].astype(np.float64))
    if lay.name == "stdan":
        kin = {n_: feat[r, FEAT_COLUMNS.index(n_)].astype(np.float64) for n_ in ("speed", "accel", "vehicle_class")}
        columns += [kin["speed"] / METRES_PER_FOOT, kin["accel"] / METRES_PER_FOOT, lane, kin["vehicle_class"]]
    else:
        columns += [lane]
    lat_of_row, lon_of_row = labels
    columns += [lat_of_row[r], lon_of_row[r]]
    traj = np.column_stack(columns + [np.where(g >= 0, vid[np.maximum(g, 0)], 0)]).astype(np.float64)
    return traj.reshape(-1, lay.traj_columns)


def _split_members(store: SampleStore, k: int, split: str, g: np.ndarray) -> np.ndarray:
    """Indices of the vehicles whose tracks split ``k``'s file holds: its own, plus its samples'
    grid neighbours ``g`` unless neighbours are restricted to the split; one per vehicle id."""
    rec = np.asarray(store.veh_recording, dtype=np.int64)
    vid = np.asarray(store.veh_id, dtype=np.int64)
    members = np.asarray(store.veh_split) == k
    if not store.meta.get("split", {}).get("restrict_neighbours_to_split", True):
        members[g[g >= 0]] = True
    members = np.flatnonzero(members)
    keys = rec[members] * (vid.max() + 1) + vid[members]
    order = np.argsort(keys, kind="stable")
    twice = np.flatnonzero(np.diff(keys[order]) == 0)
    if twice.size:
        dup = members[order[twice[0]]]
        raise ValueError(f"split {split}: vehicle {vid[dup]} of recording {rec[dup]} appears twice; one file "
                         "can hold one track per vehicle")
    return members


def _track_cells(
    store: SampleStore, members: np.ndarray, traj: np.ndarray, labels: tuple[np.ndarray, np.ndarray], lay: Layout
) -> tuple[np.ndarray, int, int]:
    """The ``tracks`` cell array (recordings x vehicle ids, each cell a (3 or 9, N) float64 track of
    the valid frames in feet, (0, 0) where none), its tracks' bytes, and how many had gaps."""
    rec = np.asarray(store.veh_recording, dtype=np.int64)
    vid = np.asarray(store.veh_id, dtype=np.int64)
    valid, feat = np.asarray(store.valid), np.asarray(store.feat)
    offset, first, num = store.veh_offset, store.veh_first_frame, store.veh_num_frames
    lat_of_row, lon_of_row = labels
    shape = (int(rec[members].max(initial=0)), int(vid[members].max(initial=0)))
    if traj.size:
        shape = (max(shape[0], int(traj[:, 0].max())), max(shape[1], int(traj[:, 1].max())))
    cells = np.empty(shape, dtype=object)
    for idx in np.ndindex(shape):
        cells[idx] = np.zeros((0, 0))
    n_bytes = gappy = 0
    for v in members:
        rows = np.arange(offset[v], offset[v] + num[v])
        keep = valid[rows]
        gappy += int(not keep.all())
        rows = rows[keep]
        if rows.size == 0:
            continue
        frames = first[v] + (rows - offset[v])
        xy_ft = store.pos[rows] / METRES_PER_FOOT
        parts = [frames, xy_ft[:, 0], xy_ft[:, 1]]
        if lay.name == "stdan":
            f = feat[rows].astype(np.float64)
            parts += [f[:, 0] / METRES_PER_FOOT, f[:, 1] / METRES_PER_FOOT, f[:, 2], f[:, 3],
                      lat_of_row[rows], lon_of_row[rows]]
        track = np.vstack(parts).astype(np.float64)
        if lay.name == "stdan" and not np.isfinite(track).all():
            raise ValueError(f"vehicle {vid[v]} of recording {rec[v]}: speed, acceleration, lane or class "
                             "unknown (NaN); the STDAN layout needs them for every frame")
        cells[rec[v] - 1, vid[v] - 1] = track
        n_bytes += track.nbytes
    return cells, n_bytes, gappy


def export_mat(store: SampleStore, directory: str | os.PathLike, layout: str = "cslstm") -> dict[str, Path]:
    """Write ``TrainSet.mat``, ``ValSet.mat``, ``TestSet.mat`` (MATLAB v5, feet) in the ``cslstm``
    or ``stdan`` layout; returns split -> path. See the module doc for what each file holds."""
    lay = _checked_layout(store, layout)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    row = _sample_rows(store, layout)
    labels = _row_labels(store, row, layout)
    split_of_sample = np.asarray(store.veh_split)[np.asarray(store.sample_vehicle, dtype=np.int64)]
    out = {}
    gappy = 0
    for k, split in enumerate(SPLITS):
        sel = np.flatnonzero(split_of_sample == k)
        g = np.asarray(store.sample_grid[sel])
        traj = _split_traj(store, sel, row[sel], g, labels, lay)
        members = _split_members(store, k, split, g)
        cells, n_bytes, n_gappy = _track_cells(store, members, traj, labels, lay)
        gappy += n_gappy
        for name, size in (("traj", traj.nbytes), ("tracks", n_bytes + 64 * cells.size)):
            if size > MAT_V5_LIMIT:
                raise ValueError(f"split {split}: variable {name} needs {size / 2**30:.1f} GiB, beyond MAT v5's 4 GiB")
        path = directory / f"{SPLIT_FILE_NAMES[split]}.mat"
        _savemat_atomic(path, {"traj": traj, "tracks": cells})
        out[split] = path
    if gappy:
        warnings.warn(f"{gappy} exported tracks have missing frames inside them; the peers' loaders index tracks "
                      "by row, so their histories of these vehicles will be shifted", stacklevel=2)
    return out
