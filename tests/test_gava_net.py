"""The GAVA network built from its Hydra configs: output contract, masking, causality, variants."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import InstantiationException
from hydra.utils import instantiate

from gava_lab.config import CONF_DIR, register_resolvers
from gava_lab.data.batch import DEFAULT_FEATURES
from helpers import synthetic_batch
from gava_lab.models.gava import GAVA, compose_net_config
from gava_lab.modules.interaction import InteractionAwareModule, OwnHistoryNodeEncoder
from gava_lab.modules.vision import AdaptiveVisualMatrix, FilteredPlusRawNodes, UniformVisualMatrix

SMALL = ["d_model=16", "n_heads=2", "priority.decoder_size=16"]
HISTORY_KEYS = ("hist", "hist_mask", "nbrs", "nbrs_mask", "nbrs_cell_mask", "speed", "automation", "nbrs_automation")
VARIANTS = {
    "gava": [],
    "-IaM": ["interaction=own_history", "use_neighbours=false"],
    "-pairwise": ["interaction=own_history"],
    "learned": ["visual_matrix=learned"],
    "-VM": ["visual_matrix=uniform"],
    "+NVM": ["node_features=filtered_plus_raw"],
    "lon3": ["n_lon=3"],
    "automation": ["context.n_automation_types=3", "interaction.time_stride=2"],
}


def build(overrides: Sequence[str] = (), seed: int = 0, features: Sequence[str] = DEFAULT_FEATURES) -> GAVA:
    torch.manual_seed(seed)
    return instantiate(compose_net_config([*SMALL, *overrides], features))


def check_contract(out: dict[str, torch.Tensor], batch_size: int, n_lon: int) -> None:
    assert set(out) == {"traj", "lat_prob", "lon_prob"}
    traj = out["traj"]
    assert traj.shape == (batch_size, 3 * n_lon, 25, 5)
    assert out["lat_prob"].shape == (batch_size, 3) and out["lon_prob"].shape == (batch_size, n_lon)
    for t in out.values():
        assert torch.isfinite(t).all()
    for key in ("lat_prob", "lon_prob"):
        assert torch.allclose(out[key].sum(-1), torch.ones(batch_size), atol=1e-5)
        assert (out[key] >= 0).all()
    assert (traj[..., 2:4] > 0).all()
    assert (traj[..., 4].abs() < 1).all()


@pytest.mark.parametrize("name", list(VARIANTS))
def test_variant_builds_from_config_and_trains(name: str) -> None:
    net = build(VARIANTS[name])
    n_lon = 3 if name == "lon3" else 2
    batch = synthetic_batch(4, n_lon=n_lon)
    out = net(batch)
    check_contract(out, 4, n_lon)
    loss = out["traj"].square().mean() - out["lat_prob"].log().mean() - out["lon_prob"].log().mean()
    loss.backward()
    # -IaM sees no neighbour, so the social attention over neighbours gets no gradient
    unused = ("context.social_",) if name == "-IaM" else ()
    assert all(p.grad is not None for n, p in net.named_parameters() if p.requires_grad and not n.startswith(unused))


def test_variant_parts_are_the_configured_modules() -> None:
    assert isinstance(build().interaction, InteractionAwareModule)
    assert isinstance(build(VARIANTS["-IaM"]).interaction, OwnHistoryNodeEncoder)
    assert isinstance(build().vision.visual_matrix, AdaptiveVisualMatrix)
    minus_vm = build(VARIANTS["-VM"])
    assert isinstance(minus_vm.vision.visual_matrix, UniformVisualMatrix)
    v = minus_vm.vision.visual_matrix(torch.randn(3, 40, 2) * 20, torch.tensor([3.0, 20.0, 35.0]))
    assert torch.equal(v, torch.ones(3, 40))
    plus_nvm = build(VARIANTS["+NVM"])
    assert isinstance(plus_nvm.vision.node_features, FilteredPlusRawNodes)
    assert plus_nvm.vision.layers[0].linear.in_features == plus_nvm.interaction.out_features  # mode split


def test_gradients_reach_every_parameter() -> None:
    net = build()
    out = net(synthetic_batch(8))
    loss = out["traj"].square().mean() - out["lat_prob"].log().mean() - out["lon_prob"].log().mean()
    loss.backward()
    dead = [name for name, p in net.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert not dead, f"no gradient reaches {dead}"


def test_empty_cells_do_not_change_the_output() -> None:
    net = build().eval()
    batch = synthetic_batch(6)
    out = net(batch)
    changed = {k: v.clone() for k, v in batch.items()}
    empty = ~batch["nbrs_cell_mask"]
    changed["nbrs"][empty] = 77.0 + torch.randn_like(changed["nbrs"][empty])
    changed["nbrs_automation"][empty] = 2
    again = net(changed)
    for key in out:
        assert torch.allclose(out[key], again[key], atol=1e-5), key
    # a real neighbour does matter
    full = batch["nbrs_cell_mask"].nonzero()[0]
    changed["nbrs"][full[0], full[1], :, 1] += 3.0
    assert not torch.allclose(net(changed)["traj"], out["traj"])


def test_future_and_labels_are_never_read() -> None:
    net = build().eval()
    batch = synthetic_batch(5)
    out = net(batch)
    perturbed = dict(batch)
    perturbed["fut"] = torch.randn_like(batch["fut"]) * 100
    perturbed["fut_mask"] = ~batch["fut_mask"]
    perturbed["lat_label"] = (batch["lat_label"] + 1) % 3
    perturbed["lon_label"] = (batch["lon_label"] + 1) % 2
    history_only = {k: batch[k] for k in HISTORY_KEYS}
    for other in (net(perturbed), net(history_only)):
        for key in out:
            assert torch.equal(out[key], other[key])


def test_samples_are_independent_of_the_batch() -> None:
    net = build()
    net(synthetic_batch(16, seed=3))  # batch-norm statistics
    net.eval()
    batch = synthetic_batch(6, seed=1)
    out = net(batch)
    for i in (0, 4):
        alone = net({k: v[i:i + 1] for k, v in batch.items()})
        for key in out:
            assert torch.allclose(alone[key][0], out[key][i], atol=1e-4), key


@pytest.mark.parametrize("area_name", ["cslstm", "wide"])
def test_groups_of_similar_scenes_equal_one_pass(area_name: str) -> None:
    """scene_group_size changes speed only: outputs and gradients, in training (dropout 0, batch
    norm on batch statistics) and in evaluation, are those of the whole batch in one pass."""
    from gava_lab.data.grid import DETECTION_AREAS

    area = DETECTION_AREAS[area_name]
    batch = synthetic_batch(40, seed=5, area=area)
    # scenes from empty to crowded, shuffled: the groups cut the batch out of order
    crowd = torch.rand(40, generator=torch.Generator().manual_seed(1))
    batch["nbrs_cell_mask"] &= torch.rand(batch["nbrs_cell_mask"].shape) < crowd[:, None]
    sizes = batch["nbrs_cell_mask"].sum(1)
    assert sizes.min() < 2 and sizes.max() > 4 * sizes.min() + 4
    results = {}
    for group_size in (40, 7):
        torch.manual_seed(0)
        net = instantiate(compose_net_config([*SMALL, "dropout=0.0", f"scene_group_size={group_size}"],
                                             detection_area=area_name))
        out = net(batch)
        out["traj"].square().mean().backward()
        grads = {n: p.grad.clone() for n, p in net.named_parameters() if p.grad is not None}
        net.eval()
        with torch.no_grad():
            results[group_size] = (out, grads, net(batch))
    (train, grads, evaluated), (train_g, grads_g, evaluated_g) = results[40], results[7]
    for key in train:
        torch.testing.assert_close(train_g[key], train[key], rtol=1e-5, atol=1e-5, msg=key)
        torch.testing.assert_close(evaluated_g[key], evaluated[key], rtol=1e-5, atol=1e-5, msg=key)
    assert grads_g.keys() == grads.keys()
    for name in grads:
        torch.testing.assert_close(grads_g[name], grads[name], rtol=1e-4, atol=1e-5, msg=name)


def test_all_ones_adaptive_matrix_equals_minus_vm() -> None:
    ones = ["visual_matrix.central_weight=1", "visual_matrix.fringe_weight=1", "visual_matrix.peripheral_weight=1"]
    adaptive, uniform = build(ones).eval(), build(VARIANTS["-VM"]).eval()
    uniform.load_state_dict(adaptive.state_dict())
    batch = synthetic_batch(4)
    assert torch.allclose(adaptive(batch)["traj"], uniform(batch)["traj"], atol=1e-6)
    default = build().eval()
    default.load_state_dict(adaptive.state_dict())
    assert not torch.allclose(default(batch)["traj"], uniform(batch)["traj"])


def test_position_only_features_use_finite_differences() -> None:
    net = build(features=("x", "y"))
    assert net.interaction.speed_index is None and net.interaction.accel_index is None
    check_contract(net(synthetic_batch(3, n_features=2)), 3, 2)
    with pytest.raises(ValueError, match="features"):
        net(synthetic_batch(3, n_features=4))


def test_config_resolves_features_and_rejects_bad_parts() -> None:
    cfg = compose_net_config([], ("x", "y", "speed", "accel", "lane"))
    assert cfg.in_features == 5 and list(cfg.feature_names) == ["x", "y", "speed", "accel", "lane"]
    with pytest.raises(InstantiationException, match="d_model"):
        instantiate(compose_net_config(["+context.d_model=32"]))
    with pytest.raises(TypeError, match="context"):
        GAVA(context=None, interaction=cfg.interaction, visual_matrix=cfg.visual_matrix,
             node_features=cfg.node_features, vision=cfg.vision, priority=cfg.priority)


def test_overrides_from_an_app_root(tmp_path: Path) -> None:
    """The net group placed as conf/model/net under a model config, as the app composes it:
    the documented command-line overrides select each variant."""
    shutil.copytree(CONF_DIR / "model" / "net", tmp_path / "model" / "net")
    (tmp_path / "model" / "gava.yaml").write_text("defaults:\n  - net: gava\n  - _self_\n")
    (tmp_path / "app.yaml").write_text(
        "defaults:\n  - model: gava\n  - _self_\ndata:\n  features: [x, y, speed, accel]\n"
        "preprocessing:\n  detection_area: {lanes_each_side: 1, cells_behind: 6, cells_ahead: 6, cell_m: 4.572}\n"
    )
    register_resolvers()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(tmp_path), version_base="1.3"):
            cfg = compose(
                "app",
                overrides=[
                    "model/net/interaction=own_history",
                    "model/net/visual_matrix=uniform",
                    "model/net/node_features=filtered_plus_raw",
                    "model.net.d_model=16",
                    "model.net.n_heads=2",
                ],
            )
    finally:
        GlobalHydra.instance().clear()
    net = instantiate(cfg.model.net)
    assert isinstance(net.interaction, OwnHistoryNodeEncoder)
    assert isinstance(net.vision.visual_matrix, UniformVisualMatrix)
    assert isinstance(net.vision.node_features, FilteredPlusRawNodes)
    check_contract(net(synthetic_batch(2)), 2, 2)
