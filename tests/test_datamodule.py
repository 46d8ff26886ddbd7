"""DataModule batches: the contract of gava_lab.data.batch, exact values, and no look-ahead."""

import numpy as np
import pytest
import torch

from gava_lab.data.batch import FUT_STEPS, HIST_STEPS
from gava_lab.data.grid import DEFAULT_AREA
from gava_lab.data.datamodule import StoreBatches, TrajectoryDataModule
from gava_lab.data.preprocess import build_store
from gava_lab.data.readers.ngsim import ngsim_to_tracks
from gava_lab.data.synthetic import synthetic_ngsim

FEATURES = ("x", "y", "speed", "accel", "lane", "vehicle_class", "automation")


@pytest.fixture(scope="module")
def tracks():
    raw = synthetic_ngsim(n_vehicles=80, track_frames=220, seed=11)
    return ngsim_to_tracks(raw, recording=1)


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory, tracks):
    return build_store(tracks, progress=False).save(tmp_path_factory.mktemp("store") / "s")


def test_batch_contract(store_dir):
    dm = TrajectoryDataModule(store_dir, batch_size=16, features=FEATURES)
    batch = next(iter(dm.train_dataloader()))
    b, f = 16, len(FEATURES)
    G = DEFAULT_AREA.n_cells  # the store was built with the default settings
    shapes = {
        "hist": (b, HIST_STEPS, f), "hist_mask": (b, HIST_STEPS), "nbrs": (b, G, HIST_STEPS, f),
        "nbrs_mask": (b, G, HIST_STEPS), "nbrs_cell_mask": (b, G), "nbrs_automation": (b, G),
        "fut": (b, FUT_STEPS, 2), "fut_mask": (b, FUT_STEPS), "lat_label": (b,), "lon_label": (b,), "speed": (b,),
        "automation": (b,), "vehicle_class": (b,), "index": (b,),
    }
    assert {k: tuple(v.shape) for k, v in batch.items()} == shapes
    assert batch["hist"].dtype == torch.float32 and batch["hist_mask"].dtype == torch.bool
    assert batch["hist_mask"].all(), "targets always have the full 3 s history"
    assert torch.equal(batch["hist"][:, -1, :2], torch.zeros(b, 2)), "positions are relative to the present"
    assert not batch["nbrs"][~batch["nbrs_mask"]].any(), "invalid neighbour steps are zero"
    assert (batch["nbrs_automation"][~batch["nbrs_mask"].any(-1)] == -1).all()


def test_values_match_the_tracks(store_dir, tracks):
    ds = TrajectoryDataModule(store_dir, features=FEATURES).dataset("test")
    store = ds.store
    k = len(ds) // 2
    batch = ds[[k]]
    sample = ds.indices[k]
    vid = int(store.veh_id[store.sample_vehicle[sample]])
    t = int(store.sample_frame[sample])
    veh = tracks[tracks["vehicle_id"] == vid].set_index("frame")
    now = veh.loc[t]
    hist_frames = np.arange(t - 30, t + 1, 2)
    expected = veh.loc[hist_frames, ["x", "y"]].to_numpy() - now[["x", "y"]].to_numpy(dtype=float)
    assert np.allclose(batch["hist"][0, :, :2].numpy(), expected, atol=1e-3)
    assert np.allclose(batch["hist"][0, :, 2].numpy(), veh.loc[hist_frames, "speed"].to_numpy(), atol=1e-5)
    fut_frames = np.arange(t + 2, t + 51, 2)
    present = np.isin(fut_frames, veh.index)
    assert np.array_equal(batch["fut_mask"][0].numpy(), present)
    expected_fut = veh.loc[fut_frames[present], ["x", "y"]].to_numpy() - now[["x", "y"]].to_numpy(dtype=float)
    assert np.allclose(batch["fut"][0].numpy()[present], expected_fut, atol=1e-3)
    assert batch["speed"][0].item() == pytest.approx(float(now["speed"]), abs=1e-5)


def test_neighbours_from_other_splits_are_masked(store_dir):
    ds = TrajectoryDataModule(store_dir).dataset("test")
    store = ds.store
    batch = ds[np.arange(len(ds))]
    grid = np.asarray(store.sample_grid)[ds.indices]
    foreign = (grid >= 0) & (np.asarray(store.veh_split)[np.maximum(grid, 0)] != 2)
    assert foreign.any(), "fixture should have cross-split neighbours"
    assert not batch["nbrs_mask"].numpy()[foreign].any()
    own = (grid >= 0) & ~foreign
    assert batch["nbrs_mask"].numpy()[own][:, -1].all(), "own-split neighbours are present at t"


