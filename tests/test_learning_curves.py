"""The learning-curve instrumentation of issue 17: maneuver scores beside their base rates, the
three readings of the mixture, the recipe's loss options, per-module gradient norms, learning-rate
factors per module, and ``gava-lab curves`` over a resumed run's logs."""

from __future__ import annotations

import math

import pandas as pd
import pytest
import torch
from hydra.utils import instantiate

from gava_lab.config import compose
from gava_lab.data.batch import FUT_STEPS
from gava_lab.losses.trajectory import TrajectoryLoss, balanced_class_weights, maneuver_cross_entropy
from gava_lab.metrics import ManeuverScores, ModeReadings
from gava_lab.reporting.curves import read_curves, run_figure, study_table
from helpers import synthetic_batch
from test_lit import CSLSTM_AREA, loader, quiet_trainer


def test_maneuver_scores_against_hand_counts() -> None:
    labels = torch.tensor([0, 0, 0, 0, 0, 0, 1, 1, 2, 2])
    predicted = torch.tensor([0, 0, 0, 0, 0, 1, 1, 0, 2, 0])
    prob = torch.full((10, 3), 0.1).scatter(1, predicted[:, None], 0.8)
    scores = ManeuverScores(3)
    scores.update(prob[:4], labels[:4])
    scores.update(prob[4:], labels[4:])
    out = scores.compute()
    assert out["accuracy"] == pytest.approx(7 / 10)
    assert out["balanced_accuracy"] == pytest.approx((5 / 6 + 1 / 2 + 1 / 2) / 3)
    assert out["cross_entropy"] == pytest.approx(-(7 * math.log(0.8) + 3 * math.log(0.1)) / 10)
    assert out["base_accuracy"] == pytest.approx(0.6)
    freq = torch.tensor([0.6, 0.2, 0.2])
    assert out["base_cross_entropy"] == pytest.approx(float(-(freq * freq.log()).sum()))
    # a head that always says the majority class sits at the base rate, balanced accuracy 1/3
    base = ManeuverScores(3)
    base.update(torch.tensor([[0.6, 0.2, 0.2]]).expand(10, 3), labels)
    assert base.compute()["balanced_accuracy"] == pytest.approx(1 / 3)
    assert base.compute()["cross_entropy"] == pytest.approx(out["base_cross_entropy"])


def test_mode_readings_predicted_true_and_oracle() -> None:
    batch = synthetic_batch(8, seed=1)
    fut = batch["fut"]
    traj = torch.zeros(8, 6, FUT_STEPS, 5)
    traj[..., 2:4] = 1.0
    true = batch["lon_label"] * 3 + batch["lat_label"]
    traj[torch.arange(8), true, :, :2] = fut  # the true maneuver's mode is exact
    lat = torch.full((8, 3), 0.1).scatter(1, ((batch["lat_label"] + 1) % 3)[:, None], 0.8)  # always wrong
    output = {"traj": traj, "lat_prob": lat, "lon_prob": torch.full((8, 2), 0.5)}
    readings = ModeReadings()
    readings.update(output, batch)
    rmse = readings.compute()
    valid = batch["fut_mask"].any(0)
    assert torch.allclose(rmse["true"][valid], torch.zeros(int(valid.sum()), dtype=torch.float64), atol=1e-6)
    assert torch.allclose(rmse["oracle"][valid], rmse["true"][valid])
    assert (rmse["predicted"][valid] > 0.1).all()


def test_balanced_class_weights_average_one_over_the_labels() -> None:
    counts = torch.tensor([90, 6, 4])
    weights = balanced_class_weights(counts, 1.0)
    freq = counts / counts.sum()
    assert float((freq * weights).sum()) == pytest.approx(1.0)
    assert float(weights[1] * freq[1]) == pytest.approx(float(weights[0] * freq[0]))  # power 1: equal totals
    assert torch.allclose(balanced_class_weights(counts, 0.0), torch.ones(3))
    assert balanced_class_weights(torch.tensor([5, 0, 5]), 0.5)[1] == 0
    prob = torch.tensor([[0.5, 0.25, 0.25], [0.2, 0.6, 0.2]])
    label = torch.tensor([0, 1])
    plain = maneuver_cross_entropy(prob, label)
    weighted = maneuver_cross_entropy(prob, label, torch.tensor([1.0, 3.0, 1.0]))
    assert float(weighted) == pytest.approx(float(-(math.log(0.5) + 3 * math.log(0.6)) / 2))
    assert float(plain) == pytest.approx(float(-(math.log(0.5) + math.log(0.6)) / 2))


