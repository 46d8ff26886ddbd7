"""Baseline networks (CS-LSTM, S-LSTM, STDAN): configs, output contract, inputs, training, metrics."""

import lightning as L
import pytest
import torch
from hydra.utils import instantiate
from torch.utils.data import DataLoader, Dataset

from gava_lab.config import compose
from gava_lab.data.batch import (
    FUT_STEPS,
    LAT_CLASSES,
)
from gava_lab.data.grid import CSLSTM_AREA
from gava_lab.data.prediction import mode_index
from helpers import synthetic_batch
from gava_lab.metrics import TrajectoryMetrics
from gava_lab.models.cslstm import CSLSTM
from gava_lab.models.lit import TrajectoryPredictor
from gava_lab.models.slstm import SLSTM
from gava_lab.models.stdan import STDAN

FUTURE_KEYS = ("fut", "fut_mask", "lat_label", "lon_label")
# (model config, extra overrides, expected network class)
VARIANTS = {
    "cslstm": ("cslstm", [], CSLSTM),
    "cslstm_unimodal": ("cslstm", ["model.net.use_maneuvers=false"], CSLSTM),
    "slstm": ("slstm", [], SLSTM),
    "stdan": ("stdan", [], STDAN),
}


def compose_train(tmp_path, *overrides):
    # synthetic batches hold CS-LSTM's 13 x 3 grid
    return compose("train", overrides=[f"paths.output_dir={tmp_path}", "preprocessing/detection_area=cslstm", *overrides])


def build_net(tmp_path, variant, *overrides):
    model, extra, _ = VARIANTS[variant]
    torch.manual_seed(0)
    net = instantiate(compose_train(tmp_path, f"model={model}", *extra, *overrides).model.net)
    return net.eval()


class HistoryOnly(dict):
    """A batch that fails loudly if a network reads a future key."""

    def __getitem__(self, key):
        if key in FUTURE_KEYS:
            raise AssertionError(f"the network read batch[{key!r}]")
        return super().__getitem__(key)

    def get(self, key, default=None):
        return self[key] if key in self else default


def run(net, batch):
    with torch.no_grad():
        return net(HistoryOnly(batch))


def assert_same(a, b):
    for key in ("traj", "lat_prob", "lon_prob"):
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=1e-6)


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("lon_classes", [2, 3])
def test_config_builds_the_network_and_honours_the_contract(tmp_path, variant, lon_classes):
    net = build_net(tmp_path, variant, f"data.lon_classes={lon_classes}")
    assert type(net) is VARIANTS[variant][2]
    out = run(net, synthetic_batch(batch_size=6, n_lon=lon_classes))
    modes = LAT_CLASSES * lon_classes
    assert set(out) == {"traj", "lat_prob", "lon_prob"}
    assert out["traj"].shape == (6, modes, FUT_STEPS, 5)
    assert out["lat_prob"].shape == (6, LAT_CLASSES) and out["lon_prob"].shape == (6, lon_classes)
    assert all(torch.isfinite(v).all() for v in out.values())
    for key in ("lat_prob", "lon_prob"):
        torch.testing.assert_close(out[key].sum(-1), torch.ones(6))
        assert (out[key] >= 0).all()
    assert (out["traj"][..., 2:4] > 0).all()
    assert (out["traj"][..., 4].abs() < 1).all()


