"""Checks of one scene before a model sees it: what :class:`gava_lab.predict.Predictor` (and any
builder or exported backend of scenes outside the DataModule) runs on its input.

A scene is one sample of the batch contract (:mod:`gava_lab.data.batch`: ``hist``, ``hist_mask``,
``nbrs``, ``nbrs_mask``, ``nbrs_cell_mask``, ``speed``; optionally ``automation`` and
``nbrs_automation``), without a batch axis or with a batch axis of 1, as torch tensors, numpy
arrays or nested lists. :func:`check_scene` returns it as a batch of one, or raises a one-line
:class:`SceneError` naming the key and what was expected:

- dtypes: floating-point states and speed become float32 (float64 is numpy's default); masks
  may be bool or integer/float arrays of 0 and 1; integer states are refused (whole metres
  are a truncated or wrongly scaled position, never converted silently); automation codes are
  integers;
- shapes: hist (T_h, F) with F >= 2 (x, y first), every other key's lengths matching it, and,
  with a :class:`SceneSpec`, T_h, F and G those of the run;
- values: every valid step of the target and of each neighbour finite and within
  :data:`MAX_STATE_MAGNITUDE`; the present (last) step of the target valid and at the origin
  (within :data:`PRESENT_TOLERANCE_M`: positions relative to the present); a cell of
  ``nbrs_cell_mask`` valid at every step; speed finite and in [0, :data:`MAX_SPEED_MS`] m/s;
  automation codes known.

Values at invalid steps are set to 0 (the contract's value there), so a NaN placeholder for a
missing step never reaches the model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch

from gava_lab.data.batch import check_features
from gava_lab.data.ngsim_format import AUTOMATION_NAMES
from gava_lab.data.pipeline import settings_from_config

SCENE_KEYS = ("hist", "hist_mask", "nbrs", "nbrs_mask", "nbrs_cell_mask", "speed")
OPTIONAL_KEYS = ("automation", "nbrs_automation")
# 324 km/h: beyond any road vehicle; a larger speed is a unit error (km/h given as m/s) or garbage
MAX_SPEED_MS = 90.0
# |value| bound of every state feature at a valid step (metres, m/s, m/s^2, codes): a history of
# 3 s at MAX_SPEED_MS plus the widest detection area stays far below it
MAX_STATE_MAGNITUDE = 1000.0
# how far the target's present position may be from the origin (float32 rounding of a
# subtraction done by the caller is ~1e-4 m at 1 km)
PRESENT_TOLERANCE_M = 0.05
# dimensions of each key without the batch axis
NDIM = {"hist": 2, "hist_mask": 1, "nbrs": 3, "nbrs_mask": 2, "nbrs_cell_mask": 1, "speed": 0, "automation": 0,
        "nbrs_automation": 1}


class SceneError(ValueError):
    """A scene the model must not see: ``key`` and what was expected, on one line."""

    def __init__(self, key: str, problem: str, expected: str) -> None:
        self.key = key
        super().__init__(f"scene: {key + ': ' if key else ''}{problem}; expected {expected}")


@dataclass(frozen=True)
class SceneSpec:
    """The scene a run's model takes: ``hist_steps`` T_h, ``features`` (F names, x and y first),
    ``grid_cells`` G of its detection area."""

    hist_steps: int
    features: tuple[str, ...]
    grid_cells: int

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> "SceneSpec":
        """The spec of a run's config (its ``preprocessing`` and ``data.features``)."""
        settings = settings_from_config(cfg.get("preprocessing"))
        return cls(settings.hist_steps, check_features(cfg["data"]["features"]), settings.detection_area.n_cells)


def _tensor(scene: Mapping, key: str) -> torch.Tensor:
    value = scene[key]
    if isinstance(value, torch.Tensor):
        return value.detach().cpu()
    try:
        return torch.as_tensor(value)
    except (TypeError, ValueError, RuntimeError) as err:
        raise SceneError(key, f"not a numeric array ({type(value).__name__}: {err})",
                         "a tensor or numpy array") from None


def _name(dtype: torch.dtype) -> str:
    return str(dtype).removeprefix("torch.")


def _states(key: str, value: torch.Tensor) -> torch.Tensor:
    """Floating-point states as float32; integer or bool states refused."""
    if not value.is_floating_point():
        raise SceneError(key, f"dtype {_name(value.dtype)} (integer or bool values are not converted: whole "
                         "metres would be truncated positions)", "floating-point values (float32 or float64)")
    return value.to(torch.float32)


