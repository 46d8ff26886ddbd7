"""Settings of a training run that Lightning or the modules would accept but that cannot give a
valid run: checked before any data is read or any step is trained, each refused with one line
naming the key and what was expected (``check_train_settings``, ``check_training_budget``)."""

from __future__ import annotations

import math
from typing import Any

from omegaconf import DictConfig

from gava_lab.data.batch import check_features
from gava_lab.data.pipeline import settings_from_config

STEP_KEYS = ("every_n_train_steps", "train_time_interval")  # saves between validations


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_train_settings(cfg: DictConfig) -> None:
    """Raise ``ValueError`` for the first setting of ``cfg`` that cannot give a valid run."""
    seed = cfg.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ValueError(f"seed: expected an integer, got {seed!r}")
    trainer = cfg.get("trainer") or {}
    clip = trainer.get("gradient_clip_val")
    if clip is not None and (not _number(clip) or not math.isfinite(clip) or clip < 0):
        raise ValueError(f"trainer.gradient_clip_val: expected a number >= 0 (0 or null: no clipping), got {clip!r}")
    optimizer = (cfg.get("model") or {}).get("optimizer") or {}
    lr = optimizer.get("lr")
    if lr is not None and (not _number(lr) or not math.isfinite(lr) or lr <= 0):
        raise ValueError(f"model.optimizer.lr: expected a number > 0, got {lr!r}")
    matrix = ((cfg.get("model") or {}).get("net") or {}).get("visual_matrix") or {}
    radii = matrix.get("central_radii_m") if hasattr(matrix, "get") else None
    if radii is not None:
        values = list(radii)
        if not all(_number(r) and math.isfinite(r) and r > 0 for r in values):
            raise ValueError(f"model.net.visual_matrix.central_radii_m: expected radii > 0 m, got {values}")
        if any(b <= a for a, b in zip(values, values[1:])):
            raise ValueError(f"model.net.visual_matrix.central_radii_m: expected radii ascending with the speed bins, "
                             f"got {values}")
    if cfg.get("preprocessing") is not None:
        settings_from_config(cfg.preprocessing)  # its own checks (split shares, frame counts, ...)
    features = (cfg.get("data") or {}).get("features")
    if features is not None:
        check_features(features)
    limit_val = trainer.get("limit_val_batches")
    if limit_val is not None and limit_val == 0:
        watching = [f"callbacks.{name}" for name, node in (cfg.get("callbacks") or {}).items()
                    if hasattr(node, "get") and str(node.get("monitor") or "").startswith("val/")]
        if watching:
            raise ValueError(f"trainer.limit_val_batches=0 runs no validation, but {', '.join(watching)} monitor "
                             f"val/*; drop them (~{' ~'.join(watching)}) to train without validation")
    best = (cfg.get("callbacks") or {}).get("model_checkpoint") or {}
    for key in STEP_KEYS:
        if best.get(key) is not None:
            raise ValueError(f"callbacks.model_checkpoint.{key}: best.ckpt is saved only when validation has scored "
                             f"its weights; set callbacks.last_checkpoint.every_n_train_steps for resume points")


def check_training_budget(cfg: DictConfig) -> None:
    """Refuse a trainer budget that trains no step (for a model with trainable parameters)."""
    trainer = cfg.get("trainer") or {}
    hint = "; a run must train at least one step (test a checkpoint with gava-lab eval)"
    max_epochs = trainer.get("max_epochs")
    if max_epochs is not None and max_epochs == 0:
        raise ValueError(f"trainer.max_epochs=0 trains nothing{hint}")
    max_steps = trainer.get("max_steps")
    if max_steps is not None and max_steps == 0:
        raise ValueError(f"trainer.max_steps=0 trains nothing{hint}")
    limit = trainer.get("limit_train_batches")
    if limit is not None and (not _number(limit) or limit <= 0):
        raise ValueError(f"trainer.limit_train_batches={limit!r} trains nothing; expected a number of batches >= 1 "
                         f"or a fraction in (0, 1]{hint}")
