"""Priority-aware module (GAVA Sec. III-D): Transformer encoder-decoder and the generator."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from gava_lab.data.batch import FUT_STEPS, HIST_STEPS, LAT_CLASSES
from gava_lab.data.prediction import gaussian_head, maneuver_codes
from gava_lab.layers import GLU


def _masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(B, T, d), (B, T) -> (B, d)."""
    weights = mask.to(x.dtype)[..., None]
    return (x * weights).sum(1) / weights.sum(1).clamp(min=1)


class ManeuverGenerator(nn.Module):
    """Maneuver classifiers and a multimodal bivariate-Gaussian trajectory decoder.

    ``forward(h_tilde (B, T_h, d), steps (B, T_h) bool)`` ->
    ``traj`` (B, M, T_f, 5) with M = n_lat * n_lon in the mode order of ``gava_lab.data.prediction``;
    ``lat_prob`` (B, n_lat); ``lon_prob`` (B, n_lon). Each mode's maneuver one-hot is
    concatenated with the mapped future feature (as CS-LSTM/STDAN do at inference) and all
    modes are decoded by one LSTM pass over B * M sequences.
    """

    def __init__(
        self,
        d_model: int = 64,
        n_lon: int = 2,
        n_lat: int = LAT_CLASSES,
        hist_steps: int = HIST_STEPS,
        fut_steps: int = FUT_STEPS,
        decoder_size: int = 64,
        dropout: float = 0.1,
    ) -> None:
        super().__init__()
        self.n_lat, self.n_lon, self.fut_steps = n_lat, n_lon, fut_steps
        self.lat_head = nn.Linear(2 * d_model, n_lat)
        self.lon_head = nn.Linear(2 * d_model, n_lon)
        self.time_map = nn.Sequential(
            nn.Linear(hist_steps, fut_steps), nn.ELU(), nn.Dropout(dropout), nn.Linear(fut_steps, fut_steps)
        )
        self.register_buffer("maneuver_codes", maneuver_codes(n_lat, n_lon), persistent=False)  # (M, n_lat + n_lon)
        # W_m over [Z~ ; one-hot], split into its two blocks so Z~ is projected once for all modes.
        self.feature_proj = nn.Linear(d_model, decoder_size)
        self.maneuver_proj = nn.Linear(n_lat + n_lon, decoder_size, bias=False)
        self.lstm = nn.LSTM(decoder_size, decoder_size, batch_first=True)
        self.output = nn.Linear(decoder_size, 5)

    @property
    def n_modes(self) -> int:
        return self.n_lat * self.n_lon

    def forward(self, h_tilde: torch.Tensor, steps: torch.Tensor) -> dict[str, torch.Tensor]:
        b = h_tilde.shape[0]
        h_tilde = h_tilde * steps[..., None]
        pooled = torch.cat([_masked_mean(h_tilde, steps), h_tilde[:, -1]], dim=-1)
        lat_prob = torch.softmax(self.lat_head(pooled), dim=-1)
        lon_prob = torch.softmax(self.lon_head(pooled), dim=-1)

        future = self.time_map(h_tilde.transpose(1, 2)).transpose(1, 2)  # Z~ (B, T_f, d)
        per_mode = self.feature_proj(future)[:, None] + self.maneuver_proj(self.maneuver_codes)[None, :, None]
        dec_in = F.elu(per_mode).reshape(b * self.n_modes, self.fut_steps, -1)
        dec_out, _ = self.lstm(dec_in)
        traj = gaussian_head(self.output(dec_out).reshape(b, self.n_modes, self.fut_steps, 5))
        return {"traj": traj, "lat_prob": lat_prob, "lon_prob": lon_prob}


class PriorityAwareModule(nn.Module):
    """Transformer encoder over the visual feature Z (node tokens plus a learned embedding of
    the node slot, absent nodes masked), decoder whose queries are the embedded context
    feature H, output Linear + dropout + GLU -> H~ (B, T_h, d), then :class:`ManeuverGenerator`.

    ``forward(visual (B, N, d), node_mask (B, N), context (B, T_h, d), steps (B, T_h),
    node_slots (B, N) long = slot of each node in 0..n_nodes-1 (its grid cell), default 0..N-1)``
    -> the model output dict of ``gava_lab.data.batch``.
    """

    def __init__(
        self,
        d_model: int = 64,
        n_heads: int = 4,
        dropout: float = 0.1,
        n_lon: int = 2,
        n_layers: int = 1,
        ff_factor: int = 2,
        n_nodes: int = 40,
        hist_steps: int = HIST_STEPS,
        fut_steps: int = FUT_STEPS,
        decoder_size: int = 64,
    ) -> None:
        super().__init__()
        self.node_embedding = nn.Parameter(torch.zeros(n_nodes, d_model))
        nn.init.normal_(self.node_embedding, std=0.02)
        ff = ff_factor * d_model
        self.encoder = nn.TransformerEncoder(
            nn.TransformerEncoderLayer(d_model, n_heads, ff, dropout, batch_first=True),
            n_layers,
            enable_nested_tensor=False,
        )
        self.query_embed = nn.Sequential(nn.Linear(d_model, d_model), nn.ELU())
        self.decoder = nn.TransformerDecoder(
            nn.TransformerDecoderLayer(d_model, n_heads, ff, dropout, batch_first=True), n_layers
        )
        self.out_linear = nn.Linear(d_model, d_model)
        self.out_glu = GLU(d_model, d_model, dropout)
        self.generator = ManeuverGenerator(d_model, n_lon, LAT_CLASSES, hist_steps, fut_steps, decoder_size, dropout)

    def forward(
        self,
        visual: torch.Tensor,
        node_mask: torch.Tensor,
        context: torch.Tensor,
        steps: torch.Tensor,
        node_slots: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        slots = self.node_embedding[: visual.shape[1]] if node_slots is None else self.node_embedding[node_slots]
        memory = self.encoder(visual + slots, src_key_padding_mask=~node_mask)
        decoded = self.decoder(
            self.query_embed(context),
            memory,
            tgt_key_padding_mask=~steps,
            memory_key_padding_mask=~node_mask,
        )
        h_tilde = self.out_glu(self.out_linear(decoded))
        return self.generator(h_tilde, steps)
