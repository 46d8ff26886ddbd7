"""DDP on CPU: two gloo processes train a few steps through the real command line."""

import json

import pytest
from helpers import TINY_GAVA, run_cli

pytestmark = pytest.mark.slow


def test_ddp_two_cpu_processes(tmp_path):
    run_dir = tmp_path / "run"
    result = run_cli("train", "trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2",
                     "trainer.sync_batchnorm=false", *TINY_GAVA, "trainer.limit_train_batches=3",
                     f"paths.root_dir={tmp_path}", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr[-4000:]
    assert "Initializing distributed: GLOBAL_RANK: 1, MEMBER: 2/2" in result.stderr + result.stdout
    summary = json.loads((run_dir / "metrics.json").read_text())
    assert summary["global_step"] == 3  # each rank ran 3 steps on its half of the batches
    assert summary["models"]["GAVA"]["rmse_5s"] is None or summary["models"]["GAVA"]["num_samples"] > 0
