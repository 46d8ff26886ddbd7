"""The preprocessed sample store: dense per-vehicle tracks plus a sample table.

This is what the cache holds and what the DataModule indexes. Nothing per-sample is
materialised beyond one row of :attr:`SampleStore.grid` (39 neighbour indices): histories are
gathered at batch time by index arithmetic into the dense track arrays.

Vehicles (V of them, ordered by ``(recording, vehicle_id)``):
    ``veh_recording`` (V,) int16, ``veh_id`` (V,) int64 id within the recording,
    ``veh_offset`` (V,) int64 first row of the vehicle in the dense arrays,
    ``veh_first_frame`` (V,) int64, ``veh_num_frames`` (V,) int64 (last - first + 1),
    ``veh_split`` (V,) int8 (0 train, 1 val, 2 test), ``veh_class`` (V,) int8,
    ``veh_automation`` (V,) int8.
Dense rows (R = sum of ``veh_num_frames``; row ``veh_offset[v] + frame - veh_first_frame[v]``):
    ``pos`` (R, 2) float64 absolute x, y in metres; ``feat`` (R, 5) float32 speed, accel,
    lane, vehicle_class, automation; ``valid`` (R,) bool (False in gaps of a track).
Samples (S):
    ``sample_vehicle`` (S,) int32 vehicle index, ``sample_frame`` (S,) int64,
    ``sample_lat`` (S,) int8 (0 keep, 1 left, 2 right),
    ``sample_lon`` (S,) int8 (0 normal, 1 braking),
    ``sample_lon3`` (S,) int8 (0 normal, 1 braking, 2 accelerating; STDAN),
    ``sample_grid`` (S, 39) int32 vehicle index of each grid cell's occupant, -1 if empty.
``meta``: JSON-serialisable settings, input hash, split convention, units and counts.

On disk a store is a directory of ``<array>.npy`` files, ``meta.json`` and, written last,
``complete.json`` (each array's shape and dtype): a directory without it, or whose arrays do not
match it, is incomplete and never loaded (:func:`incomplete_reason`).

Sources that lack a quantity mark it unknown rather than invent it: NaN in ``feat`` (the
CS-LSTM ``.mat`` layout has no speed, acceleration or class), ``veh_class`` 0, ``sample_lon3``
-1 (no 3-class labels); ``meta["features_incomplete"]`` lists them. The DataModule fills
unknown speed/acceleration causally from positions and refuses other unknown features.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

META_FILE = "meta.json"
COMPLETE_FILE = "complete.json"  # written last: array names, shapes and dtypes
TMP_INFIX = ".tmp-"
FEAT_COLUMNS = ("speed", "accel", "lane", "vehicle_class", "automation")
SPLITS = ("train", "val", "test")


@dataclass
class SampleStore:
    veh_recording: np.ndarray
    veh_id: np.ndarray
    veh_offset: np.ndarray
    veh_first_frame: np.ndarray
    veh_num_frames: np.ndarray
    veh_split: np.ndarray
    veh_class: np.ndarray
    veh_automation: np.ndarray
    pos: np.ndarray
    feat: np.ndarray
    valid: np.ndarray
    sample_vehicle: np.ndarray
    sample_frame: np.ndarray
    sample_lat: np.ndarray
    sample_lon: np.ndarray
    sample_lon3: np.ndarray
    sample_grid: np.ndarray
    meta: dict = field(default_factory=dict)

    @classmethod
    def array_names(cls) -> list[str]:
        return [f.name for f in fields(cls) if f.name != "meta"]

    @property
    def num_samples(self) -> int:
        return int(self.sample_vehicle.shape[0])

    @property
    def num_vehicles(self) -> int:
        return int(self.veh_id.shape[0])

    def sample_split(self) -> np.ndarray:
        """(S,) int8 split of each sample (the split of its target vehicle)."""
        return self.veh_split[self.sample_vehicle]

    def row_of(self, vehicle: np.ndarray, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dense row of (vehicle, frame) pairs and whether it exists and is valid.

        Shapes broadcast; ``vehicle`` may hold -1 (no vehicle), which is reported invalid.
        """
        vehicle = np.asarray(vehicle)
        safe = np.where(vehicle >= 0, vehicle, 0)
        rel = np.asarray(frame) - self.veh_first_frame[safe]
        inside = (vehicle >= 0) & (rel >= 0) & (rel < self.veh_num_frames[safe])
        row = self.veh_offset[safe] + np.where(inside, rel, 0)
        return row, inside & self.valid[row]

    def save(self, directory: str | os.PathLike) -> Path:
        """Write atomically: into a temporary sibling directory, completion marker last, then
        swap it into place by renames (an old store is moved aside first and deleted after)."""
        directory = Path(directory)
        directory.parent.mkdir(parents=True, exist_ok=True)
        tmp = directory.parent / f".{directory.name}{TMP_INFIX}{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
        try:
            manifest = {}
            for name in self.array_names():
                array = np.ascontiguousarray(getattr(self, name))
                np.save(tmp / f"{name}.npy", array)
                manifest[name] = {"shape": list(array.shape), "dtype": array.dtype.str}
            (tmp / META_FILE).write_text(json.dumps(self.meta, indent=2, sort_keys=True))
            _fsync_dir_files(tmp)
            (tmp / COMPLETE_FILE).write_text(json.dumps(manifest, indent=2, sort_keys=True))
            _swap_into_place(tmp, directory)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return directory

    @classmethod
    def load(cls, directory: str | os.PathLike, mmap: bool = True) -> "SampleStore":
        directory = Path(directory)
        problem = incomplete_reason(directory)
        if problem is not None:
            raise FileNotFoundError(f"{directory}: not a complete sample store ({problem}); "
                                    "preprocess again (gava-lab preprocess force=true)")
        arrays = {
            name: np.load(directory / f"{name}.npy", mmap_mode="r" if mmap else None)
            for name in cls.array_names()
        }
        return cls(**arrays, meta=json.loads((directory / META_FILE).read_text()))


