"""LightningDataModule over a sample store: batches gathered by vectorised index arithmetic.

Each batch is built in one pass of numpy fancy indexing into the dense per-vehicle arrays (see
:mod:`gava_lab.data.store`): no per-sample Python work, nothing per-sample materialised on disk.
Arrays are memory-mapped, so memory stays proportional to what the batches touch.

Reproducible and resumable: epoch ``e``'s training order is a permutation drawn from a generator
seeded with ``(seed, e)`` (:class:`EpochBatchSampler`), so no epoch depends on the earlier ones;
the checkpoint records the epoch and how many of its batches were trained
(:meth:`TrajectoryDataModule.state_dict`), and a resumed run trains exactly the remaining
batches. Validation runs on a fixed random subset of ``val_subset`` samples of the val split,
drawn once with ``val_subset_seed`` (the whole split when null), never the first batches in
vehicle order. ``train_fraction`` trains on the samples of a share of the training *vehicles*:
the first ``ceil(fraction x V)`` of a permutation of the V training vehicles drawn with
``train_subset_seed`` (the run's seed when null), so that for one seed a smaller share is inside
a larger one; ``min_epoch_batches`` keeps such a share's epochs as long as the whole split's
(the sampler passes over it again), so that a budget in epochs of N steps stays N steps.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator, Sequence

import lightning as L
import numpy as np
import torch
from torch.utils.data import BatchSampler, DataLoader, Dataset, Sampler, SequentialSampler

from gava_lab.data.batch import DEFAULT_FEATURES, check_features
from gava_lab.data.grid import CSLSTM_AREA, DetectionArea
from gava_lab.data.settings import PreprocessSettings
from gava_lab.data.store import FEAT_COLUMNS, SPLITS, SampleStore


def fill_kinematics(store: SampleStore) -> np.ndarray:
    """The store's features with unknown (NaN) speed and acceleration filled from backward
    differences of positions at 10 Hz (causal: row r uses rows r-1 and r-2 only; a track's first
    row gets speed 0 and its second acceleration 0).

    Sources such as CS-LSTM's .mat files carry positions alone; every other source returns its
    own values unchanged.
    """
    feat = np.asarray(store.feat)
    speed_col, accel_col = FEAT_COLUMNS.index("speed"), FEAT_COLUMNS.index("accel")
    valid = np.asarray(store.valid)
    if not (np.isnan(feat[valid, speed_col]).any() or np.isnan(feat[valid, accel_col]).any()):
        return feat
    feat = feat.copy()
    pos = np.asarray(store.pos)
    first_row = np.zeros(len(pos), dtype=bool)
    first_row[np.asarray(store.veh_offset)] = True
    has_prev = np.zeros(len(pos), dtype=bool)
    has_prev[1:] = valid[1:] & valid[:-1] & ~first_row[1:]
    speed = np.zeros(len(pos), dtype=np.float32)
    speed[1:] = np.hypot(*(pos[1:] - pos[:-1]).T) * 10.0
    speed = np.where(has_prev, speed, 0.0)  # a track's first row has no past: 0, never a later row
    accel = np.zeros(len(pos), dtype=np.float32)
    accel[1:] = (speed[1:] - speed[:-1]) * 10.0
    accel[1:] = np.where(has_prev[1:] & has_prev[:-1], accel[1:], 0.0)
    accel[0] = 0.0
    for col, derived in ((speed_col, speed), (accel_col, accel)):
        unknown = np.isnan(feat[:, col])
        feat[unknown, col] = derived[unknown]
    return feat


def store_detection_area(store: SampleStore) -> DetectionArea:
    """The store's detection area (stores from before it was a setting hold CS-LSTM's grid)."""
    area = DetectionArea.from_config(store.meta.get("settings", {}).get("detection_area") or CSLSTM_AREA)
    cells = int(np.asarray(store.sample_grid).shape[1])
    if cells != area.n_cells:
        raise ValueError(
            f"sample store: sample_grid has {cells} cells per sample but its detection area "
            f"{area.name!r} has {area.n_cells}; rebuild the store (gava-lab preprocess force=true)"
        )
    return area


class StoreBatches(Dataset):
    """Map-style dataset whose items are whole batches: ``ds[list_of_indices] -> batch dict``.

    Indices are positions within the split. ``features`` picks the per-vehicle state features
    (``x``, ``y`` first, relative to the target's present position).
    """

    def __init__(
        self,
        store: SampleStore,
        split: str,
        features: Sequence[str] = DEFAULT_FEATURES,
        lon_classes: int = 2,
    ) -> None:
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        features = check_features(features)
        if lon_classes not in (2, 3):
            raise ValueError(f"data.lon_classes must be 2 or 3, got {lon_classes}")
        if lon_classes == 3 and (np.asarray(store.sample_lon3) < 0).any():
            raise ValueError(
                f"data.lon_classes=3: this store has no 3-class longitudinal labels "
                f"(source {store.meta.get('dataset', '?')}); use data.lon_classes=2"
            )
        self.store = store
        self.split = SPLITS.index(split)
        self.features = features
        self.feat_cols = np.array([FEAT_COLUMNS.index(f) for f in features[2:]], dtype=np.int64)
        self.lon = store.sample_lon3 if lon_classes == 3 else store.sample_lon
        self.indices = np.flatnonzero(np.asarray(store.sample_split()) == self.split)
        s = {**PreprocessSettings.default().to_dict(), **store.meta.get("settings", {})}
        t_h, t_f, d_s = s["t_h"], s["t_f"], s["d_s"]
        self.hist_offsets = np.arange(-t_h, 1, d_s, dtype=np.int64)
        self.fut_offsets = np.arange(d_s, t_f + 1, d_s, dtype=np.int64)
        self.target_offsets = np.concatenate([self.hist_offsets, self.fut_offsets])
        self.restrict_neighbours = store.meta.get("split", {}).get("restrict_neighbours_to_split", True)
        self.detection_area = store_detection_area(store)

        # One float32 gather table (x, y, selected features) with a trailing all-zero row that
        # invalid steps point to: a single np.take per batch part, no masking pass afterwards.
        # float32 absolute positions keep ~0.1 mm at 1 km, far below any positioning error.
        feat = fill_kinematics(store)
        columns = [np.asarray(store.pos, dtype=np.float32)]
        if self.feat_cols.size:
            chosen = feat[:, self.feat_cols]
            missing = [features[2 + j] for j in range(self.feat_cols.size) if np.isnan(chosen[np.asarray(store.valid), j]).any()]
            if missing:
                raise ValueError(
                    f"data.features: {missing} are unknown in this store (source {store.meta.get('dataset', '?')}, "
                    f"incomplete: {store.meta.get('features_incomplete', missing)}); choose other features"
                )
            columns.append(chosen)
        table = np.concatenate(columns, axis=1)
        self.table = np.concatenate([table, np.zeros((1, table.shape[1]), np.float32)])
        self.zero_row = table.shape[0]
        self.valid = np.append(np.asarray(store.valid), False)
        self.has_gaps = not bool(self.valid[:-1].all())
        self.veh_offset = np.asarray(store.veh_offset, dtype=np.int64)
        self.veh_first = np.asarray(store.veh_first_frame, dtype=np.int64)
        self.veh_len = np.asarray(store.veh_num_frames, dtype=np.int64)
        self.veh_split = np.asarray(store.veh_split)
        self.veh_automation = np.asarray(store.veh_automation, dtype=np.int64)
        self.veh_class = np.asarray(store.veh_class, dtype=np.int64)
        self.speed = feat[:, FEAT_COLUMNS.index("speed")]

    def maneuver_counts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Label counts of the split: lateral (3,) and longitudinal (3,) classes."""
        lat = np.bincount(np.asarray(self.store.sample_lat)[self.indices], minlength=3)
        lon = np.bincount(np.asarray(self.lon)[self.indices], minlength=3)
        return torch.from_numpy(lat), torch.from_numpy(lon)

    def __len__(self) -> int:
        return int(self.indices.size)

    def _rows(self, vehicle: np.ndarray, frame: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Table rows (n, len(offsets)) of ``vehicle`` (n,) (each a vehicle of the store) at
        ``frame + offsets``: the zero row where the vehicle has no valid row; and validity."""
        rel = (frame - self.veh_first[vehicle])[:, None] + offsets
        ok = (rel >= 0) & (rel < self.veh_len[vehicle][:, None])
        rows = np.where(ok, self.veh_offset[vehicle][:, None] + rel, self.zero_row)
        if self.has_gaps:
            ok = self.valid[rows]  # the zero row is invalid
            rows[~ok] = self.zero_row
        return rows, ok

    def _states(self, rows: np.ndarray, ok: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """Table rows (n, T) -> states (n, T, C) with x, y relative to ``ref`` (n, 2) at the
        valid steps (invalid steps read the zero row and stay zero)."""
        c = self.table.shape[1]
        states = np.take(self.table, rows.ravel(), axis=0).reshape(rows.shape + (c,))
        shift = np.zeros((ref.shape[0], 1, c), dtype=np.float32)
        shift[:, 0, :2] = ref
        states -= shift * ok[..., None]  # whole contiguous rows: faster than a strided x, y view
        return states

    def __getitem__(self, batch_indices) -> dict[str, torch.Tensor]:
        st = self.store
        positions = np.asarray(batch_indices, dtype=np.int64)
        idx = self.indices[positions]
        veh = st.sample_vehicle[idx].astype(np.int64)
        frame = np.asarray(st.sample_frame[idx], dtype=np.int64)
        present = self.veh_offset[veh] + frame - self.veh_first[veh]
        ref = self.table[present, :2]  # (B, 2)
        b, t_h = veh.shape[0], self.hist_offsets.size

        # The target's history and future in one gather.
        rows, ok = self._rows(veh, frame, self.target_offsets)
        target = self._states(rows, ok, ref)
        hist, hist_ok = np.ascontiguousarray(target[:, :t_h]), np.ascontiguousarray(ok[:, :t_h])
        fut, fut_ok = np.ascontiguousarray(target[:, t_h:, :2]), np.ascontiguousarray(ok[:, t_h:])

        grid = np.asarray(st.sample_grid[idx], dtype=np.int64)  # (B, G)
        g = grid.shape[1]
        occupied = grid >= 0
        if self.restrict_neighbours:
            occupied &= self.veh_split[np.maximum(grid, 0)] == self.split
        # Gather the occupied cells only (a few of the G cells) and scatter them into the grid.
        cell = np.flatnonzero(occupied)  # flat (sample, cell) index
        sample_of = cell // g
        nbr_veh = grid.ravel()[cell]
        rows, occ_ok = self._rows(nbr_veh, frame[sample_of], self.hist_offsets)
        nbrs = np.zeros((b * g, t_h, self.table.shape[1]), dtype=np.float32)
        nbr_ok = np.zeros((b * g, t_h), dtype=bool)
        cell_full = np.zeros(b * g, dtype=bool)
        automation = np.full(b * g, -1, dtype=np.int64)
        nbrs[cell] = self._states(rows, occ_ok, ref[sample_of])
        nbr_ok[cell] = occ_ok
        cell_full[cell] = occ_ok.all(-1)
        automation[cell] = self.veh_automation[nbr_veh]

        return {
            "hist": torch.from_numpy(hist),
            "hist_mask": torch.from_numpy(hist_ok),
            "nbrs": torch.from_numpy(nbrs.reshape(b, g, t_h, -1)),
            "nbrs_mask": torch.from_numpy(nbr_ok.reshape(b, g, t_h)),
            "nbrs_cell_mask": torch.from_numpy(cell_full.reshape(b, g)),
            "nbrs_automation": torch.from_numpy(automation.reshape(b, g)),
            "fut": torch.from_numpy(fut),
            "fut_mask": torch.from_numpy(fut_ok),
            "lat_label": torch.from_numpy(st.sample_lat[idx].astype(np.int64)),
            "lon_label": torch.from_numpy(self.lon[idx].astype(np.int64)),
            "speed": torch.from_numpy(self.speed[present].astype(np.float32)),
            "automation": torch.from_numpy(self.veh_automation[veh]),
            "vehicle_class": torch.from_numpy(self.veh_class[veh]),
            "index": torch.from_numpy(positions),
        }


def epoch_seed(seed: int, epoch: int) -> int:
    """A 64-bit generator seed for ``epoch`` of a run seeded with ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(epoch)]).generate_state(1, np.uint64)[0])


