"""S-LSTM-style social pooling (Alahi et al., "Social LSTM: Human Trajectory Prediction in
Crowded Spaces", CVPR 2016) in the vehicle form Deo & Trivedi (CVPR-W 2018) compared against:
the neighbours' LSTM encodings on the detection area's grid pooled by one fully connected layer
instead of convolutions, with CS-LSTM's encoder and decoder (:class:`SocialPoolingLSTM`).

The fully connected pooling is Linear(G * 64 -> 80) + LeakyReLU(0.1) (39 cells on CS-LSTM's 13 x 3
grid), the layer left commented
out for comparison in the public conv-social-pooling ``model.py``; its 80 outputs match the size
of CS-LSTM's convolutional social embedding. All other hyper-parameters are CS-LSTM's.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from gava_lab.data.grid import DetectionArea
from gava_lab.models.cslstm import SocialPoolingLSTM


class FCSocialPooling(nn.Module):
    """Fully connected social pooling: grid (B, lanes, rows, C) -> (B, out_features)."""

    def __init__(
        self, n_cells: int, encoder_size: int = 64, out_features: int = 80, leaky_slope: float = 0.1
    ) -> None:
        super().__init__()
        self.linear = nn.Linear(n_cells * encoder_size, out_features)
        self.out_features = out_features
        self.leaky_slope = leaky_slope

    def forward(self, grid: torch.Tensor) -> torch.Tensor:
        return F.leaky_relu(self.linear(grid.flatten(1)), self.leaky_slope)


class SLSTM(SocialPoolingLSTM):
    """S-LSTM: :class:`SocialPoolingLSTM` with :class:`FCSocialPooling`."""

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
        social_embedding: int = 80,
        leaky_slope: float = 0.1,
    ) -> None:
        area = DetectionArea.from_config(detection_area)
        super().__init__(
            FCSocialPooling(area.n_cells, encoder_size, social_embedding, leaky_slope),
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
