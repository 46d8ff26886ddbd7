"""Run directories: what a training run leaves behind and how to rebuild its model from it.

A run directory (``cfg.paths.output_dir``, one per Hydra run) holds::

    config.yaml          resolved config of the run (the model is rebuilt from ``model``)
    metrics.json         test metrics of the model and the baselines (written atomically) and
                         the run's record: kind (train/eval), experiment, seed, git commit,
                         trainer budget, thread counts, the absolute sample store path, and
                         for a learned visual sector its geometry per speed bin (``learned_sector``)
    calibration.json     optional: the post-hoc calibration of the best checkpoint, fitted on
                         the validation split (``gava-lab calibrate``, docs/calibration.md)
    checkpoints/         best.ckpt (lowest val/rmse_5s, saved when validation scored it) and
                         last.ckpt (resume point: every epoch and every N training steps)
    csv/version_<n>/metrics.csv  per-epoch/step logs, one version per invocation (resumes add one)
    tensorboard/         the same for TensorBoard
    .hydra/              Hydra's own record of the composed config and overrides

Checkpoints also carry the resolved config (``run_config``), so a checkpoint file alone is
enough to rebuild its model. A calibration records the digest of the weights it was fitted for
(:func:`weights_digest`); :func:`load_run` attaches it to the model only when they match.

What a run records and the campaign budget are :mod:`gava_lab.record`. :class:`RunDir` is the
one reader of run directories: the registry (``gava_lab.results``), the
reporting helpers and the notebooks all go through it.
"""

from __future__ import annotations

import hashlib
import json
import os
from functools import cached_property
from pathlib import Path
from typing import Any

import torch
import yaml
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from gava_lab.config import conf_dir
from gava_lab.files import write_atomic
from gava_lab.record import trainer_budget

CONFIG_FILE = "config.yaml"
METRICS_FILE = "metrics.json"
CHECKPOINT_DIR = "checkpoints"
BEST_CHECKPOINT = "best.ckpt"
LAST_CHECKPOINT = "last.ckpt"
CALIBRATION_FILE = "calibration.json"
LEARNED_SECTOR = "learned_sector"  # metrics.json's key of the learned visual sector's geometry
# overrides that do not make a run's setting (gava_lab.reporting.runinfo.comparable_runs):
# multirun presets sweep experiment and seed, ckpt_path says where a run resumes from
NOT_A_SETTING = ("experiment", "seed", "multirun", "ckpt_path")
NOT_A_SETTING_PREFIXES = ("paths.", "hydra.", "callbacks.progress_bar.")
TRAIN, EVAL, TRIAL = "train", "eval", "trial"  # TRIAL: a training run of an Optuna sweep



def save_config(cfg: DictConfig, run_dir: Path) -> Path:
    return write_atomic(run_dir / CONFIG_FILE, OmegaConf.to_yaml(cfg, resolve=True))


def save_metrics(summary: dict[str, Any], run_dir: Path) -> Path:
    return write_atomic(run_dir / METRICS_FILE, json.dumps(summary, indent=2, allow_nan=False) + "\n")


def last_checkpoint(run_dir: str | os.PathLike) -> Path:
    return Path(run_dir) / CHECKPOINT_DIR / LAST_CHECKPOINT


def find_checkpoint(run_dir: Path, which: str = "best") -> Path | None:
    """``which``: ``best`` (metrics.json's record, else ``best.ckpt``; None when the run has
    neither), ``last``, or a path. ``best`` never falls back to ``last.ckpt``: those are other
    weights than the run's validation chose. A recorded best checkpoint that is gone is an error."""
    if which not in ("best", "last"):
        path = Path(which)
        if not path.is_file():
            raise FileNotFoundError(f"checkpoint {path} does not exist")
        return path
    if which == "last":
        path = last_checkpoint(run_dir)
        return path if path.is_file() else None
    recorded = None
    if (run_dir / METRICS_FILE).is_file():
        recorded = json.loads((run_dir / METRICS_FILE).read_text()).get("best_checkpoint")
    if recorded:
        path = run_dir / recorded
        if not path.is_file():
            raise FileNotFoundError(f"{path}: the best checkpoint that {run_dir / METRICS_FILE} records is missing; "
                                    f"expected it there (ckpt_path=last tests the last weights instead)")
        return path
    path = run_dir / CHECKPOINT_DIR / BEST_CHECKPOINT
    return path if path.is_file() else None


