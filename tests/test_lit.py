"""One optimisation step of every Table II configuration through the real Lightning loop."""

import lightning as L
import pytest
import torch
from hydra.utils import instantiate
from torch.utils.data import DataLoader, Dataset

from gava_lab.callbacks import ValidationHistory
from gava_lab.data.batch import FUT_STEPS
from helpers import synthetic_batch
from gava_lab.models.lit import TrajectoryPredictor
from gava_lab.reporting import experiments


class SyntheticBatches(Dataset):
    def __init__(self, n: int, batch_size: int = 16):
        self.n, self.batch_size = n, batch_size

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return synthetic_batch(batch_size=self.batch_size, seed=i)


def loader(n=1):
    return DataLoader(SyntheticBatches(n), batch_size=None)


def quiet_trainer(**kwargs):
    return L.Trainer(
        accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
        enable_model_summary=False, **kwargs,
    )


CSLSTM_AREA = "preprocessing/detection_area=cslstm"  # the synthetic batches hold CS-LSTM's 13 x 3 grid


@pytest.mark.parametrize("experiment", list(experiments.table_experiments(2).values()))
@pytest.mark.parametrize("pretrain_epochs", [1, 0])  # epoch 0 in the MSE phase / the NLL + CE phase
def test_one_training_step_per_ablation(cfg_train, experiment, pretrain_epochs):
    cfg = cfg_train(CSLSTM_AREA, f"experiment={experiment}", f"model.loss.pretrain_epochs={pretrain_epochs}")
    torch.manual_seed(0)
    model: TrajectoryPredictor = instantiate(cfg.model)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    quiet_trainer(max_steps=1, limit_val_batches=1, num_sanity_val_steps=0, gradient_clip_val=10.0).fit(
        model, train_dataloaders=loader(), val_dataloaders=loader()
    )
    after = model.state_dict()
    changed = [k for k in before if before[k].is_floating_point() and not torch.equal(before[k], after[k])]
    assert changed, f"{experiment}: no parameter moved"
    assert all(torch.isfinite(v).all() for v in after.values() if v.is_floating_point())
    logged = model.trainer.logged_metrics
    assert ("train/nll_epoch" in logged) == (pretrain_epochs == 0)
    assert float(logged["train/pretraining"]) == float(pretrain_epochs == 1)
    assert "train/mse_epoch" in logged or pretrain_epochs == 0  # the default recipe keeps an MSE term after
    assert {"val/rmse_1s", "val/rmse_5s", "val/lat_acc"} <= set(logged)


def test_ablation_switches_reach_the_network(cfg_train):
    names = {
        exp: instantiate(cfg_train(CSLSTM_AREA, f"experiment={exp}").model.net)
        for exp in ("table1_gava", "table2_no_iam", "table2_no_vm", "table2_nvm")
    }
    modules = {exp: {type(m).__name__ for m in net.modules()} for exp, net in names.items()}
    assert "OwnHistoryNodeEncoder" in modules["table2_no_iam"] - modules["table1_gava"]
    assert "UniformVisualMatrix" in modules["table2_no_vm"] - modules["table1_gava"]
    assert "FilteredPlusRawNodes" in modules["table2_nvm"] - modules["table1_gava"]


def test_without_teacher_forcing_and_with_a_scheduler(cfg_train):
    cfg = cfg_train(
        CSLSTM_AREA,
        "model.loss.pretrain_epochs=0",
        "model.loss.teacher_forcing=false",
        "+model.scheduler._target_=torch.optim.lr_scheduler.ReduceLROnPlateau",
        "+model.scheduler._partial_=true",
        "+model.scheduler.patience=0",
    )
    model = instantiate(cfg.model)
    history = ValidationHistory()
    quiet_trainer(max_epochs=1, limit_train_batches=1, limit_val_batches=1, num_sanity_val_steps=1,
                  callbacks=[history]).fit(model, train_dataloaders=loader(), val_dataloaders=loader())
    assert torch.isfinite(model.trainer.logged_metrics["train/nll_epoch"])
    assert [h["epoch"] for h in history.history] == [0]  # the sanity check is not recorded
    assert {"val/rmse_1s", "val/lat_acc"} <= set(history.history[0])


def test_test_step_fills_the_full_metric_set(cfg_train):
    cfg = cfg_train(CSLSTM_AREA, "model=constant_velocity")
    model = instantiate(cfg.model)
    quiet_trainer().test(model, dataloaders=loader(2), verbose=False)
    results = model.test_results
    assert results["num_samples"] == 32 and len(results["rmse_steps"]) == FUT_STEPS
    assert {"rmse_5s", "ade", "fde", "min_ade_6", "nll_mixture", "lat_acc", "rmse_by_speed", "rmse_by_automation"} <= set(results)
    # the metrics are reset after each test epoch
    quiet_trainer().test(model, dataloaders=loader(1), verbose=False)
    assert model.test_results["num_samples"] == 16


class FixedNet(torch.nn.Module):
    """Stand-in network: the same output for every sample, plus one trainable parameter."""

    def __init__(self):
        super().__init__()
        self.bias = torch.nn.Parameter(torch.zeros(()))

    def forward(self, batch):
        b = batch["fut"].shape[0]
        traj = torch.tensor([1.0, 2.0, 0.5, 0.25, 0.3]).expand(b, 6, FUT_STEPS, 5) + 0 * self.bias
        return {"traj": traj, "lat_prob": torch.full((b, 3), 1 / 3), "lon_prob": torch.full((b, 2), 0.5)}


def test_output_scale_reads_means_and_sigmas_in_scaled_units():
    batch = synthetic_batch(batch_size=2)
    out = TrajectoryPredictor(FixedNet(), output_scale=10.0)(batch)
    torch.testing.assert_close(out["traj"][0, 0, 0], torch.tensor([10.0, 20.0, 5.0, 2.5, 0.3]))
    with pytest.raises(ValueError, match="output_scale"):
        TrajectoryPredictor(FixedNet(), output_scale=0.0)


def test_kinematic_prior_adds_the_constant_velocity_rollout():
    from gava_lab.models.constant_velocity import ConstantVelocity

    batch = synthetic_batch(batch_size=3)
    plain = TrajectoryPredictor(FixedNet(), output_scale=10.0)(batch)["traj"]
    with_prior = TrajectoryPredictor(FixedNet(), output_scale=10.0, kinematic_prior=True)(batch)["traj"]
    rollout = ConstantVelocity()(batch)["traj"][:, :1, :, :2]
    torch.testing.assert_close(with_prior[..., :2], plain[..., :2] + rollout)
    torch.testing.assert_close(with_prior[..., 2:], plain[..., 2:])
