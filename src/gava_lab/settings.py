"""Settings that Lightning or the modules would accept but that cannot give a valid run, and
command-line overrides whose values do not fit their settings: checked before any data is read
or any step is trained, each refused with one line naming the key and what was expected
(``check_train_settings``, ``check_training_budget``, ``check_overrides``)."""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from omegaconf import DictConfig, OmegaConf

from gava_lab.config import conf_dir
from gava_lab.data.batch import check_features
from gava_lab.data.pipeline import settings_from_config

STEP_KEYS = ("every_n_train_steps", "train_time_interval")  # saves between validations
MAX_SEED = 2**32 - 1  # numpy's (Lightning's seed_everything)
MAX_LR = 1.0
LIMIT_KEYS = ("limit_train_batches", "limit_val_batches", "limit_test_batches")
# sizes of the models' layers (anywhere under model): integers >= 1
SIZE_KEYS = ("d_model", "n_heads", "hidden_size", "encoder_size", "decoder_size", "conv_channels", "embed_features",
             "n_layers", "ff_factor")
INSTANTIATE_KEYS = ("_target_", "_partial_", "_recursive_", "_convert_", "_args_")
INSTANTIATED_GROUPS = ("callbacks", "logger", "baselines")  # each entry with a _target_ is built


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _check_model_sizes(node: Any, prefix: str) -> None:
    """Layer sizes integers >= 1, ``d_model`` divisible by ``n_heads``, dropouts in [0, 1)."""
    if not isinstance(node, DictConfig):
        return
    for key in node:
        name = f"{prefix}.{key}"
        if key in SIZE_KEYS:
            value = node[key]
            if not _integer(value) or value < 1:
                raise ValueError(f"{name}: expected an integer >= 1, got {value!r}")
        elif key == "dropout":
            value = node[key]
            if not _number(value) or not 0 <= value < 1:
                raise ValueError(f"{name}: expected a probability in [0, 1), got {value!r}")
        elif isinstance(node[key], DictConfig):
            _check_model_sizes(node[key], name)
    if _integer(node.get("d_model")) and _integer(node.get("n_heads")) and node.d_model % node.n_heads:
        raise ValueError(f"{prefix}.d_model: expected a multiple of {prefix}.n_heads={node.n_heads}, "
                         f"got {node.d_model}")


def _check_trainer(trainer: Any) -> None:
    for key in ("max_epochs", "max_steps"):
        value = trainer.get(key)
        if value is not None and (not _integer(value) or value < -1):
            raise ValueError(f"trainer.{key}: expected an integer >= 1 (-1: no limit), got {value!r}")
    for key in LIMIT_KEYS:
        value = trainer.get(key)
        if value is not None and (not _number(value) or not math.isfinite(value) or value < 0
                                  or (isinstance(value, float) and value > 1)):
            raise ValueError(f"trainer.{key}: expected a number of batches >= 0 or a fraction in [0.0, 1.0], "
                             f"got {value!r}")


def check_train_settings(cfg: DictConfig) -> None:
    """Raise ``ValueError`` for the first setting of ``cfg`` that cannot give a valid run."""
    seed = cfg.get("seed")
    if not _integer(seed) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed: expected an integer 0..{MAX_SEED}, got {seed!r}")
    if not isinstance(cfg.get("test", True), bool):
        raise ValueError(f"test: expected true or false, got {cfg.test!r}")
    trainer = cfg.get("trainer") or {}
    _check_trainer(trainer)
    clip = trainer.get("gradient_clip_val")
    if clip is not None and (not _number(clip) or not math.isfinite(clip) or clip < 0):
        raise ValueError(f"trainer.gradient_clip_val: expected a number >= 0 (0 or null: no clipping), got {clip!r}")
    optimizer = (cfg.get("model") or {}).get("optimizer") or {}
    lr = optimizer.get("lr")
    if lr is not None and (not _number(lr) or not 0 < lr <= MAX_LR):
        raise ValueError(f"model.optimizer.lr: expected a number in (0, {MAX_LR:g}], got {lr!r}")
    _check_model_sizes(cfg.get("model"), "model")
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


def _parse(overrides: Sequence[str]):
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(list(overrides))


def _is_structural(override) -> bool:
    """A group choice (``model=gava``, ``+budget=campaign``), a deletion or a Hydra setting."""
    key = override.key_or_group
    return override.is_delete() or key.split(".")[0].split("/")[0] == "hydra" or (conf_dir() / key).is_dir()


