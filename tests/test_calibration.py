"""Calibration metrics: ellipse coverage against samples of known Gaussians (calibrated,
over- and under-confident), the maneuver heads' base rate and ECE, and the block every test
run writes into metrics.json."""

import json
import math

import pytest
import torch

from gava_lab.data.batch import FUT_STEPS
from gava_lab.metrics import EllipseCoverage, ManeuverCalibration, TrajectoryMetrics, expected_coverage
from gava_lab.metrics.calibration import squared_mahalanobis


def gaussian_futures(n=20000, seed=0):
    """(n, T, 5) random bivariate Gaussians (sigmas 0.3-3 m, rho in (-0.8, 0.8)) and one draw
    of the future from each: (n, T, 2)."""
    g = torch.Generator().manual_seed(seed)
    mu = torch.randn(n, FUT_STEPS, 2, generator=g, dtype=torch.float64) * 10
    sigma = 0.3 + 2.7 * torch.rand(n, FUT_STEPS, 2, generator=g, dtype=torch.float64)
    rho = 1.6 * torch.rand(n, FUT_STEPS, 1, generator=g, dtype=torch.float64) - 0.8
    z = torch.randn(n, FUT_STEPS, 2, generator=g, dtype=torch.float64)
    x = mu[..., 0] + sigma[..., 0] * z[..., 0]
    y = mu[..., 1] + sigma[..., 1] * (rho[..., 0] * z[..., 0] + torch.sqrt(1 - rho[..., 0] ** 2) * z[..., 1])
    return torch.cat([mu, sigma, rho], -1), torch.stack([x, y], -1)


def coverage_of(params, fut, mask=None):
    metric = EllipseCoverage(num_steps=fut.shape[1])
    metric.update(params, fut, torch.ones(fut.shape[:2], dtype=torch.bool) if mask is None else mask)
    return metric.compute()["coverage"]


def test_expected_coverage_of_a_bivariate_gaussian():
    assert expected_coverage(1) == pytest.approx(0.3935, abs=1e-4)
    assert expected_coverage(2) == pytest.approx(0.8647, abs=1e-4)


def test_mahalanobis_matches_the_inverse_covariance():
    params = torch.tensor([1.0, -2.0, 1.5, 0.5, 0.6], dtype=torch.float64)
    point = torch.tensor([2.0, -1.0], dtype=torch.float64)
    sx, sy, rho = 1.5, 0.5, 0.6
    cov = torch.tensor([[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]], dtype=torch.float64)
    d = point - params[:2]
    assert float(squared_mahalanobis(params, point)) == pytest.approx(float(d @ torch.linalg.inv(cov) @ d))


def test_calibrated_gaussians_cover_39_and_86_percent_at_every_step():
    params, fut = gaussian_futures()
    coverage = coverage_of(params, fut)
    # 20,000 draws per step: the binomial standard error is 0.35 points
    assert torch.allclose(coverage[0], torch.full((FUT_STEPS,), 0.3935, dtype=torch.float64), atol=0.015)
    assert torch.allclose(coverage[1], torch.full((FUT_STEPS,), 0.8647, dtype=torch.float64), atol=0.01)


@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_over_and_under_confident_sigmas(scale):
    """Sigmas scaled by s: d^2 shrinks by s^2, so P(inside k sigma) = 1 - exp(-(k s)^2 / 2)."""
    params, fut = gaussian_futures(seed=1)
    params = params.clone()
    params[..., 2:4] *= scale
    coverage = coverage_of(params, fut).mean(1)
    for level, value in zip((1, 2), coverage):
        assert float(value) == pytest.approx(expected_coverage(level * scale), abs=0.01)
    if scale < 1:  # over-confident: well below the calibrated share
        assert float(coverage[0]) < 0.2 and float(coverage[1]) < 0.5
    else:  # under-confident: above it
        assert float(coverage[0]) > 0.8 and float(coverage[1]) > 0.99


