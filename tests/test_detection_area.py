"""The detection area and the mechanisms that act on it: grid presets, the slot-ordered 3 x 3
convolution against a full-slot reference, -IaM's blindness to neighbours, the visual sector."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from hydra.utils import instantiate

from helpers import synthetic_batch
from gava_lab.data.grid import DETECTION_AREAS, DetectionArea
from gava_lab.models.gava import compose_net_config
from gava_lab.modules.interaction import InteractionAwareModule, lane_rank_neighbours, slot_neighbours
from gava_lab.modules.nodes import SceneNodes
from gava_lab.modules.vision import AdaptiveVisualMatrix, LearnedVisualMatrix

SMALL = ["d_model=16", "n_heads=2", "priority.decoder_size=16"]


def test_presets() -> None:
    cslstm, wide = DETECTION_AREAS["cslstm"], DETECTION_AREAS["wide"]
    assert (cslstm.n_lanes, cslstm.n_rows, cslstm.n_cells, cslstm.ego_cell) == (3, 13, 39, 19)
    assert cslstm.reach_ahead_m == pytest.approx(27.432)
    assert wide.n_lanes == 5 and wide.reach_ahead_m >= 1.5 * 90 and wide.reach_behind_m >= 30
    centres = wide.cell_centres()
    assert tuple(centres[wide.ego_cell]) == (0.0, 0.0)
    with pytest.raises(ValueError, match="cell_m"):
        DetectionArea(lanes_each_side=1, cells_behind=6, cells_ahead=6, cell_m=0)
    # the code's default is the configs' default (conf/preprocessing/default.yaml)
    from gava_lab.config import compose
    from gava_lab.data.grid import DEFAULT_AREA

    assert DetectionArea.from_config(None) == DEFAULT_AREA
    assert DetectionArea.from_config(compose("train").preprocessing.detection_area) == DEFAULT_AREA


def layout_index(nodes: SceneNodes, area: DetectionArea, adjacency: str) -> tuple[torch.Tensor, int]:
    """Where each packed node sits in a lane-major layout of D with one empty separator after each
    lane, and the layout's width: by grid cell (``cell``), or by rank within the lane among the
    present nodes (``lane_rank``), counted here with a loop, independently of the module."""
    lane, row = nodes.slots // area.n_rows, nodes.slots % area.n_rows
    if adjacency == "cell":
        return lane * (area.n_rows + 1) + row, area.n_lanes * (area.n_rows + 1)
    b, p = nodes.slots.shape
    rank = torch.full_like(nodes.slots, -1)
    for i in range(b):
        for k in range(p):
            if nodes.node_mask[i, k]:
                rank[i, k] = sum(1 for j in range(p) if nodes.node_mask[i, j] and lane[i, j] == lane[i, k]
                                 and row[i, j] < row[i, k])
    per_lane = int(rank.max()) + 1  # the most vehicles in one lane of one scene
    return torch.where(rank >= 0, lane * (per_lane + 1) + rank, -1), area.n_lanes * (per_lane + 1)


def full_slot_rows(module: InteractionAwareModule, nodes: SceneNodes, area: DetectionArea,
                   adjacency: str = "cell") -> torch.Tensor:
    """Independent reference: D laid out over the layout of :func:`layout_index` (lanes not
    adjacent), 1x1 conv, ELU, masking, a library 3x3 convolution with zero padding; then each
    present node's row mean over the valid columns and its entry with the target.
    -> (B, T, 2C, P) in the packed node order."""
    b, p, t, f = nodes.states.shape
    full_index, width = layout_index(nodes, area, adjacency)
    states = nodes.states.new_zeros(b, width, t, f)
    steps = torch.zeros(b, width, t, dtype=torch.bool)
    for i in range(b):
        for k in range(p):
            if nodes.node_mask[i, k]:
                states[i, full_index[i, k]] = nodes.states[i, k]
                steps[i, full_index[i, k]] = nodes.step_mask[i, k]
    d, valid = module.interaction_tensor(states, steps)  # (B, T, 3, W, W)
    m = b * d.shape[1]
    d, valid = d.reshape(m, 3, width, width), valid.reshape(m, width).float()
    pair = valid[:, :, None] * valid[:, None, :]
    hidden = F.elu(F.conv2d(d, module.expand.weight, module.expand.bias)) * pair[:, None]
    y = F.conv2d(hidden, module.conv.weight, module.conv.bias, padding=1)  # (M, C, W, W)
    mean = (y * valid[:, None, None, :]).sum(-1) / valid.sum(-1).clamp(min=1)[:, None, None]
    target_col = full_index[:, 0].repeat_interleave(d.shape[0] // b)
    with_target = y[torch.arange(m), :, :, target_col]  # (M, C, W)
    rows = torch.cat([mean, with_target], dim=1)  # (M, 2C, W)
    index = full_index.clamp(min=0).repeat_interleave(m // b, dim=0)  # (M, P)
    return torch.gather(rows, 2, index[:, None].expand(m, rows.shape[1], p)).reshape(b, -1, rows.shape[1], p)


def test_pair_column_sums_backward_is_the_derivative() -> None:
    from gava_lab.modules.interaction import PairColumnSums

    g = torch.Generator().manual_seed(0)
    m, p, c = 3, 5, 4
    inputs = [torch.randn(m, p, c, generator=g, dtype=torch.float64, requires_grad=True),
              torch.randn(m, p, c, generator=g, dtype=torch.float64, requires_grad=True),
              torch.rand(m, p, p, generator=g, dtype=torch.float64, requires_grad=True),
              torch.randn(c, generator=g, dtype=torch.float64, requires_grad=True),
              (torch.rand(m, p, 6, generator=g) < 0.5).double()]
    assert torch.autograd.gradcheck(PairColumnSums.apply, inputs)


@pytest.mark.parametrize("adjacency", ["lane_rank", "cell"])
@pytest.mark.parametrize("row_groups", [1, 5], ids=["one-width", "grouped-by-width"])
@pytest.mark.parametrize("area_name", ["cslstm", "wide"])
def test_interaction_rows_equal_a_full_layout_convolution(area_name: str, row_groups: int, adjacency: str) -> None:
    area = DETECTION_AREAS[area_name]
    torch.manual_seed(0)
    batch = synthetic_batch(6, area=area, seed=3)
    # dense scenes: adjacent occupied cells are what the 3 x 3 kernel must see
    batch["nbrs_cell_mask"] |= torch.rand(batch["nbrs_cell_mask"].shape) < 0.4
    batch["nbrs_cell_mask"][:, area.ego_cell] = False
    batch["nbrs_mask"] = batch["nbrs_cell_mask"][..., None].expand_as(batch["nbrs_mask"]).clone()
    batch["nbrs_mask"][:, :, :3] &= torch.rand(batch["nbrs_mask"][:, :, :3].shape) < 0.7  # partial histories
    nodes = SceneNodes.from_batch(batch, area)
    # grouped: the 96 rows computed in 5 groups of rows of similar width, as large batches are
    module = InteractionAwareModule(["x", "y", "speed", "accel"], area, row_groups=row_groups, min_group_rows=1,
                                    adjacency=adjacency).eval()
    node, valid = module.node_states(nodes.states, nodes.step_mask & nodes.node_mask[..., None])
    b, t, p, _ = node.shape
    around = module.kernel_neighbours(nodes.slots, nodes.node_mask)
    neighbours = around[:, None].expand(b, t, p, 3).reshape(b * t, p, 3)
    packed = module.row_features(node.reshape(b * t, p, -1), valid.reshape(b * t, p), neighbours)
    reference = full_slot_rows(module, nodes, area, adjacency)
    present = nodes.node_mask[:, None, None, :].expand_as(reference) & valid[:, :, None, :].expand_as(reference)
    assert present.sum() > 50
    if row_groups > 1:  # the groups really have different widths
        width = (valid.reshape(b * t, p) * torch.arange(1, p + 1)).amax(1)
        assert len(set(width.tolist())) > 1
    assert torch.allclose(packed.reshape(b, t, -1, p)[present], reference[present], atol=1e-5)
    # the kernel's spatial part matters: neighbouring rows change a vehicle's row
    assert (around[..., [0, 2]] < p).any()


def test_lane_rank_neighbours_are_the_follower_and_the_leader_whatever_the_gap() -> None:
    area = DETECTION_AREAS["wide"]
    lane = lambda k: k * area.n_rows  # noqa: E731 - the first cell of lane k
    # node 0 the target; 1 and 2 far behind and far ahead of it in its lane; 3 beside it (next lane)
    slots = torch.tensor([[area.ego_cell, lane(2) + 0, lane(2) + 30, lane(3) + 7, -1]])
    mask = slots >= 0
    around = lane_rank_neighbours(slots, mask, area)[0].tolist()
    pad = slots.shape[1]
    assert around[0] == [1, 0, 2]
    assert around[1] == [pad, 1, 0] and around[2] == [0, 2, pad]
    assert around[3] == [pad, 3, pad] and around[4] == [pad, pad, pad]
    # the cell layout sees none of these: the cells next to each vehicle are empty
    assert (slot_neighbours(slots, mask, area)[0, :, [0, 2]] == pad).all()


def test_interaction_depends_on_which_cells_are_adjacent() -> None:
    """``adjacency: cell``: moving a vehicle to a non-adjacent cell (same kinematics) changes its
    neighbour's row."""
    area = DETECTION_AREAS["cslstm"]
    batch = synthetic_batch(1, area=area, seed=1)
    cells = torch.zeros_like(batch["nbrs_cell_mask"])
    cells[0, [3, 4]] = True  # two adjacent cells in the left lane
    batch["nbrs_cell_mask"] = cells
    batch["nbrs_mask"] = cells[..., None].expand_as(batch["nbrs_mask"]).clone()
    moved = {k: v.clone() for k, v in batch.items()}
    moved["nbrs"][0, 10] = batch["nbrs"][0, 4]
    moved["nbrs"][0, 4] = 0
    moved["nbrs_cell_mask"][0, 4], moved["nbrs_cell_mask"][0, 10] = False, True
    moved["nbrs_mask"] = moved["nbrs_cell_mask"][..., None].expand_as(batch["nbrs_mask"]).clone()
    torch.manual_seed(0)
    module = InteractionAwareModule(["x", "y", "speed", "accel"], area, adjacency="cell").eval()
    out = module(*_node_args(batch, area))
    out_moved = module(*_node_args(moved, area))
    assert not torch.allclose(out[0, 1], out_moved[0, 1], atol=1e-5)  # the vehicle in cell 3
    # by rank, the vehicle 6 cells ahead is still the leader: the row is the same
    ranked = InteractionAwareModule(["x", "y", "speed", "accel"], area).eval()
    ranked.load_state_dict(module.state_dict())
    torch.testing.assert_close(ranked(*_node_args(batch, area))[0, 1], ranked(*_node_args(moved, area))[0, 1])


