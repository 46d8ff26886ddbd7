"""The prediction contract: what every model returns and how its maneuver modes are ordered,
named, weighted and selected. The one home of these facts; models, losses, metrics and
reporting import them from here.

Model output (``forward(batch) -> dict``), with M = n_lat * n_lon maneuver modes:

- ``traj``: (B, M, T_f, 5) f32: mu_x, mu_y, sigma_x, sigma_y (> 0, metres), rho in (-1, 1)
- ``lat_prob``: (B, n_lat), ``lon_prob``: (B, n_lon): maneuver probabilities (rows sum to 1)

Mode ``m = lon * n_lat + lat`` (the CS-LSTM order): lateral 0 keep lane, 1 left, 2 right;
longitudinal 0 normal, 1 braking (, 2 accelerating with 3 classes). The probability of mode m
is ``P(lat) P(lon)``. Horizons 1..5 s are the 1-based future steps 5, 10, 15, 20, 25 at 5 Hz.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F

from gava_lab.data.batch import LAT_CLASSES, LAT_NAMES, LON_NAMES  # noqa: F401 (the names of the modes)

STEPS_PER_SECOND = 5
HORIZONS_S = (1, 2, 3, 4, 5)


def horizon_column(seconds: int, prefix: str = "rmse") -> str:
    """The metric name of a horizon: ``horizon_column(5) == 'rmse_5s'``,
    ``horizon_column(5, 'rmse_true') == 'rmse_true_5s'``."""
    if seconds not in HORIZONS_S:
        raise ValueError(f"horizon must be one of {HORIZONS_S} s, got {seconds}")
    return f"{prefix}_{seconds}s"


def column_horizon(column: str) -> int:
    """The horizon in seconds of a :func:`horizon_column` name (``'rmse_true_5s'`` -> 5)."""
    tail = column.rsplit("_", 1)[-1]
    if not (tail.endswith("s") and tail[:-1].isdigit()):
        raise ValueError(f"{column!r} is not a per-horizon metric name such as 'rmse_5s'")
    return int(tail[:-1])


def horizon_label(column: str) -> str:
    """``'rmse_5s'`` -> ``'5 s'``: the column header of tables and plots."""
    return f"{column_horizon(column)} s"


RMSE_COLUMNS = tuple(horizon_column(s) for s in HORIZONS_S)


def horizon_index(seconds: int) -> int:
    """0-based future step of a horizon in seconds (1 s -> 4, ..., 5 s -> 24)."""
    return seconds * STEPS_PER_SECOND - 1


def mode_index(lat: torch.Tensor, lon: torch.Tensor, n_lat: int = LAT_CLASSES) -> torch.Tensor:
    """Mode index of a (lateral, longitudinal) maneuver pair: ``lon * n_lat + lat``."""
    return lon * n_lat + lat


def mode_maneuvers(m: int, n_lat: int = LAT_CLASSES) -> tuple[int, int]:
    """(lat, lon) of mode ``m``: the inverse of :func:`mode_index`."""
    return m % n_lat, m // n_lat


def mode_name(m: int, n_modes: int, n_lat: int = LAT_CLASSES) -> str:
    """``'left/braking'`` for a mode; ``'single'`` for a one-mode model."""
    if n_modes == 1:
        return "single"
    lat, lon = mode_maneuvers(m, n_lat)
    return f"{LAT_NAMES[lat]}/{LON_NAMES[lon]}"


def per_mode(lat: torch.Tensor, lon: torch.Tensor,
             combine: Callable[[torch.Tensor, torch.Tensor], torch.Tensor] = torch.mul) -> torch.Tensor:
    """(B, n_lon * n_lat) ``combine(lon[:, j], lat[:, i])`` at mode ``j * n_lat + i``:
    probabilities with ``torch.mul``, log-weights with ``torch.add``."""
    return combine(lon[:, :, None], lat[:, None, :]).flatten(1)


def maneuver_codes(n_lat: int, n_lon: int) -> torch.Tensor:
    """(M, n_lat + n_lon) one-hot [lateral; longitudinal] code of every mode, in mode order."""
    modes = torch.arange(n_lat * n_lon)
    lat, lon = mode_maneuvers(modes, n_lat)
    return torch.cat([F.one_hot(lat, n_lat), F.one_hot(lon, n_lon)], dim=1).float()


def mode_probabilities(output: dict[str, torch.Tensor]) -> torch.Tensor:
    """(B, M) probability of each mode; uniform when the model's maneuver heads do not match
    its number of modes (e.g. one trajectory)."""
    traj = output["traj"]
    lat, lon = output.get("lat_prob"), output.get("lon_prob")
    if lat is not None and lon is not None and traj.shape[1] == lat.shape[1] * lon.shape[1]:
        return per_mode(lat, lon)
    return torch.full(traj.shape[:2], 1.0 / traj.shape[1], dtype=traj.dtype, device=traj.device)


def select_mode(traj: torch.Tensor, mode: torch.Tensor) -> torch.Tensor:
    """traj (B,M,T,C), mode (B,) long -> (B,T,C): the given mode of each sample."""
    index = mode.view(-1, 1, 1, 1).expand(-1, 1, traj.shape[2], traj.shape[3])
    return traj.gather(1, index).squeeze(1)


def most_probable_mode(lat_prob: torch.Tensor, lon_prob: torch.Tensor) -> torch.Tensor:
    """(B,) mode of argmax lateral x argmax longitudinal predicted probability (the evaluation
    protocol of CS-LSTM, STDAN and GAVA)."""
    return mode_index(lat_prob.argmax(-1), lon_prob.argmax(-1), n_lat=lat_prob.shape[-1])


def true_mode(batch: dict[str, torch.Tensor], n_lat: int) -> torch.Tensor:
    """(B,) mode of the ground-truth maneuver labels."""
    return mode_index(batch["lat_label"], batch["lon_label"], n_lat=n_lat)


def best_mode_xy(output: dict[str, torch.Tensor]) -> torch.Tensor:
    """(B,T,2) predicted means of the most probable mode."""
    return select_mode(output["traj"], most_probable_mode(output["lat_prob"], output["lon_prob"]))[..., :2]


def oracle_mode(traj: torch.Tensor, fut: torch.Tensor, fut_mask: torch.Tensor) -> torch.Tensor:
    """(B,) mode whose means are closest to the ground truth (summed squared error over the valid
    steps): the best of the modes, which needs the future and is a diagnostic only.
    traj (B,M,T,5), fut (B,T,2), fut_mask (B,T) bool."""
    err = ((traj[..., :2] - torch.where(fut_mask[..., None], fut, 0)[:, None]) ** 2).sum(-1)
    return torch.where(fut_mask[:, None], err, 0).sum(-1).argmin(1)


# the metric-name prefix of each reading of :func:`evaluated_modes` (``val/rmse_true_5s``)
READING_PREFIXES = {"predicted": "rmse", "true": "rmse_true", "oracle": "rmse_oracle"}


def evaluated_modes(output: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """(B,) mode of each reading of the mixture: ``predicted`` (the protocol's most probable
    maneuver), ``true`` (the ground-truth maneuver's mode, what a perfect maneuver head would
    pick) and ``oracle`` (:func:`oracle_mode`). A model with one mode gives mode 0 for all."""
    traj, lat_prob, lon_prob = output["traj"], output["lat_prob"], output["lon_prob"]
    if traj.shape[1] != lat_prob.shape[1] * lon_prob.shape[1]:
        zero = torch.zeros(traj.shape[0], dtype=torch.long, device=traj.device)
        return {"predicted": zero, "true": zero, "oracle": zero}
    return {"predicted": most_probable_mode(lat_prob, lon_prob),
            "true": true_mode(batch, lat_prob.shape[1]),
            "oracle": oracle_mode(traj, batch["fut"], batch["fut_mask"])}


def gaussian_head(raw: torch.Tensor) -> torch.Tensor:
    """(..., 5) raw decoder output -> mu_x, mu_y, sigma_x = exp, sigma_y = exp, rho = tanh."""
    return torch.cat([raw[..., :2], torch.exp(raw[..., 2:4]), torch.tanh(raw[..., 4:])], dim=-1)
