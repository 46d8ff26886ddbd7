"""Reader of the peers' preprocessed ``.mat`` files (CS-LSTM, STDAN/HLTP, MoCAD releases).

Layouts (detected from the file: the width of ``traj`` and the row count of the cells of
``tracks``; MATLAB columns are 1-based here, as in the peers' scripts):

``cslstm`` -- conv-social-pooling's ``preprocess_data.m`` (Deo & Trivedi 2018):
    ``traj`` (S, 47): 1 dataset id, 2 vehicle id, 3 frame, 4 local x, 5 local y, 6 lane,
    7 lateral maneuver (1 keep, 2 left, 3 right), 8 longitudinal maneuver (1 normal, 2 braking),
    9-47 vehicle ids of the 39 grid cells (0 = empty; left lane 9-21, own 22-34, right 35-47,
    each from behind to ahead). ``tracks``: cell array {dataset id, vehicle id} of 3 x N
    (frame; x; y). Feet and frames at 10 Hz.
``stdan`` -- STDAN's ``preprocess_data_.m`` (Chen et al. 2022), also read by HLTP and BAT:
    ``traj`` (S, 50): 1 dataset id, 2 vehicle id, 3 frame, 4 local x, 5 local y, 6 velocity
    (ft/s), 7 acceleration (ft/s^2), 8 lane, 9 class, 10 lateral maneuver (1 keep, 2 left,
    3 right), 11 longitudinal maneuver (1 normal, 2 braking, 3 accelerating), 12-50 grid ids.
    ``tracks``: 9 x N (frame; x; y; velocity; acceleration; lane; class; lateral maneuver;
    longitudinal maneuver), the maneuvers of every frame (0 = none here, as the peers' loaders
    treat 0 as unknown).
``stdan4`` -- the STDAN-like releases of MoCAD whose ``tracks`` cells have 4 rows: the traj
    columns as ``stdan``; of the tracks only rows 1-3 (frame; x; y) are known and read, row 4
    is ignored (its meaning is not documented in any public loader).

Anything else raises :class:`~gava_lab.data.errors.DataFormatError` naming the file and variable.
MATLAB v5 files are read with :func:`scipy.io.loadmat`, v7.3 files (HDF5) with h5py (cells as
object references, arrays transposed).

Import (:func:`import_mat`, :class:`MatSource`, :class:`MoCADSource`) gives a
:class:`~gava_lab.data.store.SampleStore` in metres (x 0.3048 for feet): the split of each file
from its name (``Train*`` / ``Val*`` / ``Test*``). **Each split file's tracks stay separate**: a
vehicle of file F becomes its own store vehicle with ``veh_split`` = F's split, so a vehicle
whose track appears in several files is duplicated, once per file (vehicles are ordered by
recording, vehicle id, split). The imported vehicles of a file are those its samples refer to:
targets and grid neighbours. A grid id is resolved in the sample's own file first, then in the
other files (train, val, test); the store marks neighbours of another split, and the DataModule
drops them (``restrict_neighbours_to_split``), as the peers' loaders find no track for them. An
id found in no file's tracks becomes -1 (counted in ``meta['neighbours_without_track']``).
Per-frame features come from the tracks where the layout has them, else from the ``traj`` row of
that vehicle and frame, else NaN: ``cslstm`` has no speed, acceleration or class (NaN, class 0)
and lanes only at its traj rows; ``sample_lon3`` is -1 (unknown) for ``cslstm``, whose files
carry 2 longitudinal classes only. ``automation`` is 0 (not in any layout).

Export to these layouts is :mod:`gava_lab.data.mat_export`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from gava_lab.data.checks import MAX_ID, MAX_LANE_ID, first_frame_jump, first_position_outlier, frame_span
from gava_lab.data.errors import DataFormatError
from gava_lab.data.grid import CSLSTM_AREA
from gava_lab.data.ngsim_format import METRES_PER_FOOT
from gava_lab.data.settings import PreprocessSettings
from gava_lab.data.store import FEAT_COLUMNS, SPLITS, SampleStore
from gava_lab.data.summary import summarize

GRID_CELLS = CSLSTM_AREA.n_cells  # the files hold CS-LSTM's 13 x 3 grid
SPLIT_FILE_NAMES = {"train": "TrainSet", "val": "ValSet", "test": "TestSet"}
UNIT_SCALE = {"feet": METRES_PER_FOOT, "metres": 1.0}
MAT_V5_LIMIT = 2**32 - 2**20  # bytes per variable (MAT v5 stores sizes as uint32)
CHUNK_ROWS = 1 << 18  # traj rows per step when resolving grid ids (bounds temporary memory)


@dataclass(frozen=True)
class Layout:
    name: str
    traj_columns: int
    track_rows: int
    lat: int  # 0-based traj columns
    lon: int
    grid: int
    lon_classes: int
    traj_features: dict  # FEAT_COLUMNS name -> 0-based traj column
    track_features: dict  # FEAT_COLUMNS name -> 0-based tracks row


CSLSTM = Layout("cslstm", 47, 3, lat=6, lon=7, grid=8, lon_classes=2, traj_features={"lane": 5}, track_features={})
STDAN = Layout(
    "stdan", 50, 9, lat=9, lon=10, grid=11, lon_classes=3,
    traj_features={"speed": 5, "accel": 6, "lane": 7, "vehicle_class": 8},
    track_features={"speed": 3, "accel": 4, "lane": 5, "vehicle_class": 6},
)
STDAN4 = Layout("stdan4", 50, 4, lat=9, lon=10, grid=11, lon_classes=3,
                traj_features=STDAN.traj_features, track_features={})
LAYOUTS = {layout.name: layout for layout in (CSLSTM, STDAN, STDAN4)}
SCALED_FEATURES = ("speed", "accel")  # feet -> metres like positions
# Largest plausible change of a track's position between frames: metres per second of frames
# between them plus a margin (x lateral: 9 m/s; y along the road: twice the fastest traffic).
POSITION_STEP_M = {"x": (9.0, 9.0), "y": (91.0, 15.0)}
TRAJ_COLUMN_NAMES = {0: "dataset id", 1: "vehicle id", 2: "frame", 3: "local x", 4: "local y"}


def _describe_layouts() -> str:
    return "; ".join(f"{l.name}: traj with {l.traj_columns} columns, tracks cells of {l.track_rows} rows"
                     for l in LAYOUTS.values())


@dataclass
class MatContents:
    """The two variables of one ``.mat`` file, in MATLAB orientation (rows as in MATLAB).

    ``tracks`` maps (dataset id, vehicle id) of each non-empty cell to its (rows, N) array.
    """

    path: Path
    version: str
    traj: np.ndarray
    tracks: dict[tuple[int, int], np.ndarray]
    track_rows: int | None


# ---------------------------------------------------------------------------------------------
# Reading MATLAB files


def _check_numeric_matrix(path: Path, name: str, value) -> np.ndarray:
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "fiub":
        kind = "a cell array" if isinstance(value, np.ndarray) and value.dtype == object else type(value).__name__
        if isinstance(value, np.ndarray) and value.dtype.names:
            kind = "a struct"
        raise DataFormatError(path, f"expected a numeric matrix, found {kind}", field=name)
    if value.ndim != 2:
        raise DataFormatError(path, f"expected a 2-D matrix, found shape {value.shape}", field=name)
    return value if value.dtype.kind == "f" else value.astype(np.float64)


def _cells_from_v5(path: Path, cells) -> dict:
    if not isinstance(cells, np.ndarray) or cells.dtype != object:
        kind = f"a numeric matrix of shape {cells.shape}" if isinstance(cells, np.ndarray) else type(cells).__name__
        raise DataFormatError(path, f"expected a cell array {{dataset id, vehicle id}}, found {kind}", field="tracks")
    if cells.ndim != 2:
        raise DataFormatError(path, f"expected a 2-D cell array, found shape {cells.shape}", field="tracks")
    out = {}
    for (i, j), cell in np.ndenumerate(cells):
        if isinstance(cell, np.ndarray) and cell.dtype != object and cell.size == 0:
            continue
        out[(i + 1, j + 1)] = _check_numeric_matrix(path, f"tracks{{{i + 1},{j + 1}}}", cell)
    return out


def _read_v5(path: Path) -> tuple[dict, str]:
    import scipy.io

    try:
        names = [name for name, _, _ in scipy.io.whosmat(str(path))]
        data = scipy.io.loadmat(str(path), variable_names=["traj", "tracks"])
    except Exception as err:  # scipy raises ValueError, TypeError, MatReadError... on garbage
        raise DataFormatError(path, f"not a MATLAB .mat file (v5 or v7.3): {err}") from None
    return {"names": names, **{k: data[k] for k in ("traj", "tracks") if k in data}}, "v5"


def _read_v73(path: Path) -> tuple[dict, str]:
    import h5py

    out: dict = {}
    with h5py.File(path, "r") as f:
        out["names"] = [k for k in f.keys() if not k.startswith("#")]

        def matlab_class(obj) -> str:
            value = obj.attrs.get("MATLAB_class", b"")
            return value.decode() if isinstance(value, bytes) else str(value)

        def numeric(obj, name: str) -> np.ndarray:
            if not isinstance(obj, h5py.Dataset):
                found = matlab_class(obj) or "group"
                raise DataFormatError(path, f"expected a numeric matrix, found a {found}", field=name)
            cls = matlab_class(obj)
            if cls in ("cell", "struct", "char") or h5py.check_ref_dtype(obj.dtype) is not None:
                found = cls or "reference array"
                raise DataFormatError(path, f"expected a numeric matrix, found a {found}", field=name)
            if obj.attrs.get("MATLAB_empty", 0):
                dims = tuple(int(d) for d in np.asarray(obj[()]).ravel())
                return np.zeros(dims if len(dims) == 2 else (0, 0))
            value = np.asarray(obj[()])
            if value.dtype.kind not in "fiub":
                raise DataFormatError(path, f"expected a numeric matrix, found HDF5 type {value.dtype}", field=name)
            return value.T

        if "traj" in f:
            out["traj"] = numeric(f["traj"], "traj")
        if "tracks" in f:
            obj = f["tracks"]
            if not isinstance(obj, h5py.Dataset) or matlab_class(obj) != "cell":
                found = matlab_class(obj) or ("group" if not isinstance(obj, h5py.Dataset) else "numeric matrix")
                raise DataFormatError(path, f"expected a cell array {{dataset id, vehicle id}}, found a {found}",
                                      field="tracks")
            cells: dict = {}
            if not obj.attrs.get("MATLAB_empty", 0):
                refs = np.asarray(obj[()])
                if refs.ndim != 2 or h5py.check_ref_dtype(obj.dtype) is None:
                    raise DataFormatError(path, f"expected a 2-D cell array, found shape {refs.shape}", field="tracks")
                for (j, i), ref in np.ndenumerate(refs):  # stored transposed: (vehicle, dataset)
                    if not ref:
                        continue
                    target = f[ref]
                    if isinstance(target, h5py.Dataset) and target.attrs.get("MATLAB_empty", 0):
                        continue
                    cells[(i + 1, j + 1)] = numeric(target, f"tracks{{{i + 1},{j + 1}}}").astype(np.float64)
            out["tracks"] = cells
    return out, "v7.3"


def read_mat_file(path: str | os.PathLike) -> MatContents:
    """Read ``traj`` and ``tracks`` from a v5 or v7.3 file and check their types and shapes."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such .mat file")
    if h5py.is_hdf5(path):
        try:
            raw, version = _read_v73(path)
        except (OSError, RuntimeError, KeyError) as err:
            raise DataFormatError(path, f"truncated or corrupt MATLAB v7.3 (HDF5) file: {err}") from None
    else:
        raw, version = _read_v5(path)
    for name in ("traj", "tracks"):
        if name not in raw:
            raise DataFormatError(
                path, f"missing variable {name!r} (found {sorted(raw['names']) or 'no variables'}); "
                "expected the CS-LSTM/STDAN variables traj and tracks", field=name,
            )
    traj = _check_numeric_matrix(path, "traj", raw["traj"])
    if traj.size == 0:
        traj = traj.reshape(0, traj.shape[1] if traj.ndim == 2 and traj.shape[1] else 0)
    tracks = _cells_from_v5(path, raw["tracks"]) if version == "v5" else raw["tracks"]
    rows = {a.shape[0] for a in tracks.values()}
    if len(rows) > 1:
        by_rows = {r: next(k for k, a in tracks.items() if a.shape[0] == r) for r in sorted(rows)}
        detail = ", ".join(f"{r} rows (e.g. tracks{{{k[0]},{k[1]}}})" for r, k in by_rows.items())
        raise DataFormatError(path, f"tracks cells must all have the same number of rows, found {detail}",
                              field="tracks")
    return MatContents(path, version, traj, tracks, rows.pop() if rows else None)


