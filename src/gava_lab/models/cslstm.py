"""CS-LSTM (Deo & Trivedi, "Convolutional Social Pooling for Vehicle Trajectory Prediction",
CVPR Workshops 2018) and the social-pooling LSTM encoder-decoder it shares with S-LSTM.

Architecture (hyper-parameters of the public code, nachiket92/conv-social-pooling,
``train.py``/``model.py``, kept as defaults):

- input embedding Linear(2 -> 32) + LeakyReLU(0.1), one LSTM encoder (hidden 64) shared by the
  target and its neighbours, the target's final hidden state -> dynamics embedding
  Linear(64 -> 32) + LeakyReLU;
- the neighbours' final hidden states placed in the 13 x 3 grid (13 longitudinal rows x 3 lanes,
  empty cells and partial histories zero), convolutional social pooling Conv 3x3 (64 -> 64),
  Conv 3x1 (64 -> 16), each + LeakyReLU, MaxPool (2, 1) with padding (1, 0): 16 x 5 = 80 features;
- maneuver classifiers Linear(112 -> 3) and Linear(112 -> 2) with softmax on [social; dynamics];
- decoder LSTM (hidden 128) fed at each of the 25 future steps with [social; dynamics; one-hot
  lateral; one-hot longitudinal maneuver], Linear(128 -> 5), exp for the sigmas, tanh for rho.

Training in the public code: Adam, lr 1e-3, batch 128, gradient norm clipped at 10, 5 epochs of
MSE pre-training then 3 epochs of NLL + maneuver cross-entropy (see ``conf/model/cslstm.yaml``).
``use_maneuvers=False`` is the uni-modal variant (no maneuver heads, one decoded trajectory).
Differences from the public code are listed in ``docs/baselines.md``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from gava_lab.data.batch import FUT_STEPS, LAT_CLASSES
from gava_lab.data.grid import DetectionArea
from gava_lab.data.prediction import gaussian_head, maneuver_codes
from gava_lab.modules.nodes import gather_nodes, pack_cells


class ConvSocialPooling(nn.Module):
    """Convolutional social pooling: grid (B, lanes, rows, C) -> (B, out_features).

    On CS-LSTM's 13 x 3 grid the 3x3 and 3x1 convolutions and the (2, 1) max pool leave 16 x 5
    features, as in the public code; a wider area keeps the same layers (more features)."""

    def __init__(
        self,
        encoder_size: int = 64,
        conv_channels: int = 64,
        conv_3x1_channels: int = 16,
        leaky_slope: float = 0.1,
        area: DetectionArea | None = None,
    ) -> None:
        super().__init__()
        self.conv_3x3 = nn.Conv2d(encoder_size, conv_channels, kernel_size=3)
        self.conv_3x1 = nn.Conv2d(conv_channels, conv_3x1_channels, kernel_size=(3, 1))
        self.pool = nn.MaxPool2d((2, 1), padding=(1, 0))
        self.leaky_slope = leaky_slope
        area = DetectionArea.from_config(area)
        if area.n_rows < 5 or area.n_lanes < 3:
            raise ValueError(f"convolutional social pooling needs >= 5 rows and >= 3 lanes, got {area}")
        rows_after_convs = area.n_rows - 4
        self.out_features = conv_3x1_channels * (rows_after_convs // 2 + 1) * (area.n_lanes - 2)

    def forward(self, grid: torch.Tensor) -> torch.Tensor:
        x = grid.permute(0, 3, 2, 1)  # (B, C, rows, lanes): rows along the road, as in the public code
        x = F.leaky_relu(self.conv_3x3(x), self.leaky_slope)
        x = F.leaky_relu(self.conv_3x1(x), self.leaky_slope)
        return self.pool(x).flatten(1)


class SocialPoolingLSTM(nn.Module):
    """LSTM encoder-decoder with social pooling of the neighbours' encodings on the grid of the
    detection area (CS-LSTM's 13 x 3 by default).

    ``pooling`` maps the grid (B, lanes, rows, encoder_size) to (B, pooling.out_features); CS-LSTM pools
    with convolutions (:class:`ConvSocialPooling`), S-LSTM with a fully connected layer.

    ``forward(batch)`` reads hist, hist_mask, nbrs, nbrs_mask and nbrs_cell_mask only and returns
    ``traj`` (B, M, 25, 5), ``lat_prob`` (B, 3), ``lon_prob`` (B, n_lon) with M = 3 * n_lon; all
    modes are decoded in one LSTM pass over B * M sequences. With ``use_maneuvers=False`` every
    mode holds the same trajectory and the maneuver probabilities are uniform (no heads).
    ``node_capacity`` (None: the training path, the occupied cells picked out of the batch)
    selects the static-shape inference path: ``node_capacity`` neighbour slots per scene
    (:func:`~gava_lab.modules.nodes.pack_cells`), encoded whether they hold a neighbour or not.
    """

    def __init__(
        self,
        pooling: nn.Module,
        in_features: int,
        area: DetectionArea | None = None,
        n_lon: int = 2,
        use_maneuvers: bool = True,
        position_only: bool = True,
        input_embedding: int = 32,
        encoder_size: int = 64,
        dyn_embedding: int = 32,
        decoder_size: int = 128,
        leaky_slope: float = 0.1,
        n_lat: int = LAT_CLASSES,
        fut_steps: int = FUT_STEPS,
    ) -> None:
        super().__init__()
        if in_features < 2:
            raise ValueError(f"in_features must be >= 2 (x, y first), got {in_features}")
        self.in_features = in_features
        self.area = DetectionArea.from_config(area)
        self.node_capacity: int | None = None
        self.encoder_features = 2 if position_only else in_features
        self.n_lat, self.n_lon, self.fut_steps = n_lat, n_lon, fut_steps
        self.use_maneuvers = use_maneuvers
        self.encoder_size = encoder_size
        self.leaky_slope = leaky_slope

        self.input_embed = nn.Linear(self.encoder_features, input_embedding)
        self.encoder = nn.LSTM(input_embedding, encoder_size, batch_first=True)
        self.dyn_embed = nn.Linear(encoder_size, dyn_embedding)
        self.pooling = pooling
        context_size = pooling.out_features + dyn_embedding
        code_size = n_lat + n_lon if use_maneuvers else 0
        if use_maneuvers:
            self.lat_head = nn.Linear(context_size, n_lat)
            self.lon_head = nn.Linear(context_size, n_lon)
            self.register_buffer("maneuver_codes", maneuver_codes(n_lat, n_lon), persistent=False)
        self.decoder = nn.LSTM(context_size + code_size, decoder_size, batch_first=True)
        self.output = nn.Linear(decoder_size, 5)

    @property
    def n_modes(self) -> int:
        return self.n_lat * self.n_lon

    def _check(self, batch: dict[str, torch.Tensor]) -> None:
        if batch["hist"].shape[-1] != self.in_features:
            raise ValueError(
                f"batch['hist'] has {batch['hist'].shape[-1]} features, "
                f"the model expects in_features={self.in_features}"
            )
        if batch["nbrs"].shape[1] != self.area.n_cells:
            raise ValueError(
                f"batch['nbrs'] has {batch['nbrs'].shape[1]} grid cells; the model's detection area "
                f"{self.area.name!r} has {self.area.n_cells} (the store and the model must use the same area)"
            )

    def encode(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """-> context (B, pooling.out_features + dyn_embedding): [social; target dynamics]."""
        self._check(batch)
        f = self.encoder_features
        hist = batch["hist"][..., :f] * batch["hist_mask"][..., None]
        if self.node_capacity is not None:
            return self._encode_static(batch, hist)
        cells = batch["nbrs_cell_mask"]
        nbrs = batch["nbrs"][cells][..., :f] * batch["nbrs_mask"][cells][..., None]  # (n, T_h, f)
        b = hist.shape[0]
        # one encoder pass over the targets and the occupied cells only
        emb = F.leaky_relu(self.input_embed(torch.cat([hist, nbrs])), self.leaky_slope)
        _, (h_last, _) = self.encoder(emb)
        h_last = h_last[0]
        target, nbr_enc = h_last[:b], h_last[b:]
        grid = h_last.new_zeros(b, self.area.n_cells, self.encoder_size).index_put((cells,), nbr_enc)
        social = self.pooling(grid.view(b, self.area.n_lanes, self.area.n_rows, self.encoder_size))
        dynamics = F.leaky_relu(self.dyn_embed(target), self.leaky_slope)
        return torch.cat([social, dynamics], dim=-1)

    def _encode_static(self, batch: dict[str, torch.Tensor], hist: torch.Tensor) -> torch.Tensor:
        """:meth:`encode` with static shapes: the first ``node_capacity`` occupied cells in grid
        order (every occupied cell when the capacity is the area's), empty slots encoded too and
        left out of the grid; ``hist`` (B, T_h, f) masked."""
        b, t, f = hist.shape
        cells, valid, slot = pack_cells(batch["nbrs_cell_mask"], self.node_capacity)
        steps = gather_nodes(batch["nbrs_mask"], cells) & valid[..., None]
        nbrs = gather_nodes(batch["nbrs"][..., :f], cells) * steps[..., None]  # (B, K, T_h, f)
        emb = F.leaky_relu(self.input_embed(torch.cat([hist[:, None], nbrs], 1)), self.leaky_slope)
        _, (h_last, _) = self.encoder(emb.reshape(-1, t, emb.shape[-1]))
        h_last = h_last[0].reshape(b, -1, self.encoder_size)  # (B, 1 + K, E)
        target = h_last[:, 0]
        # cell g reads slot slot[g] of the encodings; slot K (no neighbour) is a zero row
        slots = torch.cat([h_last[:, 1:], h_last.new_zeros(b, 1, self.encoder_size)], 1)
        grid = gather_nodes(slots, slot)  # (B, G, E)
        social = self.pooling(grid.view(b, self.area.n_lanes, self.area.n_rows, self.encoder_size))
        dynamics = F.leaky_relu(self.dyn_embed(target), self.leaky_slope)
        return torch.cat([social, dynamics], dim=-1)

    def decode(self, context: torch.Tensor) -> dict[str, torch.Tensor]:
        b = context.shape[0]
        if self.use_maneuvers:
            lat_prob = torch.softmax(self.lat_head(context), dim=-1)
            lon_prob = torch.softmax(self.lon_head(context), dim=-1)
            codes = self.maneuver_codes.to(context.dtype)
            dec_in = torch.cat(
                [context[:, None].expand(-1, self.n_modes, -1), codes[None].expand(b, -1, -1)], dim=-1
            ).reshape(b * self.n_modes, -1)
        else:
            lat_prob = context.new_full((b, self.n_lat), 1.0 / self.n_lat)
            lon_prob = context.new_full((b, self.n_lon), 1.0 / self.n_lon)
            dec_in = context
        h_dec, _ = self.decoder(dec_in[:, None].expand(-1, self.fut_steps, -1))
        traj = gaussian_head(self.output(h_dec)).view(b, -1, self.fut_steps, 5)
        if not self.use_maneuvers:
            traj = traj.expand(-1, self.n_modes, -1, -1).contiguous()
        return {"traj": traj, "lat_prob": lat_prob, "lon_prob": lon_prob}

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return self.decode(self.encode(batch))


class CSLSTM(SocialPoolingLSTM):
    """CS-LSTM: :class:`SocialPoolingLSTM` with :class:`ConvSocialPooling` (see the module doc)."""

    def __init__(
        self,
        in_features: int,
        detection_area: DetectionArea | dict | None = None,
        n_lon: int = 2,
        use_maneuvers: bool = True,
        position_only: bool = True,
        input_embedding: int = 32,
        encoder_size: int = 64,
        dyn_embedding: int = 32,
        decoder_size: int = 128,
        conv_channels: int = 64,
        conv_3x1_channels: int = 16,
        leaky_slope: float = 0.1,
    ) -> None:
        area = DetectionArea.from_config(detection_area)
        super().__init__(
            ConvSocialPooling(encoder_size, conv_channels, conv_3x1_channels, leaky_slope, area),
            in_features=in_features,
            area=area,
            n_lon=n_lon,
            use_maneuvers=use_maneuvers,
            position_only=position_only,
            input_embedding=input_embedding,
            encoder_size=encoder_size,
            dyn_embedding=dyn_embedding,
            decoder_size=decoder_size,
            leaky_slope=leaky_slope,
        )
