"""End to end on a tiny SUMO simulation: train, test beside constant velocity, re-evaluate,
rebuild from the run directory, resume from last.ckpt."""

import json

import pytest
import torch
from hydra.utils import instantiate

from gava_lab.config import compose
from gava_lab.evaluate import evaluate
from gava_lab.models.lit import TrajectoryPredictor
from gava_lab.runs import load_run
from gava_lab.train import train

pytestmark = pytest.mark.slow

# the small default configuration, on a shorter simulation and fewer batches: 300 steps, one MSE
# epoch and two NLL epochs (a pipeline test; what GAVA achieves is for runs at a real budget)
TRAIN_BATCHES = 100
TINY = [
    "simulation.duration_s=240",
    "seed=7",
    # the margins of benchmarks/learning_margins.py were measured with CS-LSTM's schedule: this
    # test checks that the pipeline learns, not which recipe learns best (docs/training.md); with
    # the default recipe the first epoch already trains the heads and 1 s RMSE last/first was 0.91
    # (seed 7): re-measure the margins before moving this
    "recipe=cslstm_schedule",
    "preprocessing/detection_area=cslstm",  # 13 x 3: this is a pipeline test; the wide area trains in test_notebooks
    "trainer.max_epochs=3",
    f"trainer.limit_train_batches={TRAIN_BATCHES}",
    "trainer.limit_val_batches=5",
    "trainer.limit_test_batches=8",
    "callbacks.progress_bar.refresh_rate=0",
]


def flat(value, prefix=""):
    """Nested metrics as {"a/b/0": number} (pytest.approx compares flat mappings only)."""
    if isinstance(value, dict):
        return {k: v for key, item in value.items() for k, v in flat(item, f"{prefix}{key}/").items()}
    if isinstance(value, list):
        return {k: v for i, item in enumerate(value) for k, v in flat(item, f"{prefix}{i}/").items()}
    return {prefix.rstrip("/"): float("nan") if value is None else value}