def detect_layout(contents: MatContents, requested: str = "auto") -> Layout:
    """The layout of a file; ``requested`` (a name of :data:`LAYOUTS`) must agree with it."""
    width, rows = contents.traj.shape[1], contents.track_rows
    matches = [l for l in LAYOUTS.values() if l.traj_columns == width and rows in (None, l.track_rows)]
    if requested != "auto":
        if requested not in LAYOUTS:
            raise ValueError(f"dataset.layout: unknown layout {requested!r}; expected auto or one of {list(LAYOUTS)}")
        wanted = LAYOUTS[requested]
        if wanted not in matches:
            raise DataFormatError(
                contents.path, f"is not in the {requested} layout: traj has {width} columns and tracks cells "
                f"{rows if rows is not None else 'no'} rows; expected {wanted.traj_columns} and {wanted.track_rows}",
                field="traj" if width != wanted.traj_columns else "tracks",
            )
        return wanted
    if not matches:
        field = "traj" if width not in {l.traj_columns for l in LAYOUTS.values()} else "tracks"
        raise DataFormatError(
            contents.path, f"unknown layout: traj has {width} columns, tracks cells have "
            f"{rows if rows is not None else 'no'} rows; supported: {_describe_layouts()}", field=field,
        )
    return matches[0]  # an empty tracks variable leaves stdan and stdan4 apart only by name