def test_configs_carry_the_published_hyperparameters(tmp_path):
    cs = build_net(tmp_path, "cslstm")
    assert cs.encoder.hidden_size == 64 and cs.decoder.hidden_size == 128 and cs.input_embed.out_features == 32
    assert cs.pooling.conv_3x3.out_channels == 64 and cs.pooling.conv_3x1.out_channels == 16
    assert cs.pooling.out_features == 80 and cs.input_embed.in_features == 2
    # parameter count of the public conv-social-pooling highwayNet with use_maneuvers=True
    assert sum(p.numel() for p in cs.parameters()) == 194954
    s = build_net(tmp_path, "slstm")
    assert s.pooling.linear.in_features == 39 * 64 and s.pooling.out_features == 80
    cfg = compose_train(tmp_path, "model=stdan").model
    assert cfg.optimizer.lr == 5e-4 and cfg.scheduler.gamma == 0.6
    assert compose_train(tmp_path, "model=cslstm").model.optimizer.lr == 1e-3


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_future_keys_are_never_read(tmp_path, variant):
    net = build_net(tmp_path, variant)
    batch = synthetic_batch(batch_size=5, seed=1)
    reference = run(net, batch)  # HistoryOnly raises if a future key is read
    perturbed = dict(batch)
    perturbed["fut"] = batch["fut"] + 100.0
    perturbed["fut_mask"] = ~batch["fut_mask"]
    perturbed["lat_label"] = (batch["lat_label"] + 1) % LAT_CLASSES
    perturbed["lon_label"] = 1 - batch["lon_label"]
    assert_same(reference, net(perturbed))


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_empty_cells_and_invalid_steps_are_ignored_but_neighbours_matter(tmp_path, variant):
    net = build_net(tmp_path, variant)
    batch = synthetic_batch(batch_size=5, seed=2)
    reference = run(net, batch)

    garbage = dict(batch)
    empty = ~batch["nbrs_cell_mask"]
    garbage["nbrs"] = torch.where(empty[..., None, None], torch.full_like(batch["nbrs"], 57.0), batch["nbrs"])
    garbage["nbrs_mask"] = batch["nbrs_mask"] | empty[..., None]  # a partial/empty cell's steps
    hist_mask = batch["hist_mask"].clone()
    hist_mask[:, :4] = False
    garbage["hist_mask"] = hist_mask
    zeroed = dict(garbage, hist=batch["hist"].clone())
    zeroed["hist"][:, :4] = 0.0
    garbage["hist"] = batch["hist"].clone()
    garbage["hist"][:, :4] = -33.0
    assert_same(run(net, zeroed), run(net, garbage))
    assert_same(reference, run(net, dict(batch, nbrs=garbage["nbrs"], nbrs_mask=garbage["nbrs_mask"])))

    alone = dict(batch, nbrs_cell_mask=torch.zeros_like(batch["nbrs_cell_mask"]))
    assert not torch.allclose(run(net, alone)["traj"], reference["traj"], atol=1e-4)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_samples_are_independent(tmp_path, variant):
    net = build_net(tmp_path, variant)
    batch = synthetic_batch(batch_size=6, seed=3)
    full = run(net, batch)
    for i in (0, 4):
        single = run(net, {k: v[i : i + 1] for k, v in batch.items()})
        assert_same({k: v[i : i + 1] for k, v in full.items()}, single)


