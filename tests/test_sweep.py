"""Optuna studies: spec checks (every bad sweep file of tests/data/bad/sweeps/ refused in one line
before the first trial), conditional spaces, kill-and-resume (finished trials recorded,
interrupted ones retried once), a sweep without a completed trial, two workers, best export."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from gava_lab.config import CONF_DIR, compose
from gava_lab.results import collect
from gava_lab.sweep import WORKER_ATTR, SweepSpec, check_sweep, run_sweep, suggest_overrides

SPEC = Path(__file__).parent / "data" / "tiny_sweep.yaml"
# each file's first line: "# refused: <regex of the error>"
BAD_SWEEPS = sorted((Path(__file__).parent / "data" / "bad" / "sweeps").glob("*.yaml"))
IN_SOURCE = CONF_DIR / "experiment" / "best"


@pytest.fixture()
def cleanup_best():
    """A sweep writes its best config under its own directory, never into conf/."""
    before = IN_SOURCE.exists()
    yield
    assert IN_SOURCE.exists() == before, f"a sweep wrote into the source tree: {IN_SOURCE}"


def sweep_command(sweep_dir, *extra):
    return [sys.executable, "-m", "gava_lab.cli", "sweep", str(SPEC), "--sweep-dir", str(sweep_dir), *extra]


def load(sweep_dir):
    from optuna.storages.journal import JournalFileBackend

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(Path(sweep_dir) / "study.journal")))
    return optuna.load_study(study_name="tiny_sweep_test", storage=storage)


def test_spec_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("study_name: x\nsearch_space: {lr: {type: float, low: 1}}\n")
    with pytest.raises(ValueError, match="search_space.lr: float needs 'low' and 'high'"):
        SweepSpec.load(bad)
    bad.write_text("study_name: x\nsearch_space: {}\ntrials: 3\n")
    with pytest.raises(ValueError, match=r"unknown keys \['trials'\]"):
        SweepSpec.load(bad)


@pytest.mark.parametrize("path", BAD_SWEEPS, ids=[p.stem for p in BAD_SWEEPS])
def test_bad_sweep_file_is_refused_before_the_first_trial(path, tmp_path):
    expected = path.read_text().splitlines()[0].removeprefix("# refused: ")
    with pytest.raises(ValueError) as err:
        spec = SweepSpec.load(path)
        spec.sweep_dir = str(tmp_path / "sweep")
        run_sweep(spec)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    assert re.search(expected, message), message
    assert not (tmp_path / "sweep").exists(), "the study started"


def test_a_file_that_is_not_text_is_no_sweep_file(tmp_path):
    binary = tmp_path / "weights.yaml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(ValueError, match=rf"^{re.escape(str(binary))}: not a YAML sweep file \(not UTF-8 text\)$"):
        SweepSpec.load(binary)


def test_n_trials_from_the_command_line_is_checked(tmp_path):
    from gava_lab.sweep import main

    with pytest.raises(ValueError, match=r"n_trials: expected an integer >= 1, got 0"):
        main([str(SPEC), "--n-trials", "0", "--sweep-dir", str(tmp_path / "sweep")])
    assert not (tmp_path / "sweep").exists()


@pytest.mark.parametrize("path", [SPEC, *sorted(Path(CONF_DIR.parent / "sweeps").glob("*.yaml"))],
                         ids=lambda p: p.stem)
def test_committed_sweeps_pass_the_checks(path):
    check_sweep(SweepSpec.load(path))


def test_conditional_space_and_overrides_compose():
    spec = SweepSpec.load(SPEC)
    raw = optuna.trial.FixedTrial({"model.optimizer.lr": 1e-3, "model/net/node_features": "filtered_plus_raw"})
    overrides = suggest_overrides(raw, spec.search_space)
    assert overrides == ["model.optimizer.lr=0.001", "model/net/node_features=filtered_plus_raw"]
    cfg = compose("train", spec.base_overrides + overrides + ["paths.output_dir=."])
    assert cfg.model.optimizer.lr == 1e-3
    assert cfg.model.net.node_features._target_.endswith("FilteredPlusRawNodes")


@pytest.mark.slow
def test_killed_study_resumes_with_completed_trials_kept(tmp_path, cleanup_best):
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.Popen(sweep_command(sweep_dir), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    completed = []
    while time.time() < deadline and proc.poll() is None:
        time.sleep(1.0)
        if (sweep_dir / "study.journal").exists():
            completed = load(sweep_dir).get_trials(states=(TrialState.COMPLETE,))
            if completed:
                break
    assert completed, "no trial completed before the kill"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = {t.number: (t.params, t.value) for t in load(sweep_dir).get_trials(states=(TrialState.COMPLETE,))}

    result = subprocess.run(sweep_command(sweep_dir), capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = load(sweep_dir).get_trials()
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 3
    for number, (params, value) in kept.items():
        assert (trials[number].params, trials[number].value) == (params, value)
    assert all(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in trials)
    for trial in trials:  # the killed trial's folder is marked, never left looking like a run
        if "run_dir" not in trial.user_attrs:  # killed before it named its folder
            assert trial.state == TrialState.FAIL
            continue
        run_dir = Path(trial.user_attrs["run_dir"])
        if trial.state == TrialState.COMPLETE:
            assert (run_dir / "metrics.json").is_file()
        else:
            assert not run_dir.exists()
            marked = run_dir.with_name(run_dir.name + ".interrupted")
            assert not marked.exists() or (marked / "INTERRUPTED.json").is_file()
    for trial in trials:  # an interrupted trial's parameters are tried once more
        if trial.state == TrialState.FAIL and trial.params:
            (retry,) = [t for t in trials if t.user_attrs.get("retry_of") == trial.number]
            assert retry.params == trial.params and retry.state == TrialState.COMPLETE
    runs = collect(sweep_dir, include_trials=True)  # as many trial runs as completed trials
    assert len(runs) == len(complete)
    assert (sweep_dir / "conf" / "experiment" / "best" / "tiny_sweep_test.yaml").is_file()
    assert "hydra.searchpath" in result.stdout  # the printed command finds it
    best = compose("train", ["experiment=best/tiny_sweep_test", "paths.output_dir=.",
                             f"hydra.searchpath=[file://{sweep_dir.resolve() / 'conf'}]"])
    study = load(sweep_dir)
    assert best.model.optimizer.lr == pytest.approx(study.best_trial.params["model.optimizer.lr"])
    assert best.trainer.max_epochs == 2
    printed = result.stdout.strip().splitlines()[-1].split()  # the command the sweep prints, as a user runs it
    assert printed[:2] == ["gava-lab", "train"]
    trained = subprocess.run([sys.executable, "-m", "gava_lab.cli", "train", *(a.strip("'") for a in printed[2:]),
                              f"hydra.run.dir={tmp_path / 'best'}"], capture_output=True, text=True, timeout=400)
    assert trained.returncode == 0, trained.stderr[-3000:]


@pytest.mark.slow
def test_two_workers_share_one_storage(tmp_path, cleanup_best):
    sweep_dir = tmp_path / "sweep"
    result = subprocess.run(sweep_command(sweep_dir, "--workers", "2", "--n-trials", "4"),
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = load(sweep_dir).get_trials()
    assert sorted(t.number for t in trials) == [0, 1, 2, 3]
    assert all(t.state == TrialState.COMPLETE for t in trials)
    run_dirs = {t.user_attrs["run_dir"] for t in trials}
    assert len(run_dirs) == 4 and all((Path(d) / "metrics.json").is_file() for d in run_dirs)


def exited_process() -> dict:
    """The worker record of a process that has exited (a killed sweep's)."""
    from gava_lab.sweep import process_identity

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    identity = process_identity(child.pid)  # before it is reaped: a zombie still has its /proc entry
    child.wait()
    return identity


def test_interrupted_trials_are_recorded_or_retried_once(tmp_path):
    import json

    from optuna.distributions import FloatDistribution
    from optuna.storages.journal import JournalFileBackend

    from gava_lab.sweep import recover_interrupted_trials

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(tmp_path / "study.journal")))
    study = optuna.create_study(study_name="s", storage=storage)
    space = {"lr": FloatDistribution(1e-4, 1e-2, log=True)}
    finished, killed, unrecorded = study.ask(space), study.ask(space), study.ask(space)
    for trial in (finished, killed, unrecorded):
        run_dir = tmp_path / "trials" / f"{trial.number:04d}"
        (run_dir / "checkpoints").mkdir(parents=True)
        (run_dir / "config.yaml").write_text("seed: 1\n")
        (run_dir / "checkpoints" / "last.ckpt").write_bytes(b"weights")
        trial.set_user_attr("run_dir", str(run_dir))
        trial.set_user_attr(WORKER_ATTR, exited_process())
    (tmp_path / "trials" / "0000" / "metrics.json").write_text("{}")
    # killed between writing metrics.json and Optuna recording the trial
    (tmp_path / "trials" / "0002" / "metrics.json").write_text(json.dumps({"validation": {"val/rmse_5s": 2.5}}))
    study.tell(finished, 1.0)
    assert recover_interrupted_trials(study, "val/rmse_5s") == (1, 1)
    trials = study.get_trials()
    assert trials[killed.number].state == TrialState.FAIL
    assert trials[unrecorded.number].state == TrialState.COMPLETE and trials[unrecorded.number].value == 2.5
    assert sorted(p.name for p in (tmp_path / "trials").iterdir()) == ["0000", "0001.interrupted", "0002"]
    assert (tmp_path / "trials" / "0001.interrupted" / "INTERRUPTED.json").is_file()
    (retry,) = study.get_trials(states=(TrialState.WAITING,))  # the killed trial's parameters, once more
    assert retry.system_attrs["fixed_params"] == trials[killed.number].params
    assert retry.user_attrs["retry_of"] == killed.number
    assert recover_interrupted_trials(study, "val/rmse_5s") == (0, 0)
    again = study.ask(space)  # the retry runs (Optuna hands out the waiting trial) and is killed too
    assert again.number == retry.number and again.params == trials[killed.number].params
    again.set_user_attr(WORKER_ATTR, exited_process())
    assert recover_interrupted_trials(study, "val/rmse_5s") == (0, 1)
    assert not study.get_trials(states=(TrialState.WAITING,)), "a retry is retried only once"


