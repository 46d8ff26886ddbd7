"""The learned visual sector recorded by training (issue 35): its geometry per speed bin logged at
every validation and written into metrics.json for the best checkpoint, drawn by ``gava-lab
curves`` and read by notebook 01 with or without the checkpoint. Tiny runs: a learned one of two
epochs (two validations) and an adaptive one."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from gava_lab.config import compose
from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH, speed_bin_labels
from gava_lab.modules.vision import (
    SECTOR_QUANTITIES,
    AdaptiveVisualMatrix,
    LearnedVisualMatrix,
    parse_sector_metric_key,
    sector_geometry,
    sector_metric_key,
)
from gava_lab.reporting import curves, runinfo, sector_seeds
from gava_lab.runs import RunDir, load_run
from gava_lab.train import train
from helpers import TINY_GAVA

BIN_SPEEDS_KMH = [15.0, 45.0, 75.0, 105.0]  # the representative speeds of the default bins
NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def test_sector_metric_names_read_back() -> None:
    for quantity in SECTOR_QUANTITIES:
        for speed in (7.5, 45.0, 105.0):
            assert parse_sector_metric_key(sector_metric_key(quantity, speed)) == (quantity, speed)
    for other in ("val/rmse_5s", "sector/other_m/45kmh", "sector/central_radius_m/45", "sector/central_radius_m/xkmh"):
        assert parse_sector_metric_key(other) is None


def test_sector_geometry_is_the_modules_sector_at_each_bins_speed() -> None:
    adaptive = sector_geometry(AdaptiveVisualMatrix())
    assert [r["speed_bin"] for r in adaptive] == speed_bin_labels(DEFAULT_SPEED_THRESHOLDS_KMH)
    assert [r["speed_kmh"] for r in adaptive] == BIN_SPEEDS_KMH
    assert [r["central_radius_m"] for r in adaptive] == [30.0, 50.0, 70.0, 90.0]
    assert [r["fringe_half_angle_deg"] for r in adaptive] == [120.0, 105.0, 90.0, 75.0]
    learned = LearnedVisualMatrix(knot_speeds_kmh=(10.0, 100.0), central_radii_m=(20.0, 110.0),
                                  central_half_angles_deg=(100.0, 40.0))
    rows = sector_geometry(learned)
    # linear between the knots: 45 km/h is 35/90 of the way from 10 to 100 km/h
    assert rows[1]["central_radius_m"] == pytest.approx(20.0 + 90.0 * 35 / 90, abs=1e-3)
    assert rows[1]["central_half_angle_deg"] == pytest.approx(100.0 - 60.0 * 35 / 90, abs=1e-3)
    assert rows[0]["fringe_half_angle_deg"] == pytest.approx(min(rows[0]["central_half_angle_deg"] + 30, 180))
    assert rows[3]["fringe_radius_m"] == pytest.approx(1.5 * rows[3]["central_radius_m"])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """{"learned": run dir, "adaptive": run dir, "home": their root (data/ holds the store)},
    trained on the tiny simulation."""
    home = tmp_path_factory.mktemp("sector_runs")
    out = {"home": home}
    for name, overrides in (("learned", ["experiment=table2_learned_vm", "trainer.max_epochs=2"]),
                            ("adaptive", ["experiment=table1_gava"])):
        out[name] = home / "logs" / name
        train(compose("train", [*TINY_GAVA, *overrides, f"paths.root_dir={home}", f"paths.output_dir={out[name]}"]))
    return out


def _metrics(run):
    return json.loads((run / "metrics.json").read_text())


def _sector_keys(mapping) -> set[str]:
    return {k for k in mapping if parse_sector_metric_key(k) is not None}


@pytest.mark.slow  # trains tiny runs
def test_a_learned_run_logs_its_sector_at_every_validation(runs) -> None:
    every = {sector_metric_key(q, s) for q in SECTOR_QUANTITIES for s in BIN_SPEEDS_KMH}
    history = _metrics(runs["learned"])["validation_history"]
    assert len(history) == 2 and all(_sector_keys(entry) == every for entry in history)
    logged = curves.sector_over_training(curves.read_curves(runs["learned"]))
    assert len(logged) == 2 * len(BIN_SPEEDS_KMH) and not logged[list(SECTOR_QUANTITIES)].isna().any().any()
    # the CSV log and the history hold the same numbers, validation by validation
    from_history = runinfo.learned_sector_history(runs["learned"])
    np.testing.assert_allclose(logged[list(SECTOR_QUANTITIES)], from_history[list(SECTOR_QUANTITIES)], rtol=1e-6)
    # training moved the sector between the two validations, so the numbers tell the weights apart
    first, second = ({k: v for k, v in entry.items() if k in every} for entry in history)
    assert any(abs(first[k] - second[k]) > 1e-3 for k in every)


@pytest.mark.slow  # trains tiny runs
def test_the_recorded_sector_is_the_tested_checkpoints(runs) -> None:
    record = _metrics(runs["learned"])
    rows = record["learned_sector"]
    assert [r["speed_bin"] for r in rows] == speed_bin_labels(DEFAULT_SPEED_THRESHOLDS_KMH)
    model, _ = load_run(runs["learned"])  # the best checkpoint, the tested one
    vm = model.learned_visual_matrix()
    with torch.no_grad():
        radius, angle = vm.sector(torch.tensor(BIN_SPEEDS_KMH) / 3.6)
    expected = pd.DataFrame({"speed_kmh": BIN_SPEEDS_KMH, "central_radius_m": radius.numpy(),
                             "central_half_angle_deg": angle.numpy(),
                             "fringe_radius_m": radius.numpy() * vm.fringe_radius_factor,
                             "fringe_half_angle_deg": np.minimum(angle.numpy() + vm.fringe_extra_half_angle_deg, 180)})
    recorded = pd.DataFrame(rows)
    np.testing.assert_allclose(recorded[expected.columns], expected, rtol=1e-6)
    # the sector moved off its start, so a record of the initial module would not pass
    initial = pd.DataFrame(sector_geometry(LearnedVisualMatrix()))
    assert not np.allclose(recorded["central_half_angle_deg"], initial["central_half_angle_deg"], atol=1e-4)
    # and it is the sector of the validation that chose the checkpoint
    chosen = record["validation"]
    assert record["tested"]["global_step"] == chosen["step"]
    for row in rows:
        for q in SECTOR_QUANTITIES:
            assert chosen[sector_metric_key(q, row["speed_kmh"])] == pytest.approx(row[q], rel=1e-6)


@pytest.mark.slow  # trains tiny runs
def test_a_run_with_the_hand_set_sector_records_no_sector(runs) -> None:
    record = _metrics(runs["adaptive"])
    assert "learned_sector" not in record and RunDir(runs["adaptive"]).learned_sector is None
    assert record["validation_history"] and not any(_sector_keys(entry) for entry in record["validation_history"])
    assert not _sector_keys(curves.read_curves(runs["adaptive"]).columns)
    assert len(runinfo.learned_sector_history(runs["adaptive"])) == 0


@pytest.mark.slow  # trains tiny runs
def test_curves_draw_the_learned_sector_panels(runs, tmp_path, capsys) -> None:
    def sector_axes(fig):
        return [ax for ax in fig.axes if ax.get_title().startswith("learned sector")]

    radius_ax, angle_ax = sector_axes(curves.run_figure(runs["learned"]))
    last = curves.sector_table([runs["learned"]])
    assert len(last) == len(BIN_SPEEDS_KMH)
    drawn = {float(line.get_label().split()[0]): line.get_ydata()[-1] for line in radius_ax.get_lines()}
    assert drawn == pytest.approx(dict(zip(last["speed_kmh"], last["central_radius_m"])))
    assert [line.get_ydata()[-1] for line in angle_ax.get_lines()] == pytest.approx(
        last["central_half_angle_deg"].tolist())
    assert sector_axes(curves.run_figure(runs["adaptive"])) == []
    assert len(curves.sector_table([runs["adaptive"]])) == 0

    curves.main([str(runs["learned"]), str(runs["adaptive"]), "--out", str(tmp_path / "c.png"), "--table"])
    printed = capsys.readouterr().out
    assert "learned sector at the last validation" in printed
    assert f"| {last['central_radius_m'].iloc[-1]:.2f} |" in printed
    curves.main([str(runs["adaptive"]), "--out", str(tmp_path / "a.png"), "--table"])
    assert "learned sector" not in capsys.readouterr().out


@pytest.mark.slow  # trains tiny runs
def test_the_sector_is_read_from_the_checkpoint_else_from_the_record(runs, tmp_path) -> None:
    table, vm = runinfo.learned_sector(runs["learned"])
    assert vm is not None
    pd.testing.assert_frame_equal(table, pd.DataFrame(sector_geometry(vm)))
    copy = tmp_path / "logs" / "no_checkpoint"
    shutil.copytree(runs["learned"], copy, ignore=shutil.ignore_patterns("checkpoints"))
    assert runinfo.newest_learned_run([tmp_path / "logs"]) == copy
    from_record, none = runinfo.learned_sector(copy)
    assert none is None
    np.testing.assert_allclose(from_record[list(SECTOR_QUANTITIES)], table[list(SECTOR_QUANTITIES)], rtol=1e-6)
    (copy / "metrics.json").write_text(json.dumps({k: v for k, v in _metrics(copy).items() if k != "learned_sector"}))
    assert runinfo.newest_learned_run([tmp_path / "logs"]) is None
    with pytest.raises(FileNotFoundError, match="learned_sector"):
        runinfo.learned_sector(copy)


@pytest.mark.slow  # trains tiny runs and executes a notebook
def test_notebook_01_draws_a_learned_run_without_its_checkpoint(runs, tmp_path) -> None:
    from gava_lab.reporting.notebooks import run_notebook

    copy = tmp_path / "logs" / "no_checkpoint"
    shutil.copytree(runs["learned"], copy, ignore=shutil.ignore_patterns("checkpoints"))
    out = tmp_path / "out"
    run_notebook(NOTEBOOKS / "01_visual_sector.py",
                 {"RESULTS_ROOT": str(tmp_path / "logs"), "DATA_DIR": str(runs["home"] / "data"), "OUT_DIR": str(out),
                  "QUICK": True}, tmp_path / "01.ipynb")
    written = json.loads((out / "01_visual_sector_manifest.json").read_text())["written"]
    assert {"fig1_learned_sector.csv", "fig1_learned_sector_training.png", "fig1_sector_vs_speed.png"} <= set(written)
    shown = pd.read_csv(out / "fig1_learned_sector.csv")
    recorded = pd.DataFrame(_metrics(runs["learned"])["learned_sector"])
    np.testing.assert_allclose(shown[list(SECTOR_QUANTITIES)], recorded[list(SECTOR_QUANTITIES)], rtol=1e-9)
    over_training = pd.read_csv(out / "fig1_learned_sector_training.csv")
    assert len(over_training) == 2 * len(BIN_SPEEDS_KMH)


def _fake_learned_run(root: Path, seed: int, radius_shift: float, angle_shift: float, record: bool = True) -> Path:
    """A finished learned-sector run's records (config and metrics.json) without training: its
    sector is the initial one moved by the given shifts."""
    import yaml

    run = root / f"seed{seed}"
    run.mkdir(parents=True)
    vm_config = {"_target_": sector_seeds.LEARNED_VISUAL_MATRIX, "central_radii_m": [30.0, 50.0, 70.0, 90.0]}
    (run / "config.yaml").write_text(yaml.safe_dump({"seed": seed, "model": {"net": {"visual_matrix": vm_config}}}))
    sector = pd.DataFrame(sector_geometry(LearnedVisualMatrix()))
    sector["central_radius_m"] += radius_shift
    sector["central_half_angle_deg"] += angle_shift
    metrics = {"test": {}, **({"learned_sector": sector.to_dict("records")} if record else {})}
    (run / "metrics.json").write_text(json.dumps(metrics))
    return run


def test_the_learned_sector_across_seeds_says_whether_it_moved_beyond_their_spread(tmp_path) -> None:
    # every seed's radius grew by 10 +- 0.5 m while the half-angles scattered around their start
    moved = [_fake_learned_run(tmp_path / "a", k, radius_shift=10 + d, angle_shift=a)
             for k, d, a in ((1, -0.5, -8.0), (2, 0.0, 1.0), (3, 0.5, 7.0))]
    table = sector_seeds.learned_sector_across_seeds(moved)
    initial = pd.DataFrame(sector_geometry(LearnedVisualMatrix()))
    radius = table[table["quantity"] == "central_radius_m"].reset_index(drop=True)
    angle = table[table["quantity"] == "central_half_angle_deg"].reset_index(drop=True)
    assert len(radius) == len(angle) == len(initial)
    np.testing.assert_allclose(radius["initial"], initial["central_radius_m"])
    np.testing.assert_allclose(radius["shift"], 10.0, atol=1e-9)
    np.testing.assert_allclose(radius["sd"], 0.5, atol=1e-9)
    half = 4.302653 * 0.5 / np.sqrt(3)  # t(0.975, 2 dof) * sd / sqrt(n)
    np.testing.assert_allclose(radius["shift_high"] - radius["shift"], half, rtol=1e-5)
    assert set(radius["verdict"]) == {sector_seeds.MOVED}
    np.testing.assert_allclose(angle["shift"], 0.0, atol=1e-9)
    assert set(angle["verdict"]) == {sector_seeds.WITHIN_SPREAD}
    assert {"seed1", "seed2", "seed3"} <= set(table.columns)
    # a seed still training (no metrics.json yet) is not one of the experiment's finished seeds
    (tmp_path / "a" / "seed4").mkdir()
    assert sector_seeds.learned_seeds_beside(moved[1]) == moved


def test_the_learned_sector_across_seeds_refuses_what_it_cannot_compare(tmp_path) -> None:
    one = _fake_learned_run(tmp_path / "a", 1, 0.0, 0.0)
    with pytest.raises(ValueError, match="at least two"):
        sector_seeds.learned_sector_across_seeds([one])
    unfinished = _fake_learned_run(tmp_path / "b", 2, 0.0, 0.0, record=False)
    with pytest.raises(FileNotFoundError, match="learned_sector"):
        sector_seeds.learned_sector_across_seeds([one, unfinished])
    other_start = _fake_learned_run(tmp_path / "c", 3, 0.0, 0.0)
    config = (other_start / "config.yaml").read_text().replace("- 30.0", "- 40.0")
    (other_start / "config.yaml").write_text(config)
    with pytest.raises(ValueError, match="another sector"):
        sector_seeds.learned_sector_across_seeds([one, other_start])


def test_curves_table_prints_the_learned_sector_across_seeds(tmp_path, capsys) -> None:
    seeds = [_fake_learned_run(tmp_path / "learned_vm", k, radius_shift=10 + d, angle_shift=0.0)
             for k, d in ((1, -0.5), (2, 0.0), (3, 0.5))]
    for run in seeds:  # a validation log, for the curves themselves
        (run / "csv" / "version_0").mkdir(parents=True)
        (run / "csv" / "version_0" / "metrics.csv").write_text("step,val/rmse_5s\n500,6.0\n1000,5.5\n")
    curves.main([*map(str, seeds), "--out", str(tmp_path / "c.png"), "--table"])
    printed = capsys.readouterr().out
    assert "learned sector across seeds (best checkpoints of 3 runs" in printed
    assert printed.count(f"| {sector_seeds.MOVED} |") == len(BIN_SPEEDS_KMH)  # the radii, each bin's
    assert printed.count(f"| {sector_seeds.WITHIN_SPREAD} |") == len(BIN_SPEEDS_KMH)  # the half-angles
    curves.main([str(seeds[0]), "--out", str(tmp_path / "one.png"), "--table"])
    assert "across seeds" not in capsys.readouterr().out
