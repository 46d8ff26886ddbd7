"""Post-hoc calibration of the predictive distribution: fitted on validation data, applied to
any output of the model contract (:mod:`gava_lab.data.prediction`), scored at test time.

Four parts (``docs/calibration.md`` gives the methods, their sources and the guarantee):

- **temperature scaling** of the lateral and the longitudinal maneuver head (Guo et al., ICML
  2017): ``P_T = softmax(log P / T)``, one ``T`` per head, fitted by cross-entropy. The argmax
  maneuvers, so the evaluated mode, do not change;
- **variance scaling** per future step and axis: every mode's ``sigma_x`` times ``a_t`` and
  ``sigma_y`` times ``b_t`` (rho kept), ``(a_t, b_t)`` minimising the mixture NLL at step t
  (with the tempered mode weights). Scale 1 is a candidate, so the fitted NLL is never above
  the raw one on the data it is fitted on;
- **isotonic recalibration** (Kuleshov, Fenner & Ermon, ICML 2018) of the chi-square(2) CDF of
  the squared Mahalanobis distance ``d^2`` of the evaluated mode (under the scaled sigmas), per
  step. The isotonic fit of the empirical CDF of one-dimensional PIT values is that empirical
  CDF itself, so the map is stored as its inverse: the ``d^2`` quantiles ``q_t(p_k)`` at knots
  ``p_k = 0.01, ..., 0.99``. The calibrated level-p region is ``d^2 <= q_t(p)``: the mode's
  ellipse with radius ``sqrt(q_t(p))`` instead of ``sqrt(-2 ln(1 - p))``;
- **split-conformal regions** on the same score (Vovk et al. 2005; Lei et al., JASA 2018): at
  level ``1 - alpha`` the threshold is the ``ceil((n + 1)(1 - alpha))``-th smallest of the n
  calibration scores at that step.

Temperature and variance scaling (the calibrated *density*) are fitted on one half of the
validation vehicles, the isotonic map and the conformal thresholds (the calibrated *regions*)
on the other, so that the score the regions are calibrated on is fixed before their data is
seen. :class:`CalibratedScores` scores all four on test data.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torchmetrics import Metric

from gava_lab.data.prediction import HORIZONS_S, horizon_index, most_probable_mode, select_mode
from gava_lab.losses.gaussian import LOG_2PI, PROB_EPS, RHO_EPS, clean_future, mixture_step_nll, mode_log_weights
from gava_lab.metrics.calibration import ManeuverCalibration, expected_coverage, squared_mahalanobis
from gava_lab.metrics.trajectory import horizon_values

CALIBRATION_FORMAT = 1
VALIDATION_SPLIT = "val"  # the only split a calibration is fitted on
HEADS = ("lat", "lon")
CONFORMAL_LEVELS = (0.8, 0.95)
ISOTONIC_KNOTS = tuple(k / 100 for k in range(1, 100))
# the levels whose mean |coverage - level| is a method's ``level_gap``
GAP_LEVELS = tuple(k / 20 for k in range(1, 20))
SIGMA_NAMES = {1: "coverage_1sigma", 2: "coverage_2sigma"}
# fewest validation samples per step and half: the 95% conformal threshold needs 19
MIN_SAMPLES = 20


def chi2_quantile(level: torch.Tensor | float) -> torch.Tensor:
    """The ``level`` quantile of chi-square with 2 degrees of freedom: ``-2 ln(1 - level)``."""
    return -2.0 * torch.log1p(-torch.as_tensor(level, dtype=torch.float64))


def tempered(prob: torch.Tensor, temperature: float) -> torch.Tensor:
    """(..., C) probabilities -> ``softmax(log prob / T)`` (zeros read as ``PROB_EPS``)."""
    return torch.softmax(torch.log(prob.clamp_min(PROB_EPS)) / temperature, dim=-1)


@dataclass
class ModeResiduals:
    """Every mode's standardised residuals at every future step: ``zx``, ``zy``, ``rho`` and
    ``log_norm = log sx + log sy + 1/2 log(1 - rho^2)``, each (N, M, T) float64; ``mask`` (N, T)
    valid steps; ``mode`` (N,) the evaluated (most probable) mode."""

    zx: torch.Tensor
    zy: torch.Tensor
    rho: torch.Tensor
    log_norm: torch.Tensor
    mask: torch.Tensor
    mode: torch.Tensor

    @classmethod
    def of(cls, output: dict[str, torch.Tensor], fut: torch.Tensor, fut_mask: torch.Tensor) -> "ModeResiduals":
        traj = output["traj"].double()
        target = clean_future(fut, fut_mask).double()[:, None]
        mu_x, mu_y, sigma_x, sigma_y, rho = traj.unbind(-1)
        return cls((target[..., 0] - mu_x) / sigma_x, (target[..., 1] - mu_y) / sigma_y, rho,
                   torch.log(sigma_x) + torch.log(sigma_y) + 0.5 * torch.log((1 - rho * rho).clamp_min(RHO_EPS)),
                   fut_mask.bool(), most_probable_mode(output["lat_prob"], output["lon_prob"]))

    def evaluated_d2(self, scale: torch.Tensor) -> torch.Tensor:
        """(N, T) ``d^2`` of the evaluated mode under ``scale``."""
        pick = self.mode[:, None, None].expand(-1, 1, self.zx.shape[-1])
        zx, zy, rho = (x.gather(1, pick)[:, 0] for x in (self.zx, self.zy, self.rho))
        return scaled_d2(zx, zy, rho, scale[:, 0], scale[:, 1])


def scaled_d2(zx: torch.Tensor, zy: torch.Tensor, rho: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``d^2`` of residuals standardised by sigmas that are then scaled by ``a`` (x) and ``b``
    (y), broadcast on the last axis."""
    ux, uy = zx / a, zy / b
    return (ux * ux + uy * uy - 2.0 * rho * ux * uy) / (1.0 - rho * rho).clamp_min(RHO_EPS)