def _check_traj(contents: MatContents, layout: Layout) -> None:
    path, traj = contents.path, contents.traj
    finite = np.isfinite(traj)
    if not finite.all():
        r, c = np.argwhere(~finite)[0]
        raise DataFormatError(path, f"expected finite numbers, found {traj[r, c]}", row=int(r) + 1,
                              field=f"traj column {c + 1}")

    def check(columns, ok, expected: str) -> None:
        block = traj[:, columns]
        bad = ~ok(block) | (block != np.round(block))
        if bad.any():
            r, c = np.argwhere(bad)[0]
            col = np.arange(traj.shape[1])[columns][c]
            name = TRAJ_COLUMN_NAMES.get(col, {layout.lat: "lateral maneuver", layout.lon: "longitudinal maneuver"}
                                         .get(col, "grid vehicle id"))
            raise DataFormatError(path, f"expected {expected}, found {traj[r, col]}", row=int(r) + 1,
                                  field=f"traj column {col + 1} ({name})")

    check(slice(0, 1), lambda b: (b >= 1) & (b <= np.iinfo(np.int16).max), "a dataset id 1..32767")
    check(slice(1, 2), lambda b: b >= 1, "a positive integer id")
    check(slice(2, 3), lambda b: b >= 0, "a non-negative integer frame")
    check(slice(layout.lat, layout.lat + 1), lambda b: (b >= 1) & (b <= 3), "1 (keep), 2 (left) or 3 (right)")
    check(slice(layout.lon, layout.lon + 1), lambda b: (b >= 1) & (b <= layout.lon_classes),
          f"an integer 1..{layout.lon_classes}")
    check(slice(layout.grid, layout.grid + GRID_CELLS), lambda b: b >= 0, "a vehicle id or 0")
    check(slice(1, 3), lambda b: b <= MAX_ID, f"an id or frame up to {MAX_ID}")
    check(slice(layout.grid, layout.grid + GRID_CELLS), lambda b: b <= MAX_ID, f"a vehicle id up to {MAX_ID}")
    lane = layout.traj_features["lane"]
    wide = np.flatnonzero((traj[:, lane] < 0) | (traj[:, lane] > MAX_LANE_ID))
    if wide.size:
        r = int(wide[0])
        raise DataFormatError(path, f"expected a lane id 0..{MAX_LANE_ID}, found {traj[r, lane]:.6g}", row=r + 1,
                              field=f"traj column {lane + 1} (lane)")
    order = np.lexsort((traj[:, 2], traj[:, 1], traj[:, 0]))
    key = traj[order][:, :3]
    dup = np.flatnonzero((key[1:] == key[:-1]).all(axis=1))
    if dup.size:
        first, second = sorted(order[dup[0]:dup[0] + 2])
        ds, vid, frame = traj[second, :3]
        raise DataFormatError(path, f"duplicate sample of vehicle {vid:.0f} (dataset {ds:.0f}) at frame {frame:.0f} "
                              f"(also row {first + 1}); expected one traj row per vehicle and frame",
                              row=int(second) + 1, field="traj")


