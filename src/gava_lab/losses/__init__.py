"""Losses on the batch/model-output contract (:mod:`gava_lab.data.batch`)."""

from gava_lab.losses.gaussian import (
    bivariate_gaussian_nll,
    mixture_step_nll,
    mixture_trajectory_nll,
    mode_log_weights,
    per_mode_step_nll,
)
from gava_lab.losses.trajectory import (
    TrajectoryLoss,
    maneuver_cross_entropy,
    masked_mse,
    masked_nll,
    squared_error,
)

__all__ = [
    "TrajectoryLoss",
    "bivariate_gaussian_nll",
    "maneuver_cross_entropy",
    "masked_mse",
    "masked_nll",
    "mixture_step_nll",
    "mixture_trajectory_nll",
    "mode_log_weights",
    "per_mode_step_nll",
    "squared_error",
]