def _node_args(batch, area):
    n = SceneNodes.from_batch(batch, area)
    return n.states, n.step_mask, n.node_mask, n.slots


@pytest.mark.parametrize("area_name", ["cslstm", "wide"])
def test_minus_iam_is_blind_to_neighbours(area_name: str) -> None:
    area = DETECTION_AREAS[area_name]
    torch.manual_seed(0)
    net = instantiate(compose_net_config([*SMALL, "interaction=own_history", "use_neighbours=false"],
                                         detection_area=area_name)).eval()
    full = instantiate(compose_net_config(SMALL, detection_area=area_name)).eval()
    batch = synthetic_batch(4, area=area, seed=2)
    changed = {k: v.clone() for k, v in batch.items()}
    changed["nbrs"] = changed["nbrs"] * 3 + torch.randn_like(changed["nbrs"])  # every neighbour's history
    changed["nbrs_cell_mask"] = ~changed["nbrs_cell_mask"]
    changed["nbrs_mask"] = ~changed["nbrs_mask"]
    changed["nbrs_automation"] = (changed["nbrs_automation"] + 1) % 3
    with torch.no_grad():
        assert torch.equal(net(batch)["traj"], net(changed)["traj"])
        assert not torch.allclose(full(batch)["traj"], full(changed)["traj"])