def _fsync_dir_files(directory: Path) -> None:
    """Flush the files of ``directory`` to disk, so the completion marker never precedes them."""
    for path in directory.iterdir():
        with open(path, "rb") as fh:
            os.fsync(fh.fileno())


def _swap_into_place(tmp: Path, directory: Path) -> None:
    """Rename ``tmp`` onto ``directory``; an existing store is renamed aside first (a name that
    :func:`leftover_dirs` recognises, so a kill between the renames leaves nothing trusted)."""
    aside = None
    if directory.exists():
        aside = directory.parent / f".{directory.name}{TMP_INFIX}old-{uuid.uuid4().hex[:8]}"
        os.replace(directory, aside)
    try:
        os.replace(tmp, directory)
    except BaseException:
        if aside is not None and not directory.exists():
            os.replace(aside, directory)  # put the old store back
        raise
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def incomplete_reason(directory: str | os.PathLike) -> str | None:
    """None if ``directory`` holds a complete store: its completion marker, ``meta.json`` and
    every array with the shape and dtype the marker records; else what is wrong."""
    directory = Path(directory)
    if not directory.is_dir():
        return "no such directory"
    marker = directory / COMPLETE_FILE
    if not marker.is_file():
        return f"no {COMPLETE_FILE}: its writing was interrupted or it predates completion markers"
    if not (directory / META_FILE).is_file():
        return f"no {META_FILE}"
    try:
        manifest = json.loads(marker.read_text())
    except ValueError:
        return f"{COMPLETE_FILE} is not valid JSON"
    for name in SampleStore.array_names():
        path = directory / f"{name}.npy"
        if name not in manifest:
            return f"{COMPLETE_FILE} does not list {name}"
        if not path.is_file():
            return f"{path.name} is missing"
        try:
            array = np.load(path, mmap_mode="r")
        except (ValueError, OSError) as err:
            return f"{path.name} is unreadable ({err})"
        expected = manifest[name]
        if list(array.shape) != expected["shape"] or array.dtype.str != expected["dtype"]:
            return (f"{path.name} holds {array.dtype.str} {list(array.shape)}, expected "
                    f"{expected['dtype']} {expected['shape']}")
    return None


def leftover_dirs(cache_root: str | os.PathLike) -> dict[str, list[Path]]:
    """Temporary directories of interrupted writes in ``cache_root``, by store name."""
    out: dict[str, list[Path]] = {}
    for path in Path(cache_root).glob(f".*{TMP_INFIX}*"):
        if path.is_dir():
            out.setdefault(path.name[1:].split(TMP_INFIX)[0], []).append(path)
    return out
