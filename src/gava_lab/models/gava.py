"""The GAVA network (Liao et al., ICRA 2024) assembled from config-chosen modules.

The parts are Hydra sub-configs (``_target_`` plus their own hyperparameters) that
:class:`GAVA` instantiates, adding the shared sizes itself; so every ablation is a config
override (see ``conf/model/net/`` and ``docs/model.md``), never a code edit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch import nn

from gava_lab.data.batch import DEFAULT_FEATURES
from gava_lab.data.grid import DetectionArea
from gava_lab.modules.nodes import SceneNodes, size_groups

NET_CONF_SUBDIR = ("model", "net")


def _build(part: Mapping[str, Any] | DictConfig, name: str, **shared: Any) -> nn.Module:
    if not isinstance(part, Mapping | DictConfig) or "_target_" not in part:
        raise TypeError(f"GAVA part {name!r} must be a config with a _target_, got {part!r}")
    clash = sorted(set(shared) & set(part))
    if clash:
        raise ValueError(f"GAVA sets {clash} of part {name!r} itself; set them on the network config instead")
    module = instantiate(part, **shared)
    if not isinstance(module, nn.Module):
        raise TypeError(f"GAVA part {name!r} built {type(module).__name__}, expected an nn.Module")
    return module


class GAVA(nn.Module):
    """Context-, Interaction-, Vision- and Priority-aware modules (GAVA Fig. 2).

    Parts (configs with a ``_target_``), each given the shared sizes below when built:

    - ``context``: ``(in_features, d_model, n_heads, dropout)`` -> H (B, T_h, d)
    - ``interaction``: ``(feature_names, detection_area, d_model, dropout)`` -> H_conv (B, N, d);
      has ``out_features``
    - ``visual_matrix``: ``()`` -> V (B, N); ``node_features``: ``()`` -> N from H_conv and V
    - ``vision``: ``(visual_matrix, node_features, in_features=interaction.out_features,
      d_model, n_heads, dropout)`` -> Z (B, N, d)
    - ``priority``: ``(d_model, n_heads, dropout, n_lon, n_nodes)`` -> the model output dict

    ``detection_area`` (:class:`~gava_lab.data.grid.DetectionArea` or its config) must be the
    store's. ``use_neighbours: false`` is GAVA (-IaM) as the paper defines it ("solely on each
    vehicle's independent historical data"): the scene is the target alone, no neighbour tensor
    is read, so no path leads from any neighbour to the prediction.

    ``forward(batch) -> {"traj": (B, M, 25, 5), "lat_prob": (B, 3), "lon_prob": (B, n_lon)}``
    reads only the history keys of the batch (never fut, fut_mask or the labels). In a batch
    larger than ``scene_group_size`` the vision and priority modules run on groups of scenes of
    similar size (the same outputs, less padding). Every module
    runs on the present vehicles only, packed (N = 1 + the most neighbours in the batch; node 0
    the target), each node carrying its grid slot (:class:`~gava_lab.modules.nodes.SceneNodes`).

    ``node_capacity`` (None: the training path) selects the static-shape inference path
    (:func:`gava_lab.models.static.use_static_shapes`): N = 1 + node_capacity, no scene groups,
    every module without a size or index read from the data, the same outputs.
    """

    def __init__(
        self,
        context: Mapping[str, Any],
        interaction: Mapping[str, Any],
        visual_matrix: Mapping[str, Any],
        node_features: Mapping[str, Any],
        vision: Mapping[str, Any],
        priority: Mapping[str, Any],
        detection_area: Mapping[str, Any] | DetectionArea | None = None,
        use_neighbours: bool = True,
        in_features: int = len(DEFAULT_FEATURES),
        feature_names: Sequence[str] = DEFAULT_FEATURES,
        d_model: int = 64,
        n_heads: int = 4,
        dropout: float = 0.1,
        n_lon: int = 2,
        scene_group_size: int = 32,
    ) -> None:
        super().__init__()
        if scene_group_size < 1:
            raise ValueError(f"scene_group_size must be >= 1, got {scene_group_size}")
        self.scene_group_size = int(scene_group_size)
        self.node_capacity: int | None = None
        feature_names = tuple(str(f) for f in feature_names)
        if len(feature_names) != in_features or feature_names[:2] != ("x", "y"):
            raise ValueError(
                f"feature_names must start with x, y and have in_features={in_features} entries, "
                f"got {feature_names}"
            )
        self.feature_names = feature_names
        self.n_lon = n_lon
        self.area = DetectionArea.from_config(detection_area)
        self.use_neighbours = use_neighbours
        self.context = _build(context, "context", in_features=in_features, d_model=d_model,
                              n_heads=n_heads, dropout=dropout)
        self.interaction = _build(interaction, "interaction", feature_names=list(feature_names),
                                  detection_area=self.area, d_model=d_model, dropout=dropout)
        self.vision = _build(
            vision,
            "vision",
            visual_matrix=_build(visual_matrix, "visual_matrix"),
            node_features=_build(node_features, "node_features"),
            in_features=self.interaction.out_features,
            d_model=d_model,
            n_heads=n_heads,
            dropout=dropout,
        )
        self.priority = _build(priority, "priority", d_model=d_model, n_heads=n_heads,
                               dropout=dropout, n_lon=n_lon, n_nodes=self.area.n_cells + 1)

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        if batch["hist"].shape[-1] != len(self.feature_names):
            raise ValueError(
                f"batch['hist'] has {batch['hist'].shape[-1]} features, the model expects "
                f"{len(self.feature_names)} ({', '.join(self.feature_names)})"
            )
        static = self.node_capacity is not None
        if static and self.training:
            raise ValueError("GAVA: the static-shape path (node_capacity) is for inference; call .eval() first")
        nodes = SceneNodes.from_batch(batch, self.area, neighbours=self.use_neighbours, capacity=self.node_capacity)
        context = self.context(nodes.states, nodes.step_mask, nodes.node_mask, nodes.automation, static=static)
        h_conv = self.interaction(nodes.states, nodes.step_mask, nodes.node_mask, nodes.slots, static=static)
        # padding nodes (slot -1) take the extra, last slot embedding; they are masked anyway
        slots = torch.where(nodes.node_mask, nodes.slots, self.area.n_cells)
        parts = (h_conv, nodes.positions, batch["speed"], nodes.node_mask, context, nodes.step_mask[:, 0], slots)
        b = h_conv.shape[0]
        if static or b <= self.scene_group_size:
            return self._vision_and_priority(*parts)
        # The vision and priority modules treat each scene on its own (no batch statistics):
        # scenes of similar size run together, each group padded only to its largest scene,
        # and the outputs are put back in batch order.
        sizes = nodes.node_mask.sum(1)
        chunks, inverse = size_groups(sizes, -(-b // self.scene_group_size))
        outputs = []
        for rows in chunks:
            width = int(sizes[rows[-1]])
            group = [x.index_select(0, rows) for x in parts]
            for i in (0, 1, 3, 6):  # the node axis of h_conv, positions, node_mask and slots
                group[i] = group[i][:, :width]
            outputs.append(self._vision_and_priority(*group))
        return {k: torch.cat([out[k] for out in outputs]).index_select(0, inverse) for k in outputs[0]}

    def _vision_and_priority(self, h_conv, positions, speed, node_mask, context, steps, slots) -> dict[str, torch.Tensor]:
        """Nodes (B, N, ...) to the model output: the vision-aware module, then the priority-aware one."""
        visual = self.vision(h_conv, positions, speed, node_mask)
        return self.priority(visual, node_mask, context, steps, slots)


def compose_net_config(
    overrides: Sequence[str] = (),
    features: Sequence[str] = DEFAULT_FEATURES,
    detection_area: str = "cslstm",
) -> DictConfig:
    """The network config ``conf/model/net/gava.yaml`` composed on its own, for tests,
    benchmarks and notebooks. Overrides are relative to the net group, e.g.
    ``["visual_matrix=uniform", "d_model=32"]``; ``data.features`` is set to ``features`` and
    ``preprocessing.detection_area`` to the preset ``detection_area``.
    Returns the resolved net config (instantiate it with ``hydra.utils.instantiate``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from gava_lab.config import CONF_DIR, register_resolvers
    from gava_lab.data.grid import DETECTION_AREAS

    register_resolvers()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR.joinpath(*NET_CONF_SUBDIR)), version_base="1.3"):
        net = compose(config_name="gava", overrides=list(overrides))
    GlobalHydra.instance().clear()
    area = DETECTION_AREAS[detection_area].to_dict()
    root = OmegaConf.create(
        {"data": {"features": list(features)}, "preprocessing": {"detection_area": area}, "net": net}
    )
    OmegaConf.resolve(root)
    return root.net