def test_coverage_skips_missing_steps_and_accumulates():
    params, fut = gaussian_futures(n=400, seed=2)
    mask = torch.ones(400, FUT_STEPS, dtype=torch.bool)
    mask[:, 10:] = False
    fut = fut.clone()
    fut[:, 10:] = float("nan")
    metric = EllipseCoverage()
    metric.update(params[:200], fut[:200], mask[:200])
    metric.update(params[200:], fut[200:], mask[200:])
    result = metric.compute()
    assert torch.isnan(result["coverage"][:, 10:]).all() and (result["count"][:10] == 400).all()
    assert torch.allclose(result["coverage"][:, :10], coverage_of(params[:, :10], fut[:, :10]))


def test_maneuver_base_rate_accuracy_and_ece_by_hand():
    prob = torch.tensor([[0.92, 0.04, 0.04], [0.64, 0.26, 0.1], [0.2, 0.72, 0.08], [0.1, 0.15, 0.75]])
    label = torch.tensor([0, 1, 1, 0])
    metric = ManeuverCalibration(3, num_bins=10)
    metric.update(prob, label)
    result = metric.compute()
    assert float(result["accuracy"]) == pytest.approx(0.5)
    assert float(result["base_rate"]) == pytest.approx(0.5)
    # bins 9 (0.92, right), 6 (0.64, wrong), 7 (0.72, right; 0.75, wrong)
    # per bin |accuracy - mean confidence| x its count, over all: bin 7 is 1 of 2 right at 0.735
    ece = (abs(1 - 0.92) + abs(0 - 0.64) + 2 * abs(0.5 - 0.735)) / 4
    assert float(result["ece"]) == pytest.approx(ece)
    assert result["bin_count"].tolist() == [0, 0, 0, 0, 0, 0, 1, 2, 0, 1]
    assert float(result["bin_accuracy"][7]) == pytest.approx(0.5)
    assert math.isnan(float(result["bin_confidence"][0]))


def test_ece_small_for_calibrated_probabilities_and_large_for_sharpened_ones():
    g = torch.Generator().manual_seed(3)
    prob = torch.softmax(torch.randn(50000, 3, generator=g) * 1.5, -1)
    label = torch.multinomial(prob, 1, generator=g).squeeze(1)  # labels drawn from the predictions
    sharp = torch.softmax(torch.log(prob) * 4, -1)
    calibrated, overconfident = ManeuverCalibration(3), ManeuverCalibration(3)
    calibrated.update(prob, label)
    overconfident.update(sharp, label)
    assert float(calibrated.compute()["ece"]) < 0.01
    assert float(overconfident.compute()["ece"]) > 0.1


def test_every_test_run_reports_the_calibration_block():
    params, fut = gaussian_futures(n=64, seed=4)
    traj = params[:, None].expand(-1, 6, -1, -1).float()
    output = {"traj": traj, "lat_prob": torch.full((64, 3), 1 / 3), "lon_prob": torch.tensor([[0.8, 0.2]]).expand(64, 2)}
    batch = {"fut": fut.float(), "fut_mask": torch.ones(64, FUT_STEPS, dtype=torch.bool),
             "lat_label": torch.zeros(64, dtype=torch.long), "lon_label": (torch.arange(64) % 4 == 0).long(),
             "speed": torch.full((64,), 20.0), "automation": torch.zeros(64, dtype=torch.long)}
    metrics = TrajectoryMetrics()
    metrics.update(output, batch)
    result = json.loads(json.dumps(metrics.compute()))
    block = result["calibration"]
    assert set(block) == {*(f"coverage_{k}sigma_{h}s" for k in (1, 2) for h in range(1, 6)), "lat", "lon"}
    single = coverage_of(params, fut)
    assert block["coverage_1sigma_5s"] == pytest.approx(float(single[0, 24]), abs=1e-6)
    assert block["lon"]["base_rate"] == pytest.approx(0.75) and block["lon"]["accuracy"] == pytest.approx(0.75)
    assert block["lon"]["ece"] == pytest.approx(0.05, abs=1e-6)  # confidence 0.8, accuracy 0.75
    assert sum(block["lat"]["reliability"]["count"]) == 64