def test_a_trial_a_live_process_runs_is_left_to_it(tmp_path, monkeypatch):
    """A second ``gava-lab sweep`` of a running study fails only the trials of gone processes: a
    live worker's trial stays RUNNING with its run directory; a dead pid, a pid a later process
    took (another start time), a worker of another machine (a journal carried here) and, past the
    setup grace, a trial with no worker record are failed."""
    from optuna.distributions import FloatDistribution
    from optuna.storages.journal import JournalFileBackend

    from gava_lab import sweep

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(tmp_path / "study.journal")))
    study = optuna.create_study(study_name="s", storage=storage)
    space = {"lr": FloatDistribution(1e-4, 1e-2, log=True)}
    me = sweep.process_identity()
    workers = {"live": me, "exited": exited_process(), "pid_taken_later": {**me, "started": (me["started"] or 0) + 1},
               "other_machine": {**me, "machine": "0" * 12}, "no_record": None}
    trials = {}
    for name, worker in workers.items():
        trial = trials[name] = study.ask(space)
        (tmp_path / name).mkdir()
        trial.set_user_attr("run_dir", str(tmp_path / name))
        if worker is not None:
            trial.set_user_attr(sweep.WORKER_ATTR, worker)
    assert sweep.recover_interrupted_trials(study, "val/rmse_5s") == (0, 3)  # no record: inside the grace
    state = {name: study.get_trials()[t.number].state for name, t in trials.items()}
    assert state == {"live": TrialState.RUNNING, "exited": TrialState.FAIL, "pid_taken_later": TrialState.FAIL,
                     "other_machine": TrialState.FAIL, "no_record": TrialState.RUNNING}
    assert (tmp_path / "live").is_dir() and not (tmp_path / "exited").exists()
    monkeypatch.setattr(sweep, "SETUP_GRACE_S", 0.0)
    assert sweep.recover_interrupted_trials(study, "val/rmse_5s") == (0, 1)
    assert study.get_trials()[trials["no_record"].number].state == TrialState.FAIL
    assert study.get_trials()[trials["live"].number].state == TrialState.RUNNING


