import math

import pytest
import torch

from gava_lab.data.batch import FUT_STEPS, HIST_STEPS
from helpers import synthetic_batch
from gava_lab.data.prediction import horizon_index, mode_index
from gava_lab.data.speed import KMH_PER_MS, speed_bin, speed_bin_labels
from gava_lab.metrics import HorizonRMSE, TrajectoryMetrics
from gava_lab.models.constant_velocity import ConstantVelocity

STEPS = torch.arange(1, FUT_STEPS + 1, dtype=torch.float64)


def hand_built(n_lon=2):
    """3 samples, 6 modes; mode m is off in x by (m + 1) * 0.1 * step (step 1-based).

    Predicted maneuvers: sample 0 -> (lat 2, lon 1) = mode 5, sample 1 -> (lat 1, lon 0) = mode 1,
    sample 2 -> (lat 0, lon 1) = mode 3. Ground truth points at mode 0 (zero error) for all, so
    using the labels instead of the predictions would give RMSE 0.
    Sample 2 lacks steps 11..25 (where its prediction is absurd).
    """
    b, m = 3, 3 * n_lon
    fut = torch.zeros(b, FUT_STEPS, 2, dtype=torch.float64)
    fut[..., 1] = STEPS * 4.0
    traj = torch.zeros(b, m, FUT_STEPS, 5, dtype=torch.float64)
    traj[..., 1] = fut[:, None, :, 1]
    traj[..., 0] = (torch.arange(m, dtype=torch.float64)[:, None] + 1) * 0.1 * STEPS
    traj[..., 2:4] = 1.0
    fut_mask = torch.ones(b, FUT_STEPS, dtype=torch.bool)
    fut_mask[2, 10:] = False
    traj[2, :, 10:, 0] = 1e6
    fut[2, 10:] = float("nan")
    lat = torch.tensor([[0.2, 0.3, 0.5], [0.1, 0.6, 0.3], [0.5, 0.3, 0.2]], dtype=torch.float64)
    lon = torch.tensor([[0.4, 0.6], [0.9, 0.1], [0.3, 0.7]], dtype=torch.float64)
    batch = {
        "fut": fut,
        "fut_mask": fut_mask,
        "lat_label": torch.zeros(b, dtype=torch.long),
        "lon_label": torch.zeros(b, dtype=torch.long),
        "speed": torch.tensor([5.0, 20.0, 30.0]),  # 18, 72, 108 km/h
        "automation": torch.tensor([0, 2, 2]),
    }
    return {"traj": traj, "lat_prob": lat, "lon_prob": lon}, batch


def expected_rmse(modes, present):
    """Per-step RMSE of x offsets (m + 1) * 0.1 * step over the samples in `present`."""
    out = []
    for t in range(FUT_STEPS):
        errs = [((mode + 1) * 0.1 * (t + 1)) ** 2 for mode, ok in zip(modes, present(t)) if ok]
        out.append(math.sqrt(sum(errs) / len(errs)) if errs else None)
    return out


def test_horizon_steps_are_1_to_5_seconds_at_5_hz():
    assert [horizon_index(s) for s in (1, 2, 3, 4, 5)] == [4, 9, 14, 19, 24]


def test_rmse_uses_predicted_maneuver_and_excludes_masked_steps():
    output, batch = hand_built()
    metrics = TrajectoryMetrics()
    metrics.update(output, batch)
    result = metrics.compute()
    modes = [mode_index(2, 1), mode_index(1, 0), mode_index(0, 1)]
    assert modes == [5, 1, 3]
    expected = expected_rmse(modes, lambda t: [True, True, t < 10])
    assert result["rmse_steps"] == pytest.approx(expected)
    for s, t in zip((1, 2, 3, 4, 5), (4, 9, 14, 19, 24)):
        assert result[f"rmse_{s}s"] == pytest.approx(expected[t])
    # 1 s and 2 s include sample 2, 3-5 s do not
    assert result["rmse_1s"] == pytest.approx(math.sqrt((0.6**2 + 0.2**2 + 0.4**2) * 25 / 3))
    assert result["rmse_5s"] == pytest.approx(math.sqrt((0.6**2 + 0.2**2) * 625 / 2))
    assert result["num_samples"] == 3 and result["num_steps_5s"] == 2
    assert result["lat_acc"] == pytest.approx(1 / 3) and result["lon_acc"] == pytest.approx(1 / 3)
    # ADE/FDE of the predicted mode; the minimum over all modes is mode 0's
    ade = [0.1 * (m + 1) * sum(range(1, n + 1)) / n for m, n in zip(modes, (25, 25, 10))]
    assert result["ade"] == pytest.approx(sum(ade) / 3)
    assert result["fde"] == pytest.approx((0.6 + 0.2) * 25 / 2)
    assert result["min_ade_6"] == pytest.approx(0.1 * (13 + 13 + 5.5) / 3)
    assert result["min_fde_6"] == pytest.approx(0.1 * 25)


def test_accumulates_over_batches_like_one_batch():
    output, batch = hand_built()
    whole = TrajectoryMetrics()
    whole.update(output, batch)
    split = TrajectoryMetrics()
    for rows in ([0], [1, 2]):
        split.update({k: v[rows] for k, v in output.items()}, {k: v[rows] for k, v in batch.items()})
    a, b = whole.compute(), split.compute()
    assert a["rmse_steps"] == pytest.approx(b["rmse_steps"])
    assert a["ade"] == pytest.approx(b["ade"]) and a["nll_mixture"] == pytest.approx(b["nll_mixture"])


