"""STDAN (Chen et al., "Intention-aware vehicle trajectory prediction based on spatial-temporal
dynamic attention network for internet of vehicles", IEEE T-ITS 2022): a context-aware encoder
and a maneuver-based generator, i.e. GAVA without its interaction, vision and priority modules.

Both halves are GAVA's own building blocks, so the two models differ only in what GAVA adds:

- encoder: :class:`gava_lab.modules.context.ContextAwareModule` (state embedding Linear + ELU, a
  recurrent encoder shared by all vehicles, per-step multi-head attention of the target over its
  neighbours, GLU, residual + layer norm, temporal multi-head self-attention, GLU, residual +
  layer norm) -> H (B, T_h, d);
- generator: :class:`gava_lab.modules.priority.ManeuverGenerator` (lateral/longitudinal maneuver
  classifiers, an MLP mapping the 16 history steps to the 25 future steps, each mode's maneuver
  one-hot concatenated and all modes decoded by one LSTM pass).

Defaults are the public code's hyper-parameters (xbchen82/stdan, ``config.py``): hidden size 64,
4 heads, input embedding 32, ELU, dropout 0, decoder LSTM 64; training with Adam lr 5e-4, an
exponential learning-rate decay of 0.6 per epoch, batch 128, gradient norm clipped at 10, MSE
pre-training (6 of 20 epochs) then NLL + maneuver cross-entropy (see ``conf/model/stdan.yaml``).
The public code uses 3 longitudinal classes on NGSIM (``data.lon_classes=3``). Differences from
the public code are listed in ``docs/baselines.md``.
"""

from __future__ import annotations

import torch
from torch import nn

from gava_lab.data.batch import FUT_STEPS, HIST_STEPS, LAT_CLASSES
from gava_lab.data.grid import DetectionArea
from gava_lab.modules.context import ContextAwareModule
from gava_lab.modules.nodes import SceneNodes
from gava_lab.modules.priority import ManeuverGenerator


class STDAN(nn.Module):
    """``forward(batch)`` reads the history keys only (hist, hist_mask, nbrs, nbrs_mask,
    nbrs_cell_mask, automation, nbrs_automation) and returns ``traj`` (B, M, 25, 5),
    ``lat_prob`` (B, 3), ``lon_prob`` (B, n_lon) with M = 3 * n_lon. ``node_capacity`` (None:
    the training path) selects the static-shape inference path, as GAVA's."""

    def __init__(
        self,
        in_features: int,
        detection_area: DetectionArea | dict | None = None,
        n_lon: int = 2,
        d_model: int = 64,
        n_heads: int = 4,
        dropout: float = 0.0,
        embed_features: int = 32,
        decoder_size: int = 64,
        n_automation_types: int = 0,
    ) -> None:
        super().__init__()
        self.in_features = in_features
        self.n_lon = n_lon
        self.area = DetectionArea.from_config(detection_area)
        self.node_capacity: int | None = None
        self.context = ContextAwareModule(
            in_features, d_model, n_heads, dropout, embed_features=embed_features, n_automation_types=n_automation_types
        )
        self.generator = ManeuverGenerator(d_model, n_lon, LAT_CLASSES, HIST_STEPS, FUT_STEPS, decoder_size, dropout)

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        if batch["hist"].shape[-1] != self.in_features:
            raise ValueError(
                f"batch['hist'] has {batch['hist'].shape[-1]} features, "
                f"the model expects in_features={self.in_features}"
            )
        static = self.node_capacity is not None
        if static and self.training:
            raise ValueError("STDAN: the static-shape path (node_capacity) is for inference; call .eval() first")
        nodes = SceneNodes.from_batch(batch, self.area, capacity=self.node_capacity)
        context = self.context(nodes.states, nodes.step_mask, nodes.node_mask, nodes.automation, static=static)
        return self.generator(context, nodes.step_mask[:, 0])
