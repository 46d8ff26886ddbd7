"""Exact resume and determinism through the real command line, on a small synthetic NGSIM file.

A training process is SIGKILLed between two step checkpoints (and at a random step) and resumed
with ``ckpt_path=last``: it re-trains at most the steps since the last checkpoint and its final
metrics, validation block included, equal those of an uninterrupted run, as do a second
uninterrupted run's (same seed, one thread). best.ckpt always holds the weights its score belongs to.
A resume with other data, model or experiment settings is refused in one line and leaves the run
directory byte-identical; one with a longer budget trains on.
"""

import hashlib
import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt

pytestmark = pytest.mark.slow

HELPERS = Path(__file__).parent / "helpers"
BATCHES = 8  # per epoch; 3 epochs; last.ckpt every 4 steps and at each epoch's end
EVERY = 4
KILL_BEFORE_STEP = 14  # epoch 1, after its 6th batch: two steps after the checkpoint of step 12


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    home = tmp_path_factory.mktemp("home")
    write_ngsim_txt(synthetic_ngsim(n_vehicles=60, track_frames=200, seed=3), home / "synthetic.txt")
    return home


def command(home: Path, run_dir: Path, *extra: str) -> list[str]:
    return [
        sys.executable, "-m", "gava_lab.cli", "train", "dataset=ngsim", f"dataset.paths=[{home / 'synthetic.txt'}]",
        "seed=5", "trainer.max_epochs=3", f"trainer.limit_train_batches={BATCHES}", "trainer.limit_test_batches=2",
        "data.batch_size=16", "data.eval_batch_size=64", "data.val_subset=128", "model.net.d_model=16",
        f"callbacks.last_checkpoint.every_n_train_steps={EVERY}", "callbacks.progress_bar.refresh_rate=0",
        f"paths.root_dir={home}", f"hydra.run.dir={run_dir}", *extra,
    ]