def _mask(key: str, value: torch.Tensor) -> torch.Tensor:
    """A bool mask, from bool or from integer/float 0/1 values."""
    if value.dtype == torch.bool:
        return value
    if value.is_complex() or not ((value == 0) | (value == 1)).all():
        odd = value[(value != 0) & (value != 1)].flatten()[:1].tolist()
        example = odd[0] if odd else "?"
        raise SceneError(key, f"dtype {_name(value.dtype)} with values other than 0 and 1 (e.g. {example})",
                         "a bool mask (or 0/1 integers)")
    return value.to(torch.bool)


def _codes(key: str, value: torch.Tensor, low: int) -> torch.Tensor:
    """Automation codes as long, each in ``low .. len(AUTOMATION_NAMES) - 1``."""
    if value.is_floating_point() or value.is_complex() or value.dtype == torch.bool:
        raise SceneError(key, f"dtype {_name(value.dtype)}", "integer automation codes")
    value = value.to(torch.int64)
    high = len(AUTOMATION_NAMES) - 1
    outside = (value < low) | (value > high)
    if bool(outside.any()):
        bad = value[outside].flatten()[:1].tolist()
        raise SceneError(key, f"code {bad[0]}", f"codes {low} .. {high} ({', '.join(AUTOMATION_NAMES)}"
                         f"{', -1 for an empty cell' if low < 0 else ''})")
    return value


def _shape(key: str, value: torch.Tensor, expected: Sequence[int], names: str) -> None:
    if tuple(value.shape) != tuple(expected):
        raise SceneError(key, f"shape {tuple(value.shape)}", f"{tuple(expected)}: {names}")


def _check_steps(key: str, states: torch.Tensor, valid: torch.Tensor, features: Sequence[str]) -> None:
    """Every valid step of ``states`` (..., T_h, F) under ``valid`` (..., T_h) finite and within
    :data:`MAX_STATE_MAGNITUDE`."""
    if bool((states[valid].abs() <= MAX_STATE_MAGNITUDE).all()):  # NaN and inf compare False
        return
    bad = valid[..., None] & ~(states.abs() <= MAX_STATE_MAGNITUDE)
    where = [int(i) for i in torch.nonzero(bad)[0]]
    value = float(states[tuple(where)])
    *cell, step, feature = where
    place = f"{'neighbour cell ' + str(cell[0]) + ', ' if cell else ''}valid step {step} (feature {features[feature]})"
    expected = f"finite values within +-{MAX_STATE_MAGNITUDE:g} at every valid step"
    raise SceneError(key, f"{value:g} at {place}", expected)


def _unbatched(key: str, value: torch.Tensor, ndim: int, batched: bool) -> torch.Tensor:
    """``value`` without its batch axis of 1 (``batched``: the scene has one)."""
    if not batched:
        return value
    if value.ndim != ndim + 1 or value.shape[0] != 1:
        raise SceneError(key, f"shape {tuple(value.shape)}", "a batch axis of 1 like hist's, or none on every key")
    return value[0]


def _converted(scene: Mapping) -> dict[str, torch.Tensor]:
    """The scene's keys as tensors without a batch axis: states float32, masks bool, codes long."""
    if not isinstance(scene, Mapping):
        raise SceneError("", f"a {type(scene).__name__}", f"a dict with the keys {list(SCENE_KEYS)}")
    missing = [k for k in SCENE_KEYS if k not in scene]
    if missing:
        raise SceneError(", ".join(missing), "missing", f"a scene with the keys {list(SCENE_KEYS)} (gava_lab.predict)")
    hist = _tensor(scene, "hist")
    if hist.ndim not in (2, 3):
        raise SceneError("hist", f"shape {tuple(hist.shape)}", "(T_h, F) or (1, T_h, F)")
    out = {}
    for key in (*SCENE_KEYS, *OPTIONAL_KEYS):
        if key in scene:
            out[key] = _convert(key, _unbatched(key, _tensor(scene, key), NDIM[key], hist.ndim == 3))
    return out


def _convert(key: str, value: torch.Tensor) -> torch.Tensor:
    if key in ("hist", "nbrs", "speed"):
        return _states(key, value)
    if key.endswith("mask"):
        return _mask(key, value)
    return _codes(key, value, low=-1 if key == "nbrs_automation" else 0)


