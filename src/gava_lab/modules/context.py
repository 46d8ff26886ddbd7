"""Context-aware module (GAVA Sec. III-A, after STDAN): temporal context feature H of the target."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from gava_lab.layers import GLU, MaskedMultiHeadAttention


class ContextAwareModule(nn.Module):
    """State embedding (linear + ELU), a GRU shared by all vehicles, per-step multi-head
    attention of the target over its neighbours, GLU, residual + layer norm, then temporal
    self-attention over the history steps (GLU, residual + layer norm).

    Input: node tensors (node 0 = target) ``states`` (B, N, T, F), ``step_mask`` (B, N, T),
    ``node_mask`` (B, N), optional ``automation`` (B, N) long (-1 = none).
    Output: context feature H (B, T, d_model).

    ``static=True`` (inference only) encodes every node, absent ones masked, instead of the
    present ones picked out by a data-dependent index: the same H, with static shapes.
    """

    def __init__(
        self,
        in_features: int,
        d_model: int = 64,
        n_heads: int = 4,
        dropout: float = 0.1,
        embed_features: int = 32,
        n_automation_types: int = 0,
    ) -> None:
        super().__init__()
        self.d_model = d_model
        self.embed = nn.Linear(in_features, embed_features)
        # Optional: a learned offset per automation type (human/ACC/CACC) for mixed traffic.
        self.automation_embed = (
            nn.Embedding(n_automation_types, embed_features) if n_automation_types > 0 else None
        )
        self.gru = nn.GRU(embed_features, d_model, batch_first=True)
        self.social_attention = MaskedMultiHeadAttention(d_model, n_heads, dropout)
        self.social_glu = GLU(d_model, d_model, dropout)
        self.social_norm = nn.LayerNorm(d_model)
        self.temporal_attention = MaskedMultiHeadAttention(d_model, n_heads, dropout)
        self.temporal_glu = GLU(d_model, d_model, dropout)
        self.temporal_norm = nn.LayerNorm(d_model)

    def forward(
        self,
        states: torch.Tensor,
        step_mask: torch.Tensor,
        node_mask: torch.Tensor,
        automation: torch.Tensor | None = None,
        static: bool = False,
    ) -> torch.Tensor:
        if static:
            social = self._social_static(states, step_mask & node_mask[..., None], automation)
            return self._temporal(social, step_mask[:, 0])
        # Only present vehicles are encoded, in (sample, node) order: node 0 of each sample is its
        # target, the others its present neighbours.
        sample, node = torch.nonzero(node_mask, as_tuple=True)
        present_steps = step_mask[node_mask]  # (n_present, T)
        emb = F.elu(self.embed(states[node_mask]))
        if self.automation_embed is not None and automation is not None:
            emb = emb + self.automation_embed(automation[node_mask].clamp(min=0))[:, None]
        encoded, _ = self.gru(emb * present_steps[..., None])  # (n_present, T, d)

        is_target = node == 0
        target = encoded[is_target]  # (B, T, d): every sample has its target
        neighbour = torch.nonzero(~is_target).flatten()
        social = self.social_attention.forward_segments(
            target, encoded.index_select(0, neighbour), sample.index_select(0, neighbour),
            present_steps.index_select(0, neighbour),
        )
        return self._temporal(self.social_norm(target + self.social_glu(social)), step_mask[:, 0])

    def _social_static(self, states: torch.Tensor, step_mask: torch.Tensor, automation: torch.Tensor | None) -> torch.Tensor:
        """The target's social feature (B, T, d) from every node; ``step_mask`` (B, N, T) false
        at every step of an absent node, so that it is no key of the attention."""
        b, n, t, _ = states.shape
        emb = F.elu(self.embed(states))  # (B, N, T, e)
        if self.automation_embed is not None and automation is not None:
            emb = emb + self.automation_embed(automation.clamp(min=0))[:, :, None]
        encoded, _ = self.gru((emb * step_mask[..., None]).reshape(b * n, t, -1))
        encoded = encoded.reshape(b, n, t, -1)
        target = encoded[:, 0]
        keys = encoded[:, 1:].transpose(1, 2)  # (B, T, N - 1, d): each step's query over the neighbours
        social = self.social_attention(target[:, :, None], keys, keys, step_mask[:, 1:].transpose(1, 2))[:, :, 0]
        return self.social_norm(target + self.social_glu(social))

    def _temporal(self, fused: torch.Tensor, steps: torch.Tensor) -> torch.Tensor:
        """Temporal self-attention over the valid steps (B, T) of the fused feature (B, T, d)."""
        temporal = self.temporal_attention(fused, fused, fused, steps)
        return self.temporal_norm(fused + self.temporal_glu(temporal))
