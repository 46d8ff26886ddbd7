"""``gava-lab campaign``: fixed run directories, skip what is done, resume what is not, refuse to
redo a run whose config changed, and ``ckpt_path=auto``/``test=false`` underneath."""

from __future__ import annotations

import fcntl
import json
import re
import subprocess
from pathlib import Path

import pytest
import yaml

from gava_lab.campaign import (LOCK_FILE, PROVENANCE_FILE, CampaignRun, adopt_checkpoints, campaign_runs, changed_keys,
                               load_campaign, reproduction_table, run_state)
from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt
from gava_lab.resume import resolve_ckpt_path
from gava_lab.runs import LAST_CHECKPOINT
from helpers import run_cli


def write_campaign(path: Path, root: Path, overrides: list[str], seeds=(1, 2)) -> Path:
    path.write_text(yaml.safe_dump({"root": str(root), "seeds": list(seeds), "overrides": overrides,
                                    "experiments": {"gava": ["experiment=table1_gava"],
                                                    "no_vm": ["experiment=table2_no_vm"]}}))
    return path


def test_runs_are_fixed_directories_seeds_outermost(tmp_path) -> None:
    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", ["trainer.max_epochs=2"])))
    runs = campaign_runs(spec)
    assert [r.label for r in runs] == ["gava/seed1", "no_vm/seed1", "gava/seed2", "no_vm/seed2"]
    assert runs[2].run_dir == tmp_path / "out" / "gava" / "seed2"
    assert runs[0].overrides[-3:] == ("seed=1", f"hydra.run.dir={runs[0].run_dir}", "ckpt_path=auto")
    assert all(run_state(r) == ("pending", None) for r in runs)


def test_only_narrows_the_campaign_to_some_experiments(tmp_path) -> None:
    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", [], seeds=(1, 2, 3))))
    assert [r.label for r in campaign_runs(spec, ["no_*"])] == ["no_vm/seed1", "no_vm/seed2", "no_vm/seed3"]
    assert len(campaign_runs(spec, ["gava", "no_vm"])) == 6
    with pytest.raises(ValueError, match="--only 'pairwise' matches no experiment; experiments: gava, no_vm"):
        campaign_runs(spec, ["pairwise"])


def test_seeds_and_a_root_narrow_and_move_the_runs(tmp_path) -> None:
    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", [], seeds=(1, 2, 3))))
    runs = campaign_runs(spec, ["gava"], [1, 3], root=tmp_path / "again")
    assert [r.label for r in runs] == ["gava/seed1", "gava/seed3"]
    assert runs[1].run_dir == tmp_path / "again" / "gava" / "seed3"
    assert f"hydra.run.dir={runs[1].run_dir}" in runs[1].overrides
    with pytest.raises(ValueError, match="--seeds 4 is not a seed of the campaign; seeds: 1, 2, 3"):
        campaign_runs(spec, seeds=[4])


def _finished(run_dir: Path, rmse_5s: float, step: int) -> None:
    run_dir.mkdir(parents=True)
    (run_dir / "metrics.json").write_text(json.dumps({
        "model": "GAVA", "tested": {"global_step": step},
        "models": {"GAVA": {"rmse_1s": 0.41, "rmse_5s": rmse_5s, "rmse_steps": [0.1]},
                   "constant velocity": {"rmse_1s": 0.57, "rmse_5s": 7.4}}}))


def test_the_reproduction_table_sets_each_rerun_beside_the_campaign_s_own_run(tmp_path) -> None:
    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", [], seeds=(1, 2))))
    again = campaign_runs(spec, seeds=[1], root=tmp_path / "again")
    _finished(tmp_path / "out" / "gava" / "seed1", 5.44, 1500)
    _finished(tmp_path / "again" / "gava" / "seed1", 5.44, 1500)
    _finished(tmp_path / "out" / "no_vm" / "seed1", 5.48, 2000)
    _finished(tmp_path / "again" / "no_vm" / "seed1", 5.5, 1500)
    lines = reproduction_table(spec, again).splitlines()[1:]
    assert lines[0].split()[0] == "gava/seed1" and lines[0].endswith("tested step 1500 -> 1500: identical")
    assert "5s 5.480 -> 5.500" in lines[1] and lines[1].endswith("tested step 2000 -> 1500: largest difference 0.0200 m")
    (tmp_path / "again" / "no_vm" / "seed1" / "metrics.json").unlink()
    assert reproduction_table(spec, again).splitlines()[2].split()[-2:] == ["not", "finished"]


