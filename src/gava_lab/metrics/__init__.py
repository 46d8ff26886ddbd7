"""Evaluation metrics (torchmetrics ``Metric`` subclasses) on the model output contract."""

from gava_lab.metrics.calibration import EllipseCoverage, ManeuverCalibration, expected_coverage
from gava_lab.metrics.trajectory import (
    DisplacementErrors,
    GaussianNLL,
    HorizonRMSE,
    ManeuverHeads,
    ManeuverScores,
    ModeReadings,
    TrajectoryMetrics,
    horizon_values,
)

__all__ = [
    "DisplacementErrors",
    "EllipseCoverage",
    "GaussianNLL",
    "HorizonRMSE",
    "ManeuverHeads",
    "ManeuverScores",
    "ModeReadings",
    "ManeuverCalibration",
    "TrajectoryMetrics",
    "expected_coverage",
    "horizon_values",
]