def _output_and_batch():
    torch.manual_seed(0)
    batch = synthetic_batch(8, seed=2)
    traj = torch.randn(8, 6, FUT_STEPS, 5)
    traj[..., 2:4] = 1.0 + traj[..., 2:4].abs()
    traj[..., 4] = 0.0
    output = {"traj": traj, "lat_prob": torch.softmax(torch.randn(8, 3), -1),
              "lon_prob": torch.softmax(torch.randn(8, 2), -1)}
    return output, batch


def test_mse_kept_beside_the_nll_and_the_ce_from_the_start() -> None:
    output, batch = _output_and_batch()
    plain = TrajectoryLoss(pretrain_epochs=1)(output, batch, epoch=1)
    kept = TrajectoryLoss(pretrain_epochs=1, mse_weight=0.5)(output, batch, epoch=1)
    assert "mse" not in plain and {"mse", "nll", "ce_lat", "ce_lon"} <= set(kept)
    assert float(kept["loss"]) == pytest.approx(float(plain["loss"] + 0.5 * kept["mse"]), rel=1e-6)
    pretraining = TrajectoryLoss(pretrain_epochs=1, pretrain_ce=True)(output, batch, epoch=0)
    assert float(pretraining["loss"]) == pytest.approx(float(pretraining["mse"] + pretraining["ce_lat"]
                                                             + pretraining["ce_lon"]), rel=1e-6)
    with pytest.raises(ValueError, match="mse_weight"):
        TrajectoryLoss(mse_weight=-1)


def test_teacher_forced_pretraining_then_the_mixture_nll() -> None:
    from gava_lab.losses import mixture_trajectory_nll

    output, batch = _output_and_batch()
    hybrid = TrajectoryLoss(pretrain_epochs=1, teacher_forcing=True, mixture_nll=True)
    forced = TrajectoryLoss(pretrain_epochs=1, teacher_forcing=True)
    assert float(hybrid(output, batch, epoch=0)["mse"]) == float(forced(output, batch, epoch=0)["mse"])
    mixture = mixture_trajectory_nll(output["traj"], output["lat_prob"], output["lon_prob"], batch["fut"],
                                     batch["fut_mask"]).sum() / batch["fut_mask"].sum()
    assert float(hybrid(output, batch, epoch=1)["nll"]) == pytest.approx(float(mixture), rel=1e-6)
    assert float(forced(output, batch, epoch=1)["nll"]) != pytest.approx(float(mixture), rel=1e-3)


def test_ce_balance_weights_from_the_training_labels() -> None:
    output, batch = _output_and_batch()
    loss = TrajectoryLoss(pretrain_epochs=0, ce_balance=1.0)
    unweighted = loss(output, batch, epoch=0)["ce_lat"]
    loss.set_class_frequencies(torch.tensor([80, 10, 10]), torch.tensor([70, 30, 0]))
    weighted = loss(output, batch, epoch=0)["ce_lat"]
    weights = balanced_class_weights(torch.tensor([80, 10, 10]), 1.0)
    expected = maneuver_cross_entropy(output["lat_prob"], batch["lat_label"], weights)
    assert float(weighted) == pytest.approx(float(expected)) and float(weighted) != pytest.approx(float(unweighted))


def test_gradient_norms_per_module_are_logged_before_clipping(cfg_train) -> None:
    cfg = cfg_train(CSLSTM_AREA, "model.loss.pretrain_epochs=0")
    torch.manual_seed(0)
    model = instantiate(cfg.model)
    quiet_trainer(max_steps=1, limit_val_batches=0, num_sanity_val_steps=0, gradient_clip_val=1e-6,
                  log_every_n_steps=1).fit(model, train_dataloaders=loader())
    logged = model.trainer.logged_metrics
    parts = {k.rsplit("/", 1)[1] for k in logged if k.startswith("train/grad_norm/")}
    assert {"context", "interaction", "vision", "priority", "total"} <= parts
    total = float(logged["train/grad_norm/total"])
    assert total > 1e-3  # the norm before the (tiny) clip
    squares = sum(float(logged[f"train/grad_norm/{p}"]) ** 2 for p in parts - {"total"})
    assert total == pytest.approx(math.sqrt(squares), rel=1e-4)