def test_a_reproduction_gives_its_checkpoint_only_to_a_run_it_equals(tmp_path) -> None:
    import torch

    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", [], seeds=(1,))))
    again = campaign_runs(spec, root=tmp_path / "again")
    record = {"model": "GAVA", "models": {"GAVA": {"rmse_5s": 5.44}}, "validation_history": [{"step": 500, "v": 6.1}],
              "git": {"commit": "a"}}
    for exp, history in (("gava", record["validation_history"]), ("no_vm", [{"step": 500, "v": 6.2}])):
        (tmp_path / "out" / exp / "seed1").mkdir(parents=True)
        (tmp_path / "out" / exp / "seed1" / "metrics.json").write_text(json.dumps(record))
        rerun = tmp_path / "again" / exp / "seed1"
        (rerun / "checkpoints").mkdir(parents=True)
        (rerun / "metrics.json").write_text(json.dumps({**record, "validation_history": history, "git": {"commit": "b"}}))
        torch.save({"state_dict": {"w": torch.ones(2)}, "global_step": 500, "optimizer_states": [{"m": 1}]},
                   rerun / "checkpoints" / "best.ckpt")
    lines = adopt_checkpoints(spec, again).splitlines()
    assert lines[0].split()[1:] == ["checkpoint", "adopted"]
    assert lines[1].endswith("not adopted: validation_history differ")
    adopted = torch.load(tmp_path / "out" / "gava" / "seed1" / "checkpoints" / "best.ckpt", weights_only=True)
    assert set(adopted) == {"state_dict", "global_step"}  # slim: no optimizer state
    provenance = json.loads((tmp_path / "out" / "gava" / "seed1" / PROVENANCE_FILE).read_text())
    assert provenance["metrics_equal"] and provenance["validation_history_equal"] and provenance["differing_keys"] == ["git"]
    assert "hydra.run.dir=<another run dir>" in provenance["command"]
    assert not (tmp_path / "out" / "no_vm" / "seed1" / "checkpoints").exists()
    assert adopt_checkpoints(spec, again).splitlines()[0].endswith("already holds a checkpoint")


def test_a_committed_history_cut_at_its_tested_step_agrees_with_the_full_one_it_began() -> None:
    from gava_lab.campaign import _cut_at_tested_step

    full = {"tested": {"global_step": 1000}, "validation_history": [{"step": 500}, {"step": 1000}, {"step": 1500}]}
    cut = {**full, "validation_history": full["validation_history"][:2]}
    assert _cut_at_tested_step(cut, full)
    assert not _cut_at_tested_step({**cut, "validation_history": full["validation_history"][:1]}, full)  # not its step
    assert not _cut_at_tested_step({**cut, "validation_history": [{"step": 500, "v": 1}, {"step": 1000}]}, full)


def test_bad_campaign_files_are_named(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="known campaigns: .*recipe_screen"):
        load_campaign("no_such_campaign")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"root": "x", "seeds": [], "experiments": {"a": []}}))
    with pytest.raises(ValueError, match="bad.yaml: 'seeds' must be a non-empty list"):
        load_campaign(str(path))


def test_a_locked_run_is_running_and_not_started_twice(tmp_path) -> None:
    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", [], seeds=[1])))
    run = campaign_runs(spec)[0]
    run.run_dir.mkdir(parents=True)
    with (run.run_dir / LOCK_FILE).open("a") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert run_state(run)[0] == "running"
        from gava_lab.campaign import execute

        assert execute(run) == 0 and not (run.run_dir / "campaign.log").exists()
    assert run_state(run)[0] == "pending"


