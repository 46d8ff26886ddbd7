"""A live scene: the model inputs of every vehicle around, at one time, from their recent tracks.

A planner holds the recent tracks of the vehicles around it, not a sample store. The
:class:`SceneBuilder` turns them into one batch of the contract (:mod:`gava_lab.data.batch`), one
row per target vehicle, exactly as preprocessing (:mod:`gava_lab.data.preprocess`) and the
DataModule (:class:`~gava_lab.data.datamodule.StoreBatches`) build a sample: the same history
frames, the same detection-area grid (a neighbour in the cell ``cells_behind + round(dy /
cell_m)`` of its lane offset, the larger vehicle id winning a shared cell, the target's own cell
empty), the same float32 arithmetic, so the inputs equal the store's bit for bit
(``tests/test_live_scene.py``).

Tracks are a table (a pandas DataFrame or a mapping of equal-length 1-D arrays), one row per
vehicle and time, in the track table's convention (:mod:`gava_lab.data.tracks`: what the NGSIM
reader makes of NGSIM's columns and the highD reader of highD's), in metres:

===============  ==========================================================================
column           meaning
===============  ==========================================================================
id               vehicle id, an integer >= 0
time             seconds, on the 10 Hz grid of the data (multiples of 0.1 s)
x, y             lateral position (to the right of the direction of travel) and longitudinal
                 position (along it) of the front centre, metres in a local frame (within
                 100 km of its origin: positions become float32, as in the store)
lane             lane number, 1 = the leftmost lane (an integer)
speed            m/s along the path, as measured at that time
accel            m/s^2 (when the run's features name it)
vehicle_class    1 motorcycle, 2 car, 3 truck (when the features name it)
automation       0 human, 1 ACC, 2 CACC (optional, 0 when absent)
===============  ==========================================================================

Other columns are ignored; only the rows of the last 3 s (the history) are read. A vehicle with a
missing time between then and ``t`` has its track split there, as preprocessing splits tracks at
missing frames. Every problem is a one-line :class:`~gava_lab.data.scene_checks.SceneError`
naming the column.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from gava_lab.data.batch import check_features
from gava_lab.data.ngsim_format import FRAME_RATE_HZ
from gava_lab.data.pipeline import settings_from_config
from gava_lab.data.preprocess import matlab_round
from gava_lab.data.scene_checks import MAX_SPEED_MS, MAX_STATE_MAGNITUDE, SceneError
from gava_lab.data.settings import PreprocessSettings

REQUIRED_COLUMNS = ("id", "time", "x", "y", "lane", "speed")
# a time this far from the 10 Hz grid (in frames) is refused rather than rounded
GRID_TOLERANCE_FRAMES = 1e-3
# the largest |x|, |y| taken: metres of a local frame (NGSIM's Local_X / Local_Y), not UTM
MAX_LOCAL_M = 1e5


@dataclass
class LiveScene:
    """The targets of one time: ``ids`` (B,) int64 vehicle ids, ``batch`` the model inputs of the
    contract (hist (B, T_h, F), hist_mask, nbrs (B, G, T_h, F), nbrs_mask, nbrs_cell_mask,
    nbrs_automation, speed (B,), automation (B,)), ``origin`` (B, 2) float64 each target's x, y at
    ``time`` (the origin of its inputs and outputs), ``time`` in seconds."""

    ids: np.ndarray
    batch: dict[str, torch.Tensor]
    origin: np.ndarray
    time: float


def _column(tracks: Any, name: str) -> np.ndarray:
    try:
        values = np.asarray(tracks[name])
    except (KeyError, IndexError):
        raise SceneError(f"tracks.{name}", "missing", f"a column {name!r} (gava_lab.data.live)") from None
    if values.ndim != 1 or values.dtype.kind not in "iuf":
        raise SceneError(f"tracks.{name}", f"shape {values.shape}, dtype {values.dtype}", "a 1-D numeric column")
    if values.dtype.kind == "f" and not np.isfinite(values).all():
        bad = values[~np.isfinite(values)][0]
        raise SceneError(f"tracks.{name}", f"{bad} in row {int(np.flatnonzero(~np.isfinite(values))[0])}",
                         "finite values")
    return values


def _integers(name: str, values: np.ndarray) -> np.ndarray:
    if values.dtype.kind == "f" and (values != np.round(values)).any():
        row = int(np.flatnonzero(values != np.round(values))[0])
        raise SceneError(f"tracks.{name}", f"{values[row]:g} in row {row}", "whole numbers")
    return values.astype(np.int64)


def _in_range(name: str, values: np.ndarray, low: float, high: float, expected: str) -> None:
    bad = np.flatnonzero((values < low) | (values > high))
    if bad.size:
        raise SceneError(f"tracks.{name}", f"{values[bad[0]]:g} in row {int(bad[0])}", expected)


@dataclass(frozen=True)
class SceneBuilder:
    """Live scenes for a run's preprocessing (history length ``t_h``, step ``d_s``, detection
    area) and features (x, y first)."""

    settings: PreprocessSettings
    features: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", check_features(self.features))

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> "SceneBuilder":
        """The builder of a run's config (``preprocessing``, ``data.features``)."""
        return cls(settings_from_config(cfg.get("preprocessing")), tuple(cfg["data"]["features"]))

    @property
    def hist_offsets(self) -> np.ndarray:
        """(T_h,) frames of the history relative to the present, oldest first (StoreBatches')."""
        return np.arange(-self.settings.t_h, 1, self.settings.d_s, dtype=np.int64)

    def columns(self) -> tuple[str, ...]:
        """The columns :meth:`build` reads (automation is optional)."""
        return (*REQUIRED_COLUMNS, *(f for f in self.features[2:] if f not in REQUIRED_COLUMNS))

    def build(self, tracks: Any, time: float, ids: Iterable[int] | None = None,
              neighbour_ids: Iterable[int] | None = None) -> LiveScene:
        """The model inputs at ``time`` (seconds) of every vehicle present then with a full
        history (3 s without a missing time), in id order, or of ``ids`` in their order (each
        must have one).
        ``neighbour_ids``: the vehicles that may be neighbours (None: all); a cell whose occupant
        is not among them stays empty, as the store's split restriction leaves it."""
        now = self._frame(np.asarray([time], dtype=np.float64), "time")[0]
        rows = self._rows(tracks, now)
        vid, frame = rows["id"], rows["frame"]
        order = np.lexsort((frame, vid))
        rows = {k: v[order] for k, v in rows.items()}
        vid, frame = rows["id"], rows["frame"]
        repeated = np.flatnonzero((vid[1:] == vid[:-1]) & (frame[1:] == frame[:-1]))
        if repeated.size:
            i = repeated[0]
            raise SceneError("tracks.time", f"vehicle {vid[i]} has two rows at {frame[i] / FRAME_RATE_HZ:g} s",
                             "one row per vehicle and time")
        # the vehicles present now, each with the frames of its track back to its last gap
        present = np.flatnonzero(frame == now)
        alive = vid[present]
        first = self._first_frames(vid, frame, present)
        chosen = self._targets(alive, first, now, ids)
        grid = self._grid(rows, present, chosen)  # (B, G) index into alive, -1 empty
        if neighbour_ids is not None:
            allowed = np.isin(alive, np.asarray(list(neighbour_ids), dtype=np.int64))
            grid = np.where((grid >= 0) & allowed[np.maximum(grid, 0)], grid, -1)
        batch = self._inputs(rows, present, first, chosen, grid, now)
        origin = np.stack([rows["x"][present[chosen]], rows["y"][present[chosen]]], 1)
        return LiveScene(alive[chosen], batch, origin, now / FRAME_RATE_HZ)

    # -- reading ------------------------------------------------------------------------------

    def _frame(self, seconds: np.ndarray, key: str) -> np.ndarray:
        """Seconds -> 10 Hz frames; ``key`` names the values in an error (``tracks.time``: with
        the row)."""
        frames = seconds * FRAME_RATE_HZ
        rounded = np.rint(frames)
        off = np.flatnonzero(~(np.abs(frames - rounded) <= GRID_TOLERANCE_FRAMES))  # NaN too
        if off.size:
            where = f" in row {int(off[0])}" if key.startswith("tracks.") else ""
            raise SceneError(key, f"{seconds[off[0]]:g} s{where} is off the {FRAME_RATE_HZ} Hz grid",
                             f"times at multiples of {1 / FRAME_RATE_HZ:g} s (the data's frames)")
        return rounded.astype(np.int64)

    def _rows(self, tracks: Any, now: int) -> dict[str, np.ndarray]:
        """Every column checked (an error names the table's row), then the rows of the history
        window ``now - t_h .. now`` as arrays: id, frame, x, y (float64), lane, automation
        (int64) and each other feature (as given; float32 when the inputs are made)."""
        if not isinstance(tracks, Mapping) and not hasattr(tracks, "columns"):
            raise SceneError("tracks", f"a {type(tracks).__name__}", "a table (DataFrame or dict of columns)")
        columns = {"frame": self._frame(_column(tracks, "time").astype(np.float64), "tracks.time")}
        names = list(self.columns())
        if "automation" in (tracks.columns if hasattr(tracks, "columns") else tracks) and "automation" not in names:
            names.append("automation")
        for name in names:
            columns[name] = _column(tracks, name)
            if columns[name].shape[0] != columns["frame"].shape[0]:
                raise SceneError(f"tracks.{name}", f"{columns[name].shape[0]} rows",
                                 f"{columns['frame'].shape[0]} rows like tracks.time")
        columns["id"] = _integers("id", columns["id"])
        _in_range("id", columns["id"], 0, 2**31 - 1, "vehicle ids 0 .. 2^31 - 1")
        columns["lane"] = _integers("lane", columns["lane"])
        _in_range("lane", columns["lane"], 1, 30, "lane numbers 1 (leftmost) .. 30")
        for name in ("x", "y"):
            columns[name] = columns[name].astype(np.float64)
            _in_range(name, columns[name], -MAX_LOCAL_M, MAX_LOCAL_M, f"a local frame, |{name}| <= {MAX_LOCAL_M:g} "
                      "m (positions become float32, as in the store: 8 mm at 100 km)")
        _in_range("speed", columns["speed"], 0, MAX_SPEED_MS, f"speeds in [0, {MAX_SPEED_MS:g}] m/s")
        if "accel" in columns:
            _in_range("accel", columns["accel"], -MAX_STATE_MAGNITUDE, MAX_STATE_MAGNITUDE,
                      f"values within +-{MAX_STATE_MAGNITUDE:g}")
        if "automation" in columns:
            columns["automation"] = _integers("automation", columns["automation"])
            _in_range("automation", columns["automation"], 0, 2, "automation codes 0 human, 1 ACC, 2 CACC")
        else:
            columns["automation"] = np.zeros(columns["id"].shape[0], dtype=np.int64)
        window = (columns["frame"] >= now - self.settings.t_h) & (columns["frame"] <= now)
        return {name: values[window] for name, values in columns.items()}

    def _first_frames(self, vid: np.ndarray, frame: np.ndarray, present: np.ndarray) -> np.ndarray:
        """(V,) first frame of the gap-free track piece that holds each present row: rows are
        sorted by (id, frame), so the piece is the run of consecutive frames ending there."""
        new = np.ones(vid.shape[0], dtype=bool)
        new[1:] = (vid[1:] != vid[:-1]) | (frame[1:] != frame[:-1] + 1)
        piece_start = np.maximum.accumulate(np.where(new, np.arange(vid.shape[0]), 0))
        return frame[piece_start[present]]

    def _targets(self, alive: np.ndarray, first: np.ndarray, now: int, ids: Iterable[int] | None) -> np.ndarray:
        """Indices into the present vehicles of the targets, in id order."""
        full = now - first >= self.settings.t_h
        if ids is None:
            return np.flatnonzero(full)
        wanted = np.asarray(list(ids), dtype=np.int64)
        at = np.searchsorted(alive, wanted)
        for vehicle, i in zip(wanted, at):
            if i >= alive.size or alive[i] != vehicle:
                raise SceneError("ids", f"vehicle {vehicle} has no row at {now / FRAME_RATE_HZ:g} s",
                                 "ids of vehicles present at the time asked")
            if not full[i]:
                raise SceneError("ids", f"vehicle {vehicle} has {(now - first[i]) / FRAME_RATE_HZ:g} s of track",
                                 f"{self.settings.t_h / FRAME_RATE_HZ:g} s without a missing time")
        return at

    # -- the grid and the inputs ---------------------------------------------------------------

    def _grid(self, rows: dict[str, np.ndarray], present: np.ndarray, chosen: np.ndarray) -> np.ndarray:
        """(B, G) index into the present vehicles of each cell's occupant, -1 if empty: the
        neighbours of preprocessing's grid (:func:`gava_lab.data.preprocess._grid`)."""
        area = self.settings.detection_area
        behind, ahead, k = area.reach_behind_m, area.reach_ahead_m, area.lanes_each_side
        lane, y, vid = rows["lane"][present], rows["y"][present], rows["id"][present]
        offset = lane[None, :] - lane[chosen, None]  # (B, V) lane offset of each vehicle from each target
        dy = y[None, :] - y[chosen, None]
        keep = (np.abs(offset) <= k) & (dy > -behind) & (dy < ahead)
        keep &= (offset != 0) | ((dy != 0) & (vid[None, :] != vid[chosen, None]))
        cell = (offset + k) * area.n_rows + matlab_round((dy + behind) / area.cell_m).astype(np.int64)
        keep &= cell != area.ego_cell
        target, other = np.nonzero(keep)
        occupant = np.full((chosen.size, area.n_cells), -1, dtype=np.int64)
        np.maximum.at(occupant, (target, cell[target, other]), vid[other])  # the larger id wins a cell
        index = np.searchsorted(vid, np.maximum(occupant, 0))
        return np.where(occupant >= 0, index, -1)

    def _inputs(self, rows: dict[str, np.ndarray], present: np.ndarray, first: np.ndarray, chosen: np.ndarray,
                grid: np.ndarray, now: int) -> dict[str, torch.Tensor]:
        """The batch of the targets ``chosen`` with their neighbours ``grid``, by StoreBatches'
        arithmetic: float32 states, x, y minus the target's present x, y at the valid steps."""
        offsets = self.hist_offsets
        frames = now + offsets  # (T_h,)
        # each present vehicle's rows at the history frames (within its gap-free piece)
        ok = (frames[None, :] >= first[:, None])  # (V, T_h): frames before the piece are invalid
        row = present[:, None] + (frames[None, :] - now)
        row = np.where(ok, row, 0)
        table = np.stack([rows["x"].astype(np.float32), rows["y"].astype(np.float32),
                          *(rows[f].astype(np.float32) for f in self.features[2:])], 1)
        states = np.where(ok[..., None], table[row], np.float32(0))  # (V, T_h, C)
        automation = rows["automation"][present]

        def relative(block: np.ndarray, valid: np.ndarray, ref: np.ndarray) -> np.ndarray:
            shift = np.zeros((ref.shape[0], 1, block.shape[-1]), dtype=np.float32)
            shift[:, 0, :2] = ref
            block = block.copy()
            block -= shift * valid[..., None]
            return block

        b, g, t_h, c = chosen.size, grid.shape[1], offsets.size, table.shape[1]
        ref = table[present[chosen], :2]  # (B, 2)
        hist = relative(states[chosen], ok[chosen], ref)
        cell = np.flatnonzero(grid >= 0)
        sample_of, nbr = cell // g, grid.ravel()[cell]
        nbrs = np.zeros((b * g, t_h, c), dtype=np.float32)
        nbr_ok = np.zeros((b * g, t_h), dtype=bool)
        nbrs[cell] = relative(states[nbr], ok[nbr], ref[sample_of])
        nbr_ok[cell] = ok[nbr]
        nbr_automation = np.full(b * g, -1, dtype=np.int64)
        nbr_automation[cell] = automation[nbr]
        return {
            "hist": torch.from_numpy(hist),
            "hist_mask": torch.from_numpy(np.ascontiguousarray(ok[chosen])),
            "nbrs": torch.from_numpy(nbrs.reshape(b, g, t_h, c)),
            "nbrs_mask": torch.from_numpy(nbr_ok.reshape(b, g, t_h)),
            "nbrs_cell_mask": torch.from_numpy(nbr_ok.all(-1).reshape(b, g)),
            "nbrs_automation": torch.from_numpy(nbr_automation.reshape(b, g)),
            "speed": torch.from_numpy(rows["speed"][present[chosen]].astype(np.float32)),
            "automation": torch.from_numpy(automation[chosen]),
        }
