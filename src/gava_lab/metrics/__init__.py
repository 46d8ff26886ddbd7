"""Evaluation metrics (torchmetrics ``Metric`` subclasses) on the model output contract."""

from gava_lab.metrics.calibration import EllipseCoverage, ManeuverCalibration, expected_coverage
from gava_lab.metrics.trajectory import (
    AUTOMATION_NAMES,
    DEFAULT_SPEED_THRESHOLDS_KMH,
    DisplacementErrors,
    GaussianNLL,
    HorizonRMSE,
    ManeuverHeads,
    ManeuverScores,
    ModeReadings,
    TrajectoryMetrics,
    horizon_values,
    speed_bin,
    speed_bin_labels,
)

__all__ = [
    "AUTOMATION_NAMES",
    "DEFAULT_SPEED_THRESHOLDS_KMH",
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
    "speed_bin",
    "speed_bin_labels",
]
