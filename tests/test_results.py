"""Results registry over a real Hydra multirun, and the mean / confidence-interval summaries."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats

from gava_lab.config import compose
from gava_lab.data.prediction import RMSE_COLUMNS
from gava_lab.results import (UNCERTAINTY_COLUMNS, UNCERTAINTY_PANEL, budget_note, provenance_note, collect,
                              dedupe_baselines, format_table1, format_table2, is_share, mean_ci, share_ci,
                              split_settings, summarize, checkpoint_steps_note, thread_warning, uncertainty_panel,
                              uncertainty_title, untrained_note)
from gava_lab.record import below_campaign_budget, trainer_budget
from gava_lab.runs import RunDir

from helpers import TINY_GAVA, run_cli


def test_mean_ci_is_the_student_t_interval():
    values = [1.0, 1.2, 0.9, 1.1]
    mean, half, n = mean_ci(values)
    sem = np.std(values, ddof=1) / 2
    assert mean == pytest.approx(1.05) and n == 4
    assert half == pytest.approx(stats.t.ppf(0.975, 3) * sem)
    assert math.isnan(mean_ci([2.0])[1]) and mean_ci([])[2] == 0


def test_a_share_interval_stays_inside_zero_one_and_holds_the_logit_mean():
    shares = [0.01, 0.05, 0.002]
    mean, half, _ = mean_ci(shares)
    assert mean - half < 0  # the t-interval of the shares themselves leaves [0, 1]
    mean, lo, hi, n = share_ci(shares)
    assert n == 3 and mean == pytest.approx(np.mean(shares))
    assert 0 < lo < hi < 1 and lo < special.expit(np.mean(special.logit(shares))) < hi and lo < mean < hi
    assert 0 < share_ci([0.0, 0.0, 0.1])[1] and share_ci([1.0, 0.9, 1.0])[2] <= 1  # 0 and 1 themselves
    assert share_ci([0.4])[0] == 0.4 and math.isnan(share_ci([0.4])[1]) and share_ci([])[3] == 0


def test_summarize_bounds_the_shares_and_keeps_every_t_interval():
    coverage = "calibration/coverage_1sigma_1s"
    frame = pd.DataFrame({"dataset": ["sumo"] * 3, "model": ["GAVA"] * 3, "seed": [1, 2, 3],
                          "rmse_5s": [5.0, 5.5, 6.0], coverage: [0.01, 0.05, 0.002]})
    out = summarize(frame, metrics=["rmse_5s", coverage]).iloc[0]
    assert "rmse_5s_lo" not in out and out["rmse_5s_ci95"] == pytest.approx(mean_ci(frame["rmse_5s"])[1])
    assert [out[f"{coverage}_lo"], out[f"{coverage}_hi"]] == pytest.approx(share_ci(frame[coverage])[1:3])
    assert out[f"{coverage}_ci95"] == pytest.approx(mean_ci(frame[coverage])[1])  # what other callers read
    assert all(map(is_share, ["calibration/lat/ece", "calibration/lon/base_rate", "lat_acc", "maneuver/lat/accuracy",
                              "calibrated/conformal/coverage_95_5s", "calibrated/raw/level_gap_1s"]))
    assert not any(map(is_share, ["rmse_1s", "nll_mixture_1s", "maneuver/lat/count", "maneuver/lat/cross_entropy"]))


def _uncertainty_summary():
    """GAVA over three seeds with coverage and mixture NLL; STDAN, one run from before the
    calibration block, without them."""
    coverages, nlls = [m for m in UNCERTAINTY_PANEL.values() if "coverage" in m], \
        [m for m in UNCERTAINTY_PANEL.values() if "nll" in m]
    rows = [{"dataset": "sumo", "model": "GAVA", "seed": seed, **{m: 5.0 for m in RMSE_COLUMNS},
             **{m: cover for m in coverages}, **{m: nll for m in nlls}}
            for seed, cover, nll in ((1, 0.05, 8.0), (2, 0.04, 9.0), (3, 0.06, 10.0))]
    rows.append({"dataset": "sumo", "model": "STDAN", "seed": 1, **{m: 5.5 for m in RMSE_COLUMNS}})
    return summarize(pd.DataFrame(rows), metrics=[*RMSE_COLUMNS, *UNCERTAINTY_COLUMNS])


def test_table1_shows_coverage_and_nll_beside_rmse_and_a_dash_without_them():
    rmse, panel = format_table1(_uncertainty_summary()).split("\n\n")
    assert "1 s" in rmse and "1-sigma" not in rmse
    title, header, _, gava, stdan = panel.splitlines()
    assert "t-interval of the logits" in title and "NLL of the mixture (nats), mean ± 95% CI" in title
    assert header.split()[:4] == ["dataset", "model", "1-sigma", "1"] and "NLL 5 s" in header
    lo, hi = share_ci([0.05, 0.04, 0.06])[1:3]
    half = mean_ci([8.0, 9.0, 10.0])[1]
    assert f"0.050 [{lo:.3f}, {hi:.3f}]" in gava and f"9.000 ± {half:.3f}" in gava and "calibrated" not in panel
    assert stdan.split()[2:-3] == ["-"] * len(UNCERTAINTY_PANEL) and stdan.endswith("1 (no CI)")


def test_the_panel_adds_the_calibrated_figures_a_row_has():
    summary = _uncertainty_summary()
    assert uncertainty_panel(summary) == UNCERTAINTY_PANEL and "calibrated" not in uncertainty_title(summary)
    summary.loc[0, "calibrated/isotonic/coverage_1sigma_1s"] = 0.39  # an eval of a calibrated run
    panel = uncertainty_panel(summary)
    assert list(panel)[len(UNCERTAINTY_PANEL):] == ["calibrated 1-sigma 1 s"]
    assert "calibrated" in uncertainty_title(summary)
    assert "0.390" in format_table1(summary)


def test_table2_shows_the_panel_as_rows():
    rmse, panel = format_table2(_uncertainty_summary()).split("\n\n")
    rows = {line.split("  ")[0]: line.split() for line in panel.splitlines()[3:]}
    assert list(rows) == [*UNCERTAINTY_PANEL, "seeds"]
    assert rows["2-sigma 3 s"][3] == "0.050" and rows["2-sigma 3 s"][-1] == "-"
    assert rows["seeds"][1:] == ["3", "1", "(no", "CI)"]


def test_summarize_groups_by_model():
    frame = pd.DataFrame({"dataset": ["sumo"] * 4, "model": ["A", "A", "B", "B"], "rmse_5s": [1.0, 2.0, 3.0, 5.0]})
    out = summarize(frame, metrics=["rmse_5s"])
    assert list(out["model"]) == ["A", "B"] and list(out["rmse_5s"]) == [1.5, 4.0] and list(out["n"]) == [2, 2]


@pytest.mark.slow
def test_collect_over_a_multirun(tmp_path):
    run_cli("train", "-m", "experiment=table1_gava,table2_no_vm", "seed=1,2", f"paths.root_dir={tmp_path}", *TINY_GAVA,
            timeout=900, check=True)
    frame = collect(tmp_path / "logs")
    assert len(frame) == 4
    assert sorted(zip(frame["experiment"], frame["seed"])) == [
        ("table1_gava", 1), ("table1_gava", 2), ("table2_no_vm", 1), ("table2_no_vm", 2)]
    assert set(frame["model"]) == {"GAVA", "GAVA (-VM)"} and set(frame["dataset"]) == {"sumo"}
    assert frame["rmse_1s"].notna().all() and (frame["rmse_1s"] > 0).all()  # tiny scenario: no 5 s futures in test
    with_cv = collect(tmp_path / "logs", include_baselines=True)
    # constant velocity tested in all four runs on the same test split: one measurement
    assert len(with_cv) == 8 and (dedupe_baselines(with_cv)["kind"] == "baseline").sum() == 1
    table = format_table2(summarize(frame))
    assert "GAVA (-VM)" in table and "seeds" in table
    # one sweep folder holds Hydra's multirun.yaml and every job; results accepts it
    (sweep,) = (tmp_path / "logs" / "multiruns").iterdir()
    assert (sweep / "multirun.yaml").is_file()
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == [
        "0_table1_gava", "1_table1_gava", "2_table2_no_vm", "3_table2_no_vm"]
    printed = run_cli("results", sweep, "--table", "2", timeout=120)
    assert printed.returncode == 0 and "GAVA (-VM)" in printed.stdout


# --- run directories written by hand: the registry's rules, fast ------------------------------

def _write_run(directory, *, model="GAVA", seed=1, task="table1_gava", store="/nonexistent/store", kind="train",
               rmse=1.0, cv=2.0, test_samples=100, evaluated=None, budget=None, config_seed=None, extra=None):
    import json

    import yaml

    directory.mkdir(parents=True)
    config = {"task_name": task if kind in ("train", "trial") else "eval", "seed": seed if config_seed is None else config_seed,
              "dataset": {"name": "sumo"}, "trainer": {"max_epochs": 1, "limit_train_batches": 20,
                                                        "limit_test_batches": 5}}
    (directory / "config.yaml").write_text(yaml.safe_dump(config))
    metrics = {"model": model, "store_dir": str(store),
               "models": {model: {"rmse_1s": rmse, "rmse_5s": rmse, "num_samples": test_samples},
                          "Constant velocity": {"rmse_1s": cv, "rmse_5s": cv, "num_samples": test_samples}}}
    if kind in ("train", "trial"):
        metrics.update({"kind": kind, "experiment": task, "seed": seed, "epochs": 1,
                        "budget": budget or {"max_epochs": 1, "limit_train_batches": 20, "limit_test_batches": 5,
                                             "epochs": 1, "train_batches": 20, "test_samples": test_samples}})
    elif kind == "old_eval":  # written before evals recorded their run's seed
        metrics.update({"task_name": "eval", "run_dir": str(evaluated), "seed": config_seed})
    else:
        metrics.update({"kind": "eval", "evaluated_run": str(evaluated), "experiment": task, "seed": seed,
                        "dataset": "sumo"})
    metrics.update(extra or {})
    (directory / "metrics.json").write_text(json.dumps(metrics))
    return directory


def test_an_eval_adds_no_seed_and_inherits_the_runs(tmp_path):
    trained = _write_run(tmp_path / "logs" / "table1_gava" / "runs" / "a", seed=1, rmse=3.4)
    _write_run(tmp_path / "logs" / "eval" / "runs" / "b", kind="old_eval", evaluated=trained, config_seed=42, rmse=3.0)
    _write_run(tmp_path / "logs" / "eval" / "runs" / "c", kind="eval", evaluated=trained, seed=1, rmse=3.0)
    frame = collect(tmp_path / "logs")
    assert len(frame) == 1 and frame["seed"].tolist() == [1]
    summary = summarize(frame)
    assert summary["n"].tolist() == [1] and summary["rmse_1s"].tolist() == [3.4]
    with_evals = collect(tmp_path / "logs", include_evals=True)
    evals = with_evals[with_evals["run_kind"] == "eval"]
    assert len(evals) == 2 and evals["seed"].tolist() == [1, 1]
    assert set(evals["experiment"]) == {"table1_gava"}
    assert set(evals["evaluated_run"]) == {str(trained)}


def test_a_deterministic_baseline_tested_in_four_runs_is_one_row(tmp_path):
    for seed in (1, 2, 3, 4):
        _write_run(tmp_path / "logs" / f"run{seed}", seed=seed, rmse=1.0 + seed / 10, store=tmp_path / "store")
    frame = collect(tmp_path / "logs", include_baselines=True)
    assert (frame["model"] == "Constant velocity").sum() == 4 and frame.loc[frame["kind"] == "baseline", "seed"].isna().all()
    cv = dedupe_baselines(frame)
    cv = cv[cv["model"] == "Constant velocity"]
    assert len(cv) == 1
    summary = summarize(frame).set_index("model")
    assert summary.loc["Constant velocity", "n"] == 1 and math.isnan(summary.loc["Constant velocity", "rmse_1s_ci95"])
    assert summary.loc["GAVA", "n"] == 4 and summary.loc["GAVA", "rmse_1s_ci95"] > 0
    # another test split (store) is another measurement
    _write_run(tmp_path / "logs" / "other", seed=1, store=tmp_path / "other_store", cv=2.5)
    assert (dedupe_baselines(collect(tmp_path / "logs", include_baselines=True))["model"] == "Constant velocity").sum() == 2


def test_seeds_count_distinct_training_seeds(tmp_path):
    _write_run(tmp_path / "logs" / "a", seed=1, rmse=1.0)
    _write_run(tmp_path / "logs" / "b", seed=1, rmse=2.0)  # the same seed again
    summary = summarize(collect(tmp_path / "logs"))
    assert summary["n"].tolist() == [1] and summary["rmse_1s"].tolist() == [1.5]


def test_a_one_seed_table_carries_no_ci_and_a_budget_note(tmp_path):
    _write_run(tmp_path / "logs" / "a", seed=1, rmse=1.0)
    frame = collect(tmp_path / "logs")
    for table in (format_table1(summarize(frame)), format_table2(summarize(frame))):
        assert "n = 1, no CI" in table and "±" not in table and "95% CI" not in table
    note = budget_note(frame)
    assert note is not None and "1 epoch x 20 batches, 100 test samples" in note


def test_runs_at_the_campaign_budget_get_no_note(tmp_path):
    full = {"max_epochs": 20, "limit_train_batches": 1.0, "limit_test_batches": 1.0, "epochs": 20,
            "train_batches": 700, "test_samples": 88640}
    _write_run(tmp_path / "logs" / "a", seed=1, budget=full)
    assert budget_note(collect(tmp_path / "logs")) is None


def test_the_campaign_budget_is_what_budget_campaign_runs():
    cfg = compose("train", ["+budget=campaign"])
    assert not below_campaign_budget(trainer_budget(cfg.trainer, epochs=cfg.trainer.max_epochs))
    assert cfg.callbacks.early_stopping is None and cfg.model.loss.pretrain_epochs == 1
    demo = compose("train").trainer  # the main job's smoke-run budget (2 x 250 steps)
    assert below_campaign_budget(trainer_budget(demo, epochs=demo.max_epochs))
    shorter = compose("train", ["+budget=campaign", "trainer.max_epochs=3"]).trainer
    assert below_campaign_budget(trainer_budget(shorter, epochs=shorter.max_epochs))


def test_a_relative_store_path_resolves_from_the_notebooks_folder(tmp_path, monkeypatch):
    (tmp_path / "data" / "cache" / "sumo-x").mkdir(parents=True)
    run = _write_run(tmp_path / "logs" / "table1_gava" / "runs" / "t", store="data/cache/sumo-x")
    (tmp_path / "notebooks").mkdir()
    monkeypatch.chdir(tmp_path / "notebooks")
    assert RunDir(run).store_dir == tmp_path / "data" / "cache" / "sumo-x"
    assert RunDir(Path("..") / "logs" / "table1_gava" / "runs" / "t").store_dir.resolve() == (
        tmp_path / "data" / "cache" / "sumo-x")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data" / "cache" / "sumo-x").rmdir()
    assert RunDir(run).store_dir is None


def test_one_store_is_one_path_through_a_linked_data_folder(tmp_path, monkeypatch):
    """A checkout whose data/ links to a shared folder: a new run records the store's resolved
    path (record.store_record), a committed run its path from the root; both name one store, so
    the explorer can put them side by side."""
    from gava_lab.record import store_record

    shared = tmp_path / "shared" / "data"
    (shared / "cache" / "sumo-x").mkdir(parents=True)
    clone = tmp_path / "clone"
    clone.mkdir()
    (clone / "data").symlink_to(shared, target_is_directory=True)
    committed = _write_run(clone / "results" / "table1_core" / "gava" / "seed1", store="data/cache/sumo-x")
    new = _write_run(clone / "logs" / "table2_x" / "runs" / "t",
                     store=store_record(clone / "data" / "cache" / "sumo-x", clone)["store_dir"])
    monkeypatch.chdir(tmp_path)  # never resolved from the current directory
    assert RunDir(committed).store_dir == RunDir(new).store_dir == (shared / "cache" / "sumo-x").resolve()


def test_results_on_a_missing_path_is_one_line(tmp_path):
    result = run_cli("results", tmp_path / "nope", timeout=120)
    assert result.returncode != 0
    assert result.stderr.strip() == f"gava-lab results: {tmp_path / 'nope'}: no such directory"


def test_sweep_trials_stay_out_of_the_tables_unless_asked(tmp_path):
    _write_run(tmp_path / "logs" / "table1_gava" / "runs" / "a", seed=1)
    _write_run(tmp_path / "logs" / "sweeps" / "s" / "trials" / "0000", seed=1, kind="trial", rmse=9.0)
    assert collect(tmp_path / "logs")["run_kind"].tolist() == ["train"]
    assert sorted(collect(tmp_path / "logs", include_trials=True)["run_kind"]) == ["train", "trial"]


def test_a_moved_tree_finds_its_store_from_the_run_root(tmp_path):
    import json
    import shutil

    from gava_lab.record import store_record

    old = tmp_path / "old"
    (old / "data" / "cache" / "s").mkdir(parents=True)
    run = _write_run(old / "logs" / "table1_gava" / "runs" / "t")
    metrics = json.loads((run / "metrics.json").read_text())
    metrics.update(store_record(old / "data" / "cache" / "s", old))
    assert metrics["store_from_root"] == "data/cache/s"
    (run / "metrics.json").write_text(json.dumps(metrics))
    shutil.move(old, tmp_path / "new")
    moved = RunDir(tmp_path / "new" / "logs" / "table1_gava" / "runs" / "t")
    assert moved.store_dir == tmp_path / "new" / "data" / "cache" / "s"


def test_an_old_main_job_run_is_table1_gava(tmp_path):
    import json

    import yaml

    run = _write_run(tmp_path / "logs" / "train" / "runs" / "old", task="train")
    metrics = json.loads((run / "metrics.json").read_text())
    for key in ("kind", "experiment", "budget"):
        metrics.pop(key)
    (run / "metrics.json").write_text(json.dumps(metrics))
    (run / ".hydra").mkdir()
    (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(["seed=3"]))
    assert RunDir(run).experiment == "table1_gava"
    (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(["model/net/visual_matrix=uniform"]))
    assert RunDir(run).experiment is None


def test_runs_that_trained_no_step_stay_out_of_the_tables(tmp_path):
    _write_run(tmp_path / "logs" / "a", seed=1, rmse=3.0, extra={"global_step": 40})
    zero = {"max_epochs": 0, "limit_train_batches": 20, "limit_test_batches": 5, "epochs": 0, "train_batches": None,
            "test_samples": 100}
    _write_run(tmp_path / "logs" / "b", seed=2, rmse=9.0, budget=zero, extra={"global_step": 0})
    no_batches = {**zero, "max_epochs": 4, "limit_train_batches": 0, "train_batches": 0}
    _write_run(tmp_path / "logs" / "c", seed=3, rmse=9.0, budget=no_batches, extra={"global_step": 0})
    cv_only = {**zero, "max_epochs": 4, "train_batches": None}  # model=constant_velocity: nothing to train
    _write_run(tmp_path / "logs" / "d", model="Constant velocity", seed=4, budget=cv_only, extra={"global_step": 0})
    frame = collect(tmp_path / "logs")
    assert sorted(frame["run_dir"].map(lambda p: Path(p).name)) == ["a", "d"]
    assert summarize(frame).set_index("model").loc["GAVA", "rmse_1s"] == 3.0
    note = untrained_note(tmp_path / "logs")
    assert note.startswith("Note: 2 run(s) that trained no step left out") and "logs/b" in note and "logs/c" in note


def test_results_never_averages_runs_of_different_settings_as_seeds(tmp_path):
    """GAVA at two AV penetration rates, seed 1 each: two rows, not one mean of two 'seeds'."""
    import yaml

    for name, rate, rmse in (("a", 0.0, 6.0), ("b", 0.6, 5.0)):
        _write_run(tmp_path / "logs" / name, seed=1, rmse=rmse, store=f"/nonexistent/store_{name}")
        (tmp_path / "logs" / name / ".hydra").mkdir()
        (tmp_path / "logs" / name / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(
            ["experiment=table1_gava", "seed=1", "+budget=campaign", "ckpt_path=auto",
             f"simulation.vehicles.av_penetration={rate}"]))
    table = split_settings(collect(tmp_path / "logs"))
    assert sorted(table["model"]) == ["GAVA [simulation.vehicles.av_penetration=0.0]",
                                      "GAVA [simulation.vehicles.av_penetration=0.6]"]
    assert summarize(table)["rmse_5s"].tolist() == [6.0, 5.0]
    printed = run_cli("results", tmp_path / "logs", timeout=120)
    assert printed.returncode == 0 and "GAVA [simulation.vehicles.av_penetration=0.6]" in printed.stdout
    _write_run(tmp_path / "one" / "a", seed=1)  # no override record, one setting: the model as it is
    assert split_settings(collect(tmp_path / "one"))["model"].tolist() == ["GAVA"]


def test_a_table_of_mixed_thread_counts_warns(tmp_path):
    _write_run(tmp_path / "logs" / "a", seed=1, extra={"compute": {"threads": 1}})
    _write_run(tmp_path / "logs" / "b", seed=2, extra={"compute": {"threads": 1}})
    assert collect(tmp_path / "logs")["threads"].tolist() == [1, 1]
    assert thread_warning(collect(tmp_path / "logs", include_baselines=True)) is None
    _write_run(tmp_path / "logs" / "c", seed=3, extra={"compute": {"threads": 2}})
    _write_run(tmp_path / "logs" / "d", seed=4)  # written before runs recorded it
    warning = thread_warning(collect(tmp_path / "logs"))
    assert warning.startswith("Warning: the runs of this table mix thread counts (2 run(s) at 1 thread(s), "
                              "1 run(s) at 2 thread(s), 1 run(s) unrecorded)")
    printed = run_cli("results", tmp_path / "logs", timeout=120)
    assert printed.returncode == 0 and warning in printed.stdout


def test_results_of_validation_only_runs_says_why_there_is_no_table(tmp_path):
    _write_run(tmp_path / "screen" / "a" / "seed1", extra={"models": {}})  # a recipe-study run: test=false
    result = run_cli("results", tmp_path / "screen", timeout=120)
    assert result.returncode != 0
    assert "hold no test metrics (trained with test=false" in result.stderr and "gava-lab curves" in result.stderr


def test_provenance_note_names_budget_commits_and_dirty_trees():
    frame = pd.DataFrame({"kind": ["trained", "trained", "trained", "baseline"], "run_dir": ["a", "b", "c", "a"],
                          "commit": ["8e310e1f3fb4", "8e310e1f3fb4", "b7aa87873c9c", None],
                          "dirty": [False, True, False, None], "below_budget": [False, False, False, None]})
    note = provenance_note(frame)
    assert note.startswith("3 trained runs. Every run at the campaign budget (")
    assert note.endswith("Commits: 8e310e1 (2 runs), b7aa878 (1 run); 1 from a tree with uncommitted changes.")
    assert provenance_note(frame[frame["kind"] == "baseline"]) is None


def test_the_provenance_names_the_step_each_run_was_tested_at(tmp_path):
    for seed, step in ((2, 500), (1, 1500)):
        _write_run(tmp_path / "logs" / f"gava{seed}", seed=seed,
                   extra={"tested": {"checkpoint": "checkpoints/best.ckpt", "global_step": step}, "global_step": 2000})
    _write_run(tmp_path / "logs" / "stdan1", model="STDAN", task="table1_stdan",
               extra={"tested": {"global_step": 2000}, "global_step": 2000})
    frame = collect(tmp_path / "logs", include_baselines=True)
    assert frame.loc[frame["kind"] == "baseline", "tested_step"].isna().all()
    note = checkpoint_steps_note(frame)
    assert note == ("Tested at the best validation step (by seed) of 2,000 trained steps each: "
                    "GAVA s1 1,500, s2 500; STDAN s1 2,000.")
    assert provenance_note(frame).endswith(note)
    _write_run(tmp_path / "old" / "a")  # written before runs recorded their tested step
    assert checkpoint_steps_note(collect(tmp_path / "old")) is None


def test_seed_1_of_every_committed_row_holds_its_slim_checkpoint():
    """Issue 37: the explorer, probes, calibration and export compare any two rows of Table I
    and II on a fresh clone, so seed 1 of every trained row the ledger reads (each model, each
    share of the training vehicles) commits its slim best checkpoint."""
    from gava_lab.reporting import claims
    from gava_lab.runs import read_checkpoint

    root = Path(__file__).resolve().parents[1]
    frame = claims.default_runs(root / "results")
    first = frame[frame["seed"] == 1]
    assert {"GAVA", "STDAN", "CS-LSTM", "S-LSTM", "GAVA (-IaM)", "GAVA (-VM)", "GAVA (+NVM)"} <= set(first["model"])
    missing = sorted(d for d in first["run_dir"] if not (root / d / "checkpoints" / "best.ckpt").is_file())
    assert not missing, f"seed-1 runs without checkpoints/best.ckpt: {missing}"
    for run_dir in first["run_dir"]:
        assert "optimizer_states" not in read_checkpoint(root / run_dir / "checkpoints" / "best.ckpt")  # slim
