"""Interaction-aware module (GAVA Sec. III-B) and its -IaM replacement.

Both map the packed node tensors of a scene (node 0 = target, then the present neighbours with
their grid slots, see :class:`gava_lab.modules.nodes.SceneNodes`) to one feature vector per node, H_conv (B, N, out_features), zero for absent nodes;
``out_features`` is ``hidden_size`` (default: ``d_model``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from gava_lab.data.grid import DetectionArea
from gava_lab.modules.nodes import size_groups


def backward_difference(values: torch.Tensor, valid: torch.Tensor, lag: int, dt: float) -> torch.Tensor:
    """Rate of change over ``lag`` past steps along the last axis: (..., T) -> (..., T).

    Step t uses step max(t - lag, 0); step 0 copies step 1. Zero where an end point is invalid.
    """
    t = values.shape[-1]
    if t < 2:
        return torch.zeros_like(values)
    now = torch.arange(t, device=values.device)
    past = (now - lag).clamp(min=0)
    span = (now - past).clamp(min=1).to(values.dtype) * dt
    rate = (values - values[..., past]) / span
    ok = valid & valid[..., past]
    rate, ok = rate.clone(), ok.clone()
    rate[..., 0], ok[..., 0] = rate[..., 1], ok[..., 1]
    return torch.where(ok, rate, torch.zeros_like(rate))


def node_kinematics(
    states: torch.Tensor,
    step_mask: torch.Tensor,
    speed_index: int | None,
    accel_index: int | None,
    dt: float,
    maneuver_window: int,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Speed, acceleration and lateral speed of each node, each (..., T), zero at invalid steps.

    Speed and acceleration are the ``speed``/``accel`` state features when present (their
    column indices), else finite differences of the past positions; the lateral speed is
    measured over ``maneuver_window`` steps (negative: moving left)."""
    x, y = states[..., 0], states[..., 1]
    if speed_index is not None:
        speed = states[..., speed_index]
    else:
        vx = backward_difference(x, step_mask, 1, dt)
        vy = backward_difference(y, step_mask, 1, dt)
        speed = torch.hypot(vx, vy)
    accel = states[..., accel_index] if accel_index is not None else backward_difference(speed, step_mask, 1, dt)
    lateral = backward_difference(x, step_mask, maneuver_window, dt)
    zero = torch.zeros_like(speed)
    return tuple(torch.where(step_mask, v, zero) for v in (speed, accel, lateral))


def slot_neighbours(slots: torch.Tensor, node_mask: torch.Tensor, area: DetectionArea) -> torch.Tensor:
    """(B, P, 3) packed index of the node in the grid cell behind, the node itself and the node in
    the cell ahead, within the same lane; ``P`` (one past the last node) where that cell is empty
    or outside the lane, and for absent nodes (``adjacency: cell``)."""
    b, p = slots.shape
    pad = p
    lookup = slots.new_full((b, area.n_cells + 1), pad)  # last column: the slot of absent nodes
    safe = torch.where(node_mask, slots, area.n_cells)
    lookup.scatter_(1, safe, torch.arange(p, device=slots.device).expand(b, p))
    lookup[:, area.n_cells] = pad
    row = slots % area.n_rows
    out = []
    for offset in (-1, 0, 1):
        target = slots + offset
        inside = node_mask & (row + offset >= 0) & (row + offset < area.n_rows)
        out.append(torch.where(inside, torch.gather(lookup, 1, torch.where(inside, target, area.n_cells)), pad))
    return torch.stack(out, dim=-1)