def test_adaptive_sector_differs_from_uniform_in_every_speed_bin_on_the_wide_area() -> None:
    area = DETECTION_AREAS["wide"]
    matrix = AdaptiveVisualMatrix()
    positions = torch.as_tensor(area.cell_centres(), dtype=torch.float32)[None]
    for kmh in (15.0, 45.0, 75.0, 105.0):
        v = matrix(torch.cat([torch.zeros(1, 1, 2), positions], 1), torch.tensor([kmh / 3.6]))
        assert (v[0, 1:] != 1).any() and (v[0, 1:] == 1).any()
    low = matrix(positions, torch.tensor([15 / 3.6]))
    high = matrix(positions, torch.tensor([105 / 3.6]))
    assert (low != high).float().mean() > 0.3


def test_learned_sector_starts_at_the_hand_set_one_and_trains() -> None:
    learned = LearnedVisualMatrix()
    radius, angle = learned.sector(torch.tensor([15, 45, 75, 105, 200]) / 3.6)
    assert torch.allclose(radius, torch.tensor([30.0, 50, 70, 90, 90]), atol=1e-4)
    assert torch.allclose(angle, torch.tensor([90.0, 75, 60, 45, 45]), atol=1e-3)
    mid_r, _ = learned.sector(torch.tensor([30 / 3.6]))
    assert mid_r.item() == pytest.approx(40.0, abs=1e-3)
    positions = torch.tensor([[[0.0, 0.0], [3.7, 28.0], [0.0, 60.0], [-7.4, -20.0]]])
    v = learned(positions, torch.tensor([20.0]))
    assert v[0, 0] == 1 and ((v > 0) & (v <= 1)).all()
    v.sum().backward()
    assert learned.radius_raw.grad.abs().sum() > 0 and learned.angle_raw.grad.abs().sum() > 0
    mono = LearnedVisualMatrix(monotone=True)
    r, a = mono.knot_values()
    assert torch.allclose(r, torch.tensor([30.0, 50, 70, 90]), atol=1e-3)
    assert torch.allclose(a, torch.tensor([90.0, 75, 60, 45]), atol=1e-2)
    with torch.no_grad():
        mono.radius_raw[1:] = -5.0
    assert (mono.knot_values()[0].diff() >= 0).all()


