"""The gava-lab command line as a user runs it."""


import pytest

from gava_lab.cli import main
from helpers import run_cli


def test_help_lists_commands(capsys):
    main(["--help"])
    out = capsys.readouterr().out
    for command in ("simulate", "preprocess", "train", "eval", "demo"):
        assert command in out


def test_unknown_command_fails(capsys):
    with pytest.raises(SystemExit) as err:
        main(["fly"])
    assert err.value.code == 2
    assert "unknown command 'fly'" in capsys.readouterr().err


def test_preprocess_ngsim_file_prints_summary(tmp_path, ngsim_txt):
    home = tmp_path / "home"
    result = cli("preprocess", "dataset=ngsim", f"dataset.paths=[{ngsim_txt}]", f"paths.root_dir={home}")
    assert result.returncode == 0, result.stderr
    assert "sample store:" in result.stdout and "samples:    train" in result.stdout
    assert (home / "data" / "cache").is_dir()
    runs = list((home / "logs" / "preprocess" / "runs").iterdir())
    assert len(runs) == 1 and (runs[0] / ".hydra" / "config.yaml").is_file()


def test_bad_file_gives_a_clear_error(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    result = cli("preprocess", "dataset=ngsim", f"dataset.paths=[{bad}]", f"paths.root_dir={tmp_path}")
    assert result.returncode != 0
    assert "bad.txt, line 1: expected 18 columns (or 19 with Automation_Type), found 3" in result.stderr


@pytest.mark.slow  # runs SUMO
def test_simulate_and_preprocess_tiny_scenario_end_to_end(tmp_path):
    """The default pipeline on the tiny SUMO scenario: simulate -> NGSIM text -> store -> batches."""
    from gava_lab.config import compose
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.data.pipeline import prepare_store

    home = tmp_path / "home"
    result = cli("preprocess", "simulation=tiny", f"paths.root_dir={home}")
    assert result.returncode == 0, result.stderr
    assert "AV share" in result.stdout
    assert len(list((home / "data" / "sumo").glob("*.txt"))) == 1
    cfg = compose("preprocess", ["simulation=tiny", f"paths.root_dir={home}", "paths.output_dir=."])
    store_dir = prepare_store(cfg, progress=False)  # the cached store of the run above
    assert [p.name for p in (home / "data" / "cache").iterdir() if p.is_dir()] == [store_dir.name]
    batch = next(iter(TrajectoryDataModule(store_dir, batch_size=8).train_dataloader()))
    assert batch["hist"].shape == (8, 16, 4) and batch["automation"].max() <= 2


def cli(*args, env=None, cwd=None):
    return run_cli(*args, timeout=300, env=env, cwd=cwd)


def test_user_mistake_is_one_message_without_traceback_and_in_the_run_log(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    run_dir = tmp_path / "run"
    result = cli("preprocess", "dataset=ngsim", f"dataset.paths=[{bad}]", f"paths.root_dir={tmp_path}",
                 f"hydra.run.dir={run_dir}")
    assert result.returncode == 1
    assert "Traceback" not in result.stderr + result.stdout
    assert result.stderr.strip().splitlines() == [
        f"gava-lab preprocess: error: {bad}, line 1: expected 18 columns (or 19 with Automation_Type), found 3"
    ]
    assert "DataFormatError: " + str(bad) + ", line 1: expected 18 columns" in (run_dir / "preprocess.log").read_text()
    full = cli("preprocess", "dataset=ngsim", f"dataset.paths=[{bad}]", f"paths.root_dir={tmp_path}",
               env={"HYDRA_FULL_ERROR": "1"})
    assert full.returncode != 0 and "Traceback" in full.stderr and "DataFormatError" in full.stderr


def test_unknown_experiment_is_one_line_listing_the_available_ones(tmp_path):
    result = cli("train", "experiment=table2_no_vmm", f"paths.root_dir={tmp_path}")
    assert result.returncode == 1
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("gava-lab train: error: experiment=table2_no_vmm: no such config in experiment/; "
                           "available: gava_sumo, "), line
    assert "table2_no_vm, table2_nvm" in line
    assert not (tmp_path / "data").exists() and not (tmp_path / "logs").exists(), "something ran"


@pytest.mark.slow
def test_missing_mandatory_setting_and_bad_batch_size_name_the_setting(tmp_path, ngsim_txt):
    result = cli("preprocess", "dataset=ngsim", f"paths.root_dir={tmp_path}")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "dataset.paths" in result.stderr
    result = cli("train", "dataset=ngsim", f"dataset.paths=[{ngsim_txt}]", "data.batch_size=-1",
                 f"paths.root_dir={tmp_path}")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == "gava-lab train: error: data.batch_size: expected an integer >= 1, got -1"


def test_dataset_paths_as_a_string_is_one_file(tmp_path, ngsim_txt):
    result = cli("preprocess", "dataset=ngsim", f"dataset.paths={ngsim_txt}", f"paths.root_dir={tmp_path}")
    assert result.returncode == 0, result.stderr
    assert "sample store:" in result.stdout


def test_a_closed_output_pipe_ends_the_command_quietly(monkeypatch):
    import io
    import sys

    from gava_lab.cli import report_user_errors

    def prints_into_a_closed_pipe():
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", io.StringIO())
    with pytest.raises(SystemExit) as ended:
        report_user_errors("campaign", prints_into_a_closed_pipe)()
    assert ended.value.code == 0
