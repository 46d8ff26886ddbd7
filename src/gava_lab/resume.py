"""Resuming a run: the checkpoint ``ckpt_path`` names, and the check that this invocation's
settings are those the checkpoint was trained with, before anything of the run is touched.

``ckpt_path=last`` is ``<run_dir>/checkpoints/last.ckpt``; ``auto`` is that file when it exists
and a fresh start otherwise (what ``gava-lab campaign`` runs); any other value is a checkpoint
path. A resume may lengthen the fit (``trainer.max_epochs``, ``trainer.max_steps``: never
shorter than the checkpoint's) and change whether and on how many batches the test after it
runs (:data:`TEST_ONLY`); every other key that shapes the run
(:mod:`gava_lab.run_settings`: paths, logging and resume points aside) must equal the
checkpoint's ``run_config``, or the resume is refused in one line naming the keys.

``gava-lab train`` checks in a Hydra callback (:class:`gava_lab.cli.CheckResume`,
``conf/train.yaml``) before Hydra writes ``.hydra/`` or the log into the run directory, so a
refused resume leaves the run byte-identical; :func:`gava_lab.train.train` checks again for
callers without the command line (sweeps, tests), before the run's ``config.yaml`` or any data
is written.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from gava_lab.run_settings import NOT_COMPUTED, setting_differences
from gava_lab.runs import last_checkpoint, read_checkpoint

LONGER_ONLY = ("trainer.max_epochs", "trainer.max_steps")  # null or -1: no limit
TEST_ONLY = ("test", "trainer.limit_test_batches")  # read after the fit only
SHOWN = 5  # differences named with their values; the others by their keys


def resolve_ckpt_path(ckpt_path: str | None, run_dir: Path) -> str | None:
    """The checkpoint to resume from (None: a fresh start); a missing or unreadable one is an error."""
    if ckpt_path is None:
        return None
    if ckpt_path == "auto":
        ckpt_path = "last" if last_checkpoint(run_dir).is_file() else None
        if ckpt_path is None:
            return None
    path = last_checkpoint(run_dir) if ckpt_path == "last" else Path(ckpt_path)
    if path.is_dir():
        raise IsADirectoryError(f"ckpt_path={ckpt_path}: {path} is a directory; expected a checkpoint file (.ckpt)")
    if not path.is_file():
        hint = " (set hydra.run.dir to the run to resume)" if ckpt_path == "last" else ""
        raise FileNotFoundError(f"ckpt_path={ckpt_path}: checkpoint {path} does not exist{hint}")
    read_checkpoint(path)  # a truncated or foreign file: one line now, not a traceback from fit
    return str(path)


def _limit(value: Any) -> float | None:
    if value is None or value == -1:
        return math.inf
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def resume_differences(cfg: DictConfig, checkpoint: dict[str, Any]) -> list[tuple[str, str]]:
    """What keeps ``cfg`` from resuming ``checkpoint``: (key, phrase) per key (empty: it may)."""
    saved = checkpoint["run_config"]
    found = setting_differences(saved, cfg, ignore=(*NOT_COMPUTED, *LONGER_ONLY, *TEST_ONLY))
    out = [(d.key, d.describe("checkpoint")) for d in found]
    for d in setting_differences(saved, cfg):
        before, now = _limit(d.saved), _limit(d.now)
        if d.key in LONGER_ONLY and (before is None or now is None or now < before):
            out.append((d.key, f"{d.describe('checkpoint')} (a resume may lengthen the fit, never shorten it)"))
    return sorted(out, key=lambda problem: (problem[0].count("."), problem[0]))


def check_resume(cfg: DictConfig, ckpt_path: str) -> None:
    """Raise ``ValueError`` (one line naming the keys) unless ``cfg`` may resume ``ckpt_path``."""
    checkpoint = read_checkpoint(ckpt_path)
    where = f"ckpt_path={cfg.get('ckpt_path')}: {ckpt_path}"
    if not isinstance(checkpoint.get("run_config"), dict):
        raise ValueError(f"{where} holds no run_config, so its settings cannot be checked; expected a checkpoint "
                         f"written by gava-lab train")
    problems = resume_differences(cfg, checkpoint)
    if problems:
        shown = "; ".join(phrase for _, phrase in problems[:SHOWN])
        rest = [key for key, _ in problems[SHOWN:]]
        more = f"; and {len(rest)} more keys: {', '.join(rest)}" if rest else ""
        raise ValueError(f"{where} was trained with other settings: {shown}{more}; resume with the run's own "
                         f"overrides (its .hydra/overrides.yaml) or train a new run directory")


def check_run_resume(config: DictConfig) -> None:
    """:func:`check_resume` on a Hydra app's config before its run starts (its run directory is
    ``hydra.run.dir``; nothing to check without a checkpoint)."""
    run_dir = Path(str(OmegaConf.select(config, "hydra.run.dir"))).absolute()
    ckpt_path = resolve_ckpt_path(config.get("ckpt_path"), run_dir)
    if ckpt_path is not None:
        check_resume(config, ckpt_path)