@pytest.mark.slow
def test_a_sweep_without_a_completed_trial_exits_1(tmp_path, cleanup_best):
    command = [sys.executable, "-m", "gava_lab.cli", "sweep", str(SPEC), "data.batch_size=-1", "--sweep-dir",
               str(tmp_path / "sweep"), "--n-trials", "2"]
    result = subprocess.run(command,
                            capture_output=True, text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("gava-lab sweep: error: no trial of study tiny_sweep_test completed (2 failed)"), last
    assert "data.batch_size" in last


VISUAL_SECTOR = CONF_DIR.parent / "sweeps" / "visual_sector.yaml"


def test_the_visual_sector_study_is_committed_at_the_demo_budget_and_starts_at_gava_s_sector():
    """Issue 35, item 5: the study lands under results/, at the demo budget (the defaults),
    validation only, with pruning, 24 trials; its first trial is GAVA's default sector, and its
    runs carry the model name the claims ledger reads."""
    from gava_lab.reporting.claims import TUNED_SECTOR
    from gava_lab.sweep import CHECKOUT

    spec = SweepSpec.load(VISUAL_SECTOR)
    assert spec.directory == CHECKOUT / "results" / "optuna" / "visual_sector"
    assert spec.n_trials == 24 and spec.objective == "val/rmse_5s" and "MedianPruner" in spec.pruner["_target_"]
    trial = compose("train", spec.base_overrides + spec.trial_overrides + ["paths.output_dir=."])
    demo = compose("train", ["paths.output_dir=."])
    assert trial.trainer == demo.trainer and trial.data == demo.data and trial.model.loss == demo.model.loss
    assert trial.test is False and trial.model.name == TUNED_SECTOR
    (first,) = spec.enqueue
    default = compose("train", spec.base_overrides + [f"{k}={v}" for k, v in first.items()] + ["paths.output_dir=."])
    assert default.model.net == demo.model.net  # the enqueued trial is GAVA's own sector


SECTOR_PARAMS = {"model.net.visual_matrix.speed_thresholds_kmh": "[40,70,100]",
                 "model.net.visual_matrix.central_radii_m": "[20,40,60,80]", "model.net.visual_matrix.fringe_weight": 0.5,
                 "model.net.visual_matrix.peripheral_weight": 0.1, "model.net.vision.nearby_radius_m": 12.5}


def _study_with_one_trial(tmp_path, spec, params):
    """A journal study of ``spec`` with one complete trial of ``params`` (no training)."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution
    from optuna.storages.journal import JournalFileBackend

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(tmp_path / "study.journal")))
    study = optuna.create_study(study_name=spec.study_name, storage=storage)
    space = {name: CategoricalDistribution(d["choices"]) if d["type"] == "categorical"
             else FloatDistribution(d["low"], d["high"]) for name, d in spec.search_space.items() if name in params}
    overrides = spec.base_overrides + suggest_overrides(optuna.trial.FixedTrial(params), spec.search_space)
    study.add_trial(optuna.trial.create_trial(params=params, distributions=space, value=6.0,
                                              user_attrs={"overrides": overrides}))
    study.set_user_attr("n_trials", spec.n_trials)
    return study


def test_the_exported_best_holds_the_searched_settings_not_the_trial_budget_and_says_how_far_the_study_is(tmp_path):
    import yaml

    from gava_lab.sweep import export_best

    spec = SweepSpec.load(VISUAL_SECTOR)
    study = _study_with_one_trial(tmp_path, spec, SECTOR_PARAMS)
    path = export_best(study, spec, tmp_path)
    text = path.read_text()
    assert "1 of 24 trials finished (1 complete, 0 pruned), partial" in text.splitlines()[1]
    assert "test" not in yaml.safe_load(text)
    best = compose("train", ["+budget=campaign", "experiment=best/visual_sector", "paths.output_dir=.",
                             f"hydra.searchpath=[file://{tmp_path / 'conf'}]"])
    assert best.test is True and best.trainer.max_epochs == 4  # the campaign's budget, not the trial's
    assert list(best.model.net.visual_matrix.speed_thresholds_kmh) == [40, 70, 100]
    assert best.model.net.vision.nearby_radius_m == 12.5 and best.task_name == "visual_sector"


def test_a_partial_study_says_how_many_of_its_trials_finished(tmp_path):
    from gava_lab.reporting.study import progress

    spec = SweepSpec.load(VISUAL_SECTOR)
    study = _study_with_one_trial(tmp_path, spec, SECTOR_PARAMS)
    pruned = study.ask()
    study.tell(pruned, state=TrialState.PRUNED)
    study.tell(study.ask(), state=TrialState.FAIL)
    done = progress(study)
    assert (done.finished, done.target, done.partial) == (2, 24, True)
    assert done.text == "2 of 24 trials finished (1 complete, 1 pruned; 1 failed), partial"
    assert not progress(study, target=2).partial and progress(study, target=2).text.endswith("1 failed)")
    study.set_user_attr("n_trials", None)
    assert progress(study).partial and progress(study).text.endswith("target unknown")


def test_paths_inside_the_checkout_are_recorded_relative_to_it(tmp_path):
    from gava_lab.sweep import CHECKOUT, recorded_location, recorded_path

    inside = CHECKOUT / "results" / "optuna" / "visual_sector" / "trials" / "0000"
    assert recorded_path(inside) == "results/optuna/visual_sector/trials/0000"
    assert recorded_location(recorded_path(inside)) == inside
    assert recorded_path(tmp_path) == str(tmp_path) and recorded_location(str(tmp_path)) == tmp_path


def test_each_study_figure_has_one_centred_title_naming_the_study_and_its_progress():
    """Optuna titles the importances plot at the left; that title is folded into the centred one,
    which would otherwise be drawn over it."""
    from gava_lab.reporting.study import TARGET_ATTR, study_figures

    study = optuna.create_study(study_name="titled")
    study.set_user_attr(TARGET_ATTR, 4)
    for x in (0.1, 0.5, 0.9, 0.3):
        study.add_trial(optuna.trial.create_trial(params={"x": x, "y": 1 - x}, value=x * x, distributions={
            "x": optuna.distributions.FloatDistribution(0, 1), "y": optuna.distributions.FloatDistribution(0, 1)}))
    drawn = study_figures(study, importance_trees=4)
    assert set(drawn.figures) == {"history", "importances", "parallel_coordinate"}, drawn.skipped
    for name, fig in drawn.figures.items():
        ax = fig.axes[0]
        assert (ax.get_title("left"), ax.get_title("right")) == ("", ""), name
        assert ax.get_title().startswith("titled, ") and ax.get_title().count("\n") == 1, (name, ax.get_title())
    assert "Hyperparameter Importances" in drawn.figures["importances"].axes[0].get_title()
