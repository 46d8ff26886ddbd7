"""Training objectives on the model output contract of :mod:`gava_lab.data.batch`.

The schedule follows CS-LSTM training (Deo & Trivedi, CVPRW 2018): masked MSE of the predicted
means for the first ``pretrain_epochs`` epochs, then the Gaussian NLL plus the cross-entropy of
the lateral and longitudinal maneuver heads. ``pretrain_ce`` adds the cross-entropy to the MSE
phase as well, so that the maneuver heads, which pick the evaluated mode, train from the start
(CS-LSTM trains them only after pre-training).

With ``teacher_forcing`` (the CS-LSTM convention) both phases score the mode of the TRUE
maneuver ``m = lon_label * n_lat + lat_label``. Without it, the MSE phase scores the best mode
of each sample (winner takes all) and the NLL phase scores the whole mixture (trajectory form,
weights from the predicted maneuver probabilities), so the NLL's gradient reaches the maneuver
heads too. ``mixture_nll`` sets the NLL phase on its own (None: the mixture exactly when not
teacher forcing): ``teacher_forcing: true, mixture_nll: true`` pre-trains each maneuver's mode on
its own samples, so that modes stay bound to their maneuvers (the evaluation protocol picks
the mode by maneuver), and then scores the mixture, whose gradient reaches the heads.

``mse_weight`` keeps an MSE term (of the same mode as the MSE phase) in the NLL phase: the NLL
weights an error by 1/sigma^2, so with sigma_y of metres at 5 s it barely sees 5 s errors.
``ce_balance`` weights each class's cross-entropy by ``freq**-ce_balance`` (normalised to a
mean weight of 1 over the training labels; 0: unweighted, 1: every class counts as much as
the others in all), so that a rare lane change is not learned away by the base rate. The
class frequencies are the training split's (:meth:`TrajectoryLoss.set_class_frequencies`).
"""

from __future__ import annotations

import torch
from torch import nn

from gava_lab.data.prediction import select_mode, true_mode
from gava_lab.losses.gaussian import (
    PROB_EPS,
    clean_future,
    mixture_trajectory_nll,
    per_mode_step_nll,
)


