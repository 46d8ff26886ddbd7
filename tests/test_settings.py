"""Settings that cannot give a valid run are refused before any data is read or any step is
trained, with one line naming the key; so are checkpoints that are no checkpoints."""

import re

import pytest
import torch

from gava_lab.cli import user_error_message
from gava_lab.config import compose
from gava_lab.train import train
from helpers import run_cli

REFUSED = [
    (["seed=abc"], r"seed: expected an integer, got 'abc'"),
    (["trainer.gradient_clip_val=-1"], r"trainer.gradient_clip_val: expected a number >= 0"),
    (["model.net.visual_matrix.central_radii_m=[-30,50,70,90]"], r"central_radii_m: expected radii > 0 m"),
    (["model.net.visual_matrix.central_radii_m=[30,70,50,90]"], r"central_radii_m: expected radii ascending"),
    (["model.optimizer.lr=0"], r"model.optimizer.lr: expected a number > 0, got 0"),
    (["trainer.max_epochs=0"], r"trainer.max_epochs=0 trains nothing"),
    (["trainer.limit_train_batches=0"], r"trainer.limit_train_batches=0 trains nothing"),
    (["+trainer.max_steps=0"], r"trainer.max_steps=0 trains nothing"),
    (["+callbacks.model_checkpoint.every_n_train_steps=20"],
     r"callbacks.model_checkpoint.every_n_train_steps: best.ckpt is saved only when validation has scored"),
    (["callbacks.last_checkpoint.every_n_train_steps=0"], r"callbacks.last_checkpoint.every_n_train_steps: expected"),
    (["data.features=[x,y,x]"], r"data.features must start with x, y and name each .* at most once; \['x'\] repeated"),
    (["preprocessing.split_fractions=[0.7,0.3,0.0]"], r"split_fractions: every split \(train, val, test\) needs"),
    (["preprocessing.t_h=-6"], r"preprocessing.t_h: expected a number of frames >= 1, got -6"),
    (["preprocessing.d_s=0"], r"preprocessing.d_s: expected a number of frames >= 1, got 0"),
]


@pytest.mark.parametrize("overrides,message", REFUSED, ids=[o[0] for o, _ in REFUSED])
def test_setting_refused_before_anything_runs(overrides, message, tmp_path):
    cfg = compose("train", overrides + [f"paths.root_dir={tmp_path}", f"paths.output_dir={tmp_path / 'run'}"])
    with pytest.raises(Exception) as err:
        train(cfg)
    assert re.search(message, user_error_message(err.value) or ""), repr(err.value)  # the line the CLI prints
    assert not (tmp_path / "run").exists(), "a refused run left a run directory"
    assert not (tmp_path / "data").exists(), "a refused run read data"


def test_a_model_without_parameters_may_train_zero_epochs(tmp_path):
    from gava_lab.settings import check_training_budget

    cfg = compose("train", ["trainer.max_epochs=0"])
    with pytest.raises(ValueError):
        check_training_budget(cfg)
    check_training_budget(compose("train", ["trainer.max_epochs=1", "trainer.limit_train_batches=0.5"]))


