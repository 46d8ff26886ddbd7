"""Bivariate Gaussian negative log-likelihoods of predicted trajectories.

Derivation. For a position ``(x, y)`` under a bivariate normal with means ``mu_x, mu_y``,
standard deviations ``sigma_x, sigma_y > 0`` and correlation ``rho in (-1, 1)``, the covariance
is ``S = [[sx^2, rho sx sy], [rho sx sy, sy^2]]`` with ``det S = sx^2 sy^2 (1 - rho^2)`` and

    S^-1 = 1 / (1 - rho^2) * [[1/sx^2, -rho/(sx sy)], [-rho/(sx sy), 1/sy^2]].

With the standardised residuals ``zx = (x - mu_x) / sx`` and ``zy = (y - mu_y) / sy`` the
quadratic form is ``d^T S^-1 d = (zx^2 + zy^2 - 2 rho zx zy) / (1 - rho^2)``, so the density

    N(x, y) = exp(-d^T S^-1 d / 2) / (2 pi sqrt(det S))

gives

    -log N = log(2 pi) + log sx + log sy + 1/2 log(1 - rho^2)
             + (zx^2 + zy^2 - 2 rho zx zy) / (2 (1 - rho^2)).

Note: the conv-social-pooling reference code (Deo & Trivedi, 2018, ``maskedNLLTest``) treats
its ``sigX`` output as an inverse standard deviation and its maneuver branch has a sign/factor
slip; nothing here follows it. Sigmas here are standard deviations in metres.

The mixture over maneuver modes (weights ``w_m = P(lat_m) P(lon_m)``) comes in two forms:

- per step (the CS-LSTM evaluation convention, used for NLL at each horizon):
  ``-log sum_m w_m N_m,t(y_t)``, one value per future step;
- per trajectory (the likelihood of the whole future under the mixture of trajectory modes):
  ``-log sum_m w_m prod_t N_m,t(y_t)``, i.e. log-sum-exp over modes of
  ``log w_m + sum_t log N_m,t`` with the sum over the valid steps only.
"""

from __future__ import annotations

import math

import torch

from gava_lab.data.prediction import per_mode

LOG_2PI = math.log(2.0 * math.pi)
RHO_EPS = 1e-6
PROB_EPS = 1e-12


def bivariate_gaussian_nll(params: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Element-wise NLL ``-log N(target | params)``.

    params: (..., 5) mu_x, mu_y, sigma_x, sigma_y, rho; target: (..., 2), broadcastable to
    ``params[..., :2]``. Returns (...) in nats. ``1 - rho^2`` is floored at 1e-6.
    """
    mu_x, mu_y, sigma_x, sigma_y, rho = params.unbind(-1)
    zx = (target[..., 0] - mu_x) / sigma_x
    zy = (target[..., 1] - mu_y) / sigma_y
    one_minus_rho2 = (1.0 - rho * rho).clamp_min(RHO_EPS)
    quad = (zx * zx + zy * zy - 2.0 * rho * zx * zy) / (2.0 * one_minus_rho2)
    return LOG_2PI + torch.log(sigma_x) + torch.log(sigma_y) + 0.5 * torch.log(one_minus_rho2) + quad


def clean_future(fut: torch.Tensor, fut_mask: torch.Tensor) -> torch.Tensor:
    """``fut`` (B,T,2) with missing steps set to 0, so they cannot leak NaN into gradients."""
    return torch.where(fut_mask[..., None], fut, torch.zeros_like(fut))


def mode_log_weights(lat_prob: torch.Tensor, lon_prob: torch.Tensor) -> torch.Tensor:
    """(B, n_lon * n_lat) ``log P(lat) + log P(lon)`` in the mode order of ``gava_lab.data.prediction``.

    A zero probability gives exactly ``-inf`` (the mode drops out) with a zero, not NaN, gradient.
    """
    return per_mode(_safe_log(lat_prob), _safe_log(lon_prob), torch.add)


def _safe_log(prob: torch.Tensor) -> torch.Tensor:
    return torch.where(prob > 0, torch.log(prob.clamp_min(PROB_EPS)), -torch.inf)


def per_mode_step_nll(traj: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> torch.Tensor:
    """(B,M,T) NLL of every mode at every step; 0 where the step is missing.

    traj: (B,M,T,5); fut: (B,T,2); fut_mask: (B,T) bool.
    """
    nll = bivariate_gaussian_nll(traj, clean_future(fut, fut_mask)[:, None])
    return torch.where(fut_mask[:, None, :], nll, torch.zeros_like(nll))


def mixture_step_nll(
    traj: torch.Tensor,
    lat_prob: torch.Tensor,
    lon_prob: torch.Tensor,
    fut: torch.Tensor,
    fut_mask: torch.Tensor,
) -> torch.Tensor:
    """(B,T) per-step mixture NLL ``-log sum_m w_m N_m,t``; 0 where the step is missing."""
    log_w = mode_log_weights(lat_prob, lon_prob)[:, :, None]  # (B,M,1)
    nll = -torch.logsumexp(log_w - per_mode_step_nll(traj, fut, fut_mask), dim=1)
    return torch.where(fut_mask, nll, torch.zeros_like(nll))


def mixture_trajectory_nll(
    traj: torch.Tensor,
    lat_prob: torch.Tensor,
    lon_prob: torch.Tensor,
    fut: torch.Tensor,
    fut_mask: torch.Tensor,
) -> torch.Tensor:
    """(B,) trajectory mixture NLL ``-log sum_m w_m prod_t N_m,t`` over the valid steps."""
    log_w = mode_log_weights(lat_prob, lon_prob)  # (B,M)
    log_lik = -per_mode_step_nll(traj, fut, fut_mask).sum(-1)  # (B,M)
    return -torch.logsumexp(log_w + log_lik, dim=1)
