"""Dense batched graph attention (GAT, Velickovic et al., 2018) in plain torch.

Graphs of a batch share one padded node axis; a boolean adjacency says which edges exist.
On 128 graphs of 40 nodes this is far faster on CPU than a sparse edge-list implementation.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class DenseGATLayer(nn.Module):
    """One GAT layer with ``n_heads`` concatenated heads.

    ``x`` (B, N, in_features), ``adjacency`` (B, N, N) bool (``[b, i, j]``: node i attends to
    node j; add self-loops yourself), optional ``edge_bias`` (B, N, N) added to the attention
    logits -> (B, N, out_features). A node with no edge gets a zero output. No activation.
    """

    def __init__(
        self,
        in_features: int,
        out_features: int,
        n_heads: int = 1,
        dropout: float = 0.0,
        negative_slope: float = 0.2,
    ) -> None:
        super().__init__()
        if out_features % n_heads:
            raise ValueError(f"out_features={out_features} must be divisible by n_heads={n_heads}")
        self.n_heads = n_heads
        self.head_features = out_features // n_heads
        self.negative_slope = negative_slope
        self.linear = nn.Linear(in_features, out_features, bias=False)
        self.att_src = nn.Parameter(torch.empty(n_heads, self.head_features))
        self.att_dst = nn.Parameter(torch.empty(n_heads, self.head_features))
        self.bias = nn.Parameter(torch.zeros(out_features))
        self.attn_dropout = nn.Dropout(dropout)
        nn.init.xavier_uniform_(self.linear.weight)
        nn.init.xavier_uniform_(self.att_src)
        nn.init.xavier_uniform_(self.att_dst)

    def forward(
        self,
        x: torch.Tensor,
        adjacency: torch.Tensor,
        edge_bias: torch.Tensor | None = None,
    ) -> torch.Tensor:
        b, n, _ = x.shape
        h = self.linear(x).view(b, n, self.n_heads, self.head_features)
        alpha = self.attn_dropout(self._attention(h, adjacency, edge_bias))
        out = alpha @ h.transpose(1, 2)  # (B, H, N, C)
        out = out.transpose(1, 2).reshape(b, n, -1) + self.bias
        return out * adjacency.any(-1)[..., None]

    def attention(
        self,
        x: torch.Tensor,
        adjacency: torch.Tensor,
        edge_bias: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The attention weights ``forward`` uses (before attention dropout) for the same
        inputs: (B, H, N, N), ``[b, h, i, j]`` node i's weight on node j (rows sum to 1)."""
        b, n, _ = x.shape
        return self._attention(self.linear(x).view(b, n, self.n_heads, self.head_features), adjacency, edge_bias)

    def _attention(self, h: torch.Tensor, adjacency: torch.Tensor, edge_bias: torch.Tensor | None) -> torch.Tensor:
        score_i = (h * self.att_src).sum(-1).transpose(1, 2)  # (B, H, N): the attending node i
        score_j = (h * self.att_dst).sum(-1).transpose(1, 2)  # (B, H, N): the attended node j
        logits = F.leaky_relu(score_i[..., :, None] + score_j[..., None, :], self.negative_slope)
        if edge_bias is not None:
            logits = logits + edge_bias[:, None]
        has_edge = adjacency.any(-1)  # (B, N)
        safe = adjacency | ~has_edge[..., None]
        logits = logits.masked_fill(~safe[:, None], float("-inf"))
        return torch.softmax(logits, dim=-1)
