"""Evaluation metrics as torchmetrics ``Metric`` subclasses (sum-reduced states, DDP-safe).

Protocol (GAVA Table I, as evaluated by CS-LSTM, Deo & Trivedi 2018, and STDAN, Chen et al.
2022): for every sample take the mode of the most probable PREDICTED maneuver (argmax lateral x
argmax longitudinal probability), sum the squared Euclidean x/y error per future step over all
samples whose step exists (``fut_mask``), divide by that count and take the square root (metres).
Horizons 1..5 s are the 1-based future steps 5, 10, 15, 20, 25 at 5 Hz.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn
from torchmetrics import Metric

from gava_lab.data.batch import FUT_STEPS
from gava_lab.data.batch import LAT_CLASSES
from gava_lab.data.prediction import (
    HORIZONS_S,
    READING_PREFIXES,
    LON_NAMES,
    horizon_column,
    horizon_index,
    mode_probabilities,
    evaluated_modes,
    most_probable_mode,
    select_mode,
)
from gava_lab.losses.gaussian import PROB_EPS, mixture_step_nll, mixture_trajectory_nll, per_mode_step_nll
from gava_lab.losses.trajectory import squared_error
from gava_lab.data.ngsim_format import AUTOMATION_NAMES
from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH, speed_bin, speed_bin_labels
from gava_lab.metrics.calibration import EllipseCoverage, ManeuverCalibration

class HorizonRMSE(Metric):
    """RMSE per future step, optionally per group (speed bin, automation type, ...).

    ``update(pred_xy (B,T,2), fut (B,T,2), fut_mask (B,T), group (B,) long | None)``;
    ``compute()`` -> ``rmse`` (G,T) in metres (NaN where a group/step has no sample), ``count``
    (G,T) valid steps and ``samples`` (G,). Samples with a group outside ``[0, num_groups)``
    are ignored.
    """

    full_state_update = False

    def __init__(self, num_groups: int = 1, num_steps: int = FUT_STEPS, **kwargs):
        super().__init__(**kwargs)
        self.num_groups = num_groups
        self.add_state("sq_err", torch.zeros(num_groups, num_steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.zeros(num_groups, num_steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("samples", torch.zeros(num_groups, dtype=torch.float64), dist_reduce_fx="sum")

    def update(
        self,
        pred_xy: torch.Tensor,
        fut: torch.Tensor,
        fut_mask: torch.Tensor,
        group: torch.Tensor | None = None,
    ) -> None:
        err = squared_error(pred_xy, fut, fut_mask).double()
        mask = fut_mask.double()
        if group is None:
            group = torch.zeros(err.shape[0], dtype=torch.long, device=err.device)
        keep = (group >= 0) & (group < self.num_groups)
        self.sq_err.index_add_(0, group[keep], err[keep])
        self.count.index_add_(0, group[keep], mask[keep])
        self.samples.index_add_(0, group[keep], torch.ones_like(group[keep], dtype=torch.float64))

    def compute(self) -> dict[str, torch.Tensor]:
        rmse = torch.where(self.count > 0, self.sq_err / self.count.clamp_min(1), torch.nan).sqrt()
        return {"rmse": rmse, "count": self.count.clone(), "samples": self.samples.clone()}


class DisplacementErrors(Metric):
    """ADE/FDE of the most probable mode and minADE_k/minFDE_k over the k most probable modes.

    ADE is the mean over samples of the per-sample mean Euclidean error over its valid steps
    (samples with none are skipped); FDE is the error at the last future step (5 s), over the
    samples that have it. ``k=None`` uses all modes.
    """

    full_state_update = False

    def __init__(self, k: int | None = None, **kwargs):
        super().__init__(**kwargs)
        self.k = k
        for name in ("ade", "min_ade", "ade_count", "fde", "min_fde", "fde_count"):
            self.add_state(name, torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> None:
        traj, lat_prob, lon_prob = output["traj"], output["lat_prob"], output["lon_prob"]
        fut, fut_mask = batch["fut"], batch["fut_mask"]
        dist = squared_error(traj[..., :2], fut[:, None], fut_mask[:, None]).sqrt().double()  # (B,M,T)
        best = most_probable_mode(lat_prob, lon_prob)
        weights = mode_probabilities(output)
        k = traj.shape[1] if self.k is None else min(self.k, traj.shape[1])
        top = weights.topk(k, dim=1).indices  # (B,k)
        top_dist = dist.gather(1, top[:, :, None].expand(-1, -1, dist.shape[2]))

        n_steps = fut_mask.sum(-1).double()
        has_steps = n_steps > 0
        ade_modes = top_dist.sum(-1) / n_steps.clamp_min(1)[:, None]  # (B,k)
        ade_best = dist.sum(-1).gather(1, best[:, None]).squeeze(1) / n_steps.clamp_min(1)
        self.ade += ade_best[has_steps].sum()
        self.min_ade += ade_modes.min(1).values[has_steps].sum()
        self.ade_count += has_steps.sum()

        has_final = fut_mask[:, -1]
        self.fde += dist[:, :, -1].gather(1, best[:, None]).squeeze(1)[has_final].sum()
        self.min_fde += top_dist[:, :, -1].min(1).values[has_final].sum()
        self.fde_count += has_final.sum()

    def compute(self) -> dict[str, torch.Tensor]:
        ade_n, fde_n = self.ade_count.clamp_min(1), self.fde_count.clamp_min(1)
        return {
            "ade": self.ade / ade_n,
            "fde": self.fde / fde_n,
            "min_ade": self.min_ade / ade_n,
            "min_fde": self.min_fde / fde_n,
        }


class GaussianNLL(Metric):
    """Per-step NLL (nats) of the most probable mode and of the maneuver mixture.

    ``compute()`` gives (T,) per-step means for ``best`` and ``mixture`` (CS-LSTM convention),
    and ``mixture_trajectory``: the trajectory-mixture NLL summed over samples divided by the
    number of valid steps (nats per step).
    """

    full_state_update = False

    def __init__(self, num_steps: int = FUT_STEPS, **kwargs):
        super().__init__(**kwargs)
        for name in ("best", "mixture", "count"):
            self.add_state(name, torch.zeros(num_steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("trajectory", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> None:
        traj, lat_prob, lon_prob = output["traj"], output["lat_prob"], output["lon_prob"]
        fut, fut_mask = batch["fut"], batch["fut_mask"]
        best = select_mode(traj, most_probable_mode(lat_prob, lon_prob))
        self.best += per_mode_step_nll(best[:, None], fut, fut_mask)[:, 0].double().sum(0)
        self.mixture += mixture_step_nll(traj, lat_prob, lon_prob, fut, fut_mask).double().sum(0)
        self.count += fut_mask.double().sum(0)
        self.trajectory += mixture_trajectory_nll(traj, lat_prob, lon_prob, fut, fut_mask).double().sum()

    def compute(self) -> dict[str, torch.Tensor]:
        count = self.count.clamp_min(1)
        return {
            "best": torch.where(self.count > 0, self.best / count, torch.nan),
            "mixture": torch.where(self.count > 0, self.mixture / count, torch.nan),
            "best_mean": self.best.sum() / count.sum(),
            "mixture_mean": self.mixture.sum() / count.sum(),
            "mixture_trajectory": self.trajectory / self.count.sum().clamp_min(1),
        }


class ManeuverScores(Metric):
    """One maneuver head against its labels: accuracy, balanced accuracy (the mean recall over
    the classes present), cross-entropy, and the base-rate values beside them (always guessing
    the most frequent class; predicting the class frequencies, whose cross-entropy is their
    entropy), which an untrained head sits at.

    ``update(prob (B,C), label (B,) long)``; ``compute()`` -> floats ``accuracy``,
    ``balanced_accuracy``, ``cross_entropy``, ``base_accuracy``, ``base_cross_entropy``, and
    ``count``. Cross-entropies in nats.
    """

    full_state_update = False

    def __init__(self, num_classes: int, **kwargs):
        super().__init__(**kwargs)
        self.num_classes = num_classes
        self.add_state("confusion", torch.zeros(num_classes, num_classes, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("nll", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, prob: torch.Tensor, label: torch.Tensor) -> None:
        predicted = prob.argmax(-1)
        pairs = label * self.num_classes + predicted
        self.confusion += torch.bincount(pairs, minlength=self.num_classes ** 2).view_as(self.confusion).double()
        picked = prob.gather(1, label[:, None]).squeeze(1).double()
        self.nll -= torch.log(picked.clamp_min(PROB_EPS)).sum()

    def compute(self) -> dict[str, float | None]:
        per_class = self.confusion.sum(1)
        n = per_class.sum()
        if n == 0:
            return dict.fromkeys(("accuracy", "balanced_accuracy", "cross_entropy", "base_accuracy",
                                  "base_cross_entropy"), None) | {"count": 0}
        present = per_class > 0
        recall = self.confusion.diagonal()[present] / per_class[present]
        freq = per_class[present] / n
        return {
            "accuracy": float(self.confusion.trace() / n),
            "balanced_accuracy": float(recall.mean()),
            "cross_entropy": float(self.nll / n),
            "base_accuracy": float(freq.max()),
            "base_cross_entropy": float(-(freq * freq.log()).sum()),
            "count": int(n),
        }


READINGS = tuple(READING_PREFIXES)


class ModeReadings(nn.Module):
    """RMSE per future step of the three readings of the mixture
    (:func:`~gava_lab.data.prediction.evaluated_modes`): the protocol's predicted mode, the true
    maneuver's mode and the best of the modes. Their gaps say how much error the maneuver heads
    cost (predicted - true) and how much the modes' spread could still buy (true - oracle).

    ``update(output, batch)``; ``compute()`` -> ``{reading: (T,) rmse}``.
    """

    def __init__(self) -> None:
        super().__init__()
        self.rmse = nn.ModuleDict({reading: HorizonRMSE() for reading in READINGS})

    def update(self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> None:
        for reading, mode in evaluated_modes(output, batch).items():
            self.rmse[reading].update(select_mode(output["traj"], mode)[..., :2], batch["fut"], batch["fut_mask"])

    def compute(self) -> dict[str, torch.Tensor]:
        return {reading: metric.compute()["rmse"][0] for reading, metric in self.rmse.items()}

    def reset(self) -> None:
        for metric in self.rmse.values():
            metric.reset()


class ManeuverHeads(nn.Module):
    """:class:`ManeuverScores` of the lateral and the longitudinal head; ``update(output,
    batch)``, ``compute()`` -> ``{"lat": {...}, "lon": {...}}``."""

    def __init__(self) -> None:
        super().__init__()
        self.lat = ManeuverScores(LAT_CLASSES)
        self.lon = ManeuverScores(len(LON_NAMES))

    def update(self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> None:
        self.lat.update(output["lat_prob"], batch["lat_label"])
        self.lon.update(output["lon_prob"], batch["lon_label"])

    def compute(self) -> dict[str, dict]:
        return {"lat": self.lat.compute(), "lon": self.lon.compute()}

    def reset(self) -> None:
        self.lat.reset()
        self.lon.reset()


def _float(value: torch.Tensor) -> float | None:
    value = float(value)
    return None if value != value else value  # NaN -> None (JSON null)


def horizon_values(rmse_steps: torch.Tensor, prefix: str = "rmse") -> dict[str, float | None]:
    """``{'rmse_1s': ..., ..., 'rmse_5s': ...}`` from a (T,) per-step tensor."""
    return {horizon_column(s, prefix): _float(rmse_steps[horizon_index(s)]) for s in HORIZONS_S}


class TrajectoryMetrics(nn.Module):
    """The full test metric set; ``update(output, batch)``, ``compute() -> dict`` (JSON-able).

    Keys: ``rmse_1s``..``rmse_5s``, ``rmse_steps`` (25), ``ade``, ``fde``, ``min_ade_<k>``,
    ``min_fde_<k>``, ``nll_best[_<h>s]``, ``nll_mixture[_<h>s]``, ``nll_mixture_trajectory``,
    ``lat_acc``, ``lon_acc``, ``maneuver`` (:class:`ManeuverHeads`: accuracy, balanced accuracy
    and cross-entropy of each head beside their base-rate values), ``rmse_true_mode`` and
    ``rmse_oracle`` (``{rmse_1s..}`` of the true maneuver's mode and of the best of the modes,
    :class:`ModeReadings`), ``num_samples``, ``num_steps_5s``, ``rmse_by_speed`` and
    ``rmse_by_automation`` (``{bin: {rmse_1s.., num_samples}}``), and ``calibration``:
    ``coverage_<k>sigma_<h>s`` (k = 1, 2; the evaluated mode's ellipses, see
    :mod:`gava_lab.metrics.calibration`) and, for the ``lat`` and ``lon`` heads, ``accuracy``,
    ``base_rate``, ``ece`` and ``reliability`` (per confidence bin: ``confidence``,
    ``accuracy``, ``count``); the NLL by horizon is ``nll_best_<h>s`` (evaluated mode) and
    ``nll_mixture_<h>s``. Speed bins are cut at
    ``speed_thresholds_kmh`` (None: 30/60/90 km/h, the GAVA visual-sector thresholds).
    """

    def __init__(
        self,
        speed_thresholds_kmh: Sequence[float] | None = None,
        min_k: int | None = None,
    ):
        super().__init__()
        thresholds = [float(t) for t in (speed_thresholds_kmh or DEFAULT_SPEED_THRESHOLDS_KMH)]
        if not thresholds or thresholds != sorted(thresholds):
            raise ValueError(f"speed_thresholds_kmh must be non-empty and ascending, got {thresholds}")
        self.speed_labels = speed_bin_labels(thresholds)
        self.register_buffer("speed_thresholds_kmh", torch.tensor(thresholds), persistent=False)
        self.min_k = min_k
        self.rmse = HorizonRMSE()
        self.rmse_by_speed = HorizonRMSE(num_groups=len(self.speed_labels))
        self.rmse_by_automation = HorizonRMSE(num_groups=len(AUTOMATION_NAMES))
        self.displacement = DisplacementErrors(k=min_k)
        self.nll = GaussianNLL()
        self.maneuver = ManeuverHeads()
        self.readings = ModeReadings()
        self.coverage = EllipseCoverage()
        self.lat_calibration = ManeuverCalibration(LAT_CLASSES)
        self.lon_calibration = ManeuverCalibration(len(LON_NAMES))
        self.num_modes = 0

    def update(self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> None:
        evaluated = select_mode(output["traj"], most_probable_mode(output["lat_prob"], output["lon_prob"]))
        xy = evaluated[..., :2]
        fut, fut_mask = batch["fut"], batch["fut_mask"]
        self.num_modes = output["traj"].shape[1]
        self.rmse.update(xy, fut, fut_mask)
        self.rmse_by_speed.update(xy, fut, fut_mask, speed_bin(batch["speed"], self.speed_thresholds_kmh))
        self.rmse_by_automation.update(xy, fut, fut_mask, batch["automation"])
        self.displacement.update(output, batch)
        self.nll.update(output, batch)
        self.maneuver.update(output, batch)
        self.readings.update(output, batch)
        self.coverage.update(evaluated, fut, fut_mask)
        self.lat_calibration.update(output["lat_prob"], batch["lat_label"])
        self.lon_calibration.update(output["lon_prob"], batch["lon_label"])

    def reset(self) -> None:
        for metric in self.children():
            metric.reset()

    @staticmethod
    def _groups(metric: HorizonRMSE, labels: Sequence[str]) -> dict[str, dict]:
        result = metric.compute()
        return {
            label: {**horizon_values(result["rmse"][g]), "num_samples": int(result["samples"][g].item())}
            for g, label in enumerate(labels)
        }

    def _calibration(self) -> dict:
        coverage = self.coverage.compute()["coverage"]
        out = {}
        for level, row in zip(self.coverage.levels, coverage):
            out.update(horizon_values(row, f"coverage_{level:g}sigma"))
        for head, metric in (("lat", self.lat_calibration), ("lon", self.lon_calibration)):
            result = metric.compute()
            out[head] = {
                "accuracy": _float(result["accuracy"]),
                "base_rate": _float(result["base_rate"]),
                "ece": _float(result["ece"]),
                "reliability": {"confidence": [_float(v) for v in result["bin_confidence"]],
                                "accuracy": [_float(v) for v in result["bin_accuracy"]],
                                "count": [int(v) for v in result["bin_count"]]},
            }
        return out

    def compute(self) -> dict:
        overall = self.rmse.compute()
        rmse = overall["rmse"][0]
        disp = self.displacement.compute()
        nll = self.nll.compute()
        man = self.maneuver.compute()
        readings = self.readings.compute()
        k = self.num_modes if self.min_k is None else min(self.min_k, self.num_modes)
        return {
            **horizon_values(rmse),
            "rmse_steps": [_float(v) for v in rmse],
            "ade": _float(disp["ade"]),
            "fde": _float(disp["fde"]),
            f"min_ade_{k}": _float(disp["min_ade"]),
            f"min_fde_{k}": _float(disp["min_fde"]),
            "nll_best": _float(nll["best_mean"]),
            **horizon_values(nll["best"], "nll_best"),
            "nll_mixture": _float(nll["mixture_mean"]),
            **horizon_values(nll["mixture"], "nll_mixture"),
            "nll_mixture_trajectory": _float(nll["mixture_trajectory"]),
            "lat_acc": man["lat"]["accuracy"],
            "lon_acc": man["lon"]["accuracy"],
            "maneuver": man,
            "rmse_true_mode": horizon_values(readings["true"]),
            "rmse_oracle": horizon_values(readings["oracle"]),
            "num_samples": man["lat"]["count"],
            "num_steps_5s": int(overall["count"][0, horizon_index(5)].item()),
            "rmse_by_speed": self._groups(self.rmse_by_speed, self.speed_labels),
            "rmse_by_automation": self._groups(self.rmse_by_automation, AUTOMATION_NAMES),
            "calibration": self._calibration(),
        }
