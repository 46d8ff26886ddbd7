"""The batch contract between the DataModule and every model, loss and metric.

A batch is a ``dict[str, torch.Tensor]``; with B samples, ``T_h = 16`` history steps (3 s at
5 Hz, the present included, oldest first), ``T_f = 25`` future steps (5 s at 5 Hz),
``G`` grid cells of the store's detection area (:mod:`gava_lab.data.grid`; lane-major from the
leftmost lane, each lane from behind to ahead; CS-LSTM's 13 x 3 grid: G = 39, left lane cells
0-12, own lane 13-25, right lane 26-38, cell 19 the target's own)
and ``F`` state features (``feature_names``; ``x`` and ``y`` always first):

==================  ================  =====================================================
key                 shape / dtype     meaning
==================  ================  =====================================================
hist                (B,T_h,F) f32     target history; x, y in metres relative to the target's
                                      present position (x lateral to the right, y ahead)
hist_mask           (B,T_h) bool      valid history steps
nbrs                (B,G,T_h,F) f32   neighbour histories, same frame of reference; 0 if invalid
nbrs_mask           (B,G,T_h) bool    valid neighbour steps
nbrs_cell_mask      (B,G) bool        cell holds a neighbour with the full history (the
                                      CS-LSTM convention: partial histories are dropped)
nbrs_automation     (B,G) long        neighbour automation type, -1 for an empty cell
fut                 (B,T_f,2) f32     target future x, y relative to its present position
fut_mask            (B,T_f) bool      future steps that exist in the data
lat_label           (B,) long         0 keep lane, 1 left, 2 right (training target only)
lon_label           (B,) long         0 normal, 1 braking (, 2 accelerating with 3 classes)
speed               (B,) f32          target speed at the present frame, m/s
automation          (B,) long         target automation type: 0 human, 1 ACC, 2 CACC
vehicle_class       (B,) long         1 motorcycle, 2 car, 3 truck
index               (B,) long         sample index in its split
==================  ================  =====================================================

Labels look 4-5 s ahead, so no model may read ``lat_label``/``lon_label``/``fut`` as inputs
(except teacher forcing of the decoder during training, as in CS-LSTM).

Model output contract (``forward(batch) -> dict``), with M = n_lat * n_lon maneuver modes,
mode ``m = lon * n_lat + lat`` (the CS-LSTM order):

- ``traj``: (B, M, T_f, 5) f32: mu_x, mu_y, sigma_x, sigma_y (> 0, metres), rho in (-1, 1)
- ``lat_prob``: (B, n_lat), ``lon_prob``: (B, n_lon): maneuver probabilities (rows sum to 1)
"""

from __future__ import annotations

import torch

HIST_STEPS = 16
FUT_STEPS = 25
GRID_CELLS = 39
GRID_LANES = 3
GRID_ROWS = 13
EGO_CELL = 19
STATE_FEATURES = ("x", "y", "speed", "accel", "lane", "vehicle_class", "automation")
DEFAULT_FEATURES = ("x", "y", "speed", "accel")
LAT_CLASSES = 3
LON_CLASSES = 2


def mode_index(lat: torch.Tensor, lon: torch.Tensor, n_lat: int = LAT_CLASSES) -> torch.Tensor:
    """Mode index of a (lateral, longitudinal) maneuver pair: ``lon * n_lat + lat``."""
    return lon * n_lat + lat


def synthetic_batch(
    batch_size: int = 8,
    n_features: int = len(DEFAULT_FEATURES),
    n_lon: int = LON_CLASSES,
    seed: int = 0,
    area: "DetectionArea | None" = None,
) -> dict[str, torch.Tensor]:
    """A random batch that satisfies the contract, for unit tests of models and losses
    (``area``: the detection area, CS-LSTM's 13 x 3 grid by default)."""
    from gava_lab.data.grid import DetectionArea

    area = area or DetectionArea()
    g = torch.Generator().manual_seed(seed)
    b, th, tf, gc = batch_size, HIST_STEPS, FUT_STEPS, area.n_cells
    t = torch.arange(-th + 1, 1, dtype=torch.float32) * 0.2
    speed = 5 + 25 * torch.rand(b, generator=g)
    hist = torch.randn(b, th, n_features, generator=g) * 0.1
    hist[..., 1] += speed[:, None] * t  # moving ahead
    if n_features > 2:
        hist[..., 2] += speed[:, None]
    nbr_cell = torch.rand(b, gc, generator=g) < 0.3
    nbr_cell[:, area.ego_cell] = False
    nbrs = torch.randn(b, gc, th, n_features, generator=g)
    centres = torch.as_tensor(area.cell_centres(), dtype=torch.float32)
    nbrs[..., 0] += centres[None, :, 0, None]
    nbrs[..., 1] += centres[None, :, 1, None]
    nbrs = nbrs * nbr_cell[..., None, None]
    fut_t = torch.arange(1, tf + 1, dtype=torch.float32) * 0.2
    fut = torch.stack([0.05 * torch.randn(b, tf, generator=g), speed[:, None] * fut_t], -1)
    return {
        "hist": hist,
        "hist_mask": torch.ones(b, th, dtype=torch.bool),
        "nbrs": nbrs,
        "nbrs_mask": nbr_cell[..., None].expand(b, gc, th).clone(),
        "nbrs_cell_mask": nbr_cell,
        "nbrs_automation": torch.where(nbr_cell, torch.randint(0, 3, (b, gc), generator=g), -1),
        "fut": fut,
        "fut_mask": torch.ones(b, tf, dtype=torch.bool),
        "lat_label": torch.randint(0, LAT_CLASSES, (b,), generator=g),
        "lon_label": torch.randint(0, n_lon, (b,), generator=g),
        "speed": speed,
        "automation": torch.randint(0, 3, (b,), generator=g),
        "vehicle_class": torch.full((b,), 2, dtype=torch.long),
        "index": torch.arange(b),
    }