@pytest.fixture(scope="module")
def tiny_sumo_stores(tmp_path_factory):
    """The tiny SUMO scenario preprocessed with both detection areas: {area name: store dir}."""
    from gava_lab.config import compose
    from gava_lab.data.pipeline import prepare_store

    home = tmp_path_factory.mktemp("sumo_areas")
    return {
        name: prepare_store(compose("preprocess", overrides=[
            "simulation=tiny", f"paths.root_dir={home}", f"preprocessing/detection_area={name}"]), progress=False)
        for name in ("cslstm", "wide")
    }


@pytest.mark.slow  # runs SUMO
def test_the_sector_acts_on_real_scenes_of_the_wide_area(tiny_sumo_stores) -> None:
    """On simulated traffic: -VM (all ones) and the adaptive sector differ at every speed bin's
    sector, and the wide area makes V depend on speed far more than CS-LSTM's grid does."""
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.modules.vision import UniformVisualMatrix
    from gava_lab.reporting.sector import bin_speeds_kmh
    from gava_lab.reporting.sector_stats import sector_statistics

    adaptive, uniform = AdaptiveVisualMatrix(), UniformVisualMatrix()
    dataset = TrajectoryDataModule(tiny_sumo_stores["wide"]).dataset("train")
    assert dataset.detection_area.name == "wide" and len(dataset) > 100
    batch = dataset[list(range(min(len(dataset), 2000)))]
    present = batch["nbrs_cell_mask"] & batch["nbrs_mask"][:, :, -1]
    positions = torch.cat([torch.zeros_like(batch["nbrs"][:, :1, -1, :2]), batch["nbrs"][:, :, -1, :2]], 1)
    assert positions[:, 1:][present].norm(dim=-1).max() > 1.5 * 30  # beyond the smallest fringe
    for kmh in bin_speeds_kmh(adaptive):
        speed = torch.full_like(batch["speed"], kmh / 3.6)
        differs = adaptive(positions, speed)[:, 1:] != uniform(positions, speed)[:, 1:]
        assert differs[present].float().mean() > 0.2, kmh
    thresholds = [30.0, 60.0, 90.0]
    wide = sector_statistics(dataset, adaptive, thresholds, max_samples=3000)
    narrow = sector_statistics(TrajectoryDataModule(tiny_sumo_stores["cslstm"]).dataset("train"), adaptive,
                               thresholds, max_samples=3000)
    assert wide.speed_sensitivity > 0.3 and wide.speed_sensitivity > 2 * narrow.speed_sensitivity
    assert narrow.farthest_m < 28 < wide.farthest_m
    assert np.isclose(wide.per_bin[["central", "fringe", "peripheral"]].sum(1)[wide.per_bin.neighbours > 0], 1).all()


