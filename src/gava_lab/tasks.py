"""What ``train``, ``eval`` and the sweeps share: logging set-up, building the DataModule and
the test-only trainer, testing the baselines, reporting the RMSE table."""

from __future__ import annotations

import logging
from typing import Any

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from gava_lab.models.lit import TrajectoryPredictor
from gava_lab.progress import progress_bar as progress
from gava_lab.progress import silence_lightning_tips
from gava_lab.reporting.tables import rmse_table

log = logging.getLogger(__name__)


def route_lightning_logs_to_root() -> None:
    """Lightning gives its loggers their own console handler when imported before logging is
    configured; under Hydra (root handlers: console + run log file) that prints every line
    twice and keeps it out of the log file. Hand its records to the root handlers instead.
    Its advertising tips are dropped."""
    silence_lightning_tips()
    if not logging.getLogger().hasHandlers():
        return
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        logger = logging.getLogger(name)
        for handler in [h for h in logger.handlers if type(h) is logging.StreamHandler]:
            logger.removeHandler(handler)
        logger.propagate = True


def instantiate_group(group: DictConfig | None) -> list[Any]:
    """Instantiate every entry of a callbacks/logger group that has a ``_target_``."""
    return [instantiate(node) for node in (group or {}).values() if isinstance(node, DictConfig) and "_target_" in node]


def build_datamodule(cfg: DictConfig) -> L.LightningDataModule:
    """``cfg.data`` given the dataset, preprocessing and cache folder: its ``prepare_data()``
    builds the sample store (in ``fit``/``test``, on the first process only)."""
    return instantiate(cfg.data, _recursive_=False, dataset=OmegaConf.to_container(cfg.dataset, resolve=True),
                       preprocessing=OmegaConf.to_container(cfg.preprocessing, resolve=True),
                       data_dir=str(cfg.paths.data_dir))


def eval_trainer(cfg: DictConfig, progress_bar: bool = True) -> L.Trainer:
    """A trainer from ``cfg.trainer`` for testing only: no loggers, checkpoints or callbacks
    other than the configured progress bar (plain log lines when not in a terminal; see
    :mod:`gava_lab.progress`), or none with ``progress_bar=False``."""
    node = (cfg.get("callbacks") or {}).get("progress_bar")
    bar = instantiate(node) if progress_bar and node is not None else (progress(25) if progress_bar else None)
    return instantiate(
        cfg.trainer, logger=False, callbacks=[bar] if bar is not None else [], enable_checkpointing=False,
        enable_progress_bar=bar is not None,
    )


def test_baselines(cfg: DictConfig, datamodule: L.LightningDataModule, results: dict[str, dict]) -> None:
    """Test every ``cfg.baselines`` model on the same test split with the same metric code."""
    for key, node in (cfg.get("baselines") or {}).items():
        baseline: TrajectoryPredictor = instantiate(node)
        name = baseline.name or key
        if name in results:
            log.info("baseline %s is the trained model itself; skipped", name)
            continue
        eval_trainer(cfg, progress_bar=False).test(baseline, datamodule=datamodule, verbose=False)
        results[name] = baseline.test_results


def report(results: dict[str, dict]) -> str:
    """The RMSE table, logged (into the run's log file and, under Hydra, the console) or
    printed when logging is not configured."""
    table = rmse_table(results)
    if logging.getLogger().hasHandlers():
        log.info("test RMSE:\n%s", table)
    else:
        print(table, flush=True)
    return table
