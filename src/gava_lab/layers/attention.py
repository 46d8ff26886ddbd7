"""Multi-head attention with a key mask that may hide every key of a query."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class MaskedMultiHeadAttention(nn.Module):
    """Scaled dot-product multi-head attention over arbitrary leading batch dimensions.

    ``query`` (..., L_q, d), ``key``/``value`` (..., L_k, d), ``key_mask`` (..., L_k) bool
    (True: the key takes part) -> (..., L_q, d). A query whose keys are all masked gets a zero
    output (no NaN), so "no neighbour" contributes nothing.
    """

    def __init__(self, d_model: int, n_heads: int, dropout: float = 0.0) -> None:
        super().__init__()
        if d_model % n_heads:
            raise ValueError(f"d_model={d_model} must be divisible by n_heads={n_heads}")
        self.n_heads = n_heads
        self.dropout = dropout
        self.q_proj = nn.Linear(d_model, d_model)
        self.k_proj = nn.Linear(d_model, d_model)
        self.v_proj = nn.Linear(d_model, d_model)
        self.out_proj = nn.Linear(d_model, d_model)

    def forward(
        self,
        query: torch.Tensor,
        key: torch.Tensor,
        value: torch.Tensor,
        key_mask: torch.Tensor | None = None,
    ) -> torch.Tensor:
        lead = query.shape[:-2]
        lq, d = query.shape[-2:]
        lk = key.shape[-2]
        if lk == 0:
            return query.new_zeros(query.shape)
        heads, dh = self.n_heads, d // self.n_heads
        q = self.q_proj(query.reshape(-1, lq, d)).view(-1, lq, heads, dh)
        k = self.k_proj(key.reshape(-1, lk, d)).view(-1, lk, heads, dh)
        v = self.v_proj(value.reshape(-1, lk, d)).view(-1, lk, heads, dh)
        safe = has_key = None
        if key_mask is not None:
            key_mask = key_mask.reshape(-1, lk)
            has_key = key_mask.any(-1)
            # Rows without any key attend to all (finite softmax); their output is zeroed below.
            safe = key_mask | ~has_key[:, None]
        dropout = self.dropout if self.training else 0.0
        if lq == 1:
            # One query per row: elementwise products beat thousands of tiny batched matmuls on CPU.
            scores = (k * q).sum(-1) / math.sqrt(dh)  # (n, L_k, heads)
            if safe is not None:
                scores = scores.masked_fill(~safe[..., None], float("-inf"))
            alpha = F.dropout(torch.softmax(scores, dim=1), dropout, self.training)
            out = (alpha[..., None] * v).sum(1, keepdim=True)  # (n, 1, heads, dh)
        else:
            out = F.scaled_dot_product_attention(
                q.transpose(1, 2),
                k.transpose(1, 2),
                v.transpose(1, 2),
                attn_mask=None if safe is None else safe[:, None, None, :],
                dropout_p=dropout,
            ).transpose(1, 2)
        out = self.out_proj(out.reshape(-1, lq, d))
        if has_key is not None:
            out = out * has_key[:, None, None]
        return out.reshape(*lead, lq, d)

    def forward_segments(
        self, query: torch.Tensor, key: torch.Tensor, owner: torch.Tensor, key_mask: torch.Tensor
    ) -> torch.Tensor:
        """One query per row and step over an unpadded set of keys: ``query`` (B, T, d); ``key``
        (n, T, d), also the values, key ``k`` belonging to row ``owner[k]`` (n,) long;
        ``key_mask`` (n, T) bool -> (B, T, d). The same as :meth:`forward` with each row's keys
        padded to the most of any row, without forming the padded (B, T, L_k, d) tensors."""
        b, t, d = query.shape
        heads, dh = self.n_heads, d // self.n_heads
        q = self.q_proj(query).view(b, t, heads, dh)
        k = self.k_proj(key).view(-1, t, heads, dh)
        v = self.v_proj(key).view(-1, t, heads, dh)
        scores = (k * q.index_select(0, owner)).sum(-1) / math.sqrt(dh)  # (n, T, heads)
        valid = key_mask[..., None].expand_as(scores)
        scores = scores.masked_fill(~valid, float("-inf"))
        with torch.no_grad():  # the softmax is unchanged by the shift; no gradient through it
            top = scores.new_full((b, t, heads), float("-inf")).scatter_reduce_(
                0, owner[:, None, None].expand_as(scores), scores, "amax")
            top = torch.where(torch.isfinite(top), top, torch.zeros_like(top))
        weights = torch.exp(scores - top.index_select(0, owner))  # 0 at masked keys
        total = weights.new_zeros(b, t, heads).index_add_(0, owner, weights)
        alpha = weights / total.clamp(min=torch.finfo(weights.dtype).tiny).index_select(0, owner)
        alpha = F.dropout(alpha, self.dropout if self.training else 0.0, self.training)
        out = v.new_zeros(b, t, heads, dh).index_add_(0, owner, alpha[..., None] * v)
        return self.out_proj(out.reshape(b, t, d)) * (total > 0).any(-1, keepdim=True)