def test_no_input_looks_into_the_future(tracks):
    """Change every raw value after each sample's present frame: model inputs stay identical."""
    store = build_store(tracks, progress=False)
    ds = StoreBatches(store, "train", FEATURES)
    rng = np.random.default_rng(0)
    picks = rng.choice(len(ds), 6, replace=False)
    before = ds[picks]
    frames = np.asarray(store.sample_frame)[ds.indices[picks]]
    for pick, t in zip(picks, frames):
        changed = tracks.copy()
        later = changed["frame"] > t
        for col, scale in (("x", 3.0), ("y", 50.0), ("speed", 5.0), ("accel", 1.0)):
            noise = scale * rng.standard_normal(int(later.sum()))
            changed.loc[later, col] += noise.astype(changed[col].dtype)
        changed.loc[later, "lane"] = rng.integers(1, 6, int(later.sum())).astype(np.int16)
        new_store = build_store(changed, progress=False)
        new_ds = StoreBatches(new_store, "train", FEATURES)
        assert np.array_equal(new_ds.indices, ds.indices)
        after = new_ds[[pick]]
        row = int(np.flatnonzero(picks == pick)[0])
        for key in ("hist", "hist_mask", "nbrs", "nbrs_mask", "nbrs_cell_mask", "nbrs_automation", "speed",
                    "automation", "vehicle_class"):
            assert torch.equal(after[key][0], before[key][row]), key
        assert not torch.equal(after["fut"][0], before["fut"][row]), "the perturbation must reach the future"


def test_lon3_and_feature_validation(store_dir):
    dm = TrajectoryDataModule(store_dir, lon_classes=3)
    assert int(dm.dataset("train")[np.arange(200)]["lon_label"].max()) <= 2
    with pytest.raises(ValueError, match="must start with x, y"):
        TrajectoryDataModule(store_dir, features=["speed", "x"]).setup()


def test_unknown_kinematics_are_filled_causally(tracks):
    from gava_lab.data.datamodule import fill_kinematics
    from gava_lab.data.store import FEAT_COLUMNS

    store = build_store(tracks, progress=False)
    true_speed = np.asarray(store.feat)[:, FEAT_COLUMNS.index("speed")].copy()
    store.feat = np.asarray(store.feat).copy()
    store.feat[:, :2] = np.nan  # as a CS-LSTM .mat import: positions only
    filled = fill_kinematics(store)
    later_rows = np.ones(len(true_speed), dtype=bool)
    later_rows[np.asarray(store.veh_offset)] = False
    error = np.abs(filled[later_rows, 0] - true_speed[later_rows])
    assert np.median(error) < 0.5  # path speed from noisy positions vs the reported speed
    assert (filled[np.asarray(store.veh_offset), 0] == 0).all()
    future = store.pos.copy()
    cut = int(store.veh_offset[1]) - 20  # change the last 20 rows of vehicle 0
    store.pos = future
    store.pos[cut:int(store.veh_offset[1])] += 5.0
    again = fill_kinematics(store)
    assert np.array_equal(again[:cut], filled[:cut])


def test_epoch_sampler_orders_are_per_epoch_and_resumable():
    from gava_lab.data.datamodule import EpochBatchSampler

    sampler = EpochBatchSampler(100, 16, seed=3)
    assert len(sampler) == 6
    epoch0, epoch1 = list(sampler), list(sampler)  # without set_epoch: the next epoch each time
    assert epoch0 != epoch1 and all(len(b) == 16 for b in epoch0 + epoch1)
    assert len({i for b in epoch0 for i in b}) == 96
    sampler.set_epoch(1)
    assert list(sampler) == epoch1, "an epoch's order does not depend on the epochs before it"
    again = EpochBatchSampler(100, 16, seed=3)
    again.set_epoch(1)
    again.resume(1, 4)
    assert list(again) == epoch1[4:]
    again.set_epoch(1)
    assert list(again) == epoch1, "a resume applies to one iteration only"
    other = EpochBatchSampler(100, 16, seed=4)
    assert list(other) != epoch0
    stale = EpochBatchSampler(100, 16, seed=3)
    stale.resume(0, 4)
    stale.set_epoch(1)
    assert list(stale) == epoch1, "a resume point of another epoch is ignored"


def test_epoch_sampler_with_min_batches_passes_over_a_small_split_again():
    from gava_lab.data.datamodule import EpochBatchSampler

    plain = EpochBatchSampler(100, 16, seed=3)
    assert list(EpochBatchSampler(100, 16, seed=3, min_batches=4)) == list(plain), \
        "a minimum below one pass changes nothing"
    plain.set_epoch(0)
    long = EpochBatchSampler(100, 16, seed=3, min_batches=20)
    assert len(long) == 20
    batches = list(long)
    assert len(batches) == 20 and all(len(b) == 16 for b in batches)
    assert batches[:6] == list(plain), "the first pass is the epoch's order"
    for start in (0, 6, 12):  # each full pass: 6 batches of distinct samples
        seen = [i for b in batches[start:start + 6] for i in b]
        assert len(set(seen)) == 96
    assert batches[6:12] != batches[:6], "a later pass is a fresh order"
    assert list(long) != batches, "the next epoch's passes differ"
    again = EpochBatchSampler(100, 16, seed=3, min_batches=20)
    again.resume(0, 9)
    assert list(again) == batches[9:], "a resume inside a later pass trains exactly the remaining batches"