@pytest.fixture()
def not_checkpoints(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a checkpoint\n")
    good = tmp_path / "good.ckpt"
    torch.save({"state_dict": {"w": torch.zeros(1000)}, "global_step": 1}, good)
    truncated = tmp_path / "truncated.ckpt"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    return {"text": text, "truncated": truncated}


@pytest.mark.parametrize("which", ["text", "truncated"])
def test_a_file_that_is_no_checkpoint_is_named(which, not_checkpoints):
    from gava_lab.runs import read_checkpoint

    with pytest.raises(ValueError, match=rf"{not_checkpoints[which]}: not a readable checkpoint \(.*\); expected a "
                                         r"\.ckpt written by gava-lab train"):
        read_checkpoint(not_checkpoints[which])


def cli(*args, cwd):
    return run_cli(*args, timeout=300, cwd=cwd)


@pytest.mark.slow
def test_command_line_one_line_errors(tmp_path, not_checkpoints):
    run_dir = tmp_path / "run"
    (run_dir / "checkpoints").mkdir(parents=True)
    (run_dir / "checkpoints" / "last.ckpt").write_bytes(not_checkpoints["truncated"].read_bytes())
    cases = [
        (["eval", f"ckpt_path={not_checkpoints['text']}"], "eval",
         f"{not_checkpoints['text']}: not a readable checkpoint"),
        (["train", f"hydra.run.dir={run_dir}", "ckpt_path=last"], "train",
         f"{run_dir / 'checkpoints' / 'last.ckpt'}: not a readable checkpoint"),
        (["train", "seed=abc"], "train", "seed: expected an integer, got 'abc'"),
    ]
    for args, command, message in cases:
        result = cli(*args, f"paths.root_dir={tmp_path}", cwd=tmp_path)
        assert result.returncode == 1, result.stderr[-2000:]
        assert "Traceback" not in result.stderr + result.stdout
        lines = result.stderr.strip().splitlines()
        assert lines[-1].startswith(f"gava-lab {command}: error: {message}"), result.stderr[-2000:]


def test_best_is_never_replaced_by_last(tmp_path):
    """A run without best.ckpt is not tested from last.ckpt under the name best; a recorded
    best checkpoint that is gone is an error naming it."""
    import json

    from gava_lab.runs import RunDir, find_checkpoint, load_run

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    run_dir = tmp_path / "run"
    (run_dir / "checkpoints").mkdir(parents=True)
    cfg = compose("train", ["model.net.d_model=16", f"paths.output_dir={run_dir}"])
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    model = instantiate(cfg.model)
    torch.save({"state_dict": model.state_dict(), "global_step": 3}, run_dir / "checkpoints" / "last.ckpt")
    assert find_checkpoint(run_dir, "best") is None
    with pytest.raises(FileNotFoundError, match=r"no best checkpoint .*ckpt_path=last\) tests the last weights"):
        load_run(run_dir)
    assert load_run(run_dir, checkpoint="last")[0] is not None
    assert not RunDir(run_dir).has_checkpoint
    (run_dir / "metrics.json").write_text(json.dumps({"best_checkpoint": "checkpoints/best.ckpt"}))
    with pytest.raises(FileNotFoundError, match=r"checkpoints/best.ckpt: the best checkpoint that .*metrics.json "
                                                r"records is missing"):
        load_run(run_dir)



def test_a_run_without_validation_records_the_final_weights_as_tested(tmp_path, cfg_eval):
    from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt
    from gava_lab.evaluate import evaluate

    write_ngsim_txt(synthetic_ngsim(n_vehicles=60, track_frames=200, seed=3), tmp_path / "synthetic.txt")
    tiny = ["dataset=ngsim", f"dataset.paths=[{tmp_path / 'synthetic.txt'}]", "trainer.max_epochs=1",
            "trainer.limit_train_batches=3", "trainer.limit_test_batches=2", "data.batch_size=16",
            "data.eval_batch_size=64", "model.net.d_model=16", "callbacks.progress_bar.refresh_rate=0",
            "trainer.limit_val_batches=0", f"paths.root_dir={tmp_path}"]
    with pytest.raises(ValueError, match=r"trainer.limit_val_batches=0 runs no validation, but "
                                         r"callbacks.model_checkpoint, callbacks.early_stopping monitor val/\*"):
        train(compose("train", tiny + [f"paths.output_dir={tmp_path / 'refused'}"]))
    run_dir = tmp_path / "run"
    summary = train(compose("train", tiny + ["~callbacks.model_checkpoint", "~callbacks.early_stopping",
                                             f"paths.output_dir={run_dir}"]))
    assert summary["tested"] == {"checkpoint": "final weights", "global_step": 3}
    assert summary["best_checkpoint"] is None and summary["validation"] == {}
    assert (run_dir / "checkpoints" / "last.ckpt").is_file() and not (run_dir / "checkpoints" / "best.ckpt").exists()
    with pytest.raises(FileNotFoundError, match="no best checkpoint"):  # eval says so, never tests last.ckpt as best
        evaluate(cfg_eval(f"run_dir={run_dir}"))