def learning_figures(run_dir, summary) -> dict[str, float]:
    """What the learning test asserts on, from a run of the TINY settings: GAVA's test RMSE over
    constant velocity's at 1-5 s, and each validation figure's last epoch over its first
    (``benchmarks/learning_margins.py`` measures these over seeds and thread counts)."""
    import csv
    from pathlib import Path

    gava, cv = summary["models"]["GAVA"], summary["models"]["Constant velocity"]
    figures = {f"gava_over_cv_{s}s": gava[f"rmse_{s}s"] / cv[f"rmse_{s}s"] for s in range(1, 6)}
    with open(Path(run_dir) / "csv" / "version_0" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    for key in ("val/rmse_1s", "val/rmse_3s", "val/rmse_5s", "val/mse_best", "val/nll_mixture"):
        per_epoch = [float(r[key]) for r in rows if r.get(key)]
        figures[f"{key.removeprefix('val/')}_last_over_first"] = per_epoch[-1] / per_epoch[0]
    return figures


# The tests of the trained run go to one xdist worker (`--dist loadgroup`, the README's test
# command), which trains it once; they run in file order there, as without xdist.
SHARES_THE_TRAINED_RUN = pytest.mark.xdist_group("train_e2e_trained_run")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    cfg = compose("train", overrides=[*TINY, f"paths.output_dir={run_dir}"])
    return run_dir, cfg, train(cfg)


# Bounds of the learning test, set from `python benchmarks/learning_margins.py` (the TINY settings,
# seeds 1-5 and 7 at 1 and at 2 threads, 12 runs). A run this short does not rank GAVA against
# constant velocity: GAVA's test RMSE over CV's ranged 0.95-1.18 across the runs and horizons,
# so no "beats CV" is asserted. What every run shows is that training moves the validation
# figures far: the last epoch's mixture NLL over the first epoch's was at most 0.52, and RMSE
# at 1 s at most 0.47 (the 3 s and 5 s RMSE and the best mode's MSE vary too much to bound).
# The bounds leave room for other CPUs; GAVA_OVER_CV_MAX only catches a model that training
# made much worse than constant velocity.
LAST_OVER_FIRST_MAX = {"nll_mixture": 0.8, "rmse_1s": 0.75}
GAVA_OVER_CV_MAX = 1.4  # at every horizon


@SHARES_THE_TRAINED_RUN
def test_training_learns(trained):
    run_dir, _, summary = trained
    on_disk = json.loads((run_dir / "metrics.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    assert (run_dir / "config.yaml").is_file()
    assert (run_dir / "checkpoints" / "last.ckpt").is_file()
    assert (run_dir / "csv" / "version_0" / "metrics.csv").is_file()
    assert summary["epochs"] == 3 and summary["global_step"] == 3 * TRAIN_BATCHES
    assert set(summary["validation"]) >= {"epoch", "val/rmse_5s"}
    gava, cv = summary["models"]["GAVA"], summary["models"]["Constant velocity"]
    assert gava["num_samples"] == cv["num_samples"] > 0
    figures = learning_figures(run_dir, summary)
    for name, bound in LAST_OVER_FIRST_MAX.items():
        assert figures[f"{name}_last_over_first"] < bound, (name, figures)
    for s in range(1, 6):
        assert figures[f"gava_over_cv_{s}s"] < GAVA_OVER_CV_MAX, (s, figures)


@SHARES_THE_TRAINED_RUN
def test_load_run_and_evaluate_reproduce_the_test(trained, tmp_path):
    run_dir, cfg, summary = trained
    model, run_cfg = load_run(run_dir)
    assert isinstance(model, TrajectoryPredictor) and not model.training
    again, _ = load_run(run_dir)
    # the same as Lightning's own reload of the best checkpoint
    ckpt = run_dir / summary["best_checkpoint"]
    reference = TrajectoryPredictor.load_from_checkpoint(ckpt, net=instantiate(run_cfg.model.net), weights_only=True)
    reference.eval()
    datamodule = instantiate(run_cfg.data, store_dir=summary["store_dir"])
    batch = next(iter(datamodule.test_dataloader()))
    with torch.no_grad():
        out, out2, ref = model(batch), again(batch), reference(batch)
    for key in ("traj", "lat_prob", "lon_prob"):
        assert torch.equal(out[key], out2[key]) and torch.equal(out[key], ref[key])

    eval_cfg = compose("eval", overrides=[f"run_dir={run_dir}", f"paths.output_dir={tmp_path}", *TINY[-2:]])
    result = evaluate(eval_cfg)
    assert flat(result["models"]["GAVA"]) == pytest.approx(flat(summary["models"]["GAVA"]), nan_ok=True)
    assert json.loads((tmp_path / "metrics.json").read_text())["models"]["GAVA"]["rmse_5s"] == pytest.approx(
        summary["models"]["GAVA"]["rmse_5s"]
    )


@SHARES_THE_TRAINED_RUN
def test_resume_from_last_checkpoint(trained):
    run_dir, cfg, summary = trained
    resumed = compose(
        "train", overrides=[*TINY, f"paths.output_dir={run_dir}", "ckpt_path=last", "trainer.max_epochs=4"]
    )
    second = train(resumed)
    assert second["epochs"] == summary["epochs"] + 1
    assert second["global_step"] == summary["global_step"] + TRAIN_BATCHES
    # the resumed invocation's time is over the steps it trained, not the run's (campaign rates)
    assert (summary["resumed_from_step"], summary["trained_steps"]) == (0, summary["global_step"])
    assert (second["resumed_from_step"], second["trained_steps"]) == (summary["global_step"], TRAIN_BATCHES)
    # the first invocation's logs survive the resume
    first_log = (run_dir / "csv" / "version_0" / "metrics.csv").read_text().splitlines()
    assert any(line.startswith("0,") for line in first_log[1:])
    assert (run_dir / "csv" / "version_1" / "metrics.csv").is_file()


def test_the_record_keeps_every_validation_when_the_best_is_an_early_one(tmp_path):
    """Testing the best checkpoint restores the callbacks' states saved with it; the record must
    still hold the validations after it. A constant monitored figure (the majority-class
    accuracy) keeps the first validation best: a tie never replaces it."""
    from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt

    write_ngsim_txt(synthetic_ngsim(n_vehicles=60, track_frames=200, seed=3), tmp_path / "synthetic.txt")
    cfg = compose("train", overrides=[
        "dataset=ngsim", f"dataset.paths=[{tmp_path / 'synthetic.txt'}]", "trainer.max_epochs=3",
        "trainer.limit_train_batches=3", "trainer.limit_test_batches=2", "data.batch_size=16", "data.eval_batch_size=64",
        "data.val_subset=128", "model.net.d_model=16", "callbacks.progress_bar.refresh_rate=0",
        "callbacks.model_checkpoint.monitor=val/lat_acc_base", "callbacks.model_checkpoint.mode=max",
        "~callbacks.early_stopping", f"paths.root_dir={tmp_path}", f"paths.output_dir={tmp_path / 'run'}"])
    summary = train(cfg)
    assert summary["tested"]["global_step"] == 3
    assert [h["step"] for h in summary["validation_history"]] == [3, 6, 9]
    assert summary["validation"] == summary["validation_history"][0]


def test_resume_without_checkpoint_fails_clearly(tmp_path):
    cfg = compose("train", overrides=[*TINY, f"paths.output_dir={tmp_path}", "ckpt_path=last"])
    with pytest.raises(FileNotFoundError, match="last.ckpt"):
        train(cfg)


@SHARES_THE_TRAINED_RUN
def test_an_eval_logged_to_a_file_reads_well_and_holds_the_rmse_table(trained, tmp_path):
    import subprocess
    import sys

    run_dir, _, _ = trained
    log_path = tmp_path / "eval.log"
    with open(log_path, "w") as log:
        result = subprocess.run([sys.executable, "-m", "gava_lab.cli", "eval", f"run_dir={run_dir}",
                                 f"hydra.run.dir={tmp_path / 'eval_run'}", "trainer.limit_test_batches=8"],
                                stdout=log, stderr=subprocess.STDOUT, timeout=600)
    text = log_path.read_text()
    assert result.returncode == 0, text[-3000:]
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 500, max(lines, key=len)[:300]
    assert "\r" not in text and "\x1b[" not in text and "Tip:" not in text
    assert any(line.startswith("RMSE (m)") for line in lines) and any(line.startswith("GAVA ") for line in lines)
    # the table is in the run's own log file too, and the eval is linked to its run
    assert "RMSE (m)" in (tmp_path / "eval_run" / "eval.log").read_text()
    recorded = json.loads((tmp_path / "eval_run" / "metrics.json").read_text())
    assert recorded["kind"] == "eval" and recorded["seed"] == 7 and recorded["evaluated_run"] == str(run_dir.resolve())


def test_eval_tests_the_baselines_with_the_runs_speed_bins(tmp_path):
    run_dir = tmp_path / "run"
    cfg = compose("train", overrides=[*TINY, "model=constant_velocity", "model.name=CV run",
                                      "metrics.speed_thresholds_kmh=[20,50,80]", f"paths.output_dir={run_dir}"])
    trained = train(cfg)
    bins = ["<20 km/h", "20-50 km/h", "50-80 km/h", ">=80 km/h"]
    assert list(trained["models"]["Constant velocity"]["rmse_by_speed"]) == bins
    # this invocation's defaults cut at 30/60/90 km/h: the run's bins must win for every model
    result = evaluate(compose("eval", overrides=[f"run_dir={run_dir}", f"paths.output_dir={tmp_path / 'eval'}",
                                                 *TINY[-2:]]))
    for name in ("CV run", "Constant velocity"):
        assert list(result["models"][name]["rmse_by_speed"]) == bins, name


def test_zero_shot_from_the_simulation_to_ngsim_format_files(tmp_path, cfg_train, cfg_eval):
    """Train on the simulated data, score on other (here generated) NGSIM-format files: the path
    docs/datasets.md gives for real NGSIM (none is shipped or scored here)."""
    from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt

    run_dir = tmp_path / "run"
    summary = train(cfg_train("model.net.d_model=16"))
    assert summary["models"]["GAVA"]["num_samples"] > 0
    real = tmp_path / "us101-like.txt"
    write_ngsim_txt(synthetic_ngsim(n_vehicles=80, track_frames=200, seed=5), real)
    scored = evaluate(cfg_eval(f"run_dir={run_dir}", "use_run_data=false", "dataset=ngsim", f"dataset.paths=[{real}]",
                               "trainer.limit_test_batches=2"))
    assert scored["dataset"] == "ngsim" and scored["evaluated_run"] == str(run_dir.resolve())
    assert scored["models"]["GAVA"]["num_samples"] > 0 and scored["store_dir"] != summary["store_dir"]