def _check_tracks(contents: MatContents, scale: float) -> None:
    """Finite increasing integer frames without jumps beyond the file's span, finite positions
    without single-column outliers (``scale``: metres per file unit)."""
    if not contents.tracks:
        return
    keys = list(contents.tracks)
    arrays = [contents.tracks[k][:3] for k in keys]
    lengths = np.array([a.shape[1] for a in arrays])
    track = np.repeat(np.arange(len(keys)), lengths)
    column = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    frame, x, y = np.concatenate(arrays, axis=1) if arrays else np.zeros((3, 0))

    def fail(i: int, message: str) -> None:
        ds, vid = keys[track[i]]
        raise DataFormatError(contents.path, f"column {column[i] + 1}: {message}", field=f"tracks{{{ds},{vid}}}")

    finite = np.isfinite(frame) & np.isfinite(x) & np.isfinite(y)
    if not finite.all():
        fail(int(np.flatnonzero(~finite)[0]), "frame, x and y must be finite numbers")
    same = track[1:] == track[:-1]
    bad = np.flatnonzero((frame != np.round(frame)) | (frame < 0) | (frame > MAX_ID))
    if bad.size:
        fail(int(bad[0]), f"row 1 (frames) must hold increasing integers 0..{MAX_ID}, found {frame[bad[0]]:.6g}")
    back = np.flatnonzero(same & (np.diff(frame) <= 0))
    if back.size:
        fail(int(back[0]) + 1, "row 1 (frames) must hold increasing integers")
    span = frame_span(frame)
    jump = first_frame_jump(track, frame, span)
    if jump is not None:
        fail(jump, f"frame {frame[jump]:.0f} comes {frame[jump] - frame[jump - 1]:.0f} frames after frame "
             f"{frame[jump - 1]:.0f}, more than the file's tracks span ({span} frames); expected a typo-free frame")
    for name, values, (rate, margin) in (("x", x, POSITION_STEP_M["x"]), ("y", y, POSITION_STEP_M["y"])):
        hit = first_position_outlier(track, frame, values, rate / scale, margin / scale)
        if hit is not None:
            bad_i, other = hit
            fail(bad_i, f"{name} {values[bad_i]:.6g} at frame {frame[bad_i]:.0f} is implausibly far from "
                 f"{values[other]:.6g} at frame {frame[other]:.0f}; expected a change of at most {rate / scale:.4g} "
                 f"per second plus {margin / scale:.4g} (file units)")