def _check_shapes(scene: dict[str, torch.Tensor], spec: SceneSpec | None) -> None:
    """Every key's shape against hist's (T_h, F) and nbrs' G, and against ``spec``."""
    hist, nbrs = scene["hist"], scene["nbrs"]
    t_h, n_features = hist.shape
    if spec is not None:
        _shape("hist", hist, (spec.hist_steps, len(spec.features)),
               f"(T_h, F), the run's {spec.hist_steps} steps of {list(spec.features)}")
    elif n_features < 2:
        raise SceneError("hist", f"shape {tuple(hist.shape)}", "(T_h, F) with F >= 2 (x, y first)")
    if nbrs.ndim != 3:
        raise SceneError("nbrs", f"shape {tuple(nbrs.shape)}", f"(G, {t_h}, {n_features}): (cells, T_h, F) like hist's")
    grid_cells = spec.grid_cells if spec is not None else nbrs.shape[0]
    expected = {"nbrs": (grid_cells, t_h, n_features), "hist_mask": (t_h,), "nbrs_mask": (grid_cells, t_h),
                "nbrs_cell_mask": (grid_cells,), "speed": (), "automation": (), "nbrs_automation": (grid_cells,)}
    names = {"nbrs": "(G, T_h, F), T_h and F as hist's" + (f", the run's {grid_cells} cells" if spec else ""),
             "hist_mask": "(T_h,) as hist's", "nbrs_mask": "(G, T_h) as nbrs'", "nbrs_cell_mask": "(G,) as nbrs'",
             "speed": "one speed in m/s", "automation": "one code", "nbrs_automation": "(G,) as nbrs'"}
    for key, shape in expected.items():
        if key in scene:
            _shape(key, scene[key], shape, names[key])


def _check_values(scene: dict[str, torch.Tensor], features: Sequence[str]) -> None:
    """A valid present at the origin, finite bounded valid steps, full cells, a possible speed."""
    hist, hist_mask, speed = scene["hist"], scene["hist_mask"], scene["speed"]
    if not hist_mask[-1]:
        raise SceneError("hist_mask", f"the present (last) step is invalid ({int(hist_mask.sum())} of "
                         f"{hist_mask.numel()} valid)", "the target observed at the present step")
    _check_steps("hist", hist, hist_mask, features)
    if float(hist[-1, :2].abs().max()) > PRESENT_TOLERANCE_M:
        raise SceneError("hist", f"the present position is ({float(hist[-1, 0]):g}, {float(hist[-1, 1]):g}) m",
                         f"positions relative to the target's present position (0, 0) within {PRESENT_TOLERANCE_M} m")
    partial = torch.nonzero(scene["nbrs_cell_mask"] & ~scene["nbrs_mask"].all(-1)).flatten()[:1].tolist()
    if partial:
        raise SceneError("nbrs_cell_mask", f"cell {partial[0]} is set but nbrs_mask has invalid steps there",
                         "a cell set only for a neighbour with the full history")
    _check_steps("nbrs", scene["nbrs"], scene["nbrs_mask"], features)
    if not (torch.isfinite(speed) and 0 <= float(speed) <= MAX_SPEED_MS):
        raise SceneError("speed", f"{float(speed):g}", f"a finite speed in [0, {MAX_SPEED_MS:g}] m/s")


def check_scene(scene: Mapping, spec: SceneSpec | None = None) -> dict[str, torch.Tensor]:
    """``scene`` checked and converted, as a batch of one: hist (1, T_h, F) f32, hist_mask
    (1, T_h) bool, nbrs (1, G, T_h, F) f32, nbrs_mask (1, G, T_h) bool, nbrs_cell_mask (1, G)
    bool, speed (1,) f32, and automation (1,) / nbrs_automation (1, G) long when given.
    ``spec``: the run's T_h, F and G (without it, the keys need only agree with each other)."""
    checked = _converted(scene)
    _check_shapes(checked, spec)
    n_features = checked["hist"].shape[1]
    _check_values(checked, spec.features if spec is not None else ("x", "y", *(f"#{j}" for j in range(2, n_features))))
    checked["hist"] = torch.where(checked["hist_mask"][:, None], checked["hist"], 0.0)
    checked["nbrs"] = torch.where(checked["nbrs_mask"][..., None], checked["nbrs"], 0.0)
    return {key: value[None] for key, value in checked.items()}
