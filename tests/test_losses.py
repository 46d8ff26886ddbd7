import math

import pytest
import torch
from torch.distributions import MultivariateNormal

from gava_lab.data.batch import FUT_STEPS
from helpers import synthetic_batch
from gava_lab.data.prediction import mode_index, select_mode
from gava_lab.losses import (
    TrajectoryLoss,
    bivariate_gaussian_nll,
    maneuver_cross_entropy,
    masked_mse,
    masked_nll,
    mixture_step_nll,
    mixture_trajectory_nll,
)


def random_params(shape, seed=0):
    g = torch.Generator().manual_seed(seed)
    mu = torch.randn(*shape, 2, generator=g, dtype=torch.float64) * 3
    sigma = 0.2 + 2 * torch.rand(*shape, 2, generator=g, dtype=torch.float64)
    rho = 1.9 * torch.rand(*shape, 1, generator=g, dtype=torch.float64) - 0.95
    return torch.cat([mu, sigma, rho], -1)


def torch_nll(params, target):
    mu, sx, sy, rho = params[..., :2], params[..., 2], params[..., 3], params[..., 4]
    cov = torch.stack(
        [torch.stack([sx * sx, rho * sx * sy], -1), torch.stack([rho * sx * sy, sy * sy], -1)], -2
    )
    return -MultivariateNormal(mu, covariance_matrix=cov).log_prob(target)


def test_nll_equals_multivariate_normal_density():
    params = random_params((500,), seed=1)
    target = torch.randn(500, 2, generator=torch.Generator().manual_seed(2), dtype=torch.float64) * 3
    ours = bivariate_gaussian_nll(params, target)
    torch.testing.assert_close(ours, torch_nll(params, target), rtol=1e-10, atol=1e-10)


def test_nll_at_the_mean_of_a_standard_normal():
    params = torch.tensor([[1.0, -2.0, 1.0, 1.0, 0.0]])
    assert bivariate_gaussian_nll(params, torch.tensor([[1.0, -2.0]])).item() == pytest.approx(math.log(2 * math.pi))


def test_masked_mse_ignores_masked_steps():
    fut = torch.zeros(2, FUT_STEPS, 2)
    pred = torch.zeros(2, FUT_STEPS, 2)
    pred[0, :10] = torch.tensor([3.0, 4.0])  # squared error 25 on 10 valid steps
    pred[0, 10:] = 1e6  # huge error on steps that are missing
    fut[0, 10:] = float("nan")  # missing future may hold anything
    mask = torch.ones(2, FUT_STEPS, dtype=torch.bool)
    mask[0, 10:] = False
    expected = 25.0 * 10 / (10 + FUT_STEPS)
    pred.requires_grad_(True)
    loss = masked_mse(pred, fut, mask)
    loss.backward()
    assert loss.item() == pytest.approx(expected)
    assert torch.isfinite(pred.grad).all() and (pred.grad[0, 10:] == 0).all()


def test_masked_nll_ignores_masked_steps():
    params = random_params((3, FUT_STEPS), seed=4).float()
    fut = torch.randn(3, FUT_STEPS, 2)
    mask = torch.rand(3, FUT_STEPS, generator=torch.Generator().manual_seed(5)) > 0.4
    fut_nan = torch.where(mask[..., None], fut, torch.nan)
    expected = bivariate_gaussian_nll(params, fut)[mask].mean()
    torch.testing.assert_close(masked_nll(params, fut_nan, mask), expected)


def mixture_case(seed=0, b=4, n_lon=2):
    g = torch.Generator().manual_seed(seed)
    m = 3 * n_lon
    traj = random_params((b, m, FUT_STEPS), seed=seed)
    lat = torch.softmax(torch.randn(b, 3, generator=g, dtype=torch.float64), -1)
    lon = torch.softmax(torch.randn(b, n_lon, generator=g, dtype=torch.float64), -1)
    fut = torch.randn(b, FUT_STEPS, 2, generator=g, dtype=torch.float64) * 3
    mask = torch.ones(b, FUT_STEPS, dtype=torch.bool)
    mask[0, 20:] = False
    return traj, lat, lon, fut, mask