def test_config_differences_name_the_keys() -> None:
    from gava_lab.run_settings import config_differences

    saved = {"model": {"lr": 1, "loss": {"a": 1}}, "seed": 1}
    assert config_differences(saved, saved) == []
    assert [d.key for d in config_differences(saved, {"model": {"lr": 2, "loss": {"a": 1, "b": 0}}, "seed": 1})] == \
        ["model.loss.b", "model.lr"]


def finished_gava_run(tmp_path: Path, overrides: list[str]) -> CampaignRun:
    """The gava run of a one-seed campaign with ``overrides``, recorded as finished: the resolved
    config that ``gava-lab train`` writes for it (ckpt_path=auto, its directory as output) and a
    metrics.json."""
    from omegaconf import OmegaConf

    from gava_lab.config import compose

    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", overrides, seeds=[1])))
    run = campaign_runs(spec)[0]
    setting = [o for o in run.overrides if not o.startswith(("hydra.", "ckpt_path="))]
    cfg = compose("train", [*setting, f"paths.output_dir={run.run_dir}", "ckpt_path=auto"])
    run.run_dir.mkdir(parents=True)
    (run.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    (run.run_dir / "metrics.json").write_text(json.dumps({"global_step": 2}))
    return run


def campaign_now(tmp_path: Path, overrides: list[str]) -> CampaignRun:
    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", overrides, seeds=[1])))
    return campaign_runs(spec)[0]


BASE = ["+debug=tiny", "model.net.d_model=16"]


# one change per section that shapes a run, and the key it is reported under
SECTION_CHANGES = [
    ("trainer.max_epochs=3", "trainer.max_epochs"),
    ("trainer.limit_test_batches=5", "trainer.limit_test_batches"),
    ("model.net.d_model=32", "model.net.d_model"),
    ("data.batch_size=8", "data.batch_size"),
    ("dataset.name=sumo_b", "dataset.name"),
    ("preprocessing.t_h=20", "preprocessing.t_h"),
    ("simulation.vehicles.av_penetration=0.6", "simulation.vehicles.av_penetration"),
    ("test=false", "test"),
    ("metrics.min_k=3", "metrics.min_k"),
    ("baselines.constant_velocity.net.window=3", "baselines.constant_velocity.net.window"),
    ("callbacks.early_stopping.patience=2", "callbacks.early_stopping.patience"),
    ("callbacks.model_checkpoint.monitor=val/nll", "callbacks.model_checkpoint.monitor"),
    ("task_name=other", "task_name"),
]


@pytest.mark.parametrize(("change", "key"), SECTION_CHANGES, ids=[key for _, key in SECTION_CHANGES])
def test_a_change_of_any_section_marks_a_finished_run_changed(tmp_path, change, key) -> None:
    run = finished_gava_run(tmp_path, [*BASE, f"paths.root_dir={tmp_path}"])
    assert run_state(run) == ("done", 2)
    now = campaign_now(tmp_path, [*BASE, f"paths.root_dir={tmp_path}", change])
    assert run_state(now)[0] == "changed"
    assert changed_keys(now) == [key]  # a copy of it elsewhere (dataset.simulation, model.metrics) not named


def test_a_changed_seed_in_the_record_is_changed(tmp_path) -> None:
    run = finished_gava_run(tmp_path, BASE)
    record = run.run_dir / "config.yaml"
    record.write_text(record.read_text().replace("\nseed: 1\n", "\nseed: 2\n"))
    assert changed_keys(run) == ["seed"]


@pytest.mark.parametrize("change", ["paths.log_dir=elsewhere", "callbacks.progress_bar.refresh_rate=5",
                                    "callbacks.last_checkpoint.every_n_train_steps=50", "report.row=other",
                                    "logger.csv.name=other"])
def test_paths_logs_and_resume_points_are_no_change(tmp_path, change) -> None:
    finished_gava_run(tmp_path, [*BASE, f"paths.root_dir={tmp_path}"])
    assert run_state(campaign_now(tmp_path, [*BASE, f"paths.root_dir={tmp_path}", change]))[0] == "done"


def test_a_run_made_portable_is_still_done(tmp_path) -> None:
    from gava_lab.runs import make_portable

    run = finished_gava_run(tmp_path, [*BASE, f"paths.root_dir={tmp_path}"])
    assert make_portable(run.run_dir, tmp_path) == [run.run_dir / "config.yaml"]
    assert str(tmp_path) not in (run.run_dir / "config.yaml").read_text()
    assert run_state(run)[0] == "done"
    assert changed_keys(campaign_now(tmp_path, [*BASE, f"paths.root_dir={tmp_path}", "trainer.max_epochs=2"])) == \
        ["trainer.max_epochs"]


def test_ckpt_path_auto(tmp_path) -> None:
    assert resolve_ckpt_path("auto", tmp_path) is None
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / LAST_CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError):
        resolve_ckpt_path("auto", tmp_path)  # a broken resume point is an error, not a fresh start


