"""What a video-tracking data set does to true trajectories (``simulation.measurement``).

1. Gaussian position noise, independent per frame, longitudinal and lateral sigmas of their own,
   drawn from ``measurement.seed`` (not SUMO's seed) in the order of the sorted table.
2. The symmetric exponential moving average of Thiemann, Treiber & Kesting (2008, "Estimating
   acceleration and lane-changing dynamics from Next Generation Simulation trajectory data",
   TRR 2088) on the positions: weights ``exp(-|k| / D)`` for offsets ``|k| <= 3 D`` frames (D the
   width in frames). Near a track's ends, where the window is cut, a local linear fit with the
   same weights replaces the average (Thiemann et al. shrink the window symmetrically there,
   which leaves the first and last rows unsmoothed and their derived speeds as noisy as the raw
   positions; a plain average over the cut window would bias the ends of every moving track).
3. Speed and acceleration derived from the smoothed positions as such data sets derive them:
   speed = path length per frame (central differences), smoothed; acceleration = its central
   difference, smoothed.

The smoothing is two-sided, as the published data's is: a written position at frame t carries
information of up to 3 D frames later (1.5 s at D = 0.5 s), exactly as a real NGSIM row does, so a
model's history carries that much of the future it predicts. ``measurement.causal`` measures as an
online tracker in the vehicle would: the same weights on past frames only (a one-sided local
linear fit, unbiased for a straight line) and backward differences, so that a written row at frame
t depends on true positions up to t alone (a track's first row takes its second row's speed: no
sample's present is a track's first row).
"""

from __future__ import annotations

import numpy as np

from gava_lab.data.ngsim_format import FRAME_RATE_HZ
from gava_lab.data.sumo.scenario import Measurement


def track_bounds(vehicle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of a table sorted by vehicle: index of its track's first row and row count."""
    starts = np.flatnonzero(np.r_[True, vehicle[1:] != vehicle[:-1]])
    lengths = np.diff(np.r_[starts, len(vehicle)])
    return np.repeat(starts, lengths), np.repeat(lengths, lengths)


def exponential_smoothing(values: np.ndarray, vehicle: np.ndarray, width_s: float, causal: bool = False) -> np.ndarray:
    """The exponential moving average of ``values`` [N] within each vehicle's track (rows sorted
    by vehicle, then frame, one per frame), as a kernel-weighted local linear fit: symmetric
    (offsets -3 D..3 D; where the whole window fits in the track this is exactly the symmetric
    moving average, and near a track's ends it stays unbiased for a straight line) or ``causal``
    (offsets -3 D..0: the fit's value at the present from past frames alone). Width 0 = unchanged."""
    width = width_s * FRAME_RATE_HZ
    if width <= 0:
        return values.astype(np.float64, copy=True)
    first, length = track_bounds(vehicle)
    index = np.arange(len(values)) - first
    reach = int(np.ceil(3 * width))
    s0, s1, s2, t0, t1 = (np.zeros(len(values)) for _ in range(5))
    for k in range(-reach, (0 if causal else reach) + 1):
        inside = np.flatnonzero((index + k >= 0) & (index + k < length))
        w = np.exp(-abs(k) / width)
        s0[inside] += w
        s1[inside] += w * k
        s2[inside] += w * k * k
        t0[inside] += w * values[inside + k]
        t1[inside] += w * k * values[inside + k]
    det = s0 * s2 - s1 * s1
    flat = det <= 1e-12 * np.maximum(s0 * s2, 1e-300)  # a one-row track: the value itself
    with np.errstate(invalid="ignore", divide="ignore"):
        fitted = (s2 * t0 - s1 * t1) / np.where(flat, 1.0, det)
    return np.where(flat, t0 / s0, fitted)


def central_difference(values: np.ndarray, vehicle: np.ndarray) -> np.ndarray:
    """d values / dt per vehicle [N]: central differences inside a track, one-sided at its ends
    (0 for a one-row track)."""
    first, length = track_bounds(vehicle)
    index = np.arange(len(values)) - first
    ahead = np.where(index < length - 1, np.arange(len(values)) + 1, np.arange(len(values)))
    behind = np.where(index > 0, np.arange(len(values)) - 1, np.arange(len(values)))
    span = (ahead - behind) / FRAME_RATE_HZ
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(span > 0, (values[ahead] - values[behind]) / np.where(span > 0, span, 1.0), 0.0)


def backward_difference(values: np.ndarray, vehicle: np.ndarray) -> np.ndarray:
    """d values / dt per vehicle [N] from the previous row only; a track's first row takes its
    second row's value (0 for a one-row track)."""
    first, length = track_bounds(vehicle)
    index = np.arange(len(values)) - first
    rows = np.arange(len(values))
    opening = (index == 0) & (length > 1)
    later = np.where(opening, rows + 1, rows)
    earlier = np.where(index > 0, rows - 1, rows)
    return (values[later] - values[earlier]) * FRAME_RATE_HZ


def measure(
    vehicle: np.ndarray, longitudinal: np.ndarray, lateral: np.ndarray, m: Measurement
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Measured (longitudinal, lateral, speed, acceleration) [N] each, in metres and seconds, of
    true positions (rows sorted by vehicle, then frame, consecutive frames)."""
    rng = np.random.default_rng(m.seed)
    noisy_lon = longitudinal + rng.normal(0.0, 1.0, len(longitudinal)) * m.position_noise.longitudinal_m
    noisy_lat = lateral + rng.normal(0.0, 1.0, len(lateral)) * m.position_noise.lateral_m
    def smooth(values: np.ndarray, width_s: float) -> np.ndarray:
        return exponential_smoothing(values, vehicle, width_s, m.causal)

    derive = backward_difference if m.causal else central_difference
    lon = smooth(noisy_lon, m.smoothing.position_s)
    lat = smooth(noisy_lat, m.smoothing.position_s)
    speed = smooth(np.hypot(derive(lon, vehicle), derive(lat, vehicle)), m.smoothing.speed_s)
    accel = smooth(derive(speed, vehicle), m.smoothing.acceleration_s)
    return lon, lat, speed, accel