def squared_error(pred_xy: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> torch.Tensor:
    """(...,T) squared Euclidean error, 0 at missing steps. pred_xy (...,T,2), fut (B,T,2)."""
    err = ((pred_xy - clean_future(fut, fut_mask)) ** 2).sum(-1)
    return torch.where(fut_mask, err, torch.zeros_like(err))


def masked_mse(pred_xy: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> torch.Tensor:
    """Mean squared Euclidean error (m^2) over the valid future steps.

    pred_xy: (B,T,2), fut: (B,T,2), fut_mask: (B,T) bool -> scalar.
    """
    return squared_error(pred_xy, fut, fut_mask).sum() / fut_mask.sum().clamp_min(1)


def masked_nll(params: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> torch.Tensor:
    """Mean bivariate Gaussian NLL over the valid steps; params (B,T,5) -> scalar."""
    nll = per_mode_step_nll(params[:, None], fut, fut_mask)[:, 0]
    return nll.sum() / fut_mask.sum().clamp_min(1)


def maneuver_cross_entropy(prob: torch.Tensor, label: torch.Tensor,
                           class_weight: torch.Tensor | None = None) -> torch.Tensor:
    """Mean ``-w[label] log prob[label]``; prob (B,C) rows summing to 1, label (B,) long,
    class_weight (C,) or None (all 1)."""
    nll = -torch.log(prob.gather(1, label[:, None]).squeeze(1).clamp_min(PROB_EPS))
    if class_weight is not None:
        nll = nll * class_weight.to(nll.device)[label]
    return nll.mean()


def balanced_class_weights(counts: torch.Tensor, power: float) -> torch.Tensor:
    """(C,) weights ``freq**-power`` scaled so that their mean over the labels is 1; classes
    without labels weigh 0. counts (C,) label counts."""
    freq = counts.double() / counts.sum().clamp_min(1)
    weight = torch.where(freq > 0, freq.clamp_min(1e-12) ** -power, 0.0)
    return (weight / (freq * weight).sum().clamp_min(1e-12)).float()


class TrajectoryLoss(nn.Module):
    """Phase-dependent objective; ``forward`` returns ``loss`` and its named parts (scalars)."""

    def __init__(
        self,
        pretrain_epochs: int = 1,
        teacher_forcing: bool = True,
        ce_weight: float = 1.0,
        pretrain_ce: bool = False,
        mse_weight: float = 0.0,
        ce_balance: float = 0.0,
        mixture_nll: bool | None = None,
    ):
        super().__init__()
        for name, value in (("pretrain_epochs", pretrain_epochs), ("ce_weight", ce_weight),
                            ("mse_weight", mse_weight), ("ce_balance", ce_balance)):
            if value < 0:
                raise ValueError(f"loss.{name} must be >= 0, got {value}")
        self.pretrain_epochs = pretrain_epochs
        self.teacher_forcing = teacher_forcing
        self.ce_weight = ce_weight
        self.pretrain_ce = pretrain_ce
        self.mse_weight = mse_weight
        self.ce_balance = ce_balance
        self.mixture_nll = (not teacher_forcing) if mixture_nll is None else bool(mixture_nll)
        self.class_weights: dict[str, torch.Tensor | None] = {"lat": None, "lon": None}

    def set_class_frequencies(self, lat_counts: torch.Tensor, lon_counts: torch.Tensor) -> None:
        """The training labels' class counts, which ``ce_balance`` weights from (no-op at 0)."""
        if self.ce_balance > 0:
            self.class_weights = {"lat": balanced_class_weights(lat_counts, self.ce_balance),
                                  "lon": balanced_class_weights(lon_counts, self.ce_balance)}

    def is_pretraining(self, epoch: int) -> bool:
        return epoch < self.pretrain_epochs

    def forward(
        self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], epoch: int
    ) -> dict[str, torch.Tensor]:
        traj, lat_prob, lon_prob = output["traj"], output["lat_prob"], output["lon_prob"]
        fut, fut_mask = batch["fut"], batch["fut_mask"]
        n_valid = fut_mask.sum().clamp_min(1)
        pretraining = self.is_pretraining(epoch)
        parts = {}
        if pretraining or self.mse_weight > 0:
            if self.teacher_forcing:
                mse = masked_mse(select_mode(traj, true_mode(batch, lat_prob.shape[1]))[..., :2], fut, fut_mask)
            else:
                per_mode = squared_error(traj[..., :2], fut[:, None], fut_mask[:, None]).sum(-1)  # (B,M)
                mse = per_mode.min(dim=1).values.sum() / n_valid
            parts["mse"] = mse
        if pretraining:
            if not self.pretrain_ce:
                return {"loss": parts["mse"], **parts}
            return self._with_ce(parts["mse"], parts, output, batch)
        if self.mixture_nll:
            nll = mixture_trajectory_nll(traj, lat_prob, lon_prob, fut, fut_mask).sum() / n_valid
        else:
            nll = masked_nll(select_mode(traj, true_mode(batch, lat_prob.shape[1])), fut, fut_mask)
        parts["nll"] = nll
        trajectory_term = nll + self.mse_weight * parts["mse"] if "mse" in parts else nll
        return self._with_ce(trajectory_term, parts, output, batch)

    def _with_ce(
        self, trajectory_term: torch.Tensor, parts: dict[str, torch.Tensor], output: dict[str, torch.Tensor],
        batch: dict[str, torch.Tensor],
    ) -> dict[str, torch.Tensor]:
        """``parts`` (the trajectory terms) plus both cross-entropies and the weighted total."""
        ce_lat = maneuver_cross_entropy(output["lat_prob"], batch["lat_label"], self.class_weights["lat"])
        ce_lon = maneuver_cross_entropy(output["lon_prob"], batch["lon_label"], self.class_weights["lon"])
        loss = trajectory_term + self.ce_weight * (ce_lat + ce_lon)
        return {"loss": loss, **parts, "ce_lat": ce_lat, "ce_lon": ce_lon}
