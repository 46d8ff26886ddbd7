"""Scoring whole files at eval time: the evaluation-only split (``preprocessing.split=test_only``,
gava-lab eval's default for files it is given), the explanation of the vehicle-id split's empty
bands on sparse ids, and the real NGSIM minute of ``../shared`` scored whole."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from gava_lab.config import compose
from gava_lab.data.datamodule import TrajectoryDataModule
from gava_lab.data.errors import DataFormatError
from gava_lab.data.pipeline import prepare_store
from gava_lab.data.store import META_FILE, SPLITS, SampleStore
from gava_lab.data.synthetic import write_ngsim_txt
from gava_lab.evaluate import evaluate, refuse_seen_files
from gava_lab.runs import RunDir

REPO = Path(__file__).resolve().parents[1]
REAL_MINUTE = REPO.parent / "shared" / "data" / "ngsim-i80-first-minute" / "i80-0400-first-minute-interp10hz.txt"
COMMITTED_RUN = REPO / "results" / "table1_core" / "gava" / "seed1"
needs_real_minute = pytest.mark.skipif(not REAL_MINUTE.is_file(),
                                       reason=f"the real NGSIM minute is absent ({REAL_MINUTE})")


def config(tmp_path, path, **preprocessing):
    return OmegaConf.create({"paths": {"data_dir": str(tmp_path / "data")}, "preprocessing": preprocessing,
                             "dataset": {"_target_": "gava_lab.data.readers.ngsim.NGSIMSource", "name": "ngsim",
                                         "paths": [str(path)], "max_lane": None}})


@pytest.fixture()
def sparse_ids_txt(tmp_path, ngsim_frame):
    """60 vehicles, ids 1-57 and 3058-3060: the vehicle-id bands of round(0.7 / 0.8 * 3060) hold
    57, 0 and 3 vehicles."""
    ids = ngsim_frame["Vehicle_ID"].to_numpy()
    assert ids.min() == 1 and ids.max() == 60
    frame = ngsim_frame.assign(Vehicle_ID=np.where(ids > 57, ids + 3000, ids))
    path = tmp_path / "sparse-ids.txt"
    write_ngsim_txt(frame, path)
    return path


def test_the_vehicle_id_split_explains_sparse_ids(tmp_path, sparse_ids_txt):
    with pytest.raises(DataFormatError, match=r"sparse-ids.txt: no val samples .*: the vehicle-id split \(CS-LSTM\) "
                       r"cuts recording 1's ids 1-3060 \(60 vehicles\) at round\(0.7 \* 3060\) = 2142 and "
                       r"round\(0.8 \* 3060\) = 2448 into 57 train, 0 val and 3 test vehicles: sparse ids leave a band "
                       r"empty; expected .*preprocessing.split=rows.*preprocessing.split=test_only") as refused:
        prepare_store(config(tmp_path, sparse_ids_txt), progress=False)
    assert "\n" not in str(refused.value)


def test_the_evaluation_only_split_puts_every_vehicle_in_test(tmp_path, sparse_ids_txt):
    store_dir = prepare_store(config(tmp_path, sparse_ids_txt, split="test_only"), progress=False)
    store = SampleStore.load(store_dir)
    assert (np.asarray(store.veh_split) == SPLITS.index("test")).all() and np.unique(store.veh_id).size == 60
    assert np.bincount(store.sample_split(), minlength=3)[:2].tolist() == [0, 0] and store.num_samples > 0
    assert store.meta["split"]["convention"] == "test_only"
    with pytest.raises(ValueError, match="the train split has no samples; preprocessing.split=test_only puts every "
                       "vehicle in test, for gava-lab eval only"):
        TrajectoryDataModule(store_dir=store_dir).train_dataloader()


def test_eval_defaults_to_the_evaluation_only_split_and_training_to_the_published_one():
    assert compose("eval", ["use_run_data=false"]).preprocessing.split == "test_only"
    assert compose("train").preprocessing.split == "vehicle_id"  # training keeps the published split


def write_store_meta(directory: Path, split: str, digests: list[str]) -> Path:
    directory.mkdir(parents=True)
    meta = {"split": {"convention": split}, "inputs": [{"file": f"f{d}.txt", "sha256": d} for d in digests]}
    (directory / META_FILE).write_text(json.dumps(meta))
    return directory


def test_the_evaluation_only_split_refuses_the_runs_own_training_files(tmp_path):
    trained = write_store_meta(tmp_path / "trained", "vehicle_id", ["aa", "bb"])
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text("seed: 1\n")
    (run / "metrics.json").write_text(json.dumps({"kind": "train", "store_dir": str(trained)}))
    evaluated = RunDir(run)
    assert refuse_seen_files(write_store_meta(tmp_path / "other", "test_only", ["cc"]), evaluated) == "test_only"
    assert refuse_seen_files(write_store_meta(tmp_path / "cut", "vehicle_id", ["bb"]), evaluated) == "vehicle_id"
    with pytest.raises(ValueError, match=r"evaluate: preprocessing.split=test_only would score every vehicle of "
                       r"\['fbb.txt'\], which run .* trained on .*; expected files the run never saw"):
        refuse_seen_files(write_store_meta(tmp_path / "seen", "test_only", ["bb", "cc"]), evaluated)


@needs_real_minute
def test_the_default_split_explains_the_real_minutes_sparse_ids(tmp_path):
    with pytest.raises(DataFormatError, match=r"no val samples .*recording 1's ids 1-3355 \(77 vehicles\) .* into 74 "
                       r"train, 0 val and 3 test vehicles: sparse ids leave a band empty"):
        prepare_store(config(tmp_path, REAL_MINUTE), progress=False)


@needs_real_minute
@pytest.mark.skipif(not (COMMITTED_RUN / "checkpoints" / "best.ckpt").is_file(), reason="no committed GAVA run")
def test_eval_scores_every_vehicle_of_the_real_minute(cfg_eval):
    scored = evaluate(cfg_eval(f"run_dir={COMMITTED_RUN}", "use_run_data=false", "dataset=ngsim",
                               f"dataset.paths=[{REAL_MINUTE}]", "trainer.limit_test_batches=1"))
    assert scored["dataset"] == "ngsim" and scored["split"] == "test_only"
    assert scored["models"]["GAVA"]["num_samples"] > 0
    store = SampleStore.load(scored["store_dir"])
    assert np.unique(store.veh_id).size == 77 and (np.asarray(store.veh_split) == SPLITS.index("test")).all()
    # every sample of the minute is a test sample (5 of the 77 tracks are shorter than one sample's 3.2 s)
    assert store.num_samples == int((store.sample_split() == SPLITS.index("test")).sum()) == 18578
    assert np.unique(np.asarray(store.veh_id)[store.sample_vehicle]).size == 72