@pytest.mark.slow
def test_campaign_trains_skips_and_refuses_changed_runs(tmp_path) -> None:
    write_ngsim_txt(synthetic_ngsim(n_vehicles=60, track_frames=200, seed=3), tmp_path / "synthetic.txt")
    overrides = ["dataset=ngsim", f"dataset.paths=[{tmp_path / 'synthetic.txt'}]", "trainer.max_epochs=1",
                 "trainer.limit_train_batches=3", "trainer.limit_test_batches=2", "data.batch_size=16",
                 "data.eval_batch_size=64", "data.val_subset=128", "model.net.d_model=16",
                 "callbacks.progress_bar.refresh_rate=0", f"paths.root_dir={tmp_path}"]
    campaign = write_campaign(tmp_path / "c.yaml", tmp_path / "out", [*overrides, "test=false"], seeds=[1])

    def run(*flags: str) -> subprocess.CompletedProcess:
        return run_cli("campaign", campaign, *flags)

    first = run("--workers", "2")
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert "2 of 2 runs to do" in first.stdout
    for exp in ("gava", "no_vm"):
        metrics = json.loads((tmp_path / "out" / exp / "seed1" / "metrics.json").read_text())
        assert metrics["global_step"] == 3 and metrics["compute"]["threads"] == 1
        assert metrics["models"] == {} and metrics["tested"] is None  # test=false: no test split read
        assert metrics["validation_history"] and "val/lat_bacc" in metrics["validation_history"][-1]
    assert re.search(r"^# .* exit 0 after [0-9.]+ min$", (tmp_path / "out" / "gava" / "seed1" / "campaign.log").read_text(), re.M)
    again = run()
    assert again.returncode == 0 and "0 of 2 runs to do" in again.stdout
    status = run("--status")
    assert "2 done" in status.stdout and "h left" in status.stdout
    write_campaign(campaign, tmp_path / "out", [*overrides, "test=false", "model.optimizer.lr=0.01"], seeds=[1])
    changed = run("--status")
    assert "2 changed" in changed.stdout and "differs in model.optimizer.lr" in changed.stdout
    assert "0 of 2 runs to do" in run("--dry-run").stdout


