"""``evaluate(cfg)``: re-test a finished run from its directory (or a checkpoint) alone.

``cfg.run_dir`` (best checkpoint unless ``cfg.ckpt_path`` names one) or ``cfg.ckpt_path`` alone.
With ``use_run_data`` (default) the test split is the run's own (its ``dataset``,
``preprocessing`` and ``data`` configs, with this invocation's ``paths``); otherwise the
data configs of this invocation are used. The baselines of ``cfg.baselines`` are tested on the
same split. Writes ``metrics.json`` into this invocation's output directory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, open_dict

from gava_lab.runs import load_run, save_config, save_metrics
from gava_lab.train import build_datamodule, eval_trainer, report, route_lightning_logs_to_root, test_baselines

DATA_KEYS = ("dataset", "preprocessing", "data")


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    route_lightning_logs_to_root()
    run_dir, ckpt_path = cfg.get("run_dir"), cfg.get("ckpt_path")
    if run_dir is None and ckpt_path is None:
        raise ValueError("evaluate: set run_dir=<run directory> or ckpt_path=<checkpoint file>")
    model, run_cfg = load_run(run_dir, checkpoint=ckpt_path or "best")
    data_cfg = cfg
    if cfg.get("use_run_data", True):
        # replace, not merge: the run's dataset may have keys this invocation's default lacks
        data_cfg = cfg.copy()
        with open_dict(data_cfg):
            for key in DATA_KEYS:
                if key in run_cfg:
                    data_cfg[key] = run_cfg[key]
    datamodule = build_datamodule(data_cfg)

    trainer = eval_trainer(cfg)
    trainer.test(model, datamodule=datamodule, verbose=False)
    results = {model.name: model.test_results}
    test_baselines(cfg, datamodule, results)

    out_dir = Path(cfg.paths.output_dir)
    summary = {
        "task_name": cfg.get("task_name"),
        "run_dir": str(run_dir) if run_dir is not None else None,
        "checkpoint": str(ckpt_path or "best"),
        "model": model.name,
        "store_dir": str(datamodule.store_dir) if hasattr(datamodule, "store_dir") else None,
        "models": results,
    }
    if trainer.is_global_zero:
        out_dir.mkdir(parents=True, exist_ok=True)
        save_config(data_cfg, out_dir)
        save_metrics(summary, out_dir)
        report(results)
    return summary