def lane_rank_neighbours(slots: torch.Tensor, node_mask: torch.Tensor, area: DetectionArea) -> torch.Tensor:
    """(B, P, 3) packed index of the follower (the nearest vehicle behind in the same lane), the
    node itself and the leader (the nearest ahead in the same lane); ``P`` where there is none,
    and for absent nodes (``adjacency: lane_rank``). This orders D's rows and columns by lane,
    then by rank within the lane, so that adjacent means leader and follower whatever the gap."""
    b, p = slots.shape
    lane, row = slots // area.n_rows, slots % area.n_rows
    same_lane = (lane[:, :, None] == lane[:, None, :]) & node_mask[:, :, None] & node_mask[:, None, :]
    rows = row[:, None, :].expand(b, p, p)
    behind = torch.where(same_lane & (rows < row[:, :, None]), rows, -1).max(-1)
    ahead = torch.where(same_lane & (rows > row[:, :, None]), rows, area.n_rows).min(-1)
    pad = torch.full_like(slots, p)
    own = torch.where(node_mask, torch.arange(p, device=slots.device).expand(b, p), pad)
    return torch.stack([torch.where(behind.values >= 0, behind.indices, pad), own,
                        torch.where(ahead.values < area.n_rows, ahead.indices, pad)], dim=-1)


KERNEL_ADJACENCY = {"lane_rank": lane_rank_neighbours, "cell": slot_neighbours}


class PairColumnSums(torch.autograd.Function):
    """``bmm(ELU(u_j - s_i + w_agree * agree_ij), reads)`` over the (M, P i, C, P j) pairs of a
    group of rows, with its backward written out: (M, P, C) u, (M, P, C) s, (M, P, P) agree,
    (C,) w_agree, (M, P, 6) reads (constant) -> (M, P, C, 6).

    Autograd's own backward of these broadcasts makes about twice as many passes over the pair
    tensor (expanded gradients, negations, a zero-filled gather gradient); here it is one
    product for the gradient of the ELU output, one ELU backward from the saved output, and one
    reduction each for u, s and w_agree.
    """

    @staticmethod
    def forward(ctx, u, s, agree, w_agree, reads):
        m, p, c = u.shape
        pre = u.new_empty(m, p, c, p)  # (M, P i, C, P j), contiguous in this order for the product
        torch.sub(u.transpose(1, 2)[:, None], s[..., None], out=pre)
        hidden = F.elu(pre.addcmul_(w_agree[:, None], agree[:, :, None]), inplace=True)
        ctx.save_for_backward(hidden, agree, w_agree, reads)
        return torch.bmm(hidden.view(m, p * c, p), reads).view(m, p, c, reads.shape[-1])

    @staticmethod
    def backward(ctx, grad):
        hidden, agree, w_agree, reads = ctx.saved_tensors
        m, p, c, _ = hidden.shape
        grad_hidden = torch.bmm(grad.reshape(m, p * c, -1), reads.transpose(1, 2)).view(m, p, c, p)
        grad_pre = torch.ops.aten.elu_backward(grad_hidden, 1.0, 1, 1, True, hidden)
        grad_u = grad_pre.sum(1).transpose(1, 2) if ctx.needs_input_grad[0] else None
        grad_s = -grad_pre.sum(3) if ctx.needs_input_grad[1] else None
        grad_agree = torch.matmul(w_agree, grad_pre).view(m, p, p) if ctx.needs_input_grad[2] else None
        grad_w = (torch.bmm(grad_pre.view(m * p, c, p), agree.reshape(m * p, p, 1)).sum(0).view(c)
                  if ctx.needs_input_grad[3] else None)
        return grad_u, grad_s, grad_agree, grad_w, None


def pair_column_sums(u, s, agree, w_agree, reads):
    """:class:`PairColumnSums`'s forward as plain operators (no autograd function, no in-place
    writes), for the static-shape inference path: the same (M, P, C, 6) result."""
    m, p, c = u.shape
    hidden = F.elu(u.transpose(1, 2)[:, None] - s[..., None] + w_agree[:, None] * agree[:, :, None])
    return torch.bmm(hidden.reshape(m, p * c, p), reads).reshape(m, p, c, reads.shape[-1])