# ---------------------------------------------------------------------------------------------
# Import


def split_files(paths: str | os.PathLike | Sequence | Mapping) -> dict[str, Path]:
    """Split name -> file: a mapping, a folder (TrainSet/ValSet/TestSet.mat, or one ``Train*``,
    ``Val*``, ``Test*`` file each) or a list of files named ``Train*`` / ``Val*`` / ``Test*``."""

    def split_of(p: Path) -> str:
        stem = p.stem.lower()
        for split in ("train", "val", "test"):
            if stem.startswith(split):
                return split
        raise ValueError(f"{p}: cannot tell its split from the name; expected a name starting with "
                         "Train, Val or Test (or give dataset.paths as {train: ..., val: ..., test: ...})")

    if isinstance(paths, Mapping):
        unknown = [k for k in paths if k not in SPLITS]
        if unknown:
            raise ValueError(f"dataset.paths: unknown split(s) {unknown}; expected {list(SPLITS)}")
        out = {k: Path(v) for k, v in paths.items()}
    elif isinstance(paths, (str, os.PathLike)) and Path(paths).is_dir():
        folder = Path(paths)
        out = {}
        for split, name in SPLIT_FILE_NAMES.items():
            exact = folder / f"{name}.mat"
            if exact.is_file():
                out[split] = exact
                continue
            found = [p for p in sorted(folder.glob("*.mat")) if p.stem.lower().startswith(split)]
            if len(found) > 1:
                raise ValueError(f"{folder}: several {split} files {[p.name for p in found]}; "
                                 "name them in dataset.paths as {train: ..., val: ..., test: ...}")
            if found:
                out[split] = found[0]
        if not out:
            raise FileNotFoundError(f"{folder}: no TrainSet.mat, ValSet.mat or TestSet.mat in this folder")
    else:
        items = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
        out = {}
        for p in map(Path, items):
            split = split_of(p)
            if split in out:
                raise ValueError(f"two {split} files: {out[split]} and {p}")
            out[split] = p
    if not out:
        raise ValueError("dataset.paths is empty: name the TrainSet/ValSet/TestSet .mat files or their folder")
    for p in out.values():
        if not p.is_file():
            raise FileNotFoundError(f"{p}: no such .mat file (dataset.paths)")
    return {s: out[s] for s in SPLITS if s in out}


def _common_layout(files: Mapping[str, str | os.PathLike], layouts: dict[str, Layout]) -> Layout:
    """The one layout of all split files (``layouts``: split -> detected layout, in split order)."""
    splits = list(layouts)
    if len({l.name for l in layouts.values()}) > 1:
        # the odd one out: unlike the layout most files share (train's when none is shared)
        names = [layouts[sp].name for sp in splits]
        reference = max(names, key=names.count) if len(set(names)) < len(names) else names[0]
        odd = next(sp for sp in splits if layouts[sp].name != reference)
        raise DataFormatError(files[odd], f"is in the {layouts[odd].name} layout, unlike the other split files ("
                              + ", ".join(f"{Path(files[sp]).name} {l.name}" for sp, l in layouts.items())
                              + "); expected one layout for every split")
    return layouts[splits[0]]


@dataclass(frozen=True)
class _TrackIndex:
    """Vehicle instances (split index, dataset id, vehicle id) as one sortable int64 key,
    ``((dataset id * id_span) + vehicle id) * 3 + split index``; ``held``: per split index, the
    sorted keys (split digit 0) of the tracks its file holds."""

    id_span: int
    held: dict[int, np.ndarray]


def _track_index(contents: dict[str, MatContents], lay: Layout) -> _TrackIndex:
    """The key coding of the files' vehicle instances and each file's track keys."""
    id_span = 1 + max([int(c.traj[:, [1] + list(range(lay.grid, lay.grid + GRID_CELLS))].max(initial=0))
                       for c in contents.values()] + [v for c in contents.values() for _, v in c.tracks])
    held = {SPLITS.index(s): np.array(sorted(_encode(id_span, d, v, 0) for d, v in c.tracks), dtype=np.int64)
            for s, c in contents.items()}
    return _TrackIndex(id_span, held)


def _encode(id_span: int, ds, vid, k) -> np.ndarray:
    """Keys (:class:`_TrackIndex`) of dataset ids ``ds``, vehicle ids ``vid`` and split index ``k`` (broadcast)."""
    return (np.asarray(ds, dtype=np.int64) * id_span + np.asarray(vid, dtype=np.int64)) * len(SPLITS) + k