def environment() -> dict[str, str]:
    path = os.pathsep.join(filter(None, [str(HELPERS), os.environ.get("PYTHONPATH")]))
    return {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": path}


def train(home: Path, run_dir: Path, *extra: str) -> dict:
    result = subprocess.run(command(home, run_dir, *extra), capture_output=True, text=True, timeout=300,
                            env=environment())
    assert result.returncode == 0, result.stderr[-4000:]
    return json.loads((run_dir / "metrics.json").read_text())


@pytest.fixture(scope="module")
def uninterrupted(home):
    return train(home, home / "uninterrupted")


def test_same_seed_gives_identical_metrics(home, uninterrupted):
    again = train(home, home / "again")
    assert again["models"] == uninterrupted["models"]
    assert again["validation"] == uninterrupted["validation"]
    assert again["global_step"] == uninterrupted["global_step"] == 3 * BATCHES
    other_seed = train(home, home / "other_seed", "seed=6")
    assert other_seed["models"]["GAVA"] != uninterrupted["models"]["GAVA"], "the seed must matter"


def kill_before(home: Path, run_dir: Path, step: int) -> dict:
    """Train until just before ``step``, SIGKILL the process, return its last.ckpt."""
    proc = subprocess.Popen(
        command(home, run_dir, "+callbacks.pause._target_=pause.PauseBeforeStep", f"+callbacks.pause.step={step}"),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment(),
    )
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("PAUSED"):
                break
        assert lines and lines[-1].startswith(f"PAUSED at step {step}, batch {step % BATCHES} of epoch "
                                              f"{step // BATCHES}"), "".join(lines[-40:])
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (run_dir / "metrics.json").exists()
    import torch

    return torch.load(run_dir / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)


def assert_same_run(resumed: dict, uninterrupted: dict) -> None:
    assert resumed["global_step"] == uninterrupted["global_step"]
    assert resumed["epochs"] == uninterrupted["epochs"]
    assert resumed["models"] == uninterrupted["models"]
    assert resumed["tested"] == uninterrupted["tested"]
    assert resumed["validation"] == uninterrupted["validation"], "the validation block is not the tested weights'"


def test_kill_between_step_checkpoints_and_resume_equals_uninterrupted(home, uninterrupted):
    run_dir = home / "killed"
    last = kill_before(home, run_dir, KILL_BEFORE_STEP)
    assert last["global_step"] == 12 and last["epoch"] == 1  # 2 steps lost, fewer than EVERY
    assert last["TrajectoryDataModule"]["train_sampler"]["batches_done"] == 4
    assert_same_run(train(home, run_dir, "ckpt_path=last"), uninterrupted)


def test_kill_at_a_random_step_loses_at_most_one_interval(home, uninterrupted):
    step = random.Random().randrange(EVERY, 3 * BATCHES)  # any step after the first checkpoint
    run_dir = home / f"killed_at_{step}"
    last = kill_before(home, run_dir, step)
    expected = max(s for s in range(1, step + 1) if s % EVERY == 0 or s % BATCHES == 0)
    assert last["global_step"] == expected and step - last["global_step"] < EVERY, f"killed before step {step}"
    assert_same_run(train(home, run_dir, "ckpt_path=last"), uninterrupted)


def test_best_checkpoint_holds_the_weights_of_its_score(home, uninterrupted):
    import torch

    best = torch.load(home / "uninterrupted" / "checkpoints" / "best.ckpt", map_location="cpu", weights_only=True)
    assert best["global_step"] % BATCHES == 0, "best.ckpt saved between validations"
    assert uninterrupted["tested"] == {"checkpoint": "checkpoints/best.ckpt", "global_step": best["global_step"]}
    assert uninterrupted["validation"]["step"] == best["global_step"]
    state = next(v for k, v in best["callbacks"].items() if k.startswith("ModelCheckpoint"))
    assert float(state["best_model_score"]) == pytest.approx(uninterrupted["validation"]["val/rmse_5s"], rel=1e-6)
    last = torch.load(home / "uninterrupted" / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    history = last["callbacks"]["ValidationHistory"]["history"]
    assert [h["step"] for h in history] == [BATCHES, 2 * BATCHES, 3 * BATCHES]
    # the pre-training epoch's val/mse is not carried into the NLL epochs as if they had logged it
    # only what each validation logged: the NLL phase's val/nll is not in the pre-training epoch
    assert "val/nll" not in history[0] and all("val/nll" in h for h in history[1:])
    assert uninterrupted["compute"] == {"threads": 1, "interop_threads": uninterrupted["compute"]["interop_threads"],
                                        "OMP_NUM_THREADS": "1", "deterministic": True}


def test_eval_of_a_run_trained_on_ngsim(home, uninterrupted):
    """The run's dataset config (ngsim, with paths) replaces eval's default (sumo, without)."""
    out = home / "eval"
    result = subprocess.run(
        [sys.executable, "-m", "gava_lab.cli", "eval", f"run_dir={home / 'uninterrupted'}", "trainer.limit_test_batches=2",
         "callbacks.progress_bar.refresh_rate=0", f"paths.root_dir={home}", f"hydra.run.dir={out}"],
        capture_output=True, text=True, timeout=300, env=environment(),
    )
    assert result.returncode == 0, result.stderr[-3000:]
    evaluated = json.loads((out / "metrics.json").read_text())
    assert evaluated["models"] == uninterrupted["models"]
    assert evaluated["checkpoint"] == "best"
    assert evaluated["checkpoint_file"] == str((home / "uninterrupted" / "checkpoints" / "best.ckpt").resolve())
    assert evaluated["compute"]["threads"] == 1


def digest(run_dir: Path) -> dict[str, str]:
    """Every file under ``run_dir`` and its SHA-256."""
    return {str(p.relative_to(run_dir)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(run_dir.rglob("*")) if p.is_file()}


REFUSED = [
    (["data.batch_size=8"], "data.batch_size: checkpoint 16, now 8"),
    (["preprocessing.t_h=20"], "preprocessing.t_h: checkpoint 30, now 20"),
    (["model.net.d_model=32"], "model.net.d_model: checkpoint 16, now 32"),
    (["experiment=table2_no_vm"], "task_name: checkpoint table1_gava, now table2_no_vm"),
    (["trainer.max_epochs=2"], "trainer.max_epochs: checkpoint 3, now 2 (a resume may lengthen the fit, never shorten it)"),
]


@pytest.mark.parametrize(("changed", "message"), REFUSED, ids=["data", "preprocessing", "model", "experiment", "budget"])
def test_a_resume_with_other_settings_is_refused_in_one_line_and_touches_nothing(home, uninterrupted, changed, message):
    run_dir = home / "uninterrupted"
    before = digest(run_dir)
    result = subprocess.run(command(home, run_dir, *changed, "ckpt_path=last"), capture_output=True, text=True,
                            timeout=300, env=environment())
    assert result.returncode == 1, result.stderr[-3000:]
    assert "Traceback" not in result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"gava-lab train: error: ckpt_path=last: {run_dir / 'checkpoints' / 'last.ckpt'} was trained with other "
        f"settings: "), result.stderr
    assert message in lines[0]
    assert digest(run_dir) == before  # config.yaml, .hydra/, train.log, metrics and checkpoints as they were


def test_a_bare_resume_is_refused_before_any_data_is_made(home, uninterrupted):
    """Without the run's overrides (the default simulated data): refused before simulating it."""
    run_dir, root = home / "uninterrupted", home / "bare"
    before = digest(run_dir)
    result = subprocess.run([sys.executable, "-m", "gava_lab.cli", "train", f"hydra.run.dir={run_dir}", "ckpt_path=last",
                             f"paths.root_dir={root}"], capture_output=True, text=True, timeout=300, env=environment())
    assert result.returncode == 1 and "seed: checkpoint 5, now 42" in result.stderr, result.stderr[-3000:]
    assert len(result.stderr.strip().splitlines()) == 1
    assert not root.exists() and digest(run_dir) == before


def test_a_refused_resume_in_process_leaves_the_config_as_it_was(home, uninterrupted):
    """``train(cfg)`` without the command line (sweeps, notebooks) refuses before writing too."""
    from gava_lab.config import compose
    from gava_lab.train import train as train_in_process

    run_dir = home / "uninterrupted"
    before = digest(run_dir)
    overrides = [o for o in command(home, run_dir)[4:] if not o.startswith("hydra.")]
    cfg = compose("train", [*overrides, f"paths.output_dir={run_dir}", "ckpt_path=last", "model.net.d_model=32"])
    with pytest.raises(ValueError, match=r"was trained with other settings: model\.net\.d_model: checkpoint 16, now 32;"):
        train_in_process(cfg)
    assert digest(run_dir) == before


def test_a_resume_with_a_longer_budget_trains_on(home, uninterrupted):
    run_dir = home / "longer"
    first = train(home, run_dir)
    longer = train(home, run_dir, "ckpt_path=last", "trainer.max_epochs=4")
    assert (longer["resumed_from_step"], longer["global_step"]) == (first["global_step"], 4 * BATCHES)