def test_neighbour_encodings_land_in_the_cs_lstm_grid_order(tmp_path):
    net = build_net(tmp_path, "cslstm")
    seen = {}
    net.pooling.register_forward_hook(lambda module, args, out: seen.update(grid=args[0]))
    batch = synthetic_batch(batch_size=2, seed=4)
    cells = torch.zeros_like(batch["nbrs_cell_mask"])
    cell = 2 * CSLSTM_AREA.n_rows + 4  # right lane, row 4 (behind the target's row 6)
    cells[1, cell] = True
    batch["nbrs_cell_mask"] = cells
    batch["nbrs_mask"] = cells[..., None].expand_as(batch["nbrs_mask"]).clone()
    run(net, batch)
    grid = seen["grid"]  # (B, lanes, rows, C)
    occupied = grid.abs().sum(-1) > 0
    expected = torch.zeros_like(occupied)
    expected[1, cell // CSLSTM_AREA.n_rows, cell % CSLSTM_AREA.n_rows] = True
    assert torch.equal(occupied, expected)
    # the convolutions see where the neighbour is: the same neighbour one row ahead differs
    moved = dict(batch, nbrs=torch.roll(batch["nbrs"], 1, dims=1), nbrs_cell_mask=torch.roll(cells, 1, dims=1),
                 nbrs_mask=torch.roll(batch["nbrs_mask"], 1, dims=1))
    assert not torch.allclose(run(net, moved)["traj"][1], run(net, batch)["traj"][1], atol=1e-5)


def test_maneuver_modes_follow_the_contract_order(tmp_path):
    net = build_net(tmp_path, "cslstm", "data.lon_classes=3")
    codes = net.maneuver_codes
    for lat in range(LAT_CLASSES):
        for lon in range(3):
            m = int(mode_index(torch.tensor(lat), torch.tensor(lon)))
            assert codes[m, lat] == 1 and codes[m, LAT_CLASSES + lon] == 1 and codes[m].sum() == 2
    out = run(net, synthetic_batch(batch_size=3, n_lon=3))
    assert not torch.allclose(out["traj"][:, 0], out["traj"][:, 1])  # modes are decoded differently

    uni = run(build_net(tmp_path, "cslstm_unimodal"), synthetic_batch(batch_size=3))
    assert torch.equal(uni["traj"], uni["traj"][:, :1].expand_as(uni["traj"]))
    torch.testing.assert_close(uni["lat_prob"], torch.full((3, 3), 1 / 3))


@pytest.mark.parametrize("variant", ["cslstm", "slstm"])
def test_position_only_encodes_x_y_and_the_switch_uses_every_feature(tmp_path, variant):
    batch = synthetic_batch(batch_size=3, seed=5)
    faster = dict(batch, hist=batch["hist"].clone())
    faster["hist"][..., 2] += 5.0  # the speed column
    xy_only = build_net(tmp_path, variant)
    assert_same(run(xy_only, batch), run(xy_only, faster))
    every = build_net(tmp_path, variant, "model.net.position_only=false")
    assert every.input_embed.in_features == 4
    assert not torch.allclose(run(every, batch)["traj"], run(every, faster)["traj"])


@pytest.mark.parametrize("variant", ["cslstm", "stdan"])
def test_feature_mismatch_is_a_clear_error(tmp_path, variant):
    net = build_net(tmp_path, variant)
    with pytest.raises(ValueError, match="hist.*features"):
        run(net, synthetic_batch(batch_size=2, n_features=3))


class SyntheticBatches(Dataset):
    def __init__(self, n, batch_size=16):
        self.n, self.batch_size = n, batch_size

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return synthetic_batch(batch_size=self.batch_size, seed=10 + i)


def quiet_trainer(**kwargs):
    return L.Trainer(accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
                     enable_model_summary=False, **kwargs)


@pytest.mark.parametrize("recipe", ["cslstm_schedule", "balanced_clip_mse"])
@pytest.mark.parametrize("experiment", ["table1_cslstm_m", "table1_slstm", "table1_stdan"])
@pytest.mark.parametrize("pretrain_epochs", [1, 0])
def test_one_training_step_through_the_shared_lightning_module(tmp_path, experiment, pretrain_epochs, recipe):
    cfg = compose_train(tmp_path, f"experiment={experiment}", f"model.loss.pretrain_epochs={pretrain_epochs}",
                        f"recipe={recipe}")
    torch.manual_seed(0)
    model: TrajectoryPredictor = instantiate(cfg.model)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    loader = DataLoader(SyntheticBatches(1), batch_size=None)
    quiet_trainer(max_steps=1, limit_val_batches=1, num_sanity_val_steps=0, gradient_clip_val=10.0).fit(
        model, train_dataloaders=loader, val_dataloaders=loader
    )
    after = model.state_dict()
    unchanged = {k for k in before if before[k].is_floating_point() and torch.equal(before[k], after[k])}
    # CS-LSTM's MSE pre-training scores the trajectory only: the maneuver heads wait for the NLL +
    # CE phase; the default recipe trains them from the first step
    heads = {k for k in before if k.startswith(("net.lat_head.", "net.lon_head.", "net.generator.lat_head.",
                                                "net.generator.lon_head."))}
    assert len(heads) == (0 if experiment == "table1_slstm" else 4)  # table1_slstm is uni-modal: no heads
    waiting = pretrain_epochs == 1 and recipe == "cslstm_schedule"
    assert unchanged == (heads if waiting else set()), f"{experiment}: {sorted(unchanged)}"
    assert all(torch.isfinite(v).all() for v in after.values() if v.is_floating_point())
    logged = model.trainer.logged_metrics
    assert float(logged["train/pretraining"]) == float(pretrain_epochs == 1)
    assert "train/mse_epoch" in logged or pretrain_epochs == 0  # the default recipe keeps an MSE term after
    assert {"val/rmse_1s", "val/rmse_5s", "val/lat_acc"} <= set(logged)


def test_table1_experiments_name_the_rows(tmp_path):
    names = {
        exp: compose_train(tmp_path, f"experiment={exp}").model.name
        for exp in ("table1_slstm", "table1_cslstm", "table1_cslstm_m", "table1_stdan", "table1_gava")
    }
    assert names == {"table1_slstm": "S-LSTM", "table1_cslstm": "CS-LSTM", "table1_cslstm_m": "CS-LSTM(M)",
                     "table1_stdan": "STDAN", "table1_gava": "GAVA"}
    assert compose_train(tmp_path, "experiment=table1_cslstm").model.net.use_maneuvers is False


@pytest.mark.parametrize("variant", ["cslstm", "stdan"])
def test_shared_metric_code_scores_the_baselines(tmp_path, variant):
    net = build_net(tmp_path, variant)
    batch = synthetic_batch(batch_size=8, seed=6)
    metrics = TrajectoryMetrics()
    metrics.update(run(net, batch), batch)
    results = metrics.compute()
    assert results["num_samples"] == 8
    assert all(results[f"rmse_{s}s"] > 0 for s in (1, 5))
    assert results["rmse_5s"] > results["rmse_1s"]  # an untrained model drifts away with the horizon