class EpochBatchSampler(Sampler[list[int]]):
    """Shuffled batches of the positions ``0 .. n-1``, the last partial batch dropped.

    Epoch ``e`` uses ``torch.randperm`` from a generator seeded with :func:`epoch_seed` ``(seed,
    e)``. With ``min_batches`` above the ``n // batch_size`` full batches, the epoch goes on
    over further permutations from the same generator (each pass's partial batch dropped), so
    a small training split still trains ``min_batches`` steps per epoch; the first pass is the
    epoch's order either way. Lightning calls :meth:`set_epoch` before each epoch; without it (e.g. under a
    distributed wrapper) each iteration moves to the next epoch. :meth:`resume` makes the next
    iteration of a given epoch skip the batches already trained.
    """

    def __init__(self, n: int, batch_size: int, seed: int, min_batches: int | None = None) -> None:
        self.n, self.batch_size, self.seed = int(n), int(batch_size), int(seed)
        self.min_batches = 0 if min_batches is None else int(min_batches)
        self.epoch = 0
        self._resume: tuple[int, int] | None = None

    @property
    def batches_per_pass(self) -> int:
        return self.n // self.batch_size

    def __len__(self) -> int:
        return max(self.batches_per_pass, self.min_batches)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def resume(self, epoch: int, batches_done: int) -> None:
        self._resume = (int(epoch), int(batches_done))

    def order(self, epoch: int) -> torch.Tensor:
        """(passes, n): the epoch's permutations, as many as its batches need."""
        generator = torch.Generator().manual_seed(epoch_seed(self.seed, epoch))
        passes = -(-len(self) // self.batches_per_pass)
        return torch.stack([torch.randperm(self.n, generator=generator) for _ in range(passes)])

    def __iter__(self) -> Iterator[list[int]]:
        epoch, self.epoch = self.epoch, self.epoch + 1
        skip = 0
        if self._resume is not None and self._resume[0] == epoch:
            skip = self._resume[1]
        self._resume = None
        order = self.order(epoch)
        for b in range(skip, len(self)):
            start = (b % self.batches_per_pass) * self.batch_size
            yield order[b // self.batches_per_pass, start : start + self.batch_size].tolist()


def training_vehicle_share(sample_vehicle: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """Positions (sorted) of the samples whose vehicle is among the first ``ceil(fraction x V)``
    of a permutation, drawn with ``seed``, of the V distinct vehicles of ``sample_vehicle`` (S,)."""
    vehicles = np.unique(sample_vehicle)
    kept = np.random.default_rng(seed).permutation(vehicles)[: int(np.ceil(fraction * len(vehicles)))]
    return np.flatnonzero(np.isin(sample_vehicle, kept))


class TrajectoryDataModule(L.LightningDataModule):
    """Train/val/test loaders over a sample store directory (see :mod:`gava_lab.data.pipeline`).

    Give ``store_dir``, or the ``dataset`` and ``preprocessing`` configs and the ``data_dir``
    of the cache: ``prepare_data()`` then builds (or finds) the store itself.
    """

    def __init__(
        self,
        store_dir: str | Path | None = None,
        batch_size: int = 128,
        eval_batch_size: int | None = None,
        features: Sequence[str] = DEFAULT_FEATURES,
        lon_classes: int = 2,
        num_workers: int = 0,
        seed: int = 0,
        mmap: bool = True,
        dataset: dict | None = None,
        preprocessing: dict | None = None,
        data_dir: str | Path | None = None,
        val_subset: int | None = None,
        val_subset_seed: int = 0,
        train_fraction: float | None = None,
        train_subset_seed: int | None = None,
        min_epoch_batches: int | None = None,
    ) -> None:
        super().__init__()
        if train_fraction is not None and (isinstance(train_fraction, bool) or not isinstance(train_fraction, (int, float))
                                           or not 0.0 < train_fraction <= 1.0):
            raise ValueError(f"data.train_fraction: expected a number in (0, 1] or null, got {train_fraction!r}")
        for name, value in (("batch_size", batch_size), ("eval_batch_size", eval_batch_size),
                            ("val_subset", val_subset), ("num_workers", num_workers),
                            ("min_epoch_batches", min_epoch_batches)):
            minimum = 0 if name == "num_workers" else 1
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < minimum):
                raise ValueError(f"data.{name}: expected an integer >= {minimum}{' or null' if name != 'batch_size' else ''}, "
                                 f"got {value!r}")
        if store_dir is None and (dataset is None or data_dir is None):
            raise ValueError("TrajectoryDataModule: give store_dir, or dataset (+ preprocessing) and data_dir")
        self.store_dir = Path(store_dir) if store_dir is not None else None
        self.source = {"dataset": dataset, "preprocessing": preprocessing, "data_dir": data_dir}
        self.batch_size = batch_size
        self.eval_batch_size = eval_batch_size or batch_size
        self.val_subset = val_subset
        self.val_subset_seed = val_subset_seed
        self.train_fraction = train_fraction
        self.train_subset_seed = seed if train_subset_seed is None else train_subset_seed
        self.min_epoch_batches = min_epoch_batches
        self.train_sampler: EpochBatchSampler | None = None
        self._sampler_state: dict[str, int] | None = None
        self.feature_names = tuple(features)
        self.lon_classes = lon_classes
        self.num_workers = num_workers
        self.seed = seed
        self.mmap = mmap
        self.store: SampleStore | None = None
        self.datasets: dict[str, StoreBatches] = {}

    def prepare_data(self) -> None:
        """Build the sample store of ``(dataset, preprocessing, data_dir)`` unless given or cached."""
        if self.store_dir is None:
            self.store_dir = self._prepare_store()

    def _prepare_store(self) -> Path:
        from omegaconf import OmegaConf

        from gava_lab.config import is_terminal
        from gava_lab.data.pipeline import prepare_store

        cfg = OmegaConf.create({"dataset": self.source["dataset"], "preprocessing": self.source["preprocessing"] or {},
                                "paths": {"data_dir": str(self.source["data_dir"])}})
        return prepare_store(cfg, progress=is_terminal())

    def setup(self, stage: str | None = None) -> None:
        if self.store_dir is None:  # processes where prepare_data did not run find the cached store
            self.store_dir = self._prepare_store()
        if self.store is None:
            self.store = SampleStore.load(self.store_dir, mmap=self.mmap)
            self.datasets = {
                split: StoreBatches(self.store, split, self.feature_names, self.lon_classes) for split in SPLITS
            }
            val = self.datasets["val"]
            if self.val_subset is not None and self.val_subset < len(val):
                chosen = np.random.default_rng(self.val_subset_seed).choice(len(val), self.val_subset, replace=False)
                val.indices = val.indices[np.sort(chosen)]
            if self.train_fraction is not None and self.train_fraction < 1.0:
                train = self.datasets["train"]
                train.indices = train.indices[training_vehicle_share(
                    self.store.sample_vehicle[train.indices], self.train_fraction, self.train_subset_seed)]

    def dataset(self, split: str) -> StoreBatches:
        self.setup()
        return self.datasets[split]

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        ds = self.dataset(split)
        if len(ds) == 0:
            why = ("; preprocessing.split=test_only puts every vehicle in test, for gava-lab eval only"
                   if self.store.meta.get("split", {}).get("convention") == "test_only" else "")
            raise ValueError(f"{self.store_dir}: the {split} split has no samples{why}")
        if shuffle:
            if len(ds) < self.batch_size:
                raise ValueError(f"data.batch_size={self.batch_size}: the train split has only {len(ds)} samples")
            sampler = EpochBatchSampler(len(ds), self.batch_size, self.seed, self.min_epoch_batches)
            if self._sampler_state is not None:
                sampler.resume(self._sampler_state["epoch"], self._sampler_state["batches_done"])
                self._sampler_state = None
            self.train_sampler = sampler
        else:
            sampler = BatchSampler(SequentialSampler(ds), self.eval_batch_size, drop_last=False)
        return DataLoader(
            ds,
            sampler=sampler,
            batch_size=None,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
            generator=torch.Generator().manual_seed(self.seed),  # loader iterators never draw from the global RNG
        )

    def state_dict(self) -> dict[str, Any]:
        """The training position, saved in checkpoints: the epoch and its batches already trained."""
        trainer = self.trainer
        if trainer is None or self.train_sampler is None:
            return {}
        done = trainer.fit_loop.epoch_loop.batch_progress.current.processed
        return {"train_sampler": {"epoch": int(trainer.current_epoch), "batches_done": int(done),
                                  "seed": self.seed, "batch_size": self.batch_size}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        saved = state.get("train_sampler")
        if not saved:
            return
        for key in ("seed", "batch_size"):
            if saved[key] != getattr(self, key):
                raise ValueError(f"data.{key}={getattr(self, key)} differs from the checkpoint's {saved[key]}: "
                                 "an exact resume needs the same value")
        self._sampler_state = {"epoch": saved["epoch"], "batches_done": saved["batches_done"]}

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False)