def test_dirty_means_the_code_not_the_results(tmp_path) -> None:
    from gava_lab.record import git_state

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    git("init", "-q")
    for name in ("src/code.py", "results/run/metrics.json"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("0\n")
    git("add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x")
    assert git_state(tmp_path / "src")["dirty"] is False
    (tmp_path / "results" / "run" / "metrics.json").write_text("1\n")  # a campaign run writing
    assert git_state(tmp_path / "src")["dirty"] is False
    (tmp_path / "src" / "code.py").write_text("1\n")
    assert git_state(tmp_path / "src")["dirty"] is True


ABSOLUTE_PATH = re.compile(r"""(?:^|[\s"'=(\[,]|file://)(/[\w.-]+/[\w./-]*)""", re.MULTILINE)


def test_make_portable_leaves_no_path_of_the_machine(tmp_path) -> None:
    import torch

    from gava_lab.runs import RunDir, make_portable

    root = tmp_path / "checkout"
    store = root / "data" / "cache" / "sumo-0"
    store.mkdir(parents=True)
    run = root / "results" / "c" / "gava" / "seed1"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text(f"paths:\n  root_dir: {root}\n  output_dir: {run}\nmodel: {{}}\n")
    (run / "metrics.json").write_text(json.dumps({"store_dir": str(store), "store_from_root": "data/cache/sumo-0"}))
    (run / "train.log").write_text(f"run directory: {run}\n{root}/.venv/lib/x.py:1: warning\n")
    binary = b"\0\1" + str(root).encode()
    (run / "events.bin").write_bytes(binary)
    slim = {"state_dict": {"w": torch.ones(2)}, "hyper_parameters": {"cfg": {"dir": str(run), "n": 3}}}
    torch.save(slim, run / "checkpoints" / "best.ckpt")
    full = {**slim, "optimizer_states": [{}]}
    torch.save(full, run / "checkpoints" / "last.ckpt")

    changed = make_portable(run, root)
    assert sorted(p.name for p in changed) == ["best.ckpt", "config.yaml", "metrics.json", "train.log"]
    for name in ("config.yaml", "metrics.json", "train.log"):
        text = (run / name).read_text()
        assert str(root) not in text and not ABSOLUTE_PATH.findall(text), text
    assert yaml.safe_load((run / "config.yaml").read_text())["paths"] == {"root_dir": ".", "output_dir": "results/c/gava/seed1"}
    assert (run / "train.log").read_text() == "run directory: results/c/gava/seed1\n.venv/lib/x.py:1: warning\n"
    assert (run / "events.bin").read_bytes() == binary  # binary files as they were
    loaded = torch.load(run / "checkpoints" / "best.ckpt", weights_only=True)
    assert loaded["hyper_parameters"] == {"cfg": {"dir": "results/c/gava/seed1", "n": 3}}
    assert torch.equal(loaded["state_dict"]["w"], torch.ones(2))
    assert str(root) in repr(torch.load(run / "checkpoints" / "last.ckpt", weights_only=True))  # the resume point
    assert RunDir(run).store_dir.resolve() == store.resolve()  # still found, from the run's parents
    assert make_portable(run, root) == []


def test_committed_runs_name_no_path_of_a_machine() -> None:
    from gava_lab.campaign import REPO_ROOT

    listed = subprocess.run(["git", "-C", str(REPO_ROOT), "ls-files", "-z", "results"], capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    found = {}
    for name in filter(None, listed.stdout.split("\0")):
        try:
            text = (REPO_ROOT / name).read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        if name.endswith(".yaml"):  # a Hydra defaults entry (`- /experiment/gava_sumo`) names a config group, not a file
            text = re.sub(r"(?m)^\s*-\s*/[\w/]+\s*$", "", text)
        if "\0" not in text and (paths := ABSOLUTE_PATH.findall(text)):
            found[name] = paths[:3]
    assert not found, f"committed run records with absolute paths (gava-lab campaign <name> --portable): {found}"


def test_dry_run_prints_every_run_command_in_full_and_comments_out_the_finished(tmp_path) -> None:
    """``--dry-run`` prints each run's whole command (shared overrides, the experiment's own, seed, directory), the runs still to do
    as plain lines and the others commented out with their state."""
    from gava_lab.campaign import dry_run

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"root": str(tmp_path / "out"), "seeds": [1, 2], "overrides": ["+budget=campaign"],
                                    "experiments": {"stdan": ["experiment=table1_stdan", "model.scheduler.gamma=0.91"]}}))
    runs = campaign_runs(load_campaign(str(path)))
    (runs[0].run_dir).mkdir(parents=True)
    (runs[0].run_dir / "metrics.json").write_text('{"global_step": 2000}')  # seed 1 finished
    lines = dry_run(runs, cwd=tmp_path).splitlines()
    assert lines[0].startswith("# stdan/seed1 ") and lines[0].endswith(
        ": OMP_NUM_THREADS=1 gava-lab train +budget=campaign experiment=table1_stdan model.scheduler.gamma=0.91 "
        "seed=1 hydra.run.dir=out/stdan/seed1 ckpt_path=auto")
    assert lines[1] == ("OMP_NUM_THREADS=1 gava-lab train +budget=campaign experiment=table1_stdan "
                        "model.scheduler.gamma=0.91 seed=2 hydra.run.dir=out/stdan/seed2 ckpt_path=auto")
    assert lines[2].startswith("# 1 of 2 runs to do")
    assert len(lines) == 3


