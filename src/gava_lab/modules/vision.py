"""Vision-aware module (GAVA Sec. III-C): visual matrix V, node features N, two dense GAT layers.

Visual matrices map (positions (B, N, 2) at the present step, target speed (B,) m/s) to
V (B, N) in [0, 1]; node-feature modules combine H_conv (B, N, d) with V. Positions are
relative to the target (x lateral to the right, y ahead, metres); node 0 is the target.
:func:`sector_geometry` reads a sector per speed bin; :func:`sector_metrics` names those numbers
as training logs them for a learned sector.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH, KMH_PER_MS, speed_bin, speed_bin_labels
from gava_lab.layers import DenseGATLayer

SECTOR_QUANTITIES = ("central_radius_m", "central_half_angle_deg", "fringe_radius_m", "fringe_half_angle_deg")
SECTOR_METRIC_PREFIX = "sector/"

class AdaptiveVisualMatrix(nn.Module):
    """Speed-adaptive visual sectors: central, fringe and peripheral field weights.

    ``speed_thresholds_kmh`` (k values, ascending) split the target speed into k + 1 bins;
    bin b has a central sector of radius ``central_radii_m[b]`` and half-angle
    ``central_half_angles_deg[b]`` around the heading (+y). The fringe field is the wider sector
    of radius ``fringe_radius_factor`` x r and half-angle theta + ``fringe_extra_half_angle_deg``
    (capped at 180) minus the central one; the peripheral field is the rest of the detection
    area, behind included (mirrors). The target itself (node 0) gets weight 1.
    """

    def __init__(
        self,
        speed_thresholds_kmh: Sequence[float] = DEFAULT_SPEED_THRESHOLDS_KMH,
        central_radii_m: Sequence[float] = (30.0, 50.0, 70.0, 90.0),
        central_half_angles_deg: Sequence[float] = (90.0, 75.0, 60.0, 45.0),
        fringe_radius_factor: float = 1.5,
        fringe_extra_half_angle_deg: float = 30.0,
        central_weight: float = 1.0,
        fringe_weight: float = 0.6,
        peripheral_weight: float = 0.3,
    ) -> None:
        super().__init__()
        thresholds = [float(v) for v in speed_thresholds_kmh]
        if thresholds != sorted(thresholds):
            raise ValueError(f"speed_thresholds_kmh must be ascending, got {thresholds}")
        bins = len(thresholds) + 1
        if len(central_radii_m) != bins or len(central_half_angles_deg) != bins:
            raise ValueError(
                f"{len(thresholds)} speed thresholds need {bins} central_radii_m and "
                f"central_half_angles_deg, got {len(central_radii_m)} and {len(central_half_angles_deg)}"
            )
        self.fringe_radius_factor, self.fringe_extra_half_angle_deg, self.weights = _field_settings(
            fringe_radius_factor, fringe_extra_half_angle_deg, central_weight, fringe_weight, peripheral_weight
        )
        self.register_buffer("thresholds_kmh", torch.tensor(thresholds), persistent=False)
        self.register_buffer("radii_m", torch.tensor([float(v) for v in central_radii_m]), persistent=False)
        self.register_buffer(
            "half_angles_deg", torch.tensor([float(v) for v in central_half_angles_deg]), persistent=False
        )

    def speed_bin(self, speed: torch.Tensor) -> torch.Tensor:
        """(B,) m/s -> (B,) long bin index; a speed equal to a threshold is in the upper bin."""
        return speed_bin(speed, self.thresholds_kmh)

    def sector(self, speed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B,) m/s -> central radius (B,) m and half-angle (B,) degrees."""
        speed_bin = self.speed_bin(speed)
        return self.radii_m[speed_bin], self.half_angles_deg[speed_bin]

    def extreme_speeds_ms(self) -> tuple[float, float]:
        """A speed in the lowest and one in the highest speed bin, m/s."""
        low = float(self.thresholds_kmh[0]) / 2 if len(self.thresholds_kmh) else 0.0
        high = float(self.thresholds_kmh[-1]) + 10.0 if len(self.thresholds_kmh) else 0.0
        return low / KMH_PER_MS, high / KMH_PER_MS

    def fields(self, positions: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        """(B, N) long field of each node: 0 central, 1 fringe, 2 peripheral (target: 0)."""
        radius, half_angle = self.sector(speed)
        central, fringe = sector_membership(
            positions, radius[:, None], half_angle[:, None], self.fringe_radius_factor,
            self.fringe_extra_half_angle_deg,
        )
        out = torch.where(central, 0, torch.where(fringe, 1, 2))
        out[:, 0] = 0
        return out

    def forward(self, positions: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        w_central, w_fringe, w_peripheral = self.weights
        field = self.fields(positions, speed)
        v = torch.tensor([w_central, w_fringe, w_peripheral], dtype=positions.dtype, device=positions.device)[field]
        v[:, 0] = 1.0
        return v


def _field_settings(
    fringe_radius_factor: float, fringe_extra_half_angle_deg: float, *weights: float
) -> tuple[float, float, tuple[float, ...]]:
    """Checked fringe geometry and (central, fringe, peripheral) weights of a visual matrix."""
    for name, w in zip(("central", "fringe", "peripheral"), weights):
        if not 0.0 <= w <= 1.0:
            raise ValueError(f"{name}_weight must lie in [0, 1], got {w}")
    if fringe_radius_factor < 1 or fringe_extra_half_angle_deg < 0:
        raise ValueError("the fringe sector must contain the central one")
    return fringe_radius_factor, fringe_extra_half_angle_deg, tuple(weights)


def distance_and_bearing(positions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 2) x, y -> distance (...) m and bearing (...) degrees from the heading (0 ahead,
    180 behind, symmetric left/right)."""
    x, y = positions[..., 0], positions[..., 1]
    return torch.hypot(x, y), torch.rad2deg(torch.atan2(x.abs(), y))


def sector_membership(
    positions: torch.Tensor,
    radius: torch.Tensor,
    half_angle: torch.Tensor,
    fringe_radius_factor: float,
    fringe_extra_half_angle_deg: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Hard membership (bool, broadcast shape) of the central sector (``distance <= r`` and
    ``bearing <= theta``) and of the fringe sector (radius ``factor x r``, half-angle
    ``theta + extra``, capped at 180) that contains it."""
    distance, bearing = distance_and_bearing(positions)
    central = (distance <= radius) & (bearing <= half_angle)
    fringe = (distance <= radius * fringe_radius_factor) & (
        bearing <= (half_angle + fringe_extra_half_angle_deg).clamp(max=180.0)
    )
    return central, fringe


class LearnedVisualMatrix(nn.Module):
    """A visual sector whose radius and half-angle are learned, smooth functions of speed.

    r(s) and theta(s) interpolate linearly between values at ``knot_speeds_kmh`` (constant
    beyond the ends), initialised to the hand-set sectors (``central_radii_m``,
    ``central_half_angles_deg``: the paper's 30 m / 90 deg at low and 90 m / 45 deg at high
    speed) at the knot speeds; between knots the initial sector is their linear interpolation,
    not the hand-set step function. Knot values are free (r = softplus, theta = 180 sigmoid of a parameter), so any
    shape can be learned; ``monotone: true`` constrains r to grow and theta to shrink with speed
    (cumulative positive increments). Radii are parametrised in units of ``radius_unit_m``, so
    that an optimiser step moves them by metres, not millimetres. Fields have soft edges, logistic in distance
    (``edge_m``) and bearing (``edge_deg``), so V is differentiable in r and theta:
    ``V = w_p + (w_f - w_p) fringe + (w_c - w_f) central`` with the fields of
    :class:`AdaptiveVisualMatrix`; the target's V is 1. ``sector(speed)`` reads the learned
    sector. ``forward(positions (B, N, 2), speed (B,) m/s) -> V (B, N)``.
    """

    def __init__(
        self,
        knot_speeds_kmh: Sequence[float] = (15.0, 45.0, 75.0, 105.0),
        central_radii_m: Sequence[float] = (30.0, 50.0, 70.0, 90.0),
        central_half_angles_deg: Sequence[float] = (90.0, 75.0, 60.0, 45.0),
        monotone: bool = False,
        edge_m: float = 5.0,
        edge_deg: float = 10.0,
        radius_unit_m: float = 10.0,
        fringe_radius_factor: float = 1.5,
        fringe_extra_half_angle_deg: float = 30.0,
        central_weight: float = 1.0,
        fringe_weight: float = 0.6,
        peripheral_weight: float = 0.3,
    ) -> None:
        super().__init__()
        if radius_unit_m <= 0:
            raise ValueError(f"radius_unit_m must be > 0, got {radius_unit_m}")
        self.radius_unit_m = radius_unit_m
        knots = [float(v) for v in knot_speeds_kmh]
        if knots != sorted(knots) or len(set(knots)) != len(knots) or len(knots) < 1:
            raise ValueError(f"knot_speeds_kmh must be strictly ascending, got {knots}")
        radii = torch.tensor([float(v) for v in central_radii_m])
        angles = torch.tensor([float(v) for v in central_half_angles_deg])
        if radii.numel() != len(knots) or angles.numel() != len(knots):
            raise ValueError(
                f"{len(knots)} knot speeds need as many central_radii_m and central_half_angles_deg, "
                f"got {radii.numel()} and {angles.numel()}"
            )
        if (radii <= 0).any() or (angles <= 0).any() or (angles >= 180).any():
            raise ValueError("initial radii must be > 0 and half-angles in (0, 180) degrees")
        if monotone and ((radii.diff() <= 0).any() or (angles.diff() >= 0).any()):
            raise ValueError("monotone: true needs radii increasing and half-angles decreasing with speed")
        if edge_m <= 0 or edge_deg <= 0:
            raise ValueError("edge_m and edge_deg must be > 0")
        self.register_buffer("knots_kmh", torch.tensor(knots), persistent=False)
        self.monotone = monotone
        units = radii / radius_unit_m  # parameters of order 1, so Adam's steps move r by ~lr x unit
        if monotone:  # first value, then positive increments (radii) / decrements (angles)
            radius_raw = torch.cat([_inv_softplus(units[:1]), _inv_softplus(units.diff())])
            angle_raw = torch.cat([torch.logit(angles[:1] / 180.0), _inv_softplus(-angles.diff() / 180.0)])
        else:
            radius_raw, angle_raw = _inv_softplus(units), torch.logit(angles / 180.0)
        self.radius_raw = nn.Parameter(radius_raw)
        self.angle_raw = nn.Parameter(angle_raw)
        self.edge_m, self.edge_deg = edge_m, edge_deg
        self.fringe_radius_factor, self.fringe_extra_half_angle_deg, self.weights = _field_settings(
            fringe_radius_factor, fringe_extra_half_angle_deg, central_weight, fringe_weight, peripheral_weight
        )

    def knot_values(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(K,) radii in m and (K,) half-angles in degrees at the knot speeds."""
        if self.monotone:
            radius = self.radius_unit_m * torch.cumsum(F.softplus(self.radius_raw), 0)
            fraction = torch.sigmoid(self.angle_raw[:1]) - torch.cumsum(
                torch.cat([self.angle_raw.new_zeros(1), F.softplus(self.angle_raw[1:])]), 0
            )
            return radius, 180.0 * fraction.clamp(min=1e-3)
        return self.radius_unit_m * F.softplus(self.radius_raw), 180.0 * torch.sigmoid(self.angle_raw)

    def sector(self, speed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B,) m/s -> central radius (B,) m and half-angle (B,) degrees."""
        radius, angle = self.knot_values()
        s = (speed * KMH_PER_MS).clamp(self.knots_kmh[0], self.knots_kmh[-1])
        if self.knots_kmh.numel() == 1:
            return radius.expand_as(s), angle.expand_as(s)
        upper = torch.bucketize(s, self.knots_kmh, right=True).clamp(1, self.knots_kmh.numel() - 1)
        lo, hi = self.knots_kmh[upper - 1], self.knots_kmh[upper]
        t = (s - lo) / (hi - lo)
        lerp = lambda v: v[upper - 1] + t * (v[upper] - v[upper - 1])  # noqa: E731
        return lerp(radius), lerp(angle)

    def extreme_speeds_ms(self) -> tuple[float, float]:
        return float(self.knots_kmh[0]) / KMH_PER_MS, float(self.knots_kmh[-1]) / KMH_PER_MS

    def soft_fields(self, positions: torch.Tensor, speed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Soft central and fringe membership (B, N) in (0, 1)."""
        radius, half_angle = (v[:, None] for v in self.sector(speed))
        distance, bearing = distance_and_bearing(positions)
        central = torch.sigmoid((radius - distance) / self.edge_m) * torch.sigmoid((half_angle - bearing) / self.edge_deg)
        fringe_angle = (half_angle + self.fringe_extra_half_angle_deg).clamp(max=180.0)
        fringe = torch.sigmoid((radius * self.fringe_radius_factor - distance) / self.edge_m) * torch.sigmoid(
            (fringe_angle - bearing) / self.edge_deg
        )
        return central, torch.maximum(fringe, central)

    def fields(self, positions: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        """(B, N) long field of each node, by membership > 0.5: 0 central, 1 fringe, 2 peripheral."""
        central, fringe = self.soft_fields(positions, speed)
        out = torch.where(central > 0.5, 0, torch.where(fringe > 0.5, 1, 2))
        out[:, 0] = 0
        return out

    def forward(self, positions: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        w_central, w_fringe, w_peripheral = self.weights
        central, fringe = self.soft_fields(positions, speed)
        v = w_peripheral + (w_fringe - w_peripheral) * fringe + (w_central - w_fringe) * central
        v[:, 0] = 1.0
        return v


def _inv_softplus(x: torch.Tensor) -> torch.Tensor:
    return x + torch.log(-torch.expm1(-x))


def sector_thresholds_kmh(vm: nn.Module) -> list[float]:
    """The speed thresholds that bin a visual matrix's sector (the paper's for a learned one,
    whose sector has no bins of its own)."""
    return [float(v) for v in getattr(vm, "thresholds_kmh", DEFAULT_SPEED_THRESHOLDS_KMH)]


def bin_speeds_kmh(vm: nn.Module) -> list[float]:
    """A representative speed per bin: the midpoint of each bin, half the first threshold for
    the lowest and the last threshold plus half the last bin width (or +15) for the highest."""
    t = sector_thresholds_kmh(vm)
    last = (t[-1] - t[-2]) / 2 if len(t) > 1 else 15.0
    return [t[0] / 2] + [(a + b) / 2 for a, b in zip(t[:-1], t[1:])] + [t[-1] + last]


@torch.no_grad()
def sector_geometry(vm: nn.Module) -> list[dict[str, float | str]]:
    """The sector of an adaptive or learned visual matrix per speed bin, at the bin's
    representative speed (:func:`bin_speeds_kmh`): one row per bin with ``speed_bin`` (its
    label), ``speed_kmh`` and the :data:`SECTOR_QUANTITIES` (the module's own ``sector``)."""
    speeds = bin_speeds_kmh(vm)
    device = next(vm.buffers()).device  # both sectors keep their speeds (thresholds, knots) as buffers
    radii, angles = vm.sector(torch.tensor(speeds, device=device) / KMH_PER_MS)
    return [{"speed_bin": label, "speed_kmh": speed, "central_radius_m": r, "central_half_angle_deg": a,
             "fringe_radius_m": r * vm.fringe_radius_factor,
             "fringe_half_angle_deg": min(a + vm.fringe_extra_half_angle_deg, 180.0)}
            for label, speed, r, a in zip(speed_bin_labels(sector_thresholds_kmh(vm)), speeds, radii.tolist(),
                                          angles.tolist())]


def sector_metric_key(quantity: str, speed_kmh: float) -> str:
    """The logged name of one quantity of the sector at one speed: ``sector/central_radius_m/45kmh``."""
    return f"{SECTOR_METRIC_PREFIX}{quantity}/{speed_kmh:g}kmh"


def parse_sector_metric_key(key: str) -> tuple[str, float] | None:
    """``sector/central_radius_m/45kmh`` -> ``('central_radius_m', 45.0)``; None for other names."""
    if not key.startswith(SECTOR_METRIC_PREFIX):
        return None
    quantity, _, speed = key.removeprefix(SECTOR_METRIC_PREFIX).partition("/")
    if quantity not in SECTOR_QUANTITIES or not speed.endswith("kmh"):
        return None
    try:
        return quantity, float(speed.removesuffix("kmh"))
    except ValueError:
        return None


def sector_metrics(vm: nn.Module) -> dict[str, float]:
    """:func:`sector_geometry` as named scalars (:func:`sector_metric_key`), what training logs."""
    return {sector_metric_key(q, row["speed_kmh"]): row[q] for row in sector_geometry(vm) for q in SECTOR_QUANTITIES}


class UniformVisualMatrix(nn.Module):
    """-VM: every node weighted 1 (attention evenly spread, no speed-dependent field)."""

    def forward(self, positions: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        return positions.new_ones(positions.shape[:-1])


class FilteredNodes(nn.Module):
    """GAVA node features N = H_conv * V: (B, N, d), (B, N) -> (B, N, d)."""

    def out_features(self, in_features: int) -> int:
        return in_features

    def forward(self, h_conv: torch.Tensor, visual: torch.Tensor) -> torch.Tensor:
        return h_conv * visual[..., None]


class FilteredPlusRawNodes(nn.Module):
    """+NVM: node features that hold both what the visual matrix filtered and what it did not.

    ``mode: split`` (default): the first half of H_conv's channels filtered by V, the rest as
    they are, ``[H_conv[:, :d/2] * V, H_conv[:, d/2:]]``: (B, N, d), (B, N) -> (B, N, d), so
    the network has exactly GAVA's parameters and Table II compares mechanisms, not sizes.
    ``mode: concat``: ``[H_conv * V, H_conv]`` -> (B, N, 2d), a GAT input twice as wide (one
    d x d_model weight more); it contains both GAVA's and -VM's inputs.
    ``complement: true`` reads the paper's "results that have not been recognised by the visual
    matrix" as the part V filtered out, ``H_conv * (1 - V)``, in place of the raw part."""

    MODES = ("split", "concat")

    def __init__(self, mode: str = "split", complement: bool = False) -> None:
        super().__init__()
        if mode not in self.MODES:
            raise ValueError(f"node_features.mode must be one of {self.MODES}, got {mode!r}")
        self.mode = mode
        self.complement = complement

    def out_features(self, in_features: int) -> int:
        return 2 * in_features if self.mode == "concat" else in_features

    def forward(self, h_conv: torch.Tensor, visual: torch.Tensor) -> torch.Tensor:
        if self.mode == "split":
            half = h_conv.shape[-1] // 2
            filtered, raw = h_conv[..., :half], h_conv[..., half:]
            seen = filtered * visual[..., None]
            return torch.cat([seen, raw * (1 - visual[..., None]) if self.complement else raw], dim=-1)
        seen = h_conv * visual[..., None]
        return torch.cat([seen, h_conv - seen if self.complement else h_conv], dim=-1)


class VisionAwareModule(nn.Module):
    """Visual matrix, node features, then ``n_layers`` dense GAT layers (dropout, GAT, ELU)
    over the present nodes, fully connected with self-loops; edges between two vehicles at
    most ``nearby_radius_m`` apart get ``log(nearby_boost)`` added to their attention logits,
    i.e. their unnormalised attention weight is multiplied by ``nearby_boost`` (self-loops are
    not boosted).

    ``forward(h_conv (B, N, in_features), positions (B, N, 2), speed (B,), node_mask (B, N))
    -> visual feature Z (B, N, d_model)``, zero for absent nodes.
    """

    def __init__(
        self,
        visual_matrix: nn.Module,
        node_features: nn.Module,
        in_features: int,
        d_model: int = 64,
        n_heads: int = 4,
        dropout: float = 0.1,
        n_layers: int = 2,
        nearby_radius_m: float = 10.0,
        nearby_boost: float = 2.0,
    ) -> None:
        super().__init__()
        if nearby_boost <= 0:
            raise ValueError(f"nearby_boost must be > 0, got {nearby_boost}")
        if n_layers < 1:
            raise ValueError(f"n_layers must be >= 1, got {n_layers}")
        self.visual_matrix = visual_matrix
        self.node_features = node_features
        self.nearby_radius_m = nearby_radius_m
        self.nearby_log_boost = math.log(nearby_boost)
        sizes = [node_features.out_features(in_features)] + [d_model] * n_layers
        self.layers = nn.ModuleList(
            DenseGATLayer(sizes[i], sizes[i + 1], n_heads, dropout) for i in range(n_layers)
        )
        self.dropout = nn.Dropout(dropout)

    def nearby_bias(self, positions: torch.Tensor) -> torch.Tensor:
        """(B, N, 2) -> (B, N, N) attention-logit bias: log(nearby_boost) between two distinct
        vehicles at most nearby_radius_m apart, else 0."""
        n = positions.shape[1]
        distance = torch.cdist(positions, positions, compute_mode="donot_use_mm_for_euclid_dist")
        nearby = distance <= self.nearby_radius_m
        nearby &= ~torch.eye(n, dtype=torch.bool, device=positions.device)
        return nearby.to(positions.dtype) * self.nearby_log_boost

    def forward(
        self,
        h_conv: torch.Tensor,
        positions: torch.Tensor,
        speed: torch.Tensor,
        node_mask: torch.Tensor,
    ) -> torch.Tensor:
        visual = self.visual_matrix(positions, speed)
        x = self.node_features(h_conv, visual)
        adjacency = node_mask[:, :, None] & node_mask[:, None, :]
        edge_bias = self.nearby_bias(positions)
        for layer in self.layers:
            x = F.elu(layer(self.dropout(x), adjacency, edge_bias))
        return x * node_mask[..., None]
