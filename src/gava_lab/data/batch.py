"""The batch contract between the DataModule and every model, loss and metric.

A batch is a ``dict[str, torch.Tensor]``; with B samples, ``T_h = 16`` history steps (3 s at
5 Hz, the present included, oldest first), ``T_f = 25`` future steps (5 s at 5 Hz),
``G`` grid cells of the store's detection area (:mod:`gava_lab.data.grid`, the one home of its
geometry: lane-major from the leftmost lane, each lane from behind to ahead;
``DetectionArea.n_cells`` and ``ego_cell``) and ``F``
state features (``feature_names``; ``x`` and ``y`` always first):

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

from gava_lab.data.settings import PreprocessSettings

# the default preprocessing's (conf/preprocessing/default.yaml): 3 s and 5 s at 5 Hz
HIST_STEPS = PreprocessSettings.default().hist_steps
FUT_STEPS = PreprocessSettings.default().fut_steps
STATE_FEATURES = ("x", "y", "speed", "accel", "lane", "vehicle_class", "automation")
DEFAULT_FEATURES = ("x", "y", "speed", "accel")
LAT_CLASSES = 3
LON_CLASSES = 2
# label codes -> names (a third longitudinal class, accelerating, for the models that use it)
LAT_NAMES = ("keep", "left", "right")
LON_NAMES = ("normal", "braking", "accelerating")


def neighbours_present(batch: dict):
    """(B, G) bool: the cells whose neighbour is there at the present step (with its full
    history): the vehicles a model sees and the figures draw."""
    return batch["nbrs_cell_mask"] & batch["nbrs_mask"][:, :, -1]


def check_features(features) -> tuple[str, ...]:
    """``features`` as a tuple: x, y first, then each other state feature at most once."""
    features = tuple(features)
    unknown = [f for f in features if f not in STATE_FEATURES]
    repeated = sorted({f for f in features if features.count(f) > 1})
    if unknown or features[:2] != ("x", "y") or repeated:
        problem = f"{repeated} repeated" if repeated and not unknown else f"got {list(features)}"
        raise ValueError(f"data.features must start with x, y and name each of {STATE_FEATURES} at most once; "
                         f"{problem}")
    return features