def test_dry_run_of_the_committed_table1_campaign_prints_every_stdan_run() -> None:
    """The docs point to ``gava-lab campaign table1_core --dry-run --only stdan`` for STDAN's
    committed commands: it must print all three seeds, relative to the checkout."""
    from gava_lab.campaign import REPO_ROOT, dry_run

    spec = load_campaign("table1_core")
    runs = campaign_runs(spec, ["stdan"])
    text = dry_run(runs, cwd=REPO_ROOT)
    own = " ".join(spec["experiments"]["stdan"])
    for seed in spec["seeds"]:
        assert (f"gava-lab train {' '.join(spec['overrides'])} {own} seed={seed} "
                f"hydra.run.dir={spec['root']}/stdan/seed{seed} ckpt_path=auto") in text
    assert str(REPO_ROOT) not in text


def test_one_run_at_the_campaign_budget_is_the_campaigns_run() -> None:
    """The documented single run (``gava-lab train +budget=campaign experiment=table1_stdan
    seed=1``) composes the model and trainer of table1_core's stdan/seed1: a model's recipe at the
    budget (STDAN's learning-rate decay per 500-step epoch) lives in conf/budget/model/, which both
    read, not in the campaign file."""
    from gava_lab.config import compose

    (campaign_run,) = [r for r in campaign_runs(load_campaign("table1_core"), ["stdan"]) if r.seed == 1]
    single = compose("train", ["+budget=campaign", "experiment=table1_stdan", "seed=1"])
    for section in ("model", "trainer", "data", "seed"):
        assert single[section] == campaign_run.config()[section], section
    assert single.model.scheduler.gamma == 0.91  # not the exponential schedule's 0.6 per epoch
    assert compose("train", ["experiment=table1_stdan"]).model.scheduler.gamma == 0.6  # other budgets: as published


def test_an_experiment_changes_the_shared_recipe_only_through_its_own_recipe_file() -> None:
    """The recipe (conf/recipe/) comes after the experiment, so an experiment's own change to it
    is conf/experiment_recipe/<experiment>.yaml, read after the recipe: CS-LSTM (clip 10) clips at
    10 with or without the campaign budget, every other setting as CS-LSTM's, and the other
    experiments keep the recipe's clip of 100."""
    from gava_lab.config import compose

    for budget in ([], ["+budget=campaign"]):
        screened = compose("train", [*budget, "experiment=table1_cslstm_clip10"])
        inherited = compose("train", [*budget, "experiment=table1_cslstm"])
        assert screened.trainer.gradient_clip_val == 10.0 and inherited.trainer.gradient_clip_val == 100.0
        for a, b in ((screened, inherited), (inherited, screened)):
            assert [k for k in a.trainer if k not in b.trainer or a.trainer._get_node(k) != b.trainer._get_node(k)] \
                == ["gradient_clip_val"]
        screened.model.name = inherited.model.name
        assert screened.model == inherited.model
        assert compose("train", [*budget, "experiment=table1_stdan_lr_double"]).trainer.gradient_clip_val == 100.0


def _exported_best(conf: Path) -> Path:
    """An exported best trial of the visual-sector study, as gava-lab sweep writes it."""
    path = conf / "experiment" / "best" / "visual_sector.yaml"
    path.parent.mkdir(parents=True)
    path.write_text("# @package _global_\ndefaults:\n- /experiment/gava_sumo\n- _self_\ntask_name: visual_sector\n"
                    "model:\n  name: GAVA (tuned sector)\n  net:\n    visual_matrix:\n"
                    "      speed_thresholds_kmh: [40, 70, 100]\n")
    return conf


