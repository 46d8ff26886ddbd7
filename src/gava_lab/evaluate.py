"""``evaluate(cfg)``: re-test a finished run from its directory (or a checkpoint) alone.

``cfg.run_dir`` (best checkpoint unless ``cfg.ckpt_path`` names one) or ``cfg.ckpt_path`` alone.
With ``use_run_data`` (default) the test split is the run's own (its ``dataset``,
``preprocessing`` and ``data`` configs, with this invocation's ``paths``); otherwise the
data configs of this invocation are used, and files given at eval time are scored whole: the
eval config's ``preprocessing.split`` is ``test_only`` (every vehicle in test), refused for files
the evaluated run trained on (their training vehicles would be scored). The baselines of
``cfg.baselines`` are tested on the same split with the run's own ``metrics`` settings (speed
bins), so that every model of one ``metrics.json`` is cut the same way. Writes ``metrics.json``
into this invocation's output directory: ``kind: eval``, the evaluated run (absolute path), its
experiment and training seed, the dataset tested on and its split convention (``split``).

When the evaluated run holds a calibration of the weights tested (``calibration.json``, written
by ``gava-lab calibrate`` from its validation split), the model's entry also has the calibrated
scores (``calibrated``: :class:`gava_lab.metrics.recalibration.CalibratedScores`) beside the raw
ones, and a copy of the file goes into the output directory (``calibration`` records its name),
so the eval directory works alone like the run.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, open_dict

from gava_lab.data.store import META_FILE
from gava_lab.record import git_state, run_record, trainer_budget
from gava_lab.files import write_atomic
from gava_lab.runs import CALIBRATION_FILE, EVAL, RunDir, find_checkpoint, load_run, save_config, save_metrics
from gava_lab.tasks import build_datamodule, eval_trainer, report, route_lightning_logs_to_root, test_baselines

DATA_KEYS = ("dataset", "preprocessing", "data")
# taken from the evaluated run whatever the data: how its metrics are cut
RUN_KEYS = ("metrics",)


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    route_lightning_logs_to_root()
    run_dir, ckpt_path = cfg.get("run_dir"), cfg.get("ckpt_path")
    if run_dir is None and ckpt_path is None:
        raise ValueError("evaluate: set run_dir=<run directory> or ckpt_path=<checkpoint file>")
    which = str(ckpt_path or "best")
    used = find_checkpoint(Path(run_dir), which) if run_dir is not None else Path(which)
    model, run_cfg = load_run(run_dir, checkpoint=which)
    # replace, not merge: the run's dataset may have keys this invocation's default lacks
    keys = [*RUN_KEYS, *(DATA_KEYS if cfg.get("use_run_data", True) else ())]
    data_cfg = cfg.copy()
    with open_dict(data_cfg):
        for key in keys:
            if key in run_cfg:
                data_cfg[key] = run_cfg[key]
    datamodule = build_datamodule(data_cfg)
    datamodule.prepare_data()
    evaluated = RunDir(run_dir) if run_dir is not None and RunDir.is_run_dir(run_dir) else None
    split = refuse_seen_files(Path(datamodule.store_dir), evaluated)

    trainer = eval_trainer(data_cfg)
    trainer.test(model, datamodule=datamodule, verbose=False)
    results = {model.name: model.test_results}
    test_baselines(data_cfg, datamodule, results)

    out_dir = Path(cfg.paths.output_dir)
    budget = {**(evaluated.budget if evaluated is not None else trainer_budget(run_cfg.get("trainer"))),
              "limit_test_batches": data_cfg.trainer.get("limit_test_batches"),
              "test_samples": (model.test_results or {}).get("num_samples")}
    summary = run_record(
        EVAL, cfg, experiment=evaluated.experiment if evaluated is not None else run_cfg.get("task_name"),
        seed=evaluated.seed if evaluated is not None else run_cfg.get("seed"), git=git_state(), budget=budget,
        model=model.name, datamodule=datamodule, results=results,
        evaluated_run=str(Path(run_dir).resolve()) if run_dir is not None else None,
        dataset=data_cfg.dataset.get("name"), split=split,
        checkpoint=which,
        checkpoint_file=str(used.resolve()) if used is not None else None,
        calibration=CALIBRATION_FILE if model.calibration is not None else None,
    )
    if trainer.is_global_zero:
        out_dir.mkdir(parents=True, exist_ok=True)
        save_config(data_cfg, out_dir)
        if model.calibration is not None:
            write_atomic(out_dir / CALIBRATION_FILE, (Path(run_dir) / CALIBRATION_FILE).read_text())
        save_metrics(summary, out_dir)
        report(results)
    return summary


def refuse_seen_files(store_dir: Path, evaluated: RunDir | None) -> str | None:
    """The split convention of the store tested on; a ``test_only`` store (every vehicle scored)
    is refused when one of its input files is one the evaluated run's store was built from."""
    meta = json.loads((store_dir / META_FILE).read_text())
    split = meta.get("split", {}).get("convention")
    trained_store = evaluated.store_dir if evaluated is not None else None
    if split != "test_only" or trained_store is None or not (trained_store / META_FILE).is_file():
        return split
    trained = {entry["sha256"] for entry in json.loads((trained_store / META_FILE).read_text()).get("inputs", [])}
    seen = [entry["file"] for entry in meta.get("inputs", []) if entry["sha256"] in trained]
    if seen:
        raise ValueError(f"evaluate: preprocessing.split=test_only would score every vehicle of {seen}, which run "
                         f"{evaluated.path} trained on (store {trained_store}); expected files the run never saw, or "
                         "use_run_data=true for its own test split (or preprocessing.split=vehicle_id)")
    return split