SLIM_KEYS = ("epoch", "global_step", "pytorch-lightning_version", "state_dict", "hyper_parameters", "hparams_name",
             "run_config")


def slim_checkpoint(path: str | os.PathLike) -> Path:
    """Rewrite a checkpoint in place (atomically) with the weights and the run's config only, no
    optimizer, loop or RNG state: small enough to commit (GAVA's: about 1 MB instead of 7), and
    enough for :func:`load_run`, ``gava-lab eval``, the figures and the scene explorer, never for
    resuming training."""
    from gava_lab.files import atomic_path

    path = Path(path)
    checkpoint = read_checkpoint(path)
    with atomic_path(path) as tmp:
        torch.save({k: checkpoint[k] for k in SLIM_KEYS if k in checkpoint}, tmp)
    return path


def make_portable(run_dir: str | os.PathLike, root: str | os.PathLike) -> list[Path]:
    """Rewrite a run directory's records so that they name no path of this machine: in every
    text file under ``run_dir`` (configs, ``metrics.json``, logs, learning curves) and in the
    config inside a slim checkpoint (:func:`slim_checkpoint`), a path inside ``root`` becomes
    relative to it (``root`` itself becomes ``.``). Full checkpoints (the resume point) and other
    binary files are left as they are. Each file is rewritten atomically; returns those changed.

    What reads the paths back (:meth:`RunDir.store_dir`, the campaign) resolves relative ones
    against the run directory and its parents, so a committed run works on any clone."""
    from gava_lab.files import atomic_path, write_atomic

    root = str(Path(root).resolve())
    changed = []
    for path in sorted(Path(run_dir).rglob("*")):
        if not path.is_file() or path.is_symlink():
            continue
        if path.suffix == ".ckpt":
            checkpoint = read_checkpoint(path)
            if set(checkpoint) <= set(SLIM_KEYS) and root in repr(checkpoint):
                with atomic_path(path) as tmp:
                    torch.save(_relative_strings(checkpoint, root), tmp)
                changed.append(path)
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        if "\0" in text or root not in text:
            continue
        write_atomic(path, _relative_paths(text, root))
        changed.append(path)
    return changed


def _relative_paths(text: str, root: str) -> str:
    return text.replace(root + "/", "").replace(root, ".")


def _relative_strings(value: Any, root: str) -> Any:
    """``value`` with :func:`_relative_paths` applied to every string inside (dicts, lists,
    tuples; tensors and numbers as they are)."""
    if isinstance(value, str):
        return _relative_paths(value, root)
    if isinstance(value, dict):
        return type(value)((k, _relative_strings(v, root)) for k, v in value.items())
    if isinstance(value, list | tuple):
        return type(value)(_relative_strings(v, root) for v in value)
    return value


def read_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """A checkpoint's contents (``torch.load`` with ``weights_only``); a file that is no
    readable checkpoint (text, truncated, another pickle) is a ``ValueError`` naming it."""
    path = Path(path)
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as err:  # torch raises UnpicklingError, RuntimeError, EOFError, ... by cause
        reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        if "weights_only" in reason or "Unpickl" in type(err).__name__:
            reason = "not a checkpoint file"
        raise ValueError(f"{path}: not a readable checkpoint ({reason[:120]}); expected a .ckpt written by "
                         f"gava-lab train (truncated or other files are refused)") from None
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise ValueError(f"{path}: not a Lightning checkpoint (no state_dict); expected a .ckpt written by "
                         f"gava-lab train")
    return checkpoint


def weights_digest(state_dict: dict[str, torch.Tensor]) -> str:
    """SHA-256 of a model's weights (names, dtypes, shapes and values, in name order): the same
    for a checkpoint before and after :func:`slim_checkpoint` or :func:`make_portable`."""
    digest = hashlib.sha256()
    for name in sorted(state_dict):
        tensor = state_dict[name].detach().cpu().contiguous()
        digest.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)};".encode())
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