def test_min_epoch_batches_keeps_a_small_share_at_the_budget_steps(store_dir):
    share = TrajectoryDataModule(store_dir, batch_size=8, train_fraction=0.2, seed=3)
    per_pass = len(share.train_dataloader())
    kept = TrajectoryDataModule(store_dir, batch_size=8, train_fraction=0.2, seed=3, min_epoch_batches=per_pass + 5)
    assert len(kept.train_dataloader()) == per_pass + 5
    assert np.array_equal(kept.dataset("train").indices, share.dataset("train").indices), "the same vehicles"
    with pytest.raises(ValueError, match=r"data\.min_epoch_batches: expected an integer >= 1 or null"):
        TrajectoryDataModule(store_dir, min_epoch_batches=0)


def test_validation_uses_a_fixed_random_subset(store_dir):
    whole = TrajectoryDataModule(store_dir, val_subset=None).dataset("val").indices
    dm = TrajectoryDataModule(store_dir, val_subset=40, val_subset_seed=0)
    subset = dm.dataset("val").indices
    assert subset.size == 40 and np.isin(subset, whole).all() and np.all(np.diff(subset) > 0)
    assert not np.array_equal(subset, whole[:40]), "not the first samples in vehicle order"
    store = dm.store
    assert np.unique(store.sample_vehicle[subset]).size > np.unique(store.sample_vehicle[whole[:40]]).size
    assert np.array_equal(TrajectoryDataModule(store_dir, val_subset=40, seed=9).dataset("val").indices, subset), \
        "the training seed does not move the validation subset"
    assert not np.array_equal(TrajectoryDataModule(store_dir, val_subset=40, val_subset_seed=1).dataset("val").indices,
                              subset)
    assert np.array_equal(TrajectoryDataModule(store_dir, val_subset=10**9).dataset("val").indices, whole)
    batches = list(dm.val_dataloader())
    assert sum(len(b["index"]) for b in batches) == 40


@pytest.mark.parametrize("setting", ["batch_size=-1", "batch_size=0", "eval_batch_size=-5", "val_subset=0",
                                     "batch_size=2.5"])
def test_bad_loader_settings_name_the_setting(store_dir, setting):
    name, value = setting.split("=")
    with pytest.raises(ValueError, match=rf"data\.{name}: expected an integer"):
        TrajectoryDataModule(store_dir, **{name: float(value) if "." in value else int(value)})


def test_a_share_of_training_vehicles_is_nested_and_seeded(store_dir):
    """``train_fraction`` keeps every sample of ceil(f x V) training vehicles and no other; for one
    seed the smaller share's vehicles are inside the larger share's; another seed draws others;
    validation and test are untouched."""
    def vehicles_of(dm: TrajectoryDataModule) -> set[int]:
        train = dm.dataset("train")
        return set(dm.store.sample_vehicle[train.indices].tolist())

    whole = TrajectoryDataModule(store_dir)
    all_vehicles = vehicles_of(whole)
    shares = {f: TrajectoryDataModule(store_dir, train_fraction=f, seed=3) for f in (0.05, 0.2, 0.5)}
    for f, dm in shares.items():
        kept = vehicles_of(dm)
        assert len(kept) == int(np.ceil(f * len(all_vehicles)))
        every_sample = np.isin(whole.store.sample_vehicle[whole.dataset("train").indices], list(kept))
        assert len(dm.dataset("train")) == every_sample.sum()
        for split in ("val", "test"):
            assert np.array_equal(dm.dataset(split).indices, whole.dataset(split).indices)
    assert vehicles_of(shares[0.05]) <= vehicles_of(shares[0.2]) <= vehicles_of(shares[0.5])
    assert vehicles_of(TrajectoryDataModule(store_dir, train_fraction=0.5, seed=4)) != vehicles_of(shares[0.5])
    fixed = TrajectoryDataModule(store_dir, train_fraction=0.5, seed=4, train_subset_seed=3)
    assert vehicles_of(fixed) == vehicles_of(shares[0.5])
    assert np.array_equal(TrajectoryDataModule(store_dir, train_fraction=1.0).dataset("train").indices,
                          whole.dataset("train").indices)


@pytest.mark.parametrize("fraction", [0.0, -0.1, 1.5, True, "half"])
def test_bad_train_fraction_names_the_setting(store_dir, fraction):
    with pytest.raises(ValueError, match=r"data\.train_fraction: expected a number in \(0, 1\] or null"):
        TrajectoryDataModule(store_dir, train_fraction=fraction)
