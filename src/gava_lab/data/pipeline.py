"""From a dataset config to a cached sample store: read, preprocess, cache atomically.

The cache directory is keyed by a hash of the raw input files' contents, the reader settings
and the preprocessing settings, so a change of either builds a new store. A store is written to
a temporary directory, completion marker last, and renamed into place (``force=true`` builds
beside the old store and swaps); a store without a complete marker is rebuilt, never used.
Each run first removes what interrupted runs left: temporary ``.*.tmp-*`` directories and the
lock files of stores that do not exist, each only while holding that store's lock.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock, Timeout
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from gava_lab.data.preprocess import build_store, matlab_round
from gava_lab.data.errors import DataFormatError
from gava_lab.data.settings import PREPROCESS_VERSION, PreprocessSettings
from gava_lab.data.store import SPLITS, SampleStore, incomplete_reason, leftover_dirs
from gava_lab.data.summary import format_summary, summarize

log = logging.getLogger(__name__)

# Dataset config keys that locate inputs rather than change what is read from them.
_LOCATION_KEYS = {"_target_", "paths", "path", "out_dir", "simulation", "name"}


def file_digest(path: Path, chunk: int = 1 << 22) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def settings_from_config(node: Any) -> PreprocessSettings:
    values = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node or {})
    if "split_fractions" in values:
        values["split_fractions"] = tuple(values["split_fractions"])
    return PreprocessSettings.default(**values)


def cache_key(files: list[Path], reader_settings: dict, settings: PreprocessSettings) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(file_digest(f).encode())
    h.update(json.dumps(reader_settings, sort_keys=True, default=str).encode())
    h.update(json.dumps(settings.to_dict(), sort_keys=True).encode())
    h.update(str(PREPROCESS_VERSION).encode())
    return h.hexdigest()


def _lock(cache_root: Path, store_name: str, timeout: float = -1) -> FileLock:
    return FileLock(str(cache_root / f".{store_name}.lock"), timeout=timeout)


def clean_cache(cache_root: Path) -> list[Path]:
    """Remove leftovers of interrupted runs: temporary directories, and lock files of stores
    that do not exist. Each store's are removed only while its lock is free (taken with timeout
    0), so a build in progress elsewhere is never touched. Returns what was removed."""
    removed: list[Path] = []
    names = set(leftover_dirs(cache_root))
    names |= {p.name[1:-len(".lock")] for p in cache_root.glob(".*.lock") if not (cache_root / p.name[1:-5]).is_dir()}
    for name in sorted(names):
        lock = _lock(cache_root, name, timeout=0)
        try:
            lock.acquire()
        except Timeout:
            continue
        try:
            for tmp in leftover_dirs(cache_root).get(name, []):
                shutil.rmtree(tmp, ignore_errors=True)
                removed.append(tmp)
            if not (cache_root / name).exists():
                Path(lock.lock_file).unlink(missing_ok=True)  # unlinked while held: no waiter can be on it
                removed.append(Path(lock.lock_file))
        finally:
            lock.release()
    if removed:
        log.info("removed %d leftover(s) of interrupted runs from %s", len(removed), cache_root)
    return removed


def prepare_store(cfg: DictConfig, force: bool = False, progress: bool = True) -> Path:
    """Return the directory of the sample store for ``cfg.dataset`` + ``cfg.preprocessing``,
    building it if no valid cache exists."""
    source = instantiate(cfg.dataset, _convert_="partial")
    name = getattr(source, "name", None) or type(source).__name__.lower()
    settings = settings_from_config(cfg.get("preprocessing"))
    files = source.files()
    dataset_cfg = OmegaConf.to_container(cfg.dataset, resolve=True)
    reader_settings = {k: v for k, v in dataset_cfg.items() if k not in _LOCATION_KEYS}
    key = cache_key(files, reader_settings, settings)
    cache_root = Path(cfg.paths.data_dir) / "cache"
    store_dir = cache_root / f"{name}-{key[:16]}"
    cache_root.mkdir(parents=True, exist_ok=True)
    clean_cache(cache_root)
    lock = _lock(cache_root, store_dir.name)
    with lock:
        problem = incomplete_reason(store_dir)
        if not force and problem is None:
            log.info("using cached sample store %s", store_dir)
            return store_dir
        if store_dir.exists() and problem is not None:
            log.warning("sample store %s is incomplete (%s): rebuilding it", store_dir, problem)
        log.info("preprocessing %s into %s", [str(f) for f in files], store_dir)
        try:
            if hasattr(source, "read_store"):
                store = source.read_store()
            else:
                store = build_store(source.read(), settings, progress=progress)
            check_usable(store, files, missing_files(source))
            store.meta.update(
                {
                    "dataset": name,
                    "inputs": [{"file": f.name, "sha256": file_digest(f)} for f in files],
                    "reader_settings": reader_settings,
                    "cache_key": key,
                }
            )
            store.save(store_dir)
        except BaseException:
            if not store_dir.exists():
                Path(lock.lock_file).unlink(missing_ok=True)  # no store: the lock file is stale
            raise
    return store_dir


def missing_files(source) -> list[str]:
    """The splits a source that names one file per split (``dataset=mat``) has no file for."""
    if not hasattr(source, "split_files"):
        return []
    return [s for s in SPLITS if s not in source.split_files()]


def check_usable(store: SampleStore, files: list[Path], missing: list[str] = ()) -> None:
    """Refuse a store without train, validation or test samples (test only, for the
    ``test_only`` split), saying why, before it is cached (a run on it would train and then fail
    at its test; ``missing``: splits without a file)."""
    counts = np.bincount(np.asarray(store.sample_split()), minlength=len(SPLITS))
    convention = store.meta.get("split", {}).get("convention")
    needed = ("test",) if convention == "test_only" else SPLITS
    empty = [split for split, n in zip(SPLITS, counts) if n == 0 and split in needed]
    if not empty:
        return
    if missing:
        names = {"train": "TrainSet.mat", "val": "ValSet.mat", "test": "TestSet.mat"}
        raise DataFormatError(
            ", ".join(str(f) for f in files),
            f"no {' / '.join(empty)} samples ({counts[0]} train, {counts[1]} val, {counts[2]} test): no "
            f"{' or '.join(names[s] for s in missing)} given; expected a file for each of train, val and test",
        )
    s = store.meta.get("settings", {})
    # the split explains empty splits only where there are samples to split
    band = empty_id_band(store, s.get("split_fractions")) if convention == "vehicle_id" and sum(counts) else None
    if band is not None:
        raise DataFormatError(
            ", ".join(str(f) for f in files),
            f"no {' / '.join(empty)} samples ({counts[0]} train, {counts[1]} val, {counts[2]} test): {band}; expected "
            "vehicle ids spread over each recording's range: give preprocessing.split=rows (consecutive sample rows), "
            "or score a trained model on every vehicle with gava-lab eval use_run_data=false (preprocessing.split="
            "test_only)",
        )
    need = s.get("t_h", 30) + s.get("d_s", 2)
    longest = int(np.max(store.veh_num_frames, initial=0))
    raise DataFormatError(
        ", ".join(str(f) for f in files),
        f"no {' / '.join(empty)} samples ({counts[0]} train, {counts[1]} val, {counts[2]} test from "
        f"{store.num_vehicles} vehicles; a sample needs a track of at least {need} frames at 10 Hz and the "
        f"longest has {longest}); expected enough vehicles and frames for every split",
    )


def empty_id_band(store: SampleStore, fractions: list[float] | None) -> str | None:
    """Why the vehicle-id split left a split without vehicles, for the first recording where it
    did (sparse ids: the bands are fractions of the largest id, not of the vehicles); None if
    every recording has vehicles in every band."""
    rec, ids, split = (np.asarray(a) for a in (store.veh_recording, store.veh_id, store.veh_split))
    for r in np.unique(rec):
        sel = rec == r
        vehicles = [np.unique(ids[sel & (split == k)]).size for k in range(len(SPLITS))]
        if min(vehicles) > 0:
            continue
        top = int(ids[sel].max())
        cuts = " and ".join(f"round({f:g} * {top}) = {int(matlab_round(f * top))}"
                            for f in np.cumsum(fractions or (0.7, 0.1))[:2])
        return (f"the vehicle-id split (CS-LSTM) cuts recording {int(r)}'s ids {int(ids[sel].min())}-{top} "
                f"({np.unique(ids[sel]).size} vehicles) at {cuts} into {vehicles[0]} train, {vehicles[1]} val and "
                f"{vehicles[2]} test vehicles: sparse ids leave a band empty")
    return None


def load_summary(store_dir: Path) -> str:
    store = SampleStore.load(store_dir)
    return format_summary(store.meta.get("summary") or summarize(store))