class InteractionAwareModule(nn.Module):
    """Pairwise interaction matrices -> 1x1 conv -> ELU -> 3x3 conv over the grid slots -> row
    reduction -> GRU.

    At each (strided) history step the matrices over the P present nodes are
    ``A_vel[i, j] = (v_j - v_i) / speed_scale``, ``A_acc[i, j] = (a_j - a_i) / accel_scale`` and
    ``A_man[i, j]`` in [0, 1], the agreement of the lateral-motion states
    ``tanh(lateral speed / lateral_speed_scale)`` and the acceleration/braking states
    ``tanh(a / accel_scale)`` of i and j (1: same behaviour), all from the observed history.
    ``adjacency`` says what neighbouring rows and columns of D are. ``lane_rank`` (default): D is
    ordered by lane, then by rank within the lane, so the 3 x 3 kernel at (i, j) reads the pairs
    of the followers and leaders of i and of j in their lanes, whatever the gap. ``cell``: D is
    laid out over the grid cells (lane, then longitudinal cell), so the kernel reads the cells
    directly behind and ahead, which are shorter (4.57 m) than the spacing of vehicles and almost
    always empty. Missing neighbours are zero, like the kernel's padding. Either equals a 3 x 3
    convolution of D laid out in that order with a zero row/column between lanes (tested against
    that computation), without forming it.
    Each row i is then reduced to its mean over the valid j and its entry with the target
    (j = 0); batch norm (over valid rows), ELU, dropout, and a GRU over the steps gives node i's
    feature.

    ``forward(states (B, P, T, F), step_mask (B, P, T), node_mask (B, P), slots (B, P))
    -> (B, P, out_features)``, packed nodes (node 0 the target) as :class:`SceneNodes` gives them.
    ``static=True`` (inference only: batch norm from its running statistics) computes every row at
    the full width P and runs the GRU on every node, absent ones masked, with no size or index
    read from the data.
    """

    def __init__(
        self,
        feature_names: Sequence[str],
        detection_area: DetectionArea | dict | None = None,
        d_model: int = 64,
        dropout: float = 0.1,
        conv_channels: int = 16,
        time_stride: int = 1,
        dt: float = 0.2,
        speed_scale: float = 5.0,
        accel_scale: float = 1.0,
        lateral_speed_scale: float = 0.5,
        maneuver_window: int = 5,
        hidden_size: int | None = None,
        row_groups: int = 8,
        min_group_rows: int = 256,
        adjacency: str = "lane_rank",
    ) -> None:
        super().__init__()
        if adjacency not in KERNEL_ADJACENCY:
            raise ValueError(f"adjacency must be one of {sorted(KERNEL_ADJACENCY)}, got {adjacency!r}")
        self.adjacency = adjacency
        names = tuple(feature_names)
        if names[:2] != ("x", "y"):
            raise ValueError(f"feature_names must start with ('x', 'y'), got {names}")
        if time_stride < 1 or maneuver_window < 1:
            raise ValueError("time_stride and maneuver_window must be >= 1")
        self.area = DetectionArea.from_config(detection_area)
        self.out_features = hidden_size or d_model
        self.speed_index = names.index("speed") if "speed" in names else None
        self.accel_index = names.index("accel") if "accel" in names else None
        self.time_stride = time_stride
        self.dt = dt
        self.speed_scale = speed_scale
        self.accel_scale = accel_scale
        self.lateral_speed_scale = lateral_speed_scale
        self.maneuver_window = maneuver_window
        self.row_groups, self.min_group_rows = max(int(row_groups), 1), max(int(min_group_rows), 1)
        self.expand = nn.Conv2d(3, conv_channels, kernel_size=1)
        self.conv = nn.Conv2d(conv_channels, conv_channels, kernel_size=3, padding=1)
        self.norm = nn.BatchNorm1d(2 * conv_channels)
        self.dropout = nn.Dropout(dropout)
        self.gru = nn.GRU(2 * conv_channels, self.out_features, batch_first=True)

    def kernel_neighbours(self, slots: torch.Tensor, node_mask: torch.Tensor) -> torch.Tensor:
        """(B, P, 3) the packed rows the kernel reads around each node (behind, itself, ahead;
        ``P`` for none) under ``adjacency``."""
        return KERNEL_ADJACENCY[self.adjacency](slots, node_mask, self.area)

    def kinematics(self, states: torch.Tensor, step_mask: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Speed, acceleration and lateral speed, each (..., T), zero at invalid steps."""
        return node_kinematics(states, step_mask, self.speed_index, self.accel_index, self.dt, self.maneuver_window)

    def node_states(self, states: torch.Tensor, step_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Per node and strided step, the four quantities D compares: (B, T', P, 4) speed,
        acceleration, lateral-motion state, acceleration state (zero where invalid), and the
        validity (B, T', P); T' = the strided steps ending at the present."""
        speed, accel, lateral = self.kinematics(states, step_mask)
        t = states.shape[2]
        steps = torch.arange(t - 1, -1, -self.time_stride, device=states.device).flip(0)
        speed, accel, lateral = (v[..., steps].transpose(1, 2) for v in (speed, accel, lateral))
        valid = step_mask[..., steps].transpose(1, 2)  # (B, T', P)
        lat_state = torch.tanh(lateral / self.lateral_speed_scale)
        lon_state = torch.tanh(accel / self.accel_scale)
        return torch.stack([speed, accel, lat_state, lon_state], dim=-1), valid

    def pair_features(self, first: torch.Tensor, second: torch.Tensor) -> torch.Tensor:
        """The three channels of D for pairs (i, j): node states (..., 4) of i and of j -> (..., 3):
        ``(v_j - v_i) / speed_scale``, ``(a_j - a_i) / accel_scale`` and the behavioural agreement
        ``1 - (|s_lat,i - s_lat,j| + |s_lon,i - s_lon,j|) / 4``."""
        diff = second - first
        return torch.stack(
            [diff[..., 0] / self.speed_scale, diff[..., 1] / self.accel_scale,
             1 - (diff[..., 2].abs() + diff[..., 3].abs()) / 4],
            dim=-1,
        )

    def interaction_tensor(self, states: torch.Tensor, step_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """D (B, T', 3, P, P), zero at invalid pairs, and the node validity (B, T', P) from node
        tensors (B, P, T, F) / (B, P, T): the dense form, for inspection and tests (the forward
        pass computes D at the valid pairs only)."""
        node, valid = self.node_states(states, step_mask)
        d = self.pair_features(node[..., :, None, :], node[..., None, :, :])  # [.., i, j, :]
        pair_valid = valid[..., :, None] & valid[..., None, :]
        return (d * pair_valid[..., None]).permute(0, 1, 4, 2, 3), valid

    def expand_pairs(self, pair: torch.Tensor) -> torch.Tensor:
        """The 1x1 convolution and ELU on pairs' D channels: (..., 3) -> (..., C)."""
        return F.elu(F.linear(pair, self.expand.weight[:, :, 0, 0], self.expand.bias))

    def row_features(self, node: torch.Tensor, valid: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        """Rows of Y = conv3x3(ELU(conv1x1(D)) at valid pairs) over the grid slots.

        Node states (M, P, 4) of :meth:`node_states`, validity (M, P), slot neighbours (M, P, 3)
        from :meth:`kernel_neighbours` -> (M, 2C, P): for each row i, the mean of Y[:, i, j] over
        the valid j and Y[:, i, 0], the pair with the target.

        Scenes differ a lot in size (1 to ~35 vehicles on the wide area), so the M rows are
        sorted by how many nodes they use and cut into up to ``row_groups`` groups, each
        computed densely at its own width (:meth:`_dense_rows`): the pairs formed stay close to
        the valid ones without padding every scene to the largest. Every row's result is the
        same whatever group it falls in (nothing is shared between rows).
        """
        m, p, _ = node.shape
        if m == 0:
            return node.new_zeros(0, 2 * self.conv.out_channels, p)
        width = (valid * torch.arange(1, p + 1, device=node.device)).amax(1)
        chunks, inverse = size_groups(width, min(self.row_groups, m // self.min_group_rows))
        parts = []
        for rows in chunks:
            w = max(int(width[rows[-1]]), 1)
            nb = neighbours.index_select(0, rows)[:, :w]
            part = self._dense_rows(node.index_select(0, rows)[:, :w], valid.index_select(0, rows)[:, :w],
                                    torch.where(nb >= w, w, nb))
            parts.append(F.pad(part, (0, p - w)))
        return torch.cat(parts).index_select(0, inverse)

    def _dense_rows(self, node: torch.Tensor, valid: torch.Tensor, neighbours: torch.Tensor,
                    static: bool = False) -> torch.Tensor:
        """:meth:`row_features` on rows whose nodes all lie within the first P: (M, P, 4),
        (M, P), (M, P, 3) with P = no node -> (M, 2C, P).

        The 1x1 convolution is linear in D, whose first two channels are differences of node
        quantities, so its pre-activation at (i, j) is ``u_j - u_i + w_agree * agree_ij + b``
        with ``u`` one projection per node: the (M, P, C, P) pre-activations are formed by
        broadcasting, without gathering pairs. The 3 x 3 kernel is linear, so the sums over j
        it needs (every valid j, and the j whose slot behind / ahead holds a node) are one
        batched matrix product of the ELU output with the column masks; the kernel's weights
        are then applied to every (padded) row once before the rows a, b read are gathered.
        """
        m, p, _ = node.shape
        w = valid.to(node.dtype)
        weight1 = self.expand.weight[:, :, 0, 0]  # (C, 3): speed, acceleration, agreement channels
        c = weight1.shape[0]
        u = torch.stack([node[..., 0] / self.speed_scale, node[..., 1] / self.accel_scale], -1) @ weight1[:, :2].T
        behaviour = node[..., 2:]  # (M, P, 2) lateral-motion and acceleration states
        agree = 1 - (behaviour[:, :, None] - behaviour[:, None]).abs().sum(-1) / 4  # (M, P i, P j)
        # Kernel column b reads column k = nb(j, b) for the valid j: the column sums over j per b.
        # b = 1 (j itself) reads every valid column once; b = 0 / 2 read k where the slot ahead /
        # behind k holds a valid node.
        count = w.new_zeros(m, p + 1, 3).scatter_add_(1, neighbours, w[..., None].expand(m, p, 3))[:, :p]
        columns = (count > 0) & valid[..., None]  # (M, P j, 3 b)
        # The entry with the target reads, for each b, the one pair (i, nb(0, b)): a one-hot
        # column (zero where that slot is empty), so the same product gives it (exactly).
        near_target = torch.zeros(m, p + 1, 3, dtype=torch.bool, device=node.device)
        near_target.scatter_(1, neighbours[:, 0, None], True)
        reads = torch.cat([columns, near_target[:, :p] & valid[..., None]], -1).to(node.dtype)  # (M, P j, 6)
        column_sums = pair_column_sums if static else PairColumnSums.apply
        sums = column_sums(u, u - self.expand.bias, agree, weight1[:, 2], reads)  # (M, P i, C, 6)
        sums = sums.reshape(m, p, c, 2, 3) * w[:, :, None, None, None]
        sums = F.pad(sums.permute(0, 1, 3, 4, 2), (0, 0, 0, 0, 0, 0, 0, 1))  # (M, P + 1, 2, 3 b, C)
        # Apply the kernel at every padded row for each of its rows a: (M (P + 1), 3 a, 2, C_out).
        weight, bias = self.conv.weight, self.conv.bias  # (C_out, C, 3 a, 3 b)
        kernel = weight.permute(2, 3, 1, 0).reshape(3, 3 * c, -1)  # (a, b C, C_out)
        applied = torch.einsum("rsx,axo->raso", sums.reshape(-1, 2, 3 * c), kernel)
        # Row i reads row nb(i, a) of the kernel's row a; sum over a.
        rows_index = (torch.arange(m, device=node.device)[:, None, None] * (p + 1) + neighbours) * 3 \
            + torch.arange(3, device=node.device)  # (M, P, 3 a)
        out = applied.reshape(-1, 2, weight.shape[0]).index_select(0, rows_index.reshape(-1)).reshape(m, p, 3, 2, -1).sum(2)
        out = out / torch.stack([w.sum(-1).clamp(min=1)[:, None].expand(m, p), w.new_ones(m, p)], -1)[..., None]
        return (out + bias).reshape(m, p, -1).transpose(1, 2)

    def forward(
        self, states: torch.Tensor, step_mask: torch.Tensor, node_mask: torch.Tensor, slots: torch.Tensor,
        static: bool = False,
    ) -> torch.Tensor:
        b, p = node_mask.shape
        step_mask = step_mask & node_mask[..., None]
        node, step_valid = self.node_states(states, step_mask)
        t = node.shape[1]
        neighbours = self.kernel_neighbours(slots, node_mask)  # (B, P, 3)
        neighbours = neighbours[:, None].expand(b, t, p, 3).reshape(b * t, p, 3)
        node, step_rows = node.reshape(b * t, p, -1), step_valid.reshape(b * t, p)
        rows = (self._dense_rows(node, step_rows, neighbours, static=True) if static
                else self.row_features(node, step_rows, neighbours))
        rows = rows.reshape(b, t, -1, p).permute(0, 3, 1, 2)  # (B, P, T', 2C)
        row_valid = step_valid.transpose(1, 2)  # (B, P, T')
        if static:
            if self.training:
                raise ValueError("InteractionAwareModule(static=True) is an inference path: call .eval() first")
            observed = self.dropout(F.elu(self.norm(rows.reshape(-1, rows.shape[-1])))).reshape(rows.shape)
            _, hidden = self.gru(torch.where(row_valid[..., None], observed, 0.0).reshape(b * p, t, -1))
            return hidden[0].reshape(b, p, -1) * node_mask[..., None]
        # batch norm over the observed rows only (its statistics), then ELU and dropout on those
        observed = self.dropout(F.elu(self.norm(rows[row_valid])))
        rows = rows.new_zeros(rows.shape).index_put((row_valid,), observed)
        _, hidden = self.gru(rows[node_mask])  # present nodes only
        return rows.new_zeros(b, p, self.out_features).index_put((node_mask,), hidden[0])


class OwnHistoryNodeEncoder(nn.Module):
    """Node features from each vehicle's own history only (no pairwise matrices).

    Each step's speed / speed_scale, acceleration / accel_scale and lateral speed /
    lateral_speed_scale (the quantities the interaction module compares between vehicles, see
    :func:`node_kinematics`) -> linear + ELU -> GRU; the last hidden state is the node feature.
    ``forward(states (B, P, T, F), step_mask (B, P, T), node_mask (B, P), slots (B, P))
    -> (B, P, out_features)``, zero for absent nodes (``slots`` is unused); ``static=True``
    encodes every node, absent ones masked (static shapes, the same output).
    """

    def __init__(
        self,
        feature_names: Sequence[str],
        detection_area: DetectionArea | dict | None = None,
        d_model: int = 64,
        dropout: float = 0.1,
        embed_features: int = 32,
        hidden_size: int | None = None,
        dt: float = 0.2,
        speed_scale: float = 5.0,
        accel_scale: float = 1.0,
        lateral_speed_scale: float = 0.5,
        maneuver_window: int = 5,
    ) -> None:
        super().__init__()
        names = tuple(feature_names)
        self.out_features = hidden_size or d_model
        self.speed_index = names.index("speed") if "speed" in names else None
        self.accel_index = names.index("accel") if "accel" in names else None
        self.dt, self.maneuver_window = dt, maneuver_window
        self.register_buffer(
            "scales", torch.tensor([speed_scale, accel_scale, lateral_speed_scale]), persistent=False
        )
        self.embed = nn.Linear(3, embed_features)
        self.gru = nn.GRU(embed_features, self.out_features, batch_first=True)
        self.dropout = nn.Dropout(dropout)

    def forward(
        self, states: torch.Tensor, step_mask: torch.Tensor, node_mask: torch.Tensor, slots: torch.Tensor,
        static: bool = False,
    ) -> torch.Tensor:
        b, n = node_mask.shape
        step_mask = step_mask & node_mask[..., None]
        kin = node_kinematics(states, step_mask, self.speed_index, self.accel_index, self.dt, self.maneuver_window)
        inputs = torch.stack(kin, dim=-1) / self.scales  # (B, P, T, 3)
        if static:
            emb = F.elu(self.embed(inputs)) * step_mask[..., None]
            _, hidden = self.gru(emb.reshape(b * n, emb.shape[2], -1))
            return self.dropout(hidden[0].reshape(b, n, -1) * node_mask[..., None])
        emb = F.elu(self.embed(inputs[node_mask])) * step_mask[node_mask][..., None]
        _, hidden = self.gru(emb)
        out = emb.new_zeros(b, n, self.out_features).index_put((node_mask,), hidden[0])
        return self.dropout(out)
