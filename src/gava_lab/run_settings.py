"""Which keys of a run's resolved config shape what the run computes, and where a config of now
differs from a run's own: the one comparison behind a campaign's ``changed`` runs
(:mod:`gava_lab.campaign`) and the resume check of ``gava-lab train`` (:mod:`gava_lab.resume`).

The config of now is resolved with the run's own ``paths`` (its run directory among them), as
Hydra resolved it for that run, so keys that interpolate them (``trainer.default_root_dir``,
``dataset.out_dir``, the checkpoint folders) compare equal wherever the run lives. Every key
counts unless :data:`NOT_COMPUTED` names it (or a section above it); of the callbacks only
:data:`COMPUTED_CALLBACKS` count.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

# where a run writes, how an invocation starts, what it logs, where reporting places the run:
# none of it changes a number the run computes
NOT_COMPUTED = ("paths", "hydra", "ckpt_path", "report", "logger", "trainer.default_root_dir")
# the callbacks that choose the tested weights or stop the fit; the others log, show progress or
# save resume points (a resume is exact wherever last.ckpt was saved)
COMPUTED_CALLBACKS = ("callbacks.model_checkpoint", "callbacks.early_stopping")
_NODE_INTERPOLATION = re.compile(r"^\$\{([A-Za-z_][\w.]*)\}$")  # a whole node: ${simulation}


@dataclass(frozen=True)
class Difference:
    key: str
    saved: Any
    now: Any

    def describe(self, saved_name: str) -> str:
        """``key: <saved_name> <value>, now <value>``."""
        return f"{self.key}: {saved_name} {_show(self.saved)}, now {_show(self.now)}"


def _show(value: Any, width: int = 60) -> str:
    text = value if isinstance(value, str) else json.dumps(value, default=str)
    return text if len(text) <= width else text[:width - 3] + "..."


def _is_under(key: str, prefixes: tuple[str, ...]) -> bool:
    return any(key == p or key.startswith(p + ".") for p in prefixes)


def _is_computed(key: str, ignore: tuple[str, ...] = NOT_COMPUTED) -> bool:
    """Whether ``key`` shapes what a run computes (keys under ``ignore`` do not)."""
    if _is_under(key, ("callbacks",)) and not _is_under(key, COMPUTED_CALLBACKS):
        return False
    return not _is_under(key, ignore)


def _resolved_for_run(cfg: DictConfig, paths: dict[str, Any]) -> dict[str, Any]:
    """``cfg`` without its ``hydra`` node, resolved with ``paths`` in place of its own ``paths``
    keys (the run's: ``output_dir`` at least, which only a running Hydra app knows)."""
    raw = OmegaConf.to_container(cfg, resolve=False)
    raw.pop("hydra", None)
    raw["paths"] = {**(raw.get("paths") or {}), **paths}
    return OmegaConf.to_container(OmegaConf.create(raw), resolve=True)


def setting_differences(saved: dict[str, Any], cfg: DictConfig, run_dir: str | Path | None = None,
                        ignore: tuple[str, ...] = NOT_COMPUTED) -> list[Difference]:
    """Where ``cfg`` (composed now) differs from ``saved`` (a run's resolved config), keys under
    ``ignore`` left out; ``cfg`` is resolved with the saved ``paths`` (``run_dir`` as the output
    directory where they have none). A key that only copies another one (``dataset.simulation:
    ${simulation}``, ``data.seed: ${seed}``) is left to that key when it differs too. Outer keys
    come first (``task_name`` before the model's leaves)."""
    paths = {**({"output_dir": str(run_dir)} if run_dir is not None else {}), **(saved.get("paths") or {})}
    now = _resolved_for_run(cfg, paths)
    found = [d for d in config_differences(saved, now) if _is_computed(d.key, ignore)]
    aliases = _node_aliases(OmegaConf.to_container(cfg, resolve=False))
    keys = {d.key for d in found}
    kept = [d for d in found if _aliased_key(d.key, aliases) not in keys]
    return sorted(kept, key=lambda d: (d.key.count("."), d.key))


def config_differences(saved: Any, now: Any, prefix: str = "") -> list[Difference]:
    """Every dotted key whose value differs between two nested configs (a key on one side only
    is null on the other), in sorted order."""
    if isinstance(saved, dict) and isinstance(now, dict):
        out = []
        for key in sorted(set(saved) | set(now), key=str):
            out += config_differences(saved.get(key), now.get(key), f"{prefix}{key}.")
        return out
    return [] if saved == now else [Difference(prefix.rstrip("."), saved, now)]


def _node_aliases(raw: Any, prefix: str = "") -> dict[str, str]:
    """``{key: target}`` for every node of an unresolved config that is ``${target}``."""
    if isinstance(raw, dict):
        return {k: v for key, item in raw.items() for k, v in _node_aliases(item, f"{prefix}{key}.").items()}
    match = _NODE_INTERPOLATION.match(raw) if isinstance(raw, str) else None
    return {prefix.rstrip("."): match.group(1)} if match else {}


def _aliased_key(key: str, aliases: dict[str, str]) -> str | None:
    """The key that ``key`` copies through an interpolated node above it (or itself), else None."""
    parts = key.split(".")
    for n in range(len(parts), 0, -1):
        head = ".".join(parts[:n])
        if head in aliases:
            return ".".join([aliases[head], *parts[n:]])
    return None
