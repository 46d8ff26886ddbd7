"""The batch contract between the DataModule and every model, loss and metric.

A batch is a ``dict[str, torch.Tensor]``; with B samples, ``T_h = 16`` history steps (3 s at
5 Hz, the present included, oldest first), ``T_f = 25`` future steps (5 s at 5 Hz),
``G = 39`` grid cells (13 longitudinal x 3 lanes, CS-LSTM order: left lane cells 0-12,
own lane 13-25, right lane 26-38, each lane from behind to ahead; cell 19 is the target's own)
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

The model output contract (maneuver modes, their order, names and selection) is
:mod:`gava_lab.data.prediction`.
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


def synthetic_batch(
    batch_size: int = 8,
    n_features: int = len(DEFAULT_FEATURES),
    n_lon: int = LON_CLASSES,
    seed: int = 0,
) -> dict[str, torch.Tensor]:
    """A random batch that satisfies the contract, for unit tests of models and losses."""
    g = torch.Generator().manual_seed(seed)
    b, th, tf, gc = batch_size, HIST_STEPS, FUT_STEPS, GRID_CELLS
    t = torch.arange(-th + 1, 1, dtype=torch.float32) * 0.2
    speed = 5 + 25 * torch.rand(b, generator=g)
    hist = torch.randn(b, th, n_features, generator=g) * 0.1
    hist[..., 1] += speed[:, None] * t  # moving ahead
    if n_features > 2:
        hist[..., 2] += speed[:, None]
    nbr_cell = torch.rand(b, gc, generator=g) < 0.3
    nbr_cell[:, EGO_CELL] = False
    nbrs = torch.randn(b, gc, th, n_features, generator=g)
    row = torch.arange(gc) % GRID_ROWS
    lane = torch.arange(gc) // GRID_ROWS
    nbrs[..., 0] += ((lane - 1) * 3.7)[None, :, None]
    nbrs[..., 1] += ((row - 6) * 4.572)[None, :, None]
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