def read_calibration(path: str | os.PathLike):
    """``(Calibration, record)`` of a ``calibration.json``; a file that is no calibration, or one
    fitted on another split than validation, is a ``ValueError`` naming it (and the key)."""
    from gava_lab.metrics.recalibration import CALIBRATION_FORMAT, VALIDATION_SPLIT, Calibration

    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not JSON ({err.msg} at line {err.lineno}); expected the file written by "
                         f"gava-lab calibrate") from None
    if not isinstance(data, dict) or data.get("format") != CALIBRATION_FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"{path}: format is {found!r}; expected {CALIBRATION_FORMAT} (the file written by "
                         f"gava-lab calibrate)")
    split = (data.get("fitted_on") or {}).get("split")
    if split != VALIDATION_SPLIT:
        raise ValueError(f"{path}: fitted_on.split is {split!r}; expected {VALIDATION_SPLIT!r} (a calibration is "
                         f"fitted on the validation split, never on test)")
    return Calibration.from_dict(data, str(path)), data


def run_calibration(run_dir: str | os.PathLike, model: torch.nn.Module, required: bool = False):
    """The run's calibration (``calibration.json``) when it was fitted for ``model``'s weights,
    else None, or with ``required`` an error saying why there is none."""
    path = Path(run_dir) / CALIBRATION_FILE
    if not path.is_file():
        if required:
            raise FileNotFoundError(f"{path}: no calibration; expected the file written by gava-lab calibrate "
                                    f"run_dir={run_dir} (fitted on the run's validation split)")
        return None
    calibration, data = read_calibration(path)
    if data.get("weights_sha256") != weights_digest(model.state_dict()):
        if required:
            raise ValueError(f"{path}: fitted for other weights ({data.get('checkpoint')}, step "
                             f"{data.get('global_step')}) than the checkpoint loaded; expected a calibration of "
                             f"these weights (gava-lab calibrate run_dir={run_dir} checkpoint=<the checkpoint>)")
        return None
    return calibration


def load_run(run_dir: str | os.PathLike | None = None, checkpoint: str | os.PathLike = "best"):
    """Rebuild ``(model, cfg)`` of a run: the LightningModule in eval mode with its weights.

    ``run_dir``: the run directory (``config.yaml`` + ``checkpoints/``); ``checkpoint``: ``best``,
    ``last`` or a checkpoint path (then ``run_dir`` may be None: the config comes from the
    checkpoint). Models without trainable parameters (constant velocity) need no checkpoint.
    The run's calibration (:func:`run_calibration`) is attached to the model when it was fitted
    for these weights (``model.calibration``; the model's outputs stay raw).
    """
    run_dir = Path(run_dir) if run_dir is not None else None
    ckpt_path = None
    if run_dir is None:
        if checkpoint in ("best", "last"):
            raise ValueError("load_run: give a run directory or a checkpoint path")
        ckpt_path = find_checkpoint(Path("."), str(checkpoint))
    elif not run_dir.is_dir():
        raise FileNotFoundError(f"run directory {run_dir} does not exist")
    else:
        ckpt_path = find_checkpoint(run_dir, str(checkpoint))
    ckpt = read_checkpoint(ckpt_path) if ckpt_path is not None else None

    if run_dir is not None and (run_dir / CONFIG_FILE).is_file():
        cfg = OmegaConf.load(run_dir / CONFIG_FILE)
    elif ckpt is not None and "run_config" in ckpt:
        cfg = OmegaConf.create(ckpt["run_config"])
    else:
        raise FileNotFoundError(f"no {CONFIG_FILE} in {run_dir} and no run_config in checkpoint {ckpt_path}")

    model = instantiate(cfg.model)
    if ckpt is not None:
        model.load_state_dict(ckpt["state_dict"])
    elif any(p.requires_grad for p in model.parameters()):
        hint = "; checkpoint='last' (eval: ckpt_path=last) tests the last weights" if checkpoint == "best" else ""
        raise FileNotFoundError(f"{run_dir}: no {checkpoint} checkpoint for a model with trainable parameters "
                                f"(expected checkpoints/{checkpoint}.ckpt{hint})")
    model.eval()
    if run_dir is not None and hasattr(model, "attach_calibration"):
        model.attach_calibration(run_calibration(run_dir, model))
    return model, cfg


