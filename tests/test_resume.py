"""Exact resume and determinism through the real command line, on a small synthetic NGSIM file.

A training process is SIGKILLed mid-epoch and resumed with ``ckpt_path=last``: its final metrics
equal those of an uninterrupted run, as do a second uninterrupted run's (same seed, one thread).
"""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt

pytestmark = pytest.mark.slow

HELPERS = Path(__file__).parent / "helpers"
BATCHES = 8  # per epoch; 3 epochs; a checkpoint every 4 steps
KILL_BEFORE_STEP = 12  # epoch 1, after its 4th batch: mid-epoch, just after a checkpoint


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
        "+callbacks.model_checkpoint.every_n_train_steps=4", "callbacks.progress_bar.refresh_rate=0",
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


def test_kill_mid_epoch_and_resume_equals_uninterrupted(home, uninterrupted):
    run_dir = home / "killed"
    proc = subprocess.Popen(
        command(home, run_dir, f"+callbacks.pause._target_=pause.PauseBeforeStep",
                f"+callbacks.pause.step={KILL_BEFORE_STEP}"),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment(),
    )
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("PAUSED"):
                break
        assert lines and lines[-1].startswith(f"PAUSED at step {KILL_BEFORE_STEP}, batch 4 of epoch 1"), \
            "".join(lines[-40:])
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (run_dir / "metrics.json").exists()
    import torch

    last = torch.load(run_dir / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    assert last["global_step"] == KILL_BEFORE_STEP and last["epoch"] == 1
    assert last["TrajectoryDataModule"]["train_sampler"]["batches_done"] == 4

    resumed = train(home, run_dir, "ckpt_path=last")
    assert resumed["global_step"] == uninterrupted["global_step"]
    assert resumed["epochs"] == uninterrupted["epochs"]
    assert resumed["models"] == uninterrupted["models"]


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