def test_validation_logs_the_three_readings_and_the_base_rates(cfg_train) -> None:
    cfg = cfg_train(CSLSTM_AREA)
    model = instantiate(cfg.model)
    quiet_trainer(max_steps=1, limit_val_batches=1, num_sanity_val_steps=0).fit(
        model, train_dataloaders=loader(), val_dataloaders=loader())
    logged = set(model.trainer.logged_metrics)
    expected = {"val/rmse_5s", "val/rmse_true_5s", "val/rmse_oracle_5s", "val/lat_bacc", "val/lon_bacc",
                "val/lat_ce", "val/lat_ce_base", "val/lat_acc_base", "val/lon_acc"}
    assert expected <= logged


def test_lr_scales_make_parameter_groups(cfg_train) -> None:
    cfg = cfg_train(CSLSTM_AREA, "experiment=table2_learned_vm")
    model = instantiate(cfg.model)
    groups = model.configure_optimizers().param_groups
    vm = {id(p) for p in model.net.vision.visual_matrix.parameters()}
    assert len(groups) == 2 and {id(p) for p in groups[0]["params"]} == vm
    assert groups[0]["lr"] == pytest.approx(10 * groups[1]["lr"])
    assert sum(len(g["params"]) for g in groups) == len(list(model.parameters()))
    bad = instantiate(cfg_train(CSLSTM_AREA, "+model.lr_scales={net.nowhere: 2}").model)
    with pytest.raises(ValueError, match="net.nowhere"):
        bad.configure_optimizers()


def _write_log(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(path, index=False)


def test_curves_join_the_invocations_of_a_resumed_run(tmp_path) -> None:
    run = tmp_path / "run"
    first = [{"step": s, "train/loss_step": 10.0 - s, "val/rmse_5s": None} for s in range(0, 12, 2)]
    first.append({"step": 9, "train/loss_step": None, "val/rmse_5s": 8.0})
    # killed after step 10; the resumed invocation redoes steps 8 and 10 (other numbers) and goes on
    second = [{"step": s, "train/loss_step": 100.0 + s, "val/rmse_5s": None} for s in range(8, 20, 2)]
    second.append({"step": 19, "train/loss_step": None, "val/rmse_5s": 7.0})
    _write_log(run / "csv" / "version_0" / "metrics.csv", first)
    _write_log(run / "csv" / "version_1" / "metrics.csv", second)
    curves = read_curves(run)
    assert curves["step"].is_monotonic_increasing and curves["step"].is_unique
    by_step = curves.set_index("step")["train/loss_step"]
    assert by_step[6] == 4.0 and by_step[8] == 108.0 and by_step[18] == 118.0
    table = study_table([run], ["r"])
    assert table.loc[0, "best_rmse_5s"] == 7.0 and table.loc[0, "best_step"] == 19 and table.loc[0, "steps"] == 19
    run_figure(run)  # draws with the columns it has
    with pytest.raises(FileNotFoundError, match="nothing logged"):
        read_curves(tmp_path / "empty")


def test_curves_command_writes_a_png(tmp_path, capsys) -> None:
    from gava_lab.reporting.curves import main

    run = tmp_path / "study" / "a" / "seed1"
    _write_log(run / "csv" / "version_0" / "metrics.csv",
               [{"step": 4, "val/rmse_5s": 9.0, "val/rmse_true_5s": 8.0, "val/lat_bacc": 0.4}])
    main([str(run), str(run), "--out", str(tmp_path / "c.png"), "--table"])
    assert (tmp_path / "c.png").stat().st_size > 1000
    assert "| a |" in capsys.readouterr().out


def test_recipes_compose_with_every_model() -> None:
    for recipe in ("cslstm_schedule", "ce_from_start", "mixture_nll", "balanced_ce", "loose_clip", "cosine_lr",
                   "mse_kept", "tf_mixture"):
        for experiment in ("table1_gava", "table1_stdan", "table1_cslstm"):
            cfg = compose("train", [f"experiment={experiment}", f"recipe={recipe}"])
            TrajectoryLoss(**cfg.model.loss)
            if cfg.model.scheduler is not None:
                instantiate(cfg.model.scheduler)(optimizer=torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=1.0))