def test_the_sector_confirmation_reads_the_study_s_best_and_pairs_with_table1_core_s_gava(tmp_path) -> None:
    """sector_confirm trains the exported best trial at table1_core's budget and seeds, so that its
    runs differ from table1_core's GAVA runs in the visual sector and the model's name only."""
    from omegaconf import OmegaConf

    from gava_lab.campaign import REPO_ROOT, dry_run

    spec = load_campaign("sector_confirm")
    (folder,) = spec["searchpath"]
    if not (REPO_ROOT / folder).is_dir():  # before the study is committed: refused, naming the folder
        with pytest.raises(FileNotFoundError, match=f"searchpath {re.escape(str(REPO_ROOT / folder))} does not exist"):
            campaign_runs(spec)
    spec["searchpath"] = [str(_exported_best(tmp_path / "conf"))]
    core = load_campaign("table1_core")
    assert spec["seeds"] == core["seeds"] and spec["overrides"] == core["overrides"]
    tuned = {r.seed: r.config() for r in campaign_runs(spec)}
    gava = {r.seed: r.config() for r in campaign_runs(core, ["gava"])}
    assert tuned.keys() == gava.keys()
    for seed, cfg in tuned.items():
        for section in ("trainer", "data", "seed", "test", "simulation", "preprocessing"):
            assert cfg[section] == gava[seed][section], section
        assert cfg.model.name == "GAVA (tuned sector)" and list(cfg.model.net.visual_matrix.speed_thresholds_kmh) == [40, 70, 100]
        model = OmegaConf.to_container(cfg.model, resolve=True)  # a copy: the composed config is cached
        model["name"] = "GAVA"
        model["net"]["visual_matrix"]["speed_thresholds_kmh"] = model["metrics"]["speed_thresholds_kmh"] = [30.0, 60.0, 90.0]
        assert model == OmegaConf.to_container(gava[seed].model, resolve=True)
    shown = dry_run(campaign_runs(spec), cwd=tmp_path)
    assert f"'hydra.searchpath=[file://conf]' experiment=best/visual_sector seed=1" in shown


def test_a_run_that_starts_afresh_clears_an_earlier_attempt_without_a_checkpoint(tmp_path, monkeypatch) -> None:
    import sys

    import torch

    from gava_lab.campaign import execute

    spec = load_campaign(str(write_campaign(tmp_path / "c.yaml", tmp_path / "out", [], seeds=[1])))
    stopped, resumable = campaign_runs(spec)
    monkeypatch.setattr(CampaignRun, "command", lambda self: [sys.executable, "-c", "pass"])
    for run in (stopped, resumable):  # each stopped before it finished: logs of steps 0-1,200
        (run.run_dir / "csv" / "version_0").mkdir(parents=True)
        (run.run_dir / "csv" / "version_0" / "metrics.csv").write_text("step,val/rmse_5s\n1200,6.0\n")
        (run.run_dir / "config.yaml").write_text("seed: 1\n")
        (run.run_dir / "campaign.log").write_text("# an attempt of a week ago\n")
    (resumable.run_dir / "checkpoints").mkdir()
    torch.save({"global_step": 500, "state_dict": {}}, resumable.run_dir / "checkpoints" / LAST_CHECKPOINT)  # one to resume

    assert execute(stopped) == 0
    assert sorted(p.name for p in stopped.run_dir.iterdir()) == [LOCK_FILE, "campaign.log"]
    log = (stopped.run_dir / "campaign.log").read_text()
    assert "a week ago" not in log and "an earlier attempt left no checkpoint to resume; cleared its campaign.log, " \
                                      "config.yaml, csv" in log
    assert execute(resumable) == 0  # its attempt resumes: nothing of it is removed
    assert (resumable.run_dir / "csv" / "version_0" / "metrics.csv").is_file()
    assert (resumable.run_dir / "campaign.log").read_text().startswith("# an attempt of a week ago\n")
    assert "cleared" not in (resumable.run_dir / "campaign.log").read_text()