def test_breakdown_by_speed_and_automation():
    output, batch = hand_built()
    metrics = TrajectoryMetrics(speed_thresholds_kmh=[30, 60, 90])
    metrics.update(output, batch)
    result = metrics.compute()
    by_speed = result["rmse_by_speed"]
    assert list(by_speed) == ["<30 km/h", "30-60 km/h", "60-90 km/h", ">=90 km/h"]
    assert by_speed["<30 km/h"]["num_samples"] == 1
    assert by_speed["<30 km/h"]["rmse_5s"] == pytest.approx(0.6 * 25)
    assert by_speed["30-60 km/h"] == {**{f"rmse_{s}s": None for s in range(1, 6)}, "num_samples": 0}
    assert by_speed["60-90 km/h"]["rmse_3s"] == pytest.approx(0.2 * 15)
    assert by_speed[">=90 km/h"]["rmse_1s"] == pytest.approx(0.4 * 5)
    assert by_speed[">=90 km/h"]["rmse_3s"] is None  # its only sample has no 3 s step
    by_aut = result["rmse_by_automation"]
    assert [by_aut[k]["num_samples"] for k in ("human", "ACC", "CACC")] == [1, 0, 2]
    assert by_aut["CACC"]["rmse_1s"] == pytest.approx(math.sqrt((0.2**2 + 0.4**2) * 25 / 2))
    assert by_aut["CACC"]["rmse_5s"] == pytest.approx(0.2 * 25)


def test_speed_bin_edges():
    thresholds = torch.tensor([30.0, 60.0, 90.0])
    kmh = torch.tensor([0.0, 29.9, 30.0, 59.9, 60.0, 90.0, 200.0])
    assert speed_bin(kmh / KMH_PER_MS, thresholds).tolist() == [0, 0, 1, 1, 2, 3, 3]
    assert speed_bin_labels([30, 60, 90])[1] == "30-60 km/h"


def test_horizon_rmse_ignores_out_of_range_groups():
    metric = HorizonRMSE(num_groups=2)
    xy = torch.ones(3, FUT_STEPS, 2)
    metric.update(xy, torch.zeros(3, FUT_STEPS, 2), torch.ones(3, FUT_STEPS, dtype=torch.bool), torch.tensor([0, 5, -1]))
    result = metric.compute()
    assert result["samples"].tolist() == [1, 0]
    assert torch.allclose(result["rmse"][0], torch.full((FUT_STEPS,), math.sqrt(2), dtype=torch.float64))
    assert torch.isnan(result["rmse"][1]).all()


def straight_line_batch(acceleration=0.0):
    """Targets on straight lines at integer metres per step (exact in float32)."""
    batch = synthetic_batch(batch_size=4, seed=0)
    speed_steps = torch.tensor([1.0, 3.0, 5.0, 6.0])  # metres per 0.2 s step
    lateral = torch.tensor([0.0, 0.0, 1.0, -1.0])  # lane-change drift, metres per step
    past = torch.arange(-HIST_STEPS + 1, 1, dtype=torch.float32)
    future = torch.arange(1, FUT_STEPS + 1, dtype=torch.float32)
    batch["hist"][..., 0] = lateral[:, None] * past
    batch["hist"][..., 1] = speed_steps[:, None] * past + 0.5 * acceleration * past**2
    batch["fut"][..., 0] = lateral[:, None] * future
    batch["fut"][..., 1] = speed_steps[:, None] * future + 0.5 * acceleration * future**2
    return batch


def test_constant_velocity_is_exact_on_straight_constant_speed_lines():
    batch = straight_line_batch()
    metrics = TrajectoryMetrics()
    metrics.update(ConstantVelocity(window=1)(batch), batch)
    result = metrics.compute()
    assert all(v == 0.0 for v in result["rmse_steps"])
    assert result["ade"] == 0.0 and result["fde"] == 0.0


def test_constant_velocity_window_and_acceleration():
    batch = straight_line_batch(acceleration=0.5)
    out = ConstantVelocity(window=3, acceleration=True)(batch)
    assert out["traj"].shape == (4, 6, FUT_STEPS, 5)
    torch.testing.assert_close(out["traj"][:, 0, :, :2], batch["fut"])
    torch.testing.assert_close(out["traj"][:, 5], out["traj"][:, 0])
    torch.testing.assert_close(out["lat_prob"].sum(-1), torch.ones(4))
    # without acceleration the constant-acceleration track is missed
    plain = ConstantVelocity(window=1)(batch)
    assert not torch.allclose(plain["traj"][:, 0, :, :2], batch["fut"])


def test_constant_velocity_shrinks_its_window_to_the_valid_history():
    batch = straight_line_batch()
    batch["hist_mask"][:, :-2] = False  # only the present and one step before
    batch["hist"][:, :-2] = 1e3  # garbage where invalid
    out = ConstantVelocity(window=5)(batch)
    torch.testing.assert_close(out["traj"][:, 0, :, :2], batch["fut"])
    batch["hist_mask"][:, :-1] = False  # only the present: stand still
    out = ConstantVelocity(window=5)(batch)
    assert (out["traj"][:, 0, :, :2] == batch["hist"][:, -1:, :2]).all()