def structural_overrides(overrides: Sequence[str]) -> list[str]:
    """The overrides of ``overrides`` that shape the config; composed alone they give the defaults
    that :func:`check_overrides` checks the value overrides against."""
    return [o.input_line for o in _parse(overrides) if _is_structural(o)]


def _parameters(target: str) -> set[str] | None:
    """The keyword arguments ``target`` takes; None when it takes any, or cannot be imported here
    (instantiating it then reports that)."""
    from hydra._internal.utils import _locate  # how instantiate finds a _target_ (get_object logs failures)

    try:
        parameters = inspect.signature(_locate(target)).parameters.values()
    except (ImportError, ValueError, TypeError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    return {p.name for p in parameters}


# nodes read by a validator of their own that names every unknown key in one line, and whose
# mappings take free names (SUMO vType attributes, driver state parameters): gava_lab.data.sumo.load_scenario
SELF_VALIDATED_PREFIXES = ("simulation.",)


def _check_added(cfg: DictConfig, key: str, line: str) -> None:
    """Refuse ``+key=value`` when nothing reads ``key``: neither the constructor of the node it
    joins nor a group whose entries are built (a ``_target_`` key adds its node)."""
    if key.startswith(SELF_VALIDATED_PREFIXES):
        return
    parts = key.split(".")
    if parts[-1] in INSTANTIATE_KEYS and len(parts) > 1:
        parts = parts[:-1]
    parent = ".".join(parts[:-1])
    node = OmegaConf.select(cfg, parent) if parent else cfg
    added = OmegaConf.select(cfg, ".".join(parts))
    if parent in INSTANTIATED_GROUPS and isinstance(added, DictConfig) and "_target_" in added:
        return
    target = node.get("_target_") if isinstance(node, DictConfig) else None
    if target is None:
        raise ValueError(f"{line}: no setting {key} exists and nothing reads it; check the spelling "
                         f"(an existing setting is set without '+')")
    parameters = _parameters(str(target))
    if parameters is not None and parts[-1] not in parameters:
        raise ValueError(f"{line}: {target} (at {parent}) takes no argument {parts[-1]!r}")


def _own_setting(cfg: DictConfig, key: str) -> bool:
    """Whether ``key`` is read by gava-lab (not passed to another library's constructor, which
    may take several types and checks its own arguments)."""
    parts = key.split(".")
    for end in range(len(parts) - 1, 0, -1):
        node = OmegaConf.select(cfg, ".".join(parts[:end]), throw_on_resolution_failure=False)
        if isinstance(node, DictConfig) and "_target_" in node:
            return str(node.get("_target_")).startswith("gava_lab.")
    return True


def _check_value(key: str, value: Any, default: Any) -> None:
    if isinstance(value, str) and "${" in value:  # an interpolation, resolved later
        return
    if isinstance(default, bool) and not isinstance(value, bool):
        raise ValueError(f"{key}: expected true or false, got {value!r}")
    if _number(default) and value is not None:
        if not _number(value):
            raise ValueError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{key}: expected a finite number, got {value!r}")


def check_overrides(cfg: DictConfig, overrides: Sequence[str], compose_defaults: Callable[[list[str]], DictConfig],
                    options: Mapping[str, Any] | None = None) -> None:
    """Refuse an override of ``overrides`` (composed into ``cfg``) that no run could use: a value
    of another type than the setting's default for a boolean or number that gava-lab reads, and a
    ``+key`` (or a new ``++key``) that nothing reads. ``compose_defaults(structural)`` composes
    the config from the :func:`structural_overrides` alone, whose values are the defaults;
    ``options``: the command's own ``+key`` settings and their defaults
    (``gava-lab sector-stats +samples=...``)."""
    options = options or {}
    parsed = [o for o in _parse(overrides) if not _is_structural(o)]
    if not parsed:
        return
    defaults = compose_defaults(structural_overrides(overrides))
    absent = object()
    for override in parsed:
        key = override.key_or_group
        default = OmegaConf.select(defaults, key, default=absent, throw_on_resolution_failure=False)
        adds = override.is_add() or (override.is_force_add() and default is absent)
        if adds and key not in options:
            _check_added(cfg, key, override.input_line)
        elif key in options:
            _check_value(key, override.value(), options[key])
        elif _own_setting(cfg, key):
            _check_value(key, override.value(), default)
