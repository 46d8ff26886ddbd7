"""Settings that cannot give a valid run are refused before any data is read or any step is
trained, with one line naming the key; so are command-line values that do not fit their setting,
a ``+key`` that nothing reads, unknown config choices, and checkpoints that are no checkpoints."""

import re

import pytest
import torch

from gava_lab.cli import user_error_message
from gava_lab.config import compose
from gava_lab.train import train
from helpers import run_cli

REFUSED = [
    (["seed=abc"], r"seed: expected an integer 0\.\.4294967295, got 'abc'"),
    (["seed=-1"], r"seed: expected an integer 0\.\.4294967295, got -1"),
    (["test=maybe"], r"test: expected true or false, got 'maybe'"),
    (["trainer.max_epochs=nan"], r"trainer.max_epochs: expected an integer >= 1 \(-1: no limit\), got nan"),
    (["trainer.limit_val_batches=2.5"], r"trainer.limit_val_batches: expected a number of batches >= 0 or a fraction"),
    (["model.optimizer.lr=1e30"], r"model.optimizer.lr: expected a number in \(0, 1\], got 1e\+30"),
    (["model.net.d_model=0"], r"model.net.d_model: expected an integer >= 1, got 0"),
    (["model.net.d_model=30"], r"model.net.d_model: expected a multiple of model.net.n_heads=4, got 30"),
    (["model.net.vision.n_layers=0"], r"model.net.vision.n_layers: expected an integer >= 1, got 0"),
    (["model.net.dropout=1.5"], r"model.net.dropout: expected a probability in \[0, 1\), got 1.5"),
    (["ckpt_path={tmp}"], r"ckpt_path=.*: .* is a directory; expected a checkpoint file \(\.ckpt\)"),
    (["trainer.gradient_clip_val=-1"], r"trainer.gradient_clip_val: expected a number >= 0"),
    (["model.net.visual_matrix.central_radii_m=[-30,50,70,90]"], r"central_radii_m: expected radii > 0 m"),
    (["model.net.visual_matrix.central_radii_m=[30,70,50,90]"], r"central_radii_m: expected radii ascending"),
    (["model.optimizer.lr=0"], r"model.optimizer.lr: expected a number in \(0, 1\], got 0"),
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
    overrides = [o.format(tmp=tmp_path) for o in overrides]
    cfg = compose("train", overrides + [f"paths.root_dir={tmp_path}", f"paths.output_dir={tmp_path / 'run'}"])
    with pytest.raises(Exception) as err:
        train(cfg)
    assert re.search(message, user_error_message(err.value) or ""), repr(err.value)  # the line the CLI prints
    assert not (tmp_path / "run").exists(), "a refused run left a run directory"
    assert not (tmp_path / "data").exists(), "a refused run read data"


def check_command_line(config_name, overrides, command=None):
    """What ``gava-lab <command>`` checks in its Hydra app before the command runs; the config."""
    from gava_lab.cli import COMMAND_OPTIONS
    from gava_lab.settings import check_overrides

    cfg = compose(config_name, overrides + ["paths.output_dir=."])
    check_overrides(cfg, overrides, lambda structural: compose(config_name, structural), COMMAND_OPTIONS.get(command))
    return cfg


OVERRIDES_REFUSED = [
    ("train", ["test=maybe"], r"^test: expected true or false, got 'maybe'$"),
    ("preprocess", ["force=maybe"], r"^force: expected true or false, got 'maybe'$"),
    ("simulate", ["force=maybe"], r"^force: expected true or false, got 'maybe'$"),
    ("train", ["+no_such_key=1"], r"^\+no_such_key=1: no setting no_such_key exists and nothing reads it"),
    ("train", ["++no_such_key=1"], r"^\+\+no_such_key=1: no setting no_such_key exists"),
    ("train", ["+split=test"], r"^\+split=test: no setting split exists"),  # sector-stats reads it, train does not
    ("train", ["+model.loss.no_such_weight=1"], r"^\+model.loss.no_such_weight=1: no setting model.loss.no_such"),
    ("train", ["+trainer.no_such_argument=1"],
     r"^\+trainer.no_such_argument=1: lightning.pytorch.Trainer \(at trainer\) takes no argument 'no_such_argument'$"),
    ("train", ["model.loss.pretrain_ce=1"], r"^model.loss.pretrain_ce: expected true or false, got 1$"),
    ("train", ["data.mmap=maybe"], r"^data.mmap: expected true or false, got 'maybe'$"),
    ("train", ["model.net.dropout=abc"], r"^model.net.dropout: expected a number, got 'abc'$"),
    ("train", ["model.net.dropout=nan"], r"^model.net.dropout: expected a finite number, got nan$"),
    ("train", ["data.batch_size=true"], r"^data.batch_size: expected a number, got True$"),
    ("train", ["+force=maybe"], r"^\+force=maybe: no setting force exists"),
    ("train", ["+force=maybe"], r"^force: expected true or false, got 'maybe'$", "demo"),
    ("train", ["+samples=abc"], r"^samples: expected a number, got 'abc'$", "sector-stats"),
]


@pytest.mark.parametrize("config_name,overrides,message,command",
                         [(*case, None) if len(case) == 3 else case for case in OVERRIDES_REFUSED],
                         ids=[f"{case[-1] if len(case) == 4 else case[0]}:{case[1][0]}" for case in OVERRIDES_REFUSED])
def test_command_line_value_that_fits_no_setting_is_refused(config_name, overrides, message, command):
    with pytest.raises(ValueError) as err:
        check_command_line(config_name, overrides, command)
    assert re.search(message, str(err.value)), str(err.value)


ACCEPTED = [  # documented or used forms: group appends, new constructor arguments, other libraries' own types
    ["+budget=campaign"], ["+debug=tiny"], ["+multirun=av_penetration"], ["+trainer.max_steps=5"],
    ["+model.scheduler._target_=torch.optim.lr_scheduler.StepLR", "+model.scheduler._partial_=true",
     "+model.scheduler.step_size=2"],
    ["+callbacks.extra._target_=lightning.pytorch.callbacks.LearningRateMonitor",
     "+callbacks.extra.logging_interval=step"],
    ["+model@baselines.cslstm=cslstm"], ["trainer.deterministic=warn"], ["callbacks.model_checkpoint.save_last=link"],
    ["data.val_subset=null"], ["seed=${oc.env:NO_SUCH_VARIABLE,3}"], ["trainer.limit_train_batches=0.5"], ["++seed=3"],
    ["model/net/visual_matrix=adaptive", "model.net.visual_matrix.speed_thresholds_kmh=[20,50,80]"],
    # free names that gava_lab.data.sumo.load_scenario validates itself: SUMO vType attributes, driver state
    ["+simulation.vehicles.types.car.attributes.lcAssertive=1.5"],
    ["simulation=imperfect", "+simulation.humans.perception.driverstate.minAwareness=0.2"],
]


@pytest.mark.parametrize("overrides", ACCEPTED, ids=[o[0] for o in ACCEPTED])
def test_documented_overrides_pass_the_checks(overrides):
    check_command_line("train", overrides)


def test_sector_stats_options_are_checked_before_any_data():
    from gava_lab.reporting.sector_stats import check_sample_options

    check_command_line("train", ["+split=val", "+samples=100", "+sample_seed=3"], "sector-stats")
    check_sample_options("val", 100, 3)
    for options, message in [(("foo", 100, 0), r"^split: expected one of train, val, test, got 'foo'$"),
                             (("test", -5, 0), r"^samples: expected an integer >= 1, got -5$"),
                             (("test", 100, -1), r"^sample_seed: expected an integer >= 0, got -1$")]:
        with pytest.raises(ValueError, match=message):
            check_sample_options(*options)


def test_every_committed_campaign_run_and_experiment_passes_the_checks():
    """No false refusal: the overrides each committed campaign runs with, and every experiment."""
    from omegaconf import OmegaConf

    from gava_lab.config import CONF_DIR
    from gava_lab.settings import check_train_settings

    from gava_lab.campaign import searchpath_override

    commands = set()
    for path in sorted((CONF_DIR / "campaign").glob("*.yaml")):
        spec = OmegaConf.to_container(OmegaConf.load(path))
        if not all((CONF_DIR.parent / folder).is_dir() for folder in spec.get("searchpath", [])):
            continue  # reads a study not committed yet (tests/test_sweep.py checks it on a tiny one)
        commands |= {(*spec.get("overrides", []), *searchpath_override(spec), *own) for own in spec["experiments"].values()}
    commands |= {(f"experiment={path.stem}",) for path in (CONF_DIR / "experiment").glob("*.yaml")}
    for overrides in sorted(commands):
        check_train_settings(check_command_line("train", list(overrides)))


UNKNOWN_CHOICES = [
    (["experiment=table2_no_vmm"], r"^experiment=table2_no_vmm: no such config in experiment/; available: gava_sumo, "
                                   r"table1_cslstm, .*table2_no_vm, table2_nvm$"),
    (["model=gava2"], r"^model=gava2: no such config in model/; available: constant_velocity, cslstm, gava, "),
    (["dataset=ngsim2"], r"^dataset=ngsim2: no such config in dataset/; available: highd, mat, "),
    (["+budget=campaing"], r"^budget=campaing: no such config in budget/; available: campaign$"),
    (["model/net/visual_matrix=adaptve"], r"^model/net/visual_matrix=adaptve: no such config in "
                                          r"model/net/visual_matrix/; available: adaptive, learned, uniform$"),
    (["model.net.d_modl=16"], r"^model.net.d_modl: no such setting; check the spelling"),
    (["seed=["], r"^seed=\[: not a valid override \("),
]


@pytest.mark.parametrize("overrides,message", UNKNOWN_CHOICES, ids=[o[0] for o, _ in UNKNOWN_CHOICES])
def test_config_that_does_not_compose_is_one_line(overrides, message):
    from gava_lab.config import composition_error

    assert re.search(message, composition_error("train", overrides) or ""), composition_error("train", overrides)


def test_a_multirun_checks_each_group_choice_of_its_jobs():
    from gava_lab.config import composition_error

    assert composition_error("train", ["-m", "seed=1,2", "experiment=gava_sumo,table2_no_vm"]) is None
    assert composition_error("train", ["-m", "seed=1,2", "experiment=gava_sumo,nope"]).startswith(
        "experiment=nope: no such config in experiment/; available: gava_sumo, ")


def test_command_line_errors_are_one_line_before_anything_runs(tmp_path):
    """The three places a command line is refused: composing, the overrides' values, a command's own options."""
    cases = [(["train", "experiment=nope"], "gava-lab train: error: experiment=nope: no such config in experiment/"),
             (["train", "test=maybe"], "gava-lab train: error: test: expected true or false, got 'maybe'"),
             (["sector-stats", "+split=foo"], "gava-lab sector-stats: error: split: expected one of train, val, test")]
    for args, line in cases:
        result = cli(*args, f"paths.root_dir={tmp_path}", cwd=tmp_path)
        assert result.returncode == 1, result.stderr[-2000:]
        assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith(line), result.stderr[-2000:]
        assert not (tmp_path / "data").exists(), f"{args}: data was simulated or preprocessed"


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
        (["train", "seed=abc"], "train", "seed: expected a number, got 'abc'"),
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