def scaled_mixture_nll(residuals: ModeResiduals, log_w: torch.Tensor, step: int, log_scale: torch.Tensor,
                       rows: torch.Tensor) -> torch.Tensor:
    """Mean mixture NLL at one step of the samples ``rows`` with sigmas times
    ``exp(log_scale)`` (2,); ``log_w`` (N, M) log mode weights."""
    zx, zy, rho, log_norm = (x[rows, :, step] for x in (residuals.zx, residuals.zy, residuals.rho, residuals.log_norm))
    a, b = torch.exp(log_scale[0]), torch.exp(log_scale[1])
    nll = LOG_2PI + log_norm + log_scale.sum() + 0.5 * scaled_d2(zx, zy, rho, a, b)
    return -torch.logsumexp(log_w[rows] - nll, dim=1).mean()


def _minimise(objective, size: int) -> torch.Tensor:
    """The minimiser of ``objective`` (a scalar function of a (size,) float64 tensor) found by
    L-BFGS from zeros; zeros when L-BFGS ends above them."""
    start = torch.zeros(size, dtype=torch.float64)
    param = start.clone().requires_grad_(True)
    optimizer = torch.optim.LBFGS([param], lr=1.0, max_iter=200, tolerance_grad=1e-10, tolerance_change=1e-13,
                                  line_search_fn="strong_wolfe")

    def closure():
        optimizer.zero_grad()
        loss = objective(param)
        loss.backward()
        return loss

    optimizer.step(closure)
    with torch.no_grad():
        found = param.detach()
        if not bool(torch.isfinite(objective(found))) or objective(found) > objective(start):
            return start
    return found


def fit_temperature(prob: torch.Tensor, label: torch.Tensor) -> float:
    """The temperature minimising the cross-entropy of ``tempered(prob, T)`` against ``label``:
    prob (N, C), label (N,) long."""
    logits = torch.log(prob.double().clamp_min(PROB_EPS))

    def cross_entropy(log_t: torch.Tensor) -> torch.Tensor:
        return torch.nn.functional.cross_entropy(logits / torch.exp(log_t[0]), label)

    return float(torch.exp(_minimise(cross_entropy, 1)[0]))


