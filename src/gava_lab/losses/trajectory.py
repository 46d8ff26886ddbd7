"""Training objectives on the model output contract of :mod:`gava_lab.data.batch`.

The schedule follows CS-LSTM training (Deo & Trivedi, CVPRW 2018): masked MSE of the predicted
means for the first ``pretrain_epochs`` epochs, then the Gaussian NLL plus the cross-entropy of
the lateral and longitudinal maneuver heads. ``pretrain_ce`` adds the cross-entropy to the MSE
phase as well, so that the maneuver heads, which pick the evaluated mode, train from the start
(CS-LSTM trains them only after pre-training).

With ``teacher_forcing`` (the CS-LSTM convention) both phases score the mode of the TRUE
maneuver ``m = lon_label * n_lat + lat_label``. Without it, the MSE phase scores the best mode
of each sample (winner takes all) and the NLL phase scores the whole mixture (trajectory form,
weights from the predicted maneuver probabilities).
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


def maneuver_cross_entropy(prob: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
    """Mean ``-log prob[label]``; prob (B,C) rows summing to 1, label (B,) long."""
    picked = prob.gather(1, label[:, None]).squeeze(1)
    return -torch.log(picked.clamp_min(PROB_EPS)).mean()


class TrajectoryLoss(nn.Module):
    """Phase-dependent objective; ``forward`` returns ``loss`` and its named parts (scalars)."""

    def __init__(
        self,
        pretrain_epochs: int = 1,
        teacher_forcing: bool = True,
        ce_weight: float = 1.0,
        pretrain_ce: bool = False,
    ):
        super().__init__()
        if pretrain_epochs < 0:
            raise ValueError(f"loss.pretrain_epochs must be >= 0, got {pretrain_epochs}")
        self.pretrain_epochs = pretrain_epochs
        self.teacher_forcing = teacher_forcing
        self.ce_weight = ce_weight
        self.pretrain_ce = pretrain_ce

    def is_pretraining(self, epoch: int) -> bool:
        return epoch < self.pretrain_epochs

    def forward(
        self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], epoch: int
    ) -> dict[str, torch.Tensor]:
        traj, lat_prob, lon_prob = output["traj"], output["lat_prob"], output["lon_prob"]
        fut, fut_mask = batch["fut"], batch["fut_mask"]
        n_valid = fut_mask.sum().clamp_min(1)
        if self.is_pretraining(epoch):
            if self.teacher_forcing:
                mse = masked_mse(select_mode(traj, true_mode(batch, lat_prob.shape[1]))[..., :2], fut, fut_mask)
            else:
                per_mode = squared_error(traj[..., :2], fut[:, None], fut_mask[:, None]).sum(-1)  # (B,M)
                mse = per_mode.min(dim=1).values.sum() / n_valid
            if not self.pretrain_ce:
                return {"loss": mse, "mse": mse}
            return self._with_ce({"mse": mse}, output, batch)
        if self.teacher_forcing:
            nll = masked_nll(select_mode(traj, true_mode(batch, lat_prob.shape[1])), fut, fut_mask)
        else:
            nll = mixture_trajectory_nll(traj, lat_prob, lon_prob, fut, fut_mask).sum() / n_valid
        return self._with_ce({"nll": nll}, output, batch)

    def _with_ce(
        self, parts: dict[str, torch.Tensor], output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]
    ) -> dict[str, torch.Tensor]:
        """``parts`` (one trajectory term) plus both cross-entropies and the weighted total."""
        ce_lat = maneuver_cross_entropy(output["lat_prob"], batch["lat_label"])
        ce_lon = maneuver_cross_entropy(output["lon_prob"], batch["lon_label"])
        (trajectory_term,) = parts.values()
        loss = trajectory_term + self.ce_weight * (ce_lat + ce_lon)
        return {"loss": loss, **parts, "ce_lat": ce_lat, "ce_lon": ce_lon}
