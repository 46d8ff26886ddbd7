"""What a run records beside its metrics, and the budget it is judged against: the code's git
state, the thread counts, the trainer's limits and what the run did with them, the sample store
it used, and the results campaign's per-run budget (``conf/budget/campaign.yaml``) with the
rules that flag runs below it in tables. :mod:`gava_lab.runs` reads run directories back."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from gava_lab.config import conf_dir


def run_record(kind: str, cfg, *, experiment: str | None, seed: int | None, git: dict[str, Any], budget: dict,
               model: str, datamodule, results: dict, **fields: Any) -> dict[str, Any]:
    """A run's ``metrics.json`` (training runs and evaluations alike): who it is (kind, task,
    experiment, seed), the code and compute it ran with, its budget and model, the ``fields`` of
    its kind, the sample store it used, then ``models``: the test metrics of each model."""
    return {"kind": kind, "task_name": cfg.get("task_name"), "experiment": experiment, "seed": seed, "git": git,
            "compute": compute_record(), "budget": budget, "model": model, **fields,
            **store_record(getattr(datamodule, "store_dir", None), cfg.paths.get("root_dir")), "models": results}


def compute_record() -> dict[str, Any]:
    """The thread counts and torch's deterministic setting a run computed with: results at other
    thread counts differ (float sums in another order), so runs record them."""
    return {
        "threads": torch.get_num_threads(),
        "interop_threads": torch.get_num_interop_threads(),
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "deterministic": torch.are_deterministic_algorithms_enabled(),
    }


def git_state(directory: str | os.PathLike | None = None) -> dict[str, Any]:
    """``{"commit": sha or None, "dirty": bool or None}`` of the checkout holding ``directory``
    (default: this package's sources); None where git or the checkout is absent. ``dirty`` is
    about the code: changes to tracked files outside ``results/`` (where campaign runs write)."""
    where = str(directory or Path(__file__).resolve().parent)
    try:
        commit = subprocess.run(["git", "-C", where, "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10)
        if commit.returncode != 0:
            return {"commit": None, "dirty": None}
        status = subprocess.run(["git", "-C", where, "status", "--porcelain", "--untracked-files=no", "--",
                                 ":/", ":(exclude,top)results"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": commit.stdout.strip(), "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}


def trainer_budget(trainer_cfg, epochs: int | None = None, train_batches: float | None = None,
                   test_samples: int | None = None) -> dict[str, Any]:
    """The limits a run ran under (``cfg.trainer``) and what it did with them: epochs
    completed, training batches per epoch, test samples."""
    def limit(key: str):
        value = trainer_cfg.get(key) if trainer_cfg is not None else None
        return None if value is None else (int(value) if isinstance(value, int) else float(value))

    return {
        "max_epochs": limit("max_epochs"),
        "limit_train_batches": limit("limit_train_batches"),
        "limit_val_batches": limit("limit_val_batches"),
        "limit_test_batches": limit("limit_test_batches"),
        "epochs": epochs,
        "train_batches": None if train_batches is None or not math.isfinite(train_batches) else int(train_batches),
        "test_samples": test_samples,
    }


def _full(limit) -> bool:
    return limit is None or (isinstance(limit, float) and limit >= 1.0)


def campaign_budget() -> dict:
    """The results campaign's per-run budget, ``conf/budget/campaign.yaml`` (its one home):
    ``{'train_steps': epochs x batches, 'limit_test_batches': ...}``. Runs below it are marked
    in tables and figures."""
    trainer = OmegaConf.load(conf_dir() / "budget" / "campaign.yaml").trainer
    return {"train_steps": int(trainer.max_epochs) * int(trainer.limit_train_batches),
            "limit_test_batches": trainer.get("limit_test_batches", 1.0)}


def trained_steps(budget: dict) -> int | None:
    """Epochs x training batches of a run's budget record (None when either is unknown)."""
    epochs = budget.get("epochs") if budget.get("epochs") is not None else budget.get("max_epochs")
    batches = budget.get("train_batches")
    if batches is None and isinstance(budget.get("limit_train_batches"), int):
        batches = budget["limit_train_batches"]
    return None if epochs is None or batches is None else int(epochs) * int(batches)


def below_campaign_budget(budget: dict | None, campaign: dict | None = None) -> bool | None:
    """True when a run trained fewer steps, or was tested on less of its test split, than the
    campaign budget; None without a record."""
    if not budget:
        return None
    campaign = campaign or campaign_budget()
    steps = trained_steps(budget)
    if steps is not None and steps < campaign["train_steps"]:
        return True
    return _full(campaign["limit_test_batches"]) and not _full(budget.get("limit_test_batches"))


def describe_budget(budget: dict) -> str:
    """``'1 epoch x 20 batches, 2560 test samples'``."""
    epochs = budget.get("epochs") if budget.get("epochs") is not None else budget.get("max_epochs")
    batches = budget.get("train_batches")
    if batches is None:
        limit = budget.get("limit_train_batches")
        batches = "all" if _full(limit) else limit
    samples = budget.get("test_samples")
    parts = [f"{epochs} epoch{'s' if epochs != 1 else ''} x {batches} batches" if epochs is not None else None,
             f"{samples} test samples" if samples is not None else None]
    return ", ".join(p for p in parts if p) or "unknown budget"


def store_record(store_dir: str | os.PathLike | None, root_dir: str | os.PathLike | None) -> dict[str, str | None]:
    """``store_dir`` (absolute) and ``store_from_root`` (relative to the run root, when inside)
    for a run's ``metrics.json``."""
    if store_dir is None:
        return {"store_dir": None, "store_from_root": None}
    store = Path(store_dir).resolve()
    root = Path(root_dir).resolve() if root_dir is not None else None
    relative = str(store.relative_to(root)) if root is not None and store.is_relative_to(root) else None
    return {"store_dir": str(store), "store_from_root": relative}


def describe_campaign(campaign: dict | None = None) -> str:
    """``'2000 training steps, the whole test split'``."""
    campaign = campaign or campaign_budget()
    test = "the whole test split" if _full(campaign["limit_test_batches"]) else f"{campaign['limit_test_batches']} test batches"
    return f"{campaign['train_steps']} training steps, {test}"