def fit_variance_scale(residuals: ModeResiduals, log_w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per step the (a_t, b_t) minimising the mean mixture NLL of the valid samples: returns
    ``scale`` (T, 2) and the mean NLL per step before and after, (T,) each."""
    steps = residuals.mask.shape[1]
    scale = torch.ones(steps, 2, dtype=torch.float64)
    before, after = torch.empty(steps, dtype=torch.float64), torch.empty(steps, dtype=torch.float64)
    for t in range(steps):
        objective = functools.partial(scaled_mixture_nll, residuals, log_w, t,
                                      rows=torch.nonzero(residuals.mask[:, t]).flatten())
        log_scale = _minimise(objective, 2)
        scale[t] = torch.exp(log_scale)
        with torch.no_grad():
            before[t] = objective(torch.zeros(2, dtype=torch.float64))
            after[t] = objective(log_scale)
    return scale, before, after


def order_statistic(sorted_scores: torch.Tensor, k: int) -> float:
    """The k-th smallest (1-based) of ascending scores."""
    return float(sorted_scores[k - 1])


def conformal_rank(n: int, level: float) -> int:
    """``ceil((n + 1) level)``: the rank of the split-conformal threshold among n scores."""
    return math.ceil(round((n + 1) * level, 9))


def fit_regions(d2: torch.Tensor, mask: torch.Tensor, knots: Sequence[float] = ISOTONIC_KNOTS,
                levels: Sequence[float] = CONFORMAL_LEVELS) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """From scores d2 (N, T) at the valid steps ``mask`` (N, T): the isotonic map's ``d^2``
    quantiles (T, K) at ``knots`` (the ``ceil(p n)``-th smallest score, the inverse of the
    empirical CDF), the conformal thresholds (T, L) at ``levels`` and the sample count (T,)."""
    steps = d2.shape[1]
    quantiles = torch.empty(steps, len(knots), dtype=torch.float64)
    thresholds = torch.empty(steps, len(levels), dtype=torch.float64)
    counts = mask.sum(0)
    for t in range(steps):
        scores = torch.sort(d2[mask[:, t], t].double()).values
        n = len(scores)
        for j, level in enumerate(levels):
            rank = conformal_rank(n, level)
            if rank > n:
                raise ValueError(f"conformal {level:g} region at future step {t + 1}: {n} calibration samples; "
                                 f"expected at least {math.ceil(level / (1 - level))}")
            thresholds[t, j] = order_statistic(scores, rank)
        for k, p in enumerate(knots):
            quantiles[t, k] = order_statistic(scores, max(1, math.ceil(round(p * n, 9))))
    return quantiles, thresholds, counts


@dataclass
class ValidationOutputs:
    """What the fits read of a model's outputs on validation samples: ``residuals`` and the raw
    maneuver probabilities ``lat_prob`` (N, 3), ``lon_prob`` (N, C) with their labels (N,)."""

    residuals: ModeResiduals
    lat_prob: torch.Tensor
    lon_prob: torch.Tensor
    lat_label: torch.Tensor
    lon_label: torch.Tensor

    def rows(self, index: torch.Tensor) -> "ValidationOutputs":
        r = self.residuals
        residuals = ModeResiduals(r.zx[index], r.zy[index], r.rho[index], r.log_norm[index], r.mask[index],
                                  r.mode[index])
        return ValidationOutputs(residuals, self.lat_prob[index], self.lon_prob[index], self.lat_label[index],
                                 self.lon_label[index])

    def ece(self, head: str, temperature: float = 1.0) -> float:
        metric = ManeuverCalibration(getattr(self, f"{head}_prob").shape[1])
        metric.update(tempered(getattr(self, f"{head}_prob"), temperature), getattr(self, f"{head}_label"))
        return float(metric.compute()["ece"])


def fit_calibration(density: ValidationOutputs, regions: ValidationOutputs) -> tuple["Calibration", dict]:
    """Temperatures and variance scales fitted on ``density``, the isotonic map and the conformal
    thresholds on ``regions`` (other samples: their scores are those of the fitted density). A
    head's fitted temperature is kept only where it lowers that head's ECE on ``regions``, whose
    samples it was not fitted on; else the head stays at temperature 1.
    Returns the calibration and what the fit saw: per step the mean mixture NLL on ``density``
    raw, with the tempered heads alone and calibrated (``nll_mixture_raw``,
    ``nll_mixture_tempered``, ``nll_mixture``, (T,)), per head the ECE on
    ``regions`` before and after tempering, the samples per step of each part, and the regions'
    coverage on ``density``, whose samples they were not fitted on (:func:`held_out_coverage`)."""
    for part, outputs in (("density", density), ("regions", regions)):
        counts = outputs.residuals.mask.sum(0)
        if int(counts.min()) < MIN_SAMPLES:
            t = int(counts.argmin())
            raise ValueError(f"calibration: future step {t + 1} has {int(counts[t])} validation samples in the "
                             f"{part} half; expected at least {MIN_SAMPLES}")
    fitted = {head: fit_temperature(getattr(density, f"{head}_prob"), getattr(density, f"{head}_label"))
              for head in HEADS}
    ece = {head: {"raw": regions.ece(head), "tempered": regions.ece(head, fitted[head])} for head in HEADS}
    temperature = {head: fitted[head] if ece[head]["tempered"] < ece[head]["raw"] else 1.0 for head in HEADS}
    log_w = mode_log_weights(tempered(density.lat_prob, temperature["lat"]),
                             tempered(density.lon_prob, temperature["lon"]))
    scale, tempered_nll, nll = fit_variance_scale(density.residuals, log_w)
    raw_log_w = mode_log_weights(density.lat_prob, density.lon_prob)
    steps = scale.shape[0]
    zero = torch.zeros(2, dtype=torch.float64)
    with torch.no_grad():
        raw_nll = torch.stack([scaled_mixture_nll(density.residuals, raw_log_w, t, zero,
                                                  torch.nonzero(density.residuals.mask[:, t]).flatten())
                               for t in range(steps)])
    quantiles, thresholds, counts = fit_regions(regions.residuals.evaluated_d2(scale), regions.residuals.mask)
    calibration = Calibration(scale, temperature, {head: getattr(density, f"{head}_prob").shape[1] for head in HEADS},
                              torch.tensor(ISOTONIC_KNOTS, dtype=torch.float64), quantiles, CONFORMAL_LEVELS,
                              thresholds)
    record = {
        "nll_mixture_raw": raw_nll.tolist(), "nll_mixture_tempered": tempered_nll.tolist(), "nll_mixture": nll.tolist(),
        "ece": {head: {**ece[head], "fitted_temperature": fitted[head], "kept": temperature[head] != 1.0}
                for head in HEADS},
        "samples_per_step": {"density": density.residuals.mask.sum(0).tolist(), "regions": counts.tolist()},
        "held_out_coverage": held_out_coverage(calibration, density.residuals),
    }
    return calibration, record


def held_out_coverage(calibration: Calibration, residuals: ModeResiduals) -> dict:
    """Per step (lists of T) the coverage of the isotonic 39.3% and 86.5% regions
    (``coverage_1sigma``, ``coverage_2sigma``) and of the conformal regions (``coverage_80``,
    ``coverage_95``) on samples the regions were not fitted on."""
    d2, mask = residuals.evaluated_d2(calibration.scale), residuals.mask
    count = mask.sum(0).clamp_min(1)

    def share(bound: torch.Tensor) -> list[float]:
        return (((d2 <= bound) & mask).sum(0) / count).tolist()

    out = {"isotonic": {SIGMA_NAMES[k]: share(calibration.threshold(expected_coverage(k))) for k in SIGMA_NAMES}}
    out["conformal"] = {f"coverage_{round(100 * level)}": share(calibration.conformal_threshold(level))
                        for level in calibration.conformal_levels}
    return out


@dataclass
class Calibration:
    """A fitted calibration: ``scale`` (T, 2) factors on every mode's sigma_x and sigma_y per
    future step, ``temperature`` {head: T} and ``classes`` {head: C}, ``knots`` (K,) and
    ``quantiles`` (T, K) of the isotonic map, ``conformal_levels`` (L,) and ``conformal`` (T, L)
    thresholds on ``d^2``."""

    scale: torch.Tensor
    temperature: dict[str, float]
    classes: dict[str, int]
    knots: torch.Tensor
    quantiles: torch.Tensor
    conformal_levels: tuple[float, ...]
    conformal: torch.Tensor

    @property
    def steps(self) -> int:
        return self.scale.shape[0]

    def apply(self, output: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The calibrated density: ``output`` with every mode's sigmas scaled per step and axis
        and both maneuver heads tempered (dtype kept)."""
        traj = output["traj"]
        if traj.shape[2] != self.steps:
            raise ValueError(f"calibration of {self.steps} future steps applied to an output of {traj.shape[2]}")
        for head in HEADS:
            if output[f"{head}_prob"].shape[-1] != self.classes[head]:
                raise ValueError(f"calibration of a {self.classes[head]}-class {head} head applied to one of "
                                 f"{output[f'{head}_prob'].shape[-1]} classes")
        factors = torch.ones(traj.shape[2], traj.shape[3], dtype=torch.float64)
        factors[:, 2:4] = self.scale
        return {**output, "traj": traj * factors.to(traj.device, traj.dtype),
                **{f"{head}_prob": tempered(output[f"{head}_prob"].double(), self.temperature[head]).to(
                    output[f"{head}_prob"].dtype) for head in HEADS}}

    def threshold(self, level: float) -> torch.Tensor:
        """(T,) ``d^2`` bound of the isotonic level-``level`` region under the scaled sigmas:
        linear in the level between knots; outside them the chi-square quantile times the ratio
        to it at the nearest knot."""
        if not 0.0 < level < 1.0:
            raise ValueError(f"region level must be in (0, 1), got {level}")
        knots = self.knots
        if level <= float(knots[0]) or level >= float(knots[-1]):
            edge = 0 if level <= float(knots[0]) else -1
            return chi2_quantile(level) * self.quantiles[:, edge] / chi2_quantile(knots[edge])
        upper = int(torch.searchsorted(knots, torch.tensor(level, dtype=torch.float64)))
        lo, hi = float(knots[upper - 1]), float(knots[upper])
        weight = (level - lo) / (hi - lo)
        return self.quantiles[:, upper - 1] * (1 - weight) + self.quantiles[:, upper] * weight

    def radius(self, level: float) -> torch.Tensor:
        """(T,) Mahalanobis radius of the isotonic level region (of the scaled sigmas)."""
        return self.threshold(level).sqrt()

    def conformal_threshold(self, level: float) -> torch.Tensor:
        """(T,) ``d^2`` bound of the split-conformal region at a fitted level."""
        for j, fitted in enumerate(self.conformal_levels):
            if math.isclose(level, fitted):
                return self.conformal[:, j]
        raise ValueError(f"no conformal region at level {level:g}; fitted levels: {list(self.conformal_levels)}")

    def to_dict(self) -> dict:
        """The fitted values as JSON-able lists (the ``calibration.json`` fields of
        :func:`gava_lab.calibrate.calibrate` besides its record)."""
        return {
            "variance_scaling": {"sigma_scale": self.scale.tolist()},
            "temperature": {head: {"temperature": self.temperature[head], "classes": self.classes[head]}
                            for head in HEADS},
            "isotonic": {"levels": self.knots.tolist(), "d2_quantiles": self.quantiles.tolist()},
            "conformal": {"levels": list(self.conformal_levels), "d2_threshold": self.conformal.tolist()},
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "calibration") -> "Calibration":
        """The inverse of :meth:`to_dict`; a missing or malformed field is a ``ValueError``
        naming ``source`` and the key."""
        def field(*keys):
            node = data
            for i, key in enumerate(keys):
                if not isinstance(node, dict) or key not in node:
                    raise ValueError(f"{source}: no key {'.'.join(keys[:i + 1])!r}; expected the fields written by "
                                     f"gava-lab calibrate")
                node = node[key]
            return node

        def numbers(*keys, dims: int, columns: int | None = None, positive: bool = True) -> torch.Tensor:
            name, raw = ".".join(keys), field(*keys)
            try:
                value = torch.tensor(raw, dtype=torch.float64)
            except (TypeError, ValueError, RuntimeError):
                value = None
            shape = "a list of numbers" if dims == 1 else f"a list of rows of {columns} numbers"
            if value is None or value.dim() != dims or (dims == 2 and value.shape[1] != columns) or not len(value):
                raise ValueError(f"{source}: {name} is not {shape}")
            if not bool(torch.isfinite(value).all()) or (positive and not bool((value > 0).all())):
                raise ValueError(f"{source}: {name} holds values that are not finite and > 0")
            return value

        scale = numbers("variance_scaling", "sigma_scale", dims=2, columns=2)
        knots = numbers("isotonic", "levels", dims=1)
        quantiles = numbers("isotonic", "d2_quantiles", dims=2, columns=len(knots))
        levels = tuple(float(v) for v in numbers("conformal", "levels", dims=1))
        conformal = numbers("conformal", "d2_threshold", dims=2, columns=len(levels))
        if not (quantiles.shape[0] == conformal.shape[0] == scale.shape[0]):
            raise ValueError(f"{source}: variance_scaling, isotonic and conformal cover different numbers of future "
                             f"steps ({scale.shape[0]}, {quantiles.shape[0]}, {conformal.shape[0]})")
        if not bool((knots < 1).all()) or not bool((knots.diff() > 0).all()):
            raise ValueError(f"{source}: isotonic.levels must ascend inside (0, 1)")
        if not bool((quantiles.diff(dim=1) >= 0).all()):
            raise ValueError(f"{source}: isotonic.d2_quantiles must not decrease along the levels")
        if not all(level < 1 for level in levels):
            raise ValueError(f"{source}: conformal.levels must lie inside (0, 1)")
        temperature, classes = {}, {}
        for head in HEADS:
            value = field("temperature", head, "temperature")
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < math.inf:
                raise ValueError(f"{source}: temperature.{head}.temperature is {value!r}; expected a number > 0")
            count = field("temperature", head, "classes")
            if isinstance(count, bool) or not isinstance(count, int) or count < 2:
                raise ValueError(f"{source}: temperature.{head}.classes is {count!r}; expected an integer >= 2")
            temperature[head], classes[head] = float(value), count
        return cls(scale, temperature, classes, knots, quantiles, levels, conformal)


class CalibratedScores(Metric):
    """Test scores of a :class:`Calibration` beside the raw model, sum-reduced.

    ``update(output, batch)`` with the raw output; ``compute()`` -> a JSON-able dict:
    ``variance_scaling`` (coverage of the 1- and 2-sigma ellipses of the scaled evaluated mode,
    ``level_gap_<h>s``, the mixture NLL of the calibrated density, ``nll_mixture`` and
    ``nll_mixture_<h>s``), ``isotonic`` (coverage of the calibrated 39.3% and 86.5% regions,
    keyed as the sigma ellipses they replace, and ``level_gap``), ``conformal``
    (``coverage_<level>_<h>s``), ``raw`` (``level_gap``) and per head (``lat``, ``lon``) the
    temperature, accuracy, ECE and reliability bins of the tempered probabilities.
    ``level_gap``: mean over the levels 0.05, ..., 0.95 of ``|coverage - level|``, and
    ``coverage_by_level``: the coverage at each of those levels per horizon (lists).
    """

    full_state_update = False
    METHODS = ("raw", "variance_scaling", "isotonic")

    def __init__(self, calibration: Calibration, **kwargs):
        super().__init__(**kwargs)
        self.calibration = calibration
        self.sigma_levels = {k: expected_coverage(k) for k in SIGMA_NAMES}
        self.levels = (*GAP_LEVELS, *self.sigma_levels.values())
        chi2 = chi2_quantile(torch.tensor(self.levels, dtype=torch.float64))[:, None].expand(-1, calibration.steps)
        isotonic = torch.stack([calibration.threshold(p) for p in self.levels])
        self.thresholds = torch.stack([chi2, chi2, isotonic])  # (method, level, T)
        steps, n_levels = calibration.steps, len(self.levels)
        self.add_state("inside", torch.zeros(len(self.METHODS), n_levels, steps, dtype=torch.float64),
                       dist_reduce_fx="sum")
        self.add_state("conformal_inside", torch.zeros(len(calibration.conformal_levels), steps, dtype=torch.float64),
                       dist_reduce_fx="sum")
        self.add_state("count", torch.zeros(steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("nll", torch.zeros(steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.heads = torch.nn.ModuleDict({head: ManeuverCalibration(calibration.classes[head]) for head in HEADS})

    def update(self, output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> None:
        raw = {key: output[key].double() for key in ("traj", "lat_prob", "lon_prob")}
        calibrated = self.calibration.apply(raw)
        fut, mask = batch["fut"], batch["fut_mask"].bool()
        target = clean_future(fut, mask).double()
        mode = most_probable_mode(raw["lat_prob"], raw["lon_prob"])
        raw_d2 = squared_mahalanobis(select_mode(raw["traj"], mode), target)
        scaled_d2 = squared_mahalanobis(select_mode(calibrated["traj"], mode), target)
        d2 = torch.stack([raw_d2, scaled_d2, scaled_d2])  # (method, B, T): the regions of METHODS
        thresholds = self.thresholds.to(d2.device)
        inside = (d2[:, None] <= thresholds[:, :, None]) & mask[None, None]
        self.inside += inside.double().sum(2)
        conformal = self.calibration.conformal.T.to(d2.device)  # (L, T)
        self.conformal_inside += ((scaled_d2[None] <= conformal[:, None]) & mask[None]).double().sum(1)
        self.count += mask.double().sum(0)
        self.nll += mixture_step_nll(calibrated["traj"], calibrated["lat_prob"], calibrated["lon_prob"], fut,
                                     mask).double().sum(0)
        for head in HEADS:
            self.heads[head].update(calibrated[f"{head}_prob"], batch[f"{head}_label"])

    def reset(self) -> None:
        super().reset()
        for metric in self.heads.values():
            metric.reset()

    def compute(self) -> dict:
        count = self.count.clamp_min(1)
        coverage = torch.where(self.count > 0, self.inside / count, torch.nan)  # (method, level, T)
        gap_levels = torch.tensor(GAP_LEVELS, dtype=torch.float64)[:, None]
        n_gap = len(GAP_LEVELS)
        out: dict = {}
        for m, method in enumerate(self.METHODS):
            block = horizon_values((coverage[m, :n_gap] - gap_levels).abs().mean(0), "level_gap")
            block["coverage_by_level"] = {"levels": list(GAP_LEVELS), **{
                f"{s}s": [None if v != v else float(v) for v in coverage[m, :n_gap, horizon_index(s)]]
                for s in HORIZONS_S}}
            if method != "raw":
                for j, k in enumerate(SIGMA_NAMES):
                    block.update(horizon_values(coverage[m, n_gap + j], SIGMA_NAMES[k]))
            out[method] = block
        nll = torch.where(self.count > 0, self.nll / count, torch.nan)
        out["variance_scaling"].update({"nll_mixture": float(self.nll.sum() / count.sum()),
                                        **horizon_values(nll, "nll_mixture")})
        conformal = torch.where(self.count > 0, self.conformal_inside / count, torch.nan)
        out["conformal"] = {}
        for j, level in enumerate(self.calibration.conformal_levels):
            out["conformal"].update(horizon_values(conformal[j], f"coverage_{round(100 * level)}"))
        for head in HEADS:
            result = self.heads[head].compute()
            out[head] = {
                "temperature": self.calibration.temperature[head],
                "accuracy": float(result["accuracy"]),
                "ece": float(result["ece"]),
                "reliability": {"confidence": [None if v != v else float(v) for v in result["bin_confidence"]],
                                "accuracy": [None if v != v else float(v) for v in result["bin_accuracy"]],
                                "count": [int(v) for v in result["bin_count"]]},
            }
        return out