@pytest.mark.slow  # runs SUMO
@pytest.mark.slow  # a command-line subprocess
def test_sector_stats_command_prints_the_sensitivity_line(tmp_path) -> None:
    import re
    from helpers import run_cli

    result = run_cli("sector-stats", "simulation=tiny", f"paths.root_dir={tmp_path}", "+samples=500", "+split=train",
                     timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    last = result.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"speed sensitivity: \d+\.\d% of neighbours change V between the lowest and highest speed bin",
                        last), last


@pytest.mark.slow  # runs SUMO
def test_mat_export_refuses_a_wide_store(tiny_sumo_stores, tmp_path) -> None:
    from gava_lab.data.mat_export import export_mat
    from gava_lab.data.store import SampleStore

    with pytest.raises(ValueError, match="detection_area=cslstm"):
        export_mat(SampleStore.load(tiny_sumo_stores["wide"]), tmp_path / "wide")
    assert not (tmp_path / "wide").exists()
    export_mat(SampleStore.load(tiny_sumo_stores["cslstm"]), tmp_path / "cslstm")
    assert (tmp_path / "cslstm" / "TestSet.mat").is_file()


def test_newest_learned_run_reads_the_configs(tmp_path) -> None:
    from gava_lab.reporting.runinfo import newest_learned_run

    for name, target, ckpt in (("adaptive", "gava_lab.modules.vision.AdaptiveVisualMatrix", True),
                               ("learned_no_ckpt", "gava_lab.modules.vision.LearnedVisualMatrix", False),
                               ("learned", "gava_lab.modules.vision.LearnedVisualMatrix", True),
                               ("learned_unfinished", "gava_lab.modules.vision.LearnedVisualMatrix", None)):
        run = tmp_path / "logs" / name
        run.mkdir(parents=True)
        (run / "config.yaml").write_text(f"model:\n  net:\n    visual_matrix:\n      _target_: {target}\n")
        if ckpt is not False:  # None: still training, a resume point but no metrics.json, no best.ckpt
            (run / "checkpoints").mkdir()
            (run / "checkpoints" / ("best.ckpt" if ckpt else "last.ckpt")).write_bytes(b"")
        if ckpt:
            (run / "metrics.json").write_text("{}")
    assert newest_learned_run([tmp_path / "logs", tmp_path / "missing"]) == tmp_path / "logs" / "learned"
    assert newest_learned_run([tmp_path / "missing"]) is None
