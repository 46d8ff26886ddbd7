"""Calibration of the predictive distribution (torchmetrics ``Metric`` subclasses, sum-reduced).

- :class:`EllipseCoverage`: the share of ground-truth points inside the k-sigma ellipse of the
  evaluated (most probable) mode's bivariate Gaussian, per future step. For a calibrated
  bivariate Gaussian the squared Mahalanobis distance is chi-square with 2 degrees of freedom,
  so ``P(d^2 <= k^2) = 1 - exp(-k^2 / 2)``: 39.3% inside 1 sigma, 86.5% inside 2 sigma.
  More than that: the sigmas are too wide (under-confident); less: too narrow (over-confident).
- :class:`ManeuverCalibration`: accuracy of one maneuver head beside the base rate of its most
  frequent true class (what always guessing that class scores), and the expected calibration
  error (ECE, Guo et al. 2017) of its top-class probability over equal-width confidence bins,
  with the bins themselves for a reliability diagram.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torchmetrics import Metric

from gava_lab.data.batch import FUT_STEPS
from gava_lab.losses.gaussian import RHO_EPS

SIGMA_LEVELS = (1, 2)


def expected_coverage(k: float) -> float:
    """Probability mass of a bivariate Gaussian inside its k-sigma ellipse: ``1 - exp(-k^2/2)``."""
    return 1.0 - math.exp(-k * k / 2.0)


def squared_mahalanobis(params: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """params (..., 5) mu_x, mu_y, sigma_x, sigma_y, rho; target (..., 2) -> (...) ``d^2``."""
    mu_x, mu_y, sigma_x, sigma_y, rho = params.unbind(-1)
    zx = (target[..., 0] - mu_x) / sigma_x
    zy = (target[..., 1] - mu_y) / sigma_y
    return (zx * zx + zy * zy - 2.0 * rho * zx * zy) / (1.0 - rho * rho).clamp_min(RHO_EPS)


class EllipseCoverage(Metric):
    """Per-step share of ground-truth points inside the k-sigma ellipses, k in ``levels``.

    ``update(params (B,T,5) of one mode per sample, fut (B,T,2), fut_mask (B,T))``;
    ``compute()`` -> ``coverage`` (K,T) (NaN at steps without samples) and ``count`` (T,).
    """

    full_state_update = False

    def __init__(self, levels: Sequence[float] = SIGMA_LEVELS, num_steps: int = FUT_STEPS, **kwargs):
        super().__init__(**kwargs)
        self.levels = tuple(float(k) for k in levels)
        self.add_state("inside", torch.zeros(len(self.levels), num_steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.zeros(num_steps, dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, params: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> None:
        d2 = squared_mahalanobis(params.double(), torch.where(fut_mask[..., None], fut, 0).double())
        k2 = torch.tensor(self.levels, dtype=torch.float64, device=d2.device) ** 2
        inside = (d2[None] <= k2[:, None, None]) & fut_mask[None]
        self.inside += inside.double().sum(1)
        self.count += fut_mask.double().sum(0)

    def compute(self) -> dict[str, torch.Tensor]:
        coverage = torch.where(self.count > 0, self.inside / self.count.clamp_min(1), torch.nan)
        return {"coverage": coverage, "count": self.count.clone()}


class ManeuverCalibration(Metric):
    """Accuracy, majority-class base rate and ECE of one maneuver head.

    ``update(prob (B,C), label (B,))``; ``compute()`` -> ``accuracy``, ``base_rate`` (share of
    the most frequent true class), ``ece`` (sum over bins of ``|accuracy - confidence|``
    weighted by the bin's share of samples), and per bin (``num_bins`` equal-width bins of the
    top-class probability, the last closed at 1) ``bin_confidence``, ``bin_accuracy`` (NaN for
    empty bins) and ``bin_count``.
    """

    full_state_update = False

    def __init__(self, num_classes: int, num_bins: int = 10, **kwargs):
        super().__init__(**kwargs)
        self.num_bins = num_bins
        self.add_state("class_count", torch.zeros(num_classes, dtype=torch.float64), dist_reduce_fx="sum")
        for name in ("bin_conf", "bin_correct", "bin_count"):
            self.add_state(name, torch.zeros(num_bins, dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, prob: torch.Tensor, label: torch.Tensor) -> None:
        confidence, predicted = prob.double().max(-1)
        bins = (confidence * self.num_bins).long().clamp(0, self.num_bins - 1)
        self.bin_conf.index_add_(0, bins, confidence)
        self.bin_correct.index_add_(0, bins, (predicted == label).double())
        self.bin_count.index_add_(0, bins, torch.ones_like(confidence))
        self.class_count.index_add_(0, label, torch.ones_like(confidence))

    def compute(self) -> dict[str, torch.Tensor]:
        n = self.bin_count.sum().clamp_min(1)
        per_bin = self.bin_count.clamp_min(1)
        gap = (self.bin_correct - self.bin_conf).abs()  # = count x |accuracy - confidence| per bin
        empty = self.bin_count == 0
        return {
            "accuracy": self.bin_correct.sum() / n,
            "base_rate": self.class_count.max() / n,
            "ece": gap.sum() / n,
            "bin_confidence": torch.where(empty, torch.nan, self.bin_conf / per_bin),
            "bin_accuracy": torch.where(empty, torch.nan, self.bin_correct / per_bin),
            "bin_count": self.bin_count.clone(),
        }