def test_mixture_nll_matches_explicit_sum_over_modes():
    mpmath = pytest.importorskip("mpmath")
    traj, lat, lon, fut, mask = mixture_case()
    b = traj.shape[0]
    step = torch.zeros(b, FUT_STEPS, dtype=torch.float64)
    whole = torch.zeros(b, dtype=torch.float64)
    for i in range(b):  # densities summed in arbitrary precision, no log-sum-exp
        density = [mpmath.mpf(0)] * FUT_STEPS
        path = mpmath.mpf(0)
        for la in range(3):
            for lo in range(lon.shape[1]):
                w = mpmath.mpf(float(lat[i, la] * lon[i, lo]))
                nll = torch_nll(traj[i, mode_index(la, lo)], fut[i])
                n = [mpmath.exp(-mpmath.mpf(float(v))) for v in nll]
                density = [d + w * nt for d, nt in zip(density, n)]
                path += w * mpmath.fprod(nt for nt, ok in zip(n, mask[i]) if ok)
        step[i] = torch.tensor([float(-mpmath.log(d)) if ok else 0.0 for d, ok in zip(density, mask[i])])
        whole[i] = float(-mpmath.log(path))
    torch.testing.assert_close(mixture_step_nll(traj, lat, lon, fut, mask), step)
    torch.testing.assert_close(mixture_trajectory_nll(traj, lat, lon, fut, mask), whole)


def test_mixture_with_certain_maneuver_reduces_to_that_mode():
    traj, _, _, fut, mask = mixture_case(seed=3)
    lat = torch.tensor([[0.0, 1.0, 0.0]] * 4, dtype=torch.float64)
    lon = torch.tensor([[0.0, 1.0]] * 4, dtype=torch.float64)
    single = bivariate_gaussian_nll(traj[:, mode_index(1, 1)], fut)
    torch.testing.assert_close(mixture_step_nll(traj, lat, lon, fut, mask), torch.where(mask, single, 0.0))
    # zero-probability modes drop out without NaN gradients
    lat.requires_grad_(True)
    mixture_trajectory_nll(traj, lat, lon, fut, mask).sum().backward()
    assert torch.isfinite(lat.grad).all()


def test_cross_entropy_and_mode_selection():
    prob = torch.tensor([[0.7, 0.2, 0.1], [0.1, 0.1, 0.8]])
    assert maneuver_cross_entropy(prob, torch.tensor([0, 2])).item() == pytest.approx(
        -(math.log(0.7) + math.log(0.8)) / 2
    )
    traj = torch.arange(2 * 6 * 3 * 5, dtype=torch.float32).view(2, 6, 3, 5)
    torch.testing.assert_close(select_mode(traj, torch.tensor([4, 1])), torch.stack([traj[0, 4], traj[1, 1]]))


def test_loss_phases_and_teacher_forcing():
    batch = synthetic_batch(batch_size=6, seed=1)
    traj, lat, lon, _, _ = mixture_case(seed=2, b=6)
    out = {"traj": traj.float(), "lat_prob": lat.float(), "lon_prob": lon.float()}
    true = mode_index(batch["lat_label"], batch["lon_label"])
    forced = TrajectoryLoss(pretrain_epochs=2, teacher_forcing=True)

    pre = forced(out, batch, epoch=1)
    assert set(pre) == {"loss", "mse"}
    torch.testing.assert_close(pre["loss"], masked_mse(select_mode(out["traj"], true)[..., :2], batch["fut"], batch["fut_mask"]))

    post = forced(out, batch, epoch=2)
    assert set(post) == {"loss", "nll", "ce_lat", "ce_lon"}
    expected_nll = masked_nll(select_mode(out["traj"], true), batch["fut"], batch["fut_mask"])
    torch.testing.assert_close(post["nll"], expected_nll)
    torch.testing.assert_close(post["loss"], post["nll"] + post["ce_lat"] + post["ce_lon"])

    free = TrajectoryLoss(pretrain_epochs=0, teacher_forcing=False)(out, batch, epoch=0)
    n_valid = batch["fut_mask"].sum()
    mix = mixture_trajectory_nll(out["traj"], out["lat_prob"], out["lon_prob"], batch["fut"], batch["fut_mask"])
    torch.testing.assert_close(free["nll"], mix.sum() / n_valid)

    with_ce = TrajectoryLoss(pretrain_epochs=2, pretrain_ce=True, ce_weight=0.5)(out, batch, epoch=0)
    assert set(with_ce) == {"loss", "mse", "ce_lat", "ce_lon"}
    torch.testing.assert_close(with_ce["mse"], pre["mse"])
    torch.testing.assert_close(with_ce["loss"], pre["mse"] + 0.5 * (post["ce_lat"] + post["ce_lon"]))

    # winner-takes-all MSE never exceeds the teacher-forced one
    wta = TrajectoryLoss(pretrain_epochs=1, teacher_forcing=False)(out, batch, epoch=0)
    assert wta["mse"] <= pre["mse"]