def main_experiment() -> str | None:
    """The experiment ``gava-lab train`` / ``gava-lab demo`` run by default: the ``experiment``
    entry of ``conf/train.yaml``'s defaults list."""
    for entry in (yaml.safe_load((conf_dir() / "train.yaml").read_text()) or {}).get("defaults", []):
        if isinstance(entry, dict) and "experiment" in entry:
            return entry["experiment"]
    return None


class RunDir:
    """One run directory, read lazily: ``config`` and ``metrics`` (plain dicts), the facts the
    registry and the notebooks need, and the checkpoints.

    ``kind``: ``train`` (a training run), ``trial`` (a training run of an Optuna sweep, with
    the trial's hyperparameters) or ``eval`` (``gava-lab eval`` of another run; then
    ``evaluated`` is that run and ``seed`` / ``experiment`` are inherited from it).
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    @staticmethod
    def is_run_dir(path: str | os.PathLike) -> bool:
        path = Path(path)
        return (path / METRICS_FILE).is_file() and (path / CONFIG_FILE).is_file()

    @classmethod
    def find(cls, root: str | os.PathLike) -> list["RunDir"]:
        """Every run directory under ``root`` (``root`` itself included), in path order."""
        root = Path(root)
        if not root.exists():
            raise FileNotFoundError(f"{root}: no such directory")
        return [cls(p.parent) for p in sorted(root.rglob(METRICS_FILE)) if (p.parent / CONFIG_FILE).is_file()]

    @cached_property
    def config(self) -> dict:
        path = self.path / CONFIG_FILE
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file (a run directory holds config.yaml and metrics.json)")
        return yaml.safe_load(path.read_text()) or {}

    @cached_property
    def metrics(self) -> dict:
        path = self.path / METRICS_FILE
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file (a run directory holds config.yaml and metrics.json)")
        return json.loads(path.read_text())

    def value(self, dotted: str, default: Any = None) -> Any:
        """``config['a']['b']`` for ``'a.b'``; ``default`` where a key is absent."""
        node: Any = self.config
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node

    @property
    def kind(self) -> str:
        recorded = self.metrics.get("kind")
        if recorded:
            return recorded
        return EVAL if "run_dir" in self.metrics or "checkpoint" in self.metrics else TRAIN

    @cached_property
    def evaluated(self) -> "RunDir | None":
        """The run an eval tested (None for a training run, or when it is gone)."""
        if self.kind != EVAL:
            return None
        recorded = self.metrics.get("evaluated_run") or self.metrics.get("run_dir")
        if not recorded:
            return None
        candidate = self._resolve(recorded)
        return RunDir(candidate) if candidate is not None and RunDir.is_run_dir(candidate) else None

    @property
    def experiment(self) -> str | None:
        """The experiment (``task_name`` of the training run; an eval inherits it)."""
        if "experiment" in self.metrics:
            return self.metrics["experiment"]
        if self.kind == EVAL:
            return self.evaluated.experiment if self.evaluated is not None else None
        task = self.config.get("task_name") or self.metrics.get("task_name")
        if task == TRAIN:  # written before runs recorded their experiment
            return main_experiment() if self._was_the_main_job() else None
        return task

    def _was_the_main_job(self) -> bool:
        """An old ``gava-lab train`` / ``demo`` run of GAVA without an experiment or model
        override: the main job, which is experiment ``table1_gava``."""
        overrides = self.overrides or []
        chosen = {item.partition("=")[0].lstrip("+~") for item in overrides}
        return self.model == "GAVA" and not chosen & {"experiment", "model", "model/net/interaction",
                                                      "model/net/visual_matrix", "model/net/node_features"}

    @property
    def seed(self) -> int | None:
        """The training seed (an eval records the seed of the run it tested; older evals
        recorded their own config's seed, so theirs is read from the evaluated run)."""
        if self.kind != EVAL:
            return self.metrics.get("seed", self.config.get("seed"))
        if self.metrics.get("kind") == EVAL:
            return self.metrics.get("seed")
        return self.evaluated.seed if self.evaluated is not None else None

    @property
    def dataset(self) -> str | None:
        return self.value("dataset.name")

    @property
    def model(self) -> str | None:
        return self.metrics.get("model")

    @property
    def git(self) -> dict:
        return self.metrics.get("git") or {"commit": None, "dirty": None}

    @property
    def budget(self) -> dict:
        """The trainer limits (and what the run did); for an eval, those of the training run
        with the eval's own test samples."""
        recorded = dict(self.metrics.get("budget") or {})
        if not recorded:
            recorded = trainer_budget(self.config.get("trainer"), epochs=self.metrics.get("epochs"))
        if recorded.get("test_samples") is None and self.model in (self.metrics.get("models") or {}):
            recorded["test_samples"] = (self.metrics["models"][self.model] or {}).get("num_samples")
        return recorded

    def _resolve(self, recorded: str | os.PathLike) -> Path | None:
        """A recorded path as it exists now: absolute as is; relative against the run directory,
        the run's ``paths.root_dir`` and every folder above the run (the root the run was
        started from holds ``logs/``), never against the current directory."""
        path = Path(recorded)
        if path.is_absolute():
            return path if path.exists() else None
        bases = [self.path]
        root = self.value("paths.root_dir")
        if root and Path(root).is_absolute():
            bases.append(Path(root))
        bases += list(self.path.resolve().parents)
        return next((base / path for base in bases if (base / path).exists()), None)

    @property
    def store_dir(self) -> Path | None:
        """The sample store the run was tested on, or None when it no longer exists: the
        recorded absolute path, else its path from the run root (``store_from_root``; a tree
        of ``logs/`` and ``data/`` moved as a whole). Resolved (links followed), as
        ``record.store_record`` writes it: one store is one path however it is reached, e.g. a
        new run and a committed one on a ``data/`` that is a link to a shared folder."""
        for key in ("store_dir", "store_from_root"):
            recorded = self.metrics.get(key)
            found = self._resolve(recorded) if recorded else None
            if found is not None:
                return found.resolve()
        return None

    @property
    def overrides(self) -> list[str] | None:
        """The command-line overrides (``.hydra/overrides.yaml``); None without a record (runs
        composed in Python, e.g. sweep trials)."""
        path = self.path / ".hydra" / "overrides.yaml"
        if not path.is_file():
            return None
        return [str(item) for item in (yaml.safe_load(path.read_text()) or [])]

    def setting(self, ignore: tuple[str, ...] = NOT_A_SETTING,
                ignore_prefixes: tuple[str, ...] = NOT_A_SETTING_PREFIXES) -> str | None:
        """The overrides other than ``ignore`` keys and ``ignore_prefixes``, sorted and
        space-joined (``''`` when none, None without a record): two runs of one setting differ
        only in what is ignored, by default experiment, seed and where files go."""
        items = self.overrides
        if items is None:
            return None
        kept = [item for item in items
                if not ((key := item.partition("=")[0].lstrip("+~")) in ignore or key.startswith(ignore_prefixes))]
        return " ".join(sorted(kept))

    def checkpoint(self, which: str = "best") -> Path | None:
        return find_checkpoint(self.path, which)

    @property
    def learned_sector(self) -> list[dict[str, Any]] | None:
        """The learned visual sector of the best checkpoint per speed bin, as ``metrics.json``
        records it (rows of :func:`gava_lab.modules.vision.sector_geometry`); None for a run
        without a learned sector or recorded before runs wrote it."""
        return self.metrics.get(LEARNED_SECTOR)

    @property
    def has_checkpoint(self) -> bool:
        """Whether the run's best checkpoint exists (a recorded one that is gone: False)."""
        try:
            return self.checkpoint("best") is not None
        except FileNotFoundError:
            return False

    @property
    def trained_no_step(self) -> bool:
        """A training run (or trial) of a trainable model that trained no step (``max_epochs=0``,
        ``limit_train_batches=0``, written before such runs were refused): not a result."""
        if self.kind == EVAL or self.metrics.get("global_step", 1) != 0:
            return False
        budget = self.budget
        return (budget.get("max_epochs") == 0 or budget.get("limit_train_batches") == 0
                or budget.get("train_batches") is not None)

    @property
    def threads(self) -> int | None:
        """The torch thread count the run computed with (None where it did not record it)."""
        return (self.metrics.get("compute") or {}).get("threads")
