"""Unit tests of the GAVA layers and modules (gava_lab.layers, gava_lab.modules)."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from gava_lab.data.batch import DEFAULT_FEATURES
from gava_lab.data.grid import CSLSTM_AREA
from helpers import synthetic_batch
from gava_lab.layers import GLU, DenseGATLayer, MaskedMultiHeadAttention
from gava_lab.modules.context import ContextAwareModule
from gava_lab.modules.interaction import InteractionAwareModule, OwnHistoryNodeEncoder, backward_difference
from gava_lab.modules.nodes import SceneNodes
from gava_lab.modules.priority import ManeuverGenerator, PriorityAwareModule
from gava_lab.modules.vision import (
    AdaptiveVisualMatrix,
    FilteredNodes,
    FilteredPlusRawNodes,
    UniformVisualMatrix,
    VisionAwareModule,
)

KMH = 1 / 3.6  # m/s per km/h


def polar(distance: float, bearing_deg: float) -> tuple[float, float]:
    """x (right), y (ahead) of a point at ``distance`` and ``bearing_deg`` from the heading."""
    rad = math.radians(bearing_deg)
    return distance * math.sin(rad), distance * math.cos(rad)


def visual_weight(matrix: AdaptiveVisualMatrix, speed_kmh: float, xy: tuple[float, float]) -> float:
    positions = torch.tensor([[[0.0, 0.0], list(xy)]])
    return float(matrix(positions, torch.tensor([speed_kmh * KMH]))[0, 1])


# --- layers -------------------------------------------------------------------------------


def test_attention_all_masked_gives_zero_without_nan() -> None:
    torch.manual_seed(0)
    attn = MaskedMultiHeadAttention(8, 2)
    q = torch.randn(3, 1, 8, requires_grad=True)
    kv = torch.randn(3, 5, 8)
    mask = torch.tensor([[True, False, True, False, False], [False] * 5, [True] * 5])
    out = attn(q, kv, kv, mask)
    assert torch.isfinite(out).all()
    assert torch.equal(out[1], torch.zeros_like(out[1]))
    out.sum().backward()
    assert torch.isfinite(q.grad).all()


def test_attention_ignores_masked_keys() -> None:
    torch.manual_seed(0)
    attn = MaskedMultiHeadAttention(8, 2)
    q, kv = torch.randn(2, 3, 8), torch.randn(2, 5, 8)
    mask = torch.tensor([[True, True, False, True, False]] * 2)
    changed = kv.clone()
    changed[:, [2, 4]] = 100 * torch.randn(2, 2, 8)
    assert torch.allclose(attn(q, kv, kv, mask), attn(q, changed, changed, mask), atol=1e-6)
    assert not torch.allclose(attn(q, kv, kv, None), attn(q, changed, changed, None))


def test_attention_single_query_path_matches_the_general_one() -> None:
    torch.manual_seed(0)
    attn = MaskedMultiHeadAttention(8, 2)
    q, kv = torch.randn(4, 1, 8), torch.randn(4, 5, 8)
    mask = torch.rand(4, 5) < 0.5
    mask[0] = False
    single = attn(q, kv, kv, mask)
    double = attn(q.expand(4, 2, 8), kv, kv, mask)  # two queries: the general path
    assert torch.allclose(single[:, 0], double[:, 0], atol=1e-6)


def test_glu_shape_and_gate() -> None:
    glu = GLU(6, 4)
    assert glu(torch.randn(2, 3, 6)).shape == (2, 3, 4)
    with torch.no_grad():
        glu.linear.weight.zero_()
        glu.linear.bias.copy_(torch.tensor([1.0, 2, 3, 4, 0, 0, 0, 0]))
    assert torch.allclose(glu(torch.randn(1, 6)), torch.tensor([[1.0, 2, 3, 4]]) * 0.5)


def reference_gat(layer: DenseGATLayer, x: torch.Tensor, adj: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """Per-node loop implementation of GAT for one graph (N, d)."""
    h = layer.linear(x).view(x.shape[0], layer.n_heads, -1)
    out = torch.zeros(x.shape[0], layer.n_heads * layer.head_features)
    for i in range(x.shape[0]):
        nbrs = adj[i].nonzero()[:, 0]
        if len(nbrs) == 0:
            continue
        heads = []
        for k in range(layer.n_heads):
            e = torch.stack([
                F.leaky_relu((h[i, k] * layer.att_src[k]).sum() + (h[j, k] * layer.att_dst[k]).sum(), 0.2) + bias[i, j]
                for j in nbrs
            ])
            alpha = torch.softmax(e, 0)
            heads.append((alpha[:, None] * h[nbrs, k]).sum(0))
        out[i] = torch.cat(heads) + layer.bias
    return out


def test_dense_gat_matches_reference_and_respects_adjacency() -> None:
    torch.manual_seed(0)
    layer = DenseGATLayer(5, 6, n_heads=2).eval()
    x = torch.randn(2, 4, 5)
    adj = torch.tensor([[1, 1, 0, 0], [1, 1, 1, 0], [0, 1, 1, 0], [0, 0, 0, 0]], dtype=torch.bool)
    adj = torch.stack([adj, torch.ones(4, 4, dtype=torch.bool)])
    bias = torch.randn(2, 4, 4)
    out = layer(x, adj, bias)
    for g in range(2):
        assert torch.allclose(out[g], reference_gat(layer, x[g], adj[g], bias[g]), atol=1e-5)
    assert torch.equal(out[0, 3], torch.zeros(6))  # no edge: zero
    changed = x.clone()
    changed[0, 3] = 50.0  # node 3 of graph 0 is not adjacent to anyone
    assert torch.allclose(layer(changed, adj, bias)[0, :3], out[0, :3])
    changed[0, 2] = 50.0  # node 2 is adjacent to 1 and 2 but not 0
    moved = layer(changed, adj, bias)[0]
    assert torch.allclose(moved[0], out[0, 0]) and not torch.allclose(moved[1], out[0, 1])


# --- node helpers ---------------------------------------------------------------------------


def test_scene_nodes_pack_the_present_vehicles_with_their_slots() -> None:
    area = CSLSTM_AREA
    batch = synthetic_batch(3)
    nodes = SceneNodes.from_batch(batch, area)
    counts = batch["nbrs_cell_mask"].sum(1)
    assert nodes.states.shape == (3, 1 + int(counts.max()), 16, 4)
    assert nodes.node_mask[:, 0].all() and nodes.node_mask.sum(1).tolist() == (1 + counts).tolist()
    assert (nodes.slots[:, 0] == area.ego_cell).all()
    for i in range(3):
        cells = torch.nonzero(batch["nbrs_cell_mask"][i]).flatten()
        assert nodes.slots[i, 1:1 + cells.numel()].tolist() == cells.tolist()  # grid order kept
        assert torch.equal(nodes.positions[i, 1:1 + cells.numel()], batch["nbrs"][i, cells, -1, :2])
    assert (nodes.slots[~nodes.node_mask] == -1).all()
    alone = SceneNodes.from_batch({k: v for k, v in batch.items() if not k.startswith("nbrs")}, area, neighbours=False)
    assert alone.states.shape == (3, 1, 16, 4) and torch.equal(alone.states[:, 0], nodes.states[:, 0])


# --- vision ---------------------------------------------------------------------------------


def test_visual_matrix_speed_bins() -> None:
    vm = AdaptiveVisualMatrix()
    speeds = torch.tensor([0.0, 29.9, 30.0, 59.9, 60.0, 89.9, 90.0, 130.0]) * KMH
    assert vm.speed_bin(speeds).tolist() == [0, 0, 1, 1, 2, 2, 3, 3]


@pytest.mark.parametrize(
    ("speed_kmh", "distance", "bearing", "expected"),
    [
        (20, 20, 0, 1.0),  # 20 m ahead: central at low speed
        (100, 20, 0, 1.0),  # ... and at high speed
        (100, 60, 25, 1.0),  # 60 m at 25 deg: central at high speed (r 90 m, 45 deg)
        (20, 60, 25, 0.3),  # ... beyond the low-speed sector (r 30 m) and its fringe (45 m)
        (20, 40, 0, 0.6),  # 40 m ahead at low speed: fringe (30 m < 40 m <= 45 m)
        (45, 40, 0, 1.0),  # ... central at 45 km/h (r 50 m)
        (20, 20, 70, 1.0),  # 70 deg off the heading: central at low speed (90 deg)
        (100, 20, 70, 0.6),  # ... fringe at high speed (45 + 30 deg)
        (70, 20, 70, 0.6),  # ... fringe in the 60-90 km/h bin (60 deg)
        (70, 20, 55, 1.0),  # ... inside its 60 deg
        (20, 10, 180, 0.3),  # straight behind: peripheral (mirrors)
        (20, 10, 110, 0.6),  # behind the side at low speed: fringe (90 + 30 deg)
    ],
)
def test_visual_matrix_fields(speed_kmh: float, distance: float, bearing: float, expected: float) -> None:
    vm = AdaptiveVisualMatrix()
    assert visual_weight(vm, speed_kmh, polar(distance, bearing)) == pytest.approx(expected)
    # mirrored to the left side: the same field
    x, y = polar(distance, bearing)
    assert visual_weight(vm, speed_kmh, (-x, y)) == pytest.approx(expected)


def test_visual_matrix_target_and_config() -> None:
    vm = AdaptiveVisualMatrix(central_weight=0.9, fringe_weight=0.5, peripheral_weight=0.0)
    v = vm(torch.tensor([[[0.0, 0.0], [0.0, 10.0], [0.0, -10.0]]]), torch.tensor([10.0]))
    assert v[0].tolist() == pytest.approx([1.0, 0.9, 0.0])  # target itself always 1
    narrow = AdaptiveVisualMatrix(speed_thresholds_kmh=[50], central_radii_m=[10, 20], central_half_angles_deg=[10, 5])
    assert visual_weight(narrow, 40, polar(15, 0)) == pytest.approx(0.6)
    assert visual_weight(narrow, 60, polar(15, 0)) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="central_radii_m"):
        AdaptiveVisualMatrix(speed_thresholds_kmh=[30, 60], central_radii_m=[1, 2])
    with pytest.raises(ValueError, match="fringe_weight"):
        AdaptiveVisualMatrix(fringe_weight=1.5)


def test_uniform_visual_matrix_is_ones_and_node_features() -> None:
    positions = torch.randn(2, 40, 2) * 30
    v = UniformVisualMatrix()(positions, torch.tensor([5.0, 40.0]))
    assert torch.equal(v, torch.ones(2, 40))
    h = torch.randn(2, 40, 3)
    w = torch.rand(2, 40)
    assert torch.equal(FilteredNodes()(h, w), h * w[..., None])
    both = FilteredPlusRawNodes(mode="concat")(h, w)
    assert both.shape == (2, 40, 6) and torch.equal(both[..., 3:], h)
    assert FilteredNodes().out_features(3) == 3 and FilteredPlusRawNodes(mode="concat").out_features(3) == 6
    h = torch.randn(2, 40, 4)
    split = FilteredPlusRawNodes()(h, w)
    assert split.shape == h.shape and FilteredPlusRawNodes().out_features(4) == 4
    assert torch.equal(split[..., :2], h[..., :2] * w[..., None]) and torch.equal(split[..., 2:], h[..., 2:])
    complement = FilteredPlusRawNodes(complement=True)(h, w)
    assert torch.allclose(complement[..., 2:], h[..., 2:] * (1 - w[..., None]))
    with pytest.raises(ValueError, match="mode"):
        FilteredPlusRawNodes(mode="sum")


def test_nvm_has_exactly_gavas_parameters_and_concat_has_more() -> None:
    from hydra.utils import instantiate

    from gava_lab.models.gava import compose_net_config

    def count(overrides):
        return sum(p.numel() for p in instantiate(compose_net_config(overrides, detection_area="wide")).parameters())

    gava = count([])
    assert count(["node_features=filtered_plus_raw"]) == gava
    assert count(["node_features=filtered_plus_raw", "node_features.mode=concat"]) == gava + 32 * 64


def test_nearby_bias() -> None:
    vision = VisionAwareModule(UniformVisualMatrix(), FilteredNodes(), 4, d_model=4, n_heads=1,
                               nearby_radius_m=10.0, nearby_boost=3.0)
    bias = vision.nearby_bias(torch.tensor([[[0.0, 0.0], [3.0, 9.0], [0.0, -50.0]]]))
    b = math.log(3.0)
    assert torch.allclose(bias[0], torch.tensor([[0, b, 0], [b, 0, 0], [0, 0, 0]]))


def test_vision_module_masks_absent_nodes_and_boosts_nearby_edges() -> None:
    torch.manual_seed(0)
    vision = VisionAwareModule(AdaptiveVisualMatrix(), FilteredNodes(), 8, d_model=8, n_heads=2, dropout=0.0).eval()
    h = torch.randn(2, 40, 8)
    positions = torch.randn(2, 40, 2) * 20
    positions[:, 0] = 0
    mask = torch.rand(2, 40) < 0.5
    mask[:, 0] = True
    z = vision(h, positions, torch.tensor([5.0, 30.0]), mask)
    assert z.shape == (2, 40, 8)
    assert torch.equal(z[~mask], torch.zeros_like(z[~mask]))
    changed_h, changed_p = h.clone(), positions.clone()
    changed_h[~mask] = 1e3
    changed_p[~mask] = 1.0
    assert torch.allclose(vision(changed_h, changed_p, torch.tensor([5.0, 30.0]), mask), z, atol=1e-6)
    unboosted = VisionAwareModule(AdaptiveVisualMatrix(), FilteredNodes(), 8, d_model=8, n_heads=2, dropout=0.0,
                                  nearby_boost=1.0).eval()
    unboosted.load_state_dict(vision.state_dict())
    assert not torch.allclose(unboosted(h, positions, torch.tensor([5.0, 30.0]), mask), z)


# --- interaction ----------------------------------------------------------------------------


def test_backward_difference() -> None:
    values = torch.tensor([0.0, 2.0, 4.0, 6.0, 8.0])
    valid = torch.tensor([True, True, True, False, True])
    rate = backward_difference(values, valid, 1, 0.5)
    assert rate.tolist() == [4.0, 4.0, 4.0, 0.0, 0.0]  # invalid end points give 0
    assert backward_difference(values, torch.ones(5, dtype=torch.bool), 2, 0.5).tolist() == [4.0] * 5


def moving_nodes(speeds: list[float], lateral: list[float], t: int = 16) -> tuple[torch.Tensor, torch.Tensor]:
    """Node tensors (1, N, T, 2) of vehicles moving at constant speeds (x, y only)."""
    time = torch.arange(t, dtype=torch.float32) * 0.2
    xs = torch.stack([v * time for v in lateral]) + torch.arange(len(speeds))[:, None] * 3.7
    ys = torch.stack([v * time for v in speeds])
    return torch.stack([xs, ys], -1)[None], torch.ones(1, len(speeds), t, dtype=torch.bool)


def test_kinematics_from_positions_and_features() -> None:
    module = InteractionAwareModule(("x", "y"))
    states, mask = moving_nodes([10.0, 20.0], [0.0, 1.0])
    speed, accel, lateral = module.kinematics(states, mask)
    assert torch.allclose(speed[0, 0], torch.full((16,), 10.0), atol=1e-4)
    assert torch.allclose(speed[0, 1], torch.full((16,), math.hypot(20, 1)), atol=1e-3)
    assert torch.allclose(accel, torch.zeros_like(accel), atol=1e-2)
    assert torch.allclose(lateral[0, 1], torch.ones(16), atol=1e-4)
    with_features = InteractionAwareModule(("x", "y", "accel", "speed"))
    feats = torch.cat([states, torch.full((1, 2, 16, 1), 0.5), torch.full((1, 2, 16, 1), 7.0)], -1)
    speed, accel, _ = with_features.kinematics(feats, mask)
    assert torch.all(speed == 7.0) and torch.all(accel == 0.5)


def test_interaction_matrices() -> None:
    module = InteractionAwareModule(("x", "y"))
    # node 0 and 1 drift right together, node 2 keeps its lane
    states, mask = moving_nodes([10.0, 10.0, 15.0], [1.0, 1.0, 0.0])
    mask[0, 2, :3] = False
    d, valid = module.interaction_tensor(states, mask)
    assert d.shape == (1, 16, 3, 3, 3)
    last = d[0, -1]
    assert last[0, 0, 2] == pytest.approx((15 - math.hypot(10, 1)) / module.speed_scale, abs=1e-3)
    assert last[0, 2, 0] == pytest.approx(-last[0, 0, 2].item())
    assert last[2, 0, 1] == pytest.approx(1.0, abs=1e-5)  # same behaviour
    assert last[2, 0, 2] < 0.9  # lateral states differ
    assert torch.equal(d[0, 0, :, 2], torch.zeros(3, 3)) and not valid[0, 0, 2]  # invalid step


def node_inputs(batch_size: int = 4, seed: int = 0) -> SceneNodes:
    return SceneNodes.from_batch(synthetic_batch(batch_size, seed=seed), CSLSTM_AREA)


@pytest.mark.parametrize("cls", [InteractionAwareModule, OwnHistoryNodeEncoder])
def test_node_encoders_ignore_absent_nodes_and_batch_width(cls: type) -> None:
    torch.manual_seed(0)
    module = cls(DEFAULT_FEATURES, d_model=8, dropout=0.0)
    module.train()
    nodes = node_inputs(6)
    module(nodes.states, nodes.step_mask, nodes.node_mask, nodes.slots)  # BN statistics
    module.eval()
    out = module(nodes.states, nodes.step_mask, nodes.node_mask, nodes.slots)
    assert out.shape == (6, nodes.node_mask.shape[1], 8)
    assert torch.equal(out[~nodes.node_mask], torch.zeros_like(out[~nodes.node_mask]))
    changed = nodes.states.clone()
    changed[~nodes.node_mask] = 123.0
    assert torch.allclose(module(changed, nodes.step_mask, nodes.node_mask, nodes.slots), out, atol=1e-6)
    # the sample with the fewest neighbours gives the same output alone (and unpadded) as in the batch
    i = int(nodes.node_mask.sum(1).argmin())
    p = int(nodes.node_mask[i].sum())
    alone = module(nodes.states[i:i + 1, :p], nodes.step_mask[i:i + 1, :p], nodes.node_mask[i:i + 1, :p],
                   nodes.slots[i:i + 1, :p])
    assert torch.allclose(alone[0], out[i, :p], atol=1e-5)


def test_interaction_rejects_features_without_xy() -> None:
    with pytest.raises(ValueError, match="x"):
        InteractionAwareModule(("speed", "x", "y"))


# --- context --------------------------------------------------------------------------------


def test_context_module_shapes_and_masking() -> None:
    torch.manual_seed(0)
    ctx = ContextAwareModule(4, d_model=8, n_heads=2, dropout=0.0).eval()
    nodes = node_inputs(4)
    h = ctx(nodes.states, nodes.step_mask, nodes.node_mask)
    assert h.shape == (4, 16, 8) and torch.isfinite(h).all()
    changed = nodes.states.clone()
    changed[~nodes.node_mask] = -50.0
    assert torch.allclose(ctx(changed, nodes.step_mask, nodes.node_mask), h, atol=1e-6)
    alone = torch.zeros_like(nodes.node_mask)
    alone[:, 0] = True  # no neighbours at all
    h_alone = ctx(nodes.states, nodes.step_mask, alone)
    assert torch.isfinite(h_alone).all() and not torch.allclose(h_alone, h)


def test_context_automation_embedding_is_used() -> None:
    torch.manual_seed(0)
    ctx = ContextAwareModule(4, d_model=8, n_heads=2, dropout=0.0, n_automation_types=3).eval()
    nodes = node_inputs(2)
    human = torch.where(nodes.node_mask, 0, -1)
    acc = torch.where(nodes.node_mask, 1, -1)
    assert not torch.allclose(
        ctx(nodes.states, nodes.step_mask, nodes.node_mask, human),
        ctx(nodes.states, nodes.step_mask, nodes.node_mask, acc),
    )


# --- priority / generator -------------------------------------------------------------------


@pytest.mark.parametrize("n_lon", [2, 3])
def test_generator_contract_and_mode_order(n_lon: int) -> None:
    torch.manual_seed(0)
    gen = ManeuverGenerator(d_model=8, n_lon=n_lon, decoder_size=8)
    out = gen(torch.randn(5, 16, 8), torch.ones(5, 16, dtype=torch.bool))
    assert out["traj"].shape == (5, 3 * n_lon, 25, 5)
    assert out["lat_prob"].shape == (5, 3) and out["lon_prob"].shape == (5, n_lon)
    codes = gen.maneuver_codes
    for m in range(3 * n_lon):
        lat, lon = codes[m, :3].argmax().item(), codes[m, 3:].argmax().item()
        assert m == lon * 3 + lat
    # modes differ only through the maneuver code
    assert not torch.allclose(out["traj"][:, 0], out["traj"][:, 1])


def test_priority_module_masks_absent_nodes() -> None:
    torch.manual_seed(0)
    prio = PriorityAwareModule(d_model=8, n_heads=2, dropout=0.0, decoder_size=8).eval()
    z = torch.randn(3, 40, 8)
    mask = torch.rand(3, 40) < 0.4
    mask[:, 0] = True
    h = torch.randn(3, 16, 8)
    steps = torch.ones(3, 16, dtype=torch.bool)
    out = prio(z, mask, h, steps)
    changed = z.clone()
    changed[~mask] = 9.0
    again = prio(changed, mask, h, steps)
    for key in out:
        assert torch.allclose(out[key], again[key], atol=1e-5)