def _has_track(index: _TrackIndex, k: int, pair_keys: np.ndarray) -> np.ndarray:
    """Whether the file of split index ``k`` holds the track of each key (split digit 0)."""
    keys = index.held[k]
    at = np.minimum(np.searchsorted(keys, pair_keys), max(keys.size - 1, 0))
    return (keys[at] == pair_keys) if keys.size else np.zeros(pair_keys.shape, dtype=bool)


def _search_order(s: str, splits: Sequence[str]) -> list[int]:
    """Split indices whose tracks resolve the grid ids of split ``s``'s file: its own first,
    then the other files' (train, val, test)."""
    return [SPLITS.index(s)] + [SPLITS.index(x) for x in splits if x != s]


def _neighbours(
    index: _TrackIndex, traj: np.ndarray, lay: Layout, search: list[int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Keys (split digit 0), holding split index (-1: no track anywhere) and occupancy, each
    (n, 39), of the grid cells of the ``traj`` rows (n, traj_columns); ids resolve in the split
    files in ``search`` order."""
    grid_ids = traj[:, lay.grid:lay.grid + GRID_CELLS].astype(np.int64)
    pair = _encode(index.id_span, traj[:, :1], grid_ids, 0)
    owner = np.full(grid_ids.shape, -1, dtype=np.int64)
    for o in search:
        open_ = (owner < 0) & (grid_ids > 0)
        owner[open_] = np.where(_has_track(index, o, pair[open_]), o, -1)
    return pair, owner, grid_ids > 0


def _chunks(contents: MatContents) -> list[slice]:
    """Slices of at most :data:`CHUNK_ROWS` traj rows covering the file's traj."""
    n_rows = contents.traj.shape[0]
    return [slice(i, i + CHUNK_ROWS) for i in range(0, n_rows, CHUNK_ROWS)]


def _referenced_keys(
    contents: dict[str, MatContents], index: _TrackIndex, lay: Layout
) -> tuple[np.ndarray, int]:
    """Sorted keys of the vehicle instances the samples refer to (targets and resolved grid
    neighbours), and the number of grid ids found in no file's tracks."""
    splits = list(contents)
    wanted: list[np.ndarray] = []
    unresolved = 0
    for s, c in contents.items():
        k = SPLITS.index(s)
        ds = c.traj[:, 0].astype(np.int64)
        vid = c.traj[:, 1].astype(np.int64)
        target = _encode(index.id_span, ds, vid, 0)
        missing = ~_has_track(index, k, target)
        if missing.any():
            r = int(np.flatnonzero(missing)[0])
            raise DataFormatError(c.path, f"sample of vehicle {vid[r]} (dataset {ds[r]}) has no track in "
                                  f"tracks{{{ds[r]},{vid[r]}}}", row=r + 1, field="traj")
        wanted.append(np.unique(target + k))
        for rows in _chunks(c):
            pair, owner, occupied = _neighbours(index, c.traj[rows], lay, _search_order(s, splits))
            unresolved += int((occupied & (owner < 0)).sum())
            wanted.append(np.unique((pair + owner)[owner >= 0]))
    keys = np.unique(np.concatenate(wanted)) if wanted else np.zeros(0, np.int64)
    return keys, unresolved


def _vehicle_tracks(
    contents: dict[str, MatContents], keys: np.ndarray, index: _TrackIndex, lay: Layout, scale: float
) -> dict[str, np.ndarray]:
    """The store's vehicles (one per key, V of them) and dense rows (R) from the tracks cells:
    ``veh_split``, ``veh_rec``, ``veh_id``, ``first``, ``num``, ``offset``, ``veh_class`` (V,);
    ``pos`` (R, 2) metres, ``feat`` (R, len(FEAT_COLUMNS)) (NaN where the tracks lack a feature),
    ``valid`` (R,)."""
    n = keys.size
    veh_split = (keys % len(SPLITS)).astype(np.int8)
    veh_rec = (keys // len(SPLITS) // index.id_span).astype(np.int16)
    veh_id = (keys // len(SPLITS) % index.id_span).astype(np.int64)
    arrays = [contents[SPLITS[k]].tracks[(int(d), int(v))].astype(np.float64, copy=False)
              for k, d, v in zip(veh_split, veh_rec, veh_id)]
    first = np.array([int(a[0, 0]) for a in arrays], dtype=np.int64)
    num = np.array([int(a[0, -1]) - int(a[0, 0]) + 1 for a in arrays], dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum(num)[:-1]]).astype(np.int64) if n else np.zeros(0, np.int64)
    total = int(num.sum())
    pos = np.zeros((total, 2), dtype=np.float64)
    feat = np.full((total, len(FEAT_COLUMNS)), np.nan, dtype=np.float32)
    feat[:, FEAT_COLUMNS.index("automation")] = 0
    valid = np.zeros(total, dtype=bool)
    veh_class = np.zeros(n, dtype=np.int8)
    for i, a in enumerate(arrays):
        rows = offset[i] + a[0].astype(np.int64) - first[i]
        pos[rows] = a[1:3].T * scale
        valid[rows] = True
        for name, r in lay.track_features.items():
            feat[rows, FEAT_COLUMNS.index(name)] = a[r] * (scale if name in SCALED_FEATURES else 1.0)
        if "vehicle_class" in lay.track_features:
            veh_class[i] = int(a[lay.track_features["vehicle_class"], 0])
    return {"veh_split": veh_split, "veh_rec": veh_rec, "veh_id": veh_id, "first": first, "num": num,
            "offset": offset, "pos": pos, "feat": feat, "valid": valid, "veh_class": veh_class}


def _sample_rows(
    c: MatContents, k: int, index: _TrackIndex, keys: np.ndarray, veh: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vehicle index, frame and dense row, each (S,), of the samples of file ``c`` (split index
    ``k``); every sample's frame must be in its track."""
    first, num, offset, valid = veh["first"], veh["num"], veh["offset"], veh["valid"]
    ds, vid, frame = (c.traj[:, i].astype(np.int64) for i in range(3))
    v = np.searchsorted(keys, _encode(index.id_span, ds, vid, k))
    rel = frame - first[v]
    inside = (rel >= 0) & (rel < num[v])
    ok = inside & valid[offset[v] + np.where(inside, rel, 0)]
    if not ok.all():
        r = int(np.flatnonzero(~ok)[0])
        raise DataFormatError(c.path, f"vehicle {vid[r]}'s track in tracks{{{ds[r]},{vid[r]}}} has no frame "
                              f"{frame[r]}", row=r + 1, field="traj")
    return v, frame, offset[v] + rel


def _fill_from_traj(
    c: MatContents, lay: Layout, scale: float, v: np.ndarray, rows: np.ndarray, veh: dict[str, np.ndarray]
) -> None:
    """Write into ``veh``'s ``feat`` (at dense ``rows``) and ``veh_class`` (of vehicles ``v``) the
    per-frame features the tracks lack, from the traj rows (each row tells its own frame)."""
    feat, veh_class = veh["feat"], veh["veh_class"]
    for name, col in lay.traj_features.items():
        if name not in lay.track_features:
            feat[rows, FEAT_COLUMNS.index(name)] = c.traj[:, col] * (scale if name in SCALED_FEATURES else 1.0)
    if "vehicle_class" not in lay.track_features and "vehicle_class" in lay.traj_features:
        veh_class[v] = c.traj[:, lay.traj_features["vehicle_class"]].astype(np.int8)


def _sample_grid(
    c: MatContents, index: _TrackIndex, keys: np.ndarray, lay: Layout, search: list[int]
) -> np.ndarray:
    """(S, 39) int32 store vehicle index of each grid cell's neighbour, -1 if empty or unresolved."""
    grid = np.full((c.traj.shape[0], GRID_CELLS), -1, dtype=np.int32)
    for rows in _chunks(c):
        pair, owner, _ = _neighbours(index, c.traj[rows], lay, search)
        grid[rows] = np.where(owner >= 0, np.searchsorted(keys, pair + np.maximum(owner, 0)), -1)
    return grid


def _maneuvers(c: MatContents, lay: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S,) int8 lateral, 2-class and 3-class longitudinal labels (0-based; lon3 -1 when the layout
    has 2 longitudinal classes)."""
    lat = c.traj[:, lay.lat].astype(np.int8) - 1
    lon_raw = c.traj[:, lay.lon].astype(np.int8) - 1
    if lay.lon_classes == 3:
        lon3, lon = lon_raw, (lon_raw == 1).astype(np.int8)
    else:
        lon3, lon = np.full(lon_raw.shape, -1, dtype=np.int8), lon_raw
    return lat, lon, lon3


def _concat(parts: dict[str, list[np.ndarray]], key: str, dtype, shape=(0,)) -> np.ndarray:
    """The per-file arrays of ``parts[key]`` joined, or an empty array of ``shape``."""
    return np.concatenate(parts[key]).astype(dtype) if parts[key] else np.zeros(shape, dtype)


def _import_meta(
    files: Mapping[str, str | os.PathLike], contents: dict[str, MatContents], lay: Layout, units: str,
    dataset: str, unresolved: int,
) -> dict:
    """``meta`` of an imported store (its ``summary`` is added once the store exists)."""
    splits = list(contents)
    missing = [name for name in ("speed", "accel", "lane", "vehicle_class") if name not in lay.track_features]
    return {
        "source": "mat",
        "dataset": dataset,
        "layout": lay.name,
        "files": {s: str(files[s]) for s in splits},
        "mat_version": {s: contents[s].version for s in splits},
        "units_in_files": units,
        "units": "metres, seconds; frames at 10 Hz",
        "settings": PreprocessSettings.default(detection_area=CSLSTM_AREA).to_dict(),
        "split": {
            "convention": "file",
            "description": "split of each sample from the file it came from (TrainSet/ValSet/TestSet); each "
            "file's tracks kept separate: a vehicle is one store vehicle per file holding its track",
            "restrict_neighbours_to_split": True,
        },
        "features_incomplete": {
            name: ("from traj rows only, NaN elsewhere" if name in lay.traj_features else "not in the layout: NaN")
            for name in missing
        },
        "sample_lon3": "from the file" if lay.lon_classes == 3
        else "unknown (-1): the layout has 2 longitudinal classes",
        "neighbours_without_track": unresolved,
    }


def import_mat(
    files: Mapping[str, str | os.PathLike], layout: str = "auto", units: str = "feet", dataset: str = "mat"
) -> SampleStore:
    """Read peer ``.mat`` split files into one sample store (see the module doc)."""
    if units not in UNIT_SCALE:
        raise ValueError(f"dataset.units must be one of {list(UNIT_SCALE)}, got {units!r}")
    scale = UNIT_SCALE[units]
    splits = [s for s in SPLITS if s in files]
    contents = {s: read_mat_file(files[s]) for s in splits}
    lay = _common_layout(files, {s: detect_layout(c, layout) for s, c in contents.items()})
    for c in contents.values():
        _check_traj(c, lay)
        _check_tracks(c, scale)

    index = _track_index(contents, lay)
    keys, unresolved = _referenced_keys(contents, index, lay)
    veh = _vehicle_tracks(contents, keys, index, lay, scale)
    parts: dict[str, list[np.ndarray]] = {name: [] for name in ("vehicle", "frame", "lat", "lon", "lon3", "grid")}
    for s, c in contents.items():
        v, frame, rows = _sample_rows(c, SPLITS.index(s), index, keys, veh)
        _fill_from_traj(c, lay, scale, v, rows, veh)
        grid = _sample_grid(c, index, keys, lay, _search_order(s, splits))
        lat, lon, lon3 = _maneuvers(c, lay)
        for key, value in zip(parts, (v, frame, lat, lon, lon3, grid)):
            parts[key].append(value)

    store = SampleStore(
        veh_recording=veh["veh_rec"],
        veh_id=veh["veh_id"],
        veh_offset=veh["offset"],
        veh_first_frame=veh["first"],
        veh_num_frames=veh["num"],
        veh_split=veh["veh_split"],
        veh_class=veh["veh_class"],
        veh_automation=np.zeros(keys.size, dtype=np.int8),
        pos=veh["pos"],
        feat=veh["feat"],
        valid=veh["valid"],
        sample_vehicle=_concat(parts, "vehicle", np.int32),
        sample_frame=_concat(parts, "frame", np.int64),
        sample_lat=_concat(parts, "lat", np.int8),
        sample_lon=_concat(parts, "lon", np.int8),
        sample_lon3=_concat(parts, "lon3", np.int8),
        sample_grid=_concat(parts, "grid", np.int32, (0, GRID_CELLS)),
    )
    store.meta = _import_meta(files, contents, lay, units, dataset, unresolved)
    store.meta["summary"] = summarize(store)
    return store


@dataclass
class MatSource:
    """Peer ``.mat`` files as a store source (:func:`import_mat`).

    ``paths``: a folder with TrainSet/ValSet/TestSet.mat, a list of files named Train*/Val*/Test*,
    or a mapping ``{train: ..., val: ..., test: ...}`` (any subset). ``layout``: ``auto`` or one of
    :data:`LAYOUTS`; ``units``: ``feet`` (CS-LSTM, STDAN) or ``metres``.
    """

    paths: str | Sequence[str] | Mapping[str, str]
    layout: str = "auto"
    units: str = "feet"
    name: str = "mat"

    def split_files(self) -> dict[str, Path]:
        return split_files(self.paths)

    def files(self) -> list[Path]:
        return list(self.split_files().values())

    def read_store(self) -> SampleStore:
        return import_mat(self.split_files(), layout=self.layout, units=self.units, dataset=self.name)


@dataclass
class MoCADSource(MatSource):
    """MoCAD as released by its authors (STDAN-like ``.mat`` files, 9- or 4-row tracks).

    The release does not state its length unit, so ``units`` must be given (``feet`` if the files
    went through the STDAN/HLTP scripts unchanged, ``metres`` otherwise).
    """

    units: str | None = None
    name: str = "mocad"

    def read_store(self) -> SampleStore:
        if self.units is None:
            raise ValueError("dataset.units: MoCAD's release does not state its unit; set dataset.units=feet or metres")
        if self.layout not in ("auto", "stdan", "stdan4"):
            raise ValueError(f"dataset.layout: MoCAD files are STDAN-like (stdan or stdan4), got {self.layout!r}")
        store = import_mat(self.split_files(), layout=self.layout, units=self.units, dataset=self.name)
        if store.meta["layout"] not in ("stdan", "stdan4"):
            raise DataFormatError(self.files()[0], f"is in the {store.meta['layout']} layout; MoCAD releases are "
                                  "STDAN-like (traj with 50 columns): use dataset=mat for other files")
        return store
