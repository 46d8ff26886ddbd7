"""gava_lab.reporting: the paper's data, the improvement, side-by-side tables, groups, the Fig. 1
and Fig. 3 helpers, outputs and the notebook executor (parameter injection, kernel)."""

import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import nbformat  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
import yaml  # noqa: E402

from gava_lab import results  # noqa: E402
from gava_lab.data import prediction  # noqa: E402
from gava_lab.data.grid import CSLSTM_AREA  # noqa: E402
from helpers import synthetic_batch  # noqa: E402
from gava_lab.modules.vision import AdaptiveVisualMatrix  # noqa: E402
from gava_lab.reporting import compare, groups, notebooks, outputs, paper, runinfo, scenes, sector  # noqa: E402

RMSE = [f"rmse_{s}s" for s in (1, 2, 3, 4, 5)]


# --- the paper's numbers -------------------------------------------------------------------


def test_paper_tables_have_the_papers_shape_and_are_marked_reported():
    t1, t2 = paper.table1(), paper.table2()
    assert t1.groupby("dataset").size().to_dict() == {"NGSIM": 18, "HighD": 13, "MoCAD": 11}
    assert list(t2["model"]) == ["GAVA (-IaM)", "GAVA (-VM)", "GAVA (+NVM)", "GAVA"]
    for frame, citation in ((t1, paper.CITATION_TABLE1), (t2, paper.CITATION_TABLE2)):
        assert set(frame["source"]) == {"reported"} and set(frame["citation"]) == {citation}
        assert not frame.duplicated(["dataset", "model"]).any()
        values = frame[RMSE].to_numpy()
        finite = values[np.isfinite(values)]
        assert (finite > 0).all() and (finite < 10).all()
        # errors grow with the horizon in every printed row
        for row in values:
            row = row[np.isfinite(row)]
            assert (np.diff(row) >= 0).all()
    gava = t1[(t1["dataset"] == "NGSIM") & (t1["model"] == "GAVA")].iloc[0]
    assert [gava[m] for m in RMSE] == [0.40, 0.94, 1.52, 2.24, 3.13]
    drbp = t1[(t1["dataset"] == "HighD") & (t1["model"] == "DRBP")].iloc[0]
    assert math.isnan(drbp["rmse_5s"])  # the paper's '-'
    assert set(paper.claimed_improvements()["dataset"]) == set(paper.PAPER_DATASETS)


# --- improvement and side by side ----------------------------------------------------------


def test_improvement_is_the_relative_reduction_against_the_best_baseline():
    frame = pd.DataFrame({
        "dataset": ["a", "a", "a", "a", "b", "b", "c"],
        "model": ["GAVA", "X", "Y", "Z", "GAVA", "X", "X"],
        "rmse_5s": [2.0, 2.5, 4.0, np.nan, 3.0, 2.0, 1.0],
    })
    out = compare.improvement_over_best_baseline(frame).set_index("dataset")
    assert list(out.index) == ["a", "b"]  # no GAVA row in c
    assert out.loc["a", "best_baseline"] == "X" and out.loc["a", "improvement"] == pytest.approx(0.2)
    assert out.loc["a", "n_baselines"] == 2  # the NaN baseline does not count
    assert out.loc["b", "improvement"] == pytest.approx(-0.5)  # a better baseline: negative
    excluded = compare.improvement_over_best_baseline(frame, exclude=["X"]).set_index("dataset")
    assert excluded.loc["a", "best_baseline"] == "Y" and excluded.loc["a", "improvement"] == pytest.approx(0.5)
    assert pd.isna(excluded.loc["b", "best_baseline"]) and math.isnan(excluded.loc["b", "improvement"])
    with pytest.raises(ValueError, match="several rows"):
        compare.improvement_over_best_baseline(pd.concat([frame, frame]))


def test_improvement_recomputed_from_the_papers_table1():
    out = compare.improvement_over_best_baseline(paper.table1()).set_index("dataset")
    assert out.loc["NGSIM", "best_baseline"] == "STDAN"
    assert out.loc["NGSIM", "improvement"] == pytest.approx((3.67 - 3.13) / 3.67)
    assert out.loc["MoCAD", "improvement"] == pytest.approx((3.32 - 2.91) / 3.32)
    # HighD: MHA-LSTM(+f) reports 1.18 m at 5 s, below GAVA's 1.31 m
    assert out.loc["HighD", "best_baseline"] == "MHA-LSTM(+f)" and out.loc["HighD", "improvement"] < 0


def test_side_by_side_maps_our_datasets_to_the_papers():
    measured = pd.DataFrame({"dataset": ["ngsim_us101", "sumo"], "model": ["GAVA", "GAVA"], "n": [3, 2],
                             **{m: [1.0, 2.0] for m in RMSE}, **{f"{m}_ci95": [0.1, np.nan] for m in RMSE}})
    out = compare.side_by_side(measured, paper.table1())
    assert list(out["paper_dataset"].fillna("-")) == ["NGSIM", "-"]
    assert out.loc[0, "reported_rmse_5s"] == 3.13 and math.isnan(out.loc[1, "reported_rmse_5s"])
    shown = compare.format_side_by_side(out)
    assert shown.loc[0, "5 s ours"] == "1.00 ± 0.10" and shown.loc[0, "5 s paper"] == "3.13"
    assert shown.loc[1, "5 s ours"] == "2.00" and shown.loc[1, "5 s paper"] == "-"


def test_select_runs_by_experiment_pattern_model_and_kind():
    frame = pd.DataFrame({"experiment": ["table1_gava", "table2_no_vm", None, "table1_cslstm"],
                          "model": ["GAVA", "GAVA", "GAVA", "Constant velocity"],
                          "kind": ["trained", "trained", "trained", "baseline"]})
    assert len(compare.select_runs(frame, ["table1_*"])) == 1
    assert len(compare.select_runs(frame, ["table1_*"], kinds=("trained", "baseline"))) == 2
    assert len(compare.select_runs(frame, None, models=["GAVA"])) == 3


# --- groups --------------------------------------------------------------------------------


def _grouped_frame():
    rows = []
    for model, offset in (("GAVA", 0.0), ("GAVA (-VM)", 0.5)):
        for seed in (1, 2):
            row = {"run_dir": f"{model}{seed}", "model": model, "experiment": "e", "dataset": "sumo", "seed": seed,
                   "av_penetration": 0.3, "rmse_5s": 2.0 + offset + seed}
            for label, base in ((">=90 km/h", 3.0), ("<30 km/h", 1.0), ("30-60 km/h", 2.0)):
                row[f"rmse_by_speed/{label}/rmse_5s"] = base + offset * (label == "<30 km/h") + seed
                row[f"rmse_by_speed/{label}/num_samples"] = 10
            row["rmse_by_speed/60-90 km/h/rmse_5s"] = np.nan
            row["rmse_by_speed/60-90 km/h/num_samples"] = 0
            rows.append(row)
    return pd.DataFrame(rows)


def test_group_labels_are_in_speed_order_and_empty_groups_dropped():
    frame = _grouped_frame()
    assert groups.group_labels(frame, groups.SPEED) == ["<30 km/h", "30-60 km/h", "60-90 km/h", ">=90 km/h"]
    long = groups.long_by_group(frame, groups.SPEED, metrics=["rmse_5s"])
    assert set(long["group"]) == {"<30 km/h", "30-60 km/h", ">=90 km/h"} and len(long) == 12
    summary = groups.summarize_by_group(long, by=("model",), metrics=["rmse_5s"])
    row = summary[(summary["model"] == "GAVA") & (summary["group"] == "<30 km/h")].iloc[0]
    # the group's test samples of one run (both seeds test the same split), not their sum
    assert row["rmse_5s"] == pytest.approx(2.5) and row["n"] == 2 and row["num_samples"] == 10


def test_paired_gain_per_group_and_overall():
    frame = _grouped_frame()
    gain = groups.paired_gain(frame, groups.SPEED, metric="rmse_5s").set_index("group")
    assert list(gain.index) == ["<30 km/h", "30-60 km/h", ">=90 km/h"]
    assert gain.loc["<30 km/h", "gain"] == pytest.approx(0.5) and gain.loc["<30 km/h", "pairs"] == 2
    assert gain.loc[">=90 km/h", "gain"] == pytest.approx(0.0)
    overall = groups.paired_gain(frame, None, metric="rmse_5s")
    assert overall["gain"].iloc[0] == pytest.approx(0.5) and overall["group"].iloc[0] == "all"
    with pytest.raises(ValueError, match="several 'GAVA' runs"):
        groups.paired_gain(pd.concat([frame, frame.iloc[:1]]), None, metric="rmse_5s")
    rates = pd.concat([frame.assign(av_penetration=0.6), frame.assign(av_penetration=0.0)], ignore_index=True)
    assert groups.paired_gain(rates, None, metric="rmse_5s")["av_penetration"].tolist() == [0.0, 0.6]


# --- run directories -----------------------------------------------------------------------


def _run(tmp_path, name, overrides, cfg):
    run = tmp_path / name
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    return str(run)


def test_settings_keep_one_comparable_set_of_runs(tmp_path):
    adaptive = {"model": {"net": {"visual_matrix": {"_target_": "gava_lab.modules.vision.AdaptiveVisualMatrix",
                                                    "speed_thresholds_kmh": [30.0, 60.0, 90.0]}}}}
    runs = [
        _run(tmp_path, "a1", ["experiment=table1_gava", "seed=1", "paths.root_dir=/x"], adaptive),
        _run(tmp_path, "a2", ["experiment=table2_no_vm", "seed=1"], {"model": {"net": {"visual_matrix": {
            "_target_": "gava_lab.modules.vision.UniformVisualMatrix"}}}}),
        _run(tmp_path, "b1", ["experiment=table1_gava", "seed=1", "model.net.visual_matrix.speed_thresholds_kmh=[20,50,80]"],
             adaptive),
    ]
    frame = pd.DataFrame({"run_dir": runs, "experiment": ["table1_gava", "table2_no_vm", "table1_gava"],
                          "dataset": ["sumo"] * 3, "av_penetration": [0.6, None, 0.6]})
    kept, left = runinfo.comparable_runs(frame)
    assert list(kept["run_dir"]) == runs[:2] and list(left["run_dir"]) == runs[2:]
    assert set(kept["setting"]) == {""}
    thresholds = runinfo.with_speed_thresholds(frame)
    assert thresholds["thresholds_label"].fillna("-").tolist() == ["30/60/90 km/h", "-", "30/60/90 km/h"]
    shares = runinfo.with_av_penetration(frame)["av_penetration"]
    assert shares.dtype == float and shares[0] == 0.6 and math.isnan(shares[1])


def test_a_table1_row_keeps_its_model_and_leaves_its_variants_out(tmp_path):
    """Table I ignores model overrides across rows (each row is a model), but a row never
    averages GAVA with GAVA at other speed thresholds, even when the variant has more runs."""
    variant = "model.net.visual_matrix.speed_thresholds_kmh=[20,50,80]"
    rows = [("g1", "GAVA", ["experiment=table1_gava", "seed=1"]),
            ("g2", "GAVA", ["experiment=table1_gava", "seed=2"]),
            *((f"v{k}", "GAVA", ["experiment=table1_gava", f"seed={k}", variant]) for k in (1, 2, 3)),
            ("s1", "STDAN", ["experiment=table1_stdan", "seed=1", "model.optimizer.lr=0.002"]),
            ("s2", "STDAN", ["experiment=table1_stdan", "seed=2", "model.optimizer.lr=0.002"])]
    frame = pd.DataFrame({"run_dir": [_run(tmp_path, name, overrides, {}) for name, _, overrides in rows],
                          "model": [model for _, model, _ in rows],
                          "experiment": [overrides[0].partition("=")[2] for _, _, overrides in rows]})
    across, _ = runinfo.comparable_runs(frame, ignore_prefixes=(*runinfo.NOT_A_SETTING_PREFIXES, "model."))
    assert len(across) == 7  # the thresholds are a model override: one setting across rows
    kept, variants = runinfo.one_setting_per_row(across)
    assert [Path(d).name for d in kept["run_dir"]] == ["g1", "g2", "s1", "s2"]
    assert [Path(d).name for d in variants["run_dir"]] == ["v1", "v2", "v3"]
    assert set(variants["setting"]) == {variant}


def test_table1_runs_set_the_published_form_and_other_rates_apart(tmp_path):
    """Table I keeps the default runs; the "as published" ones are found beside them by their one
    extra override; GAVA at another AV penetration is neither."""
    published, rate = "model/output_form=published", "simulation.vehicles.av_penetration=0.6"
    rows = [("g1", "GAVA", ["experiment=table1_gava", "seed=1", "+budget=campaign", "model.net.d_model=16"]),
            ("c1", "CS-LSTM", ["experiment=table1_cslstm", "seed=1", "+budget=campaign"]),
            ("p1", "CS-LSTM", ["experiment=table1_cslstm", "seed=1", "+budget=campaign", published]),
            ("p2", "CS-LSTM", ["experiment=table1_cslstm", "seed=2", published]),  # another budget
            ("m1", "GAVA", ["experiment=table1_gava", "seed=1", "+budget=campaign", rate])]
    frame = pd.DataFrame({"run_dir": [_run(tmp_path, name, overrides, {}) for name, _, overrides in rows],
                          "model": [model for _, model, _ in rows],
                          "experiment": [overrides[0].partition("=")[2] for _, _, overrides in rows]})
    runs, left_out, variants = runinfo.table1_runs(frame)
    assert [Path(d).name for d in runs["run_dir"]] == ["g1", "c1"] and variants.empty
    assert sorted(Path(d).name for d in left_out["run_dir"]) == ["m1", "p1", "p2"]
    assert set(runs["setting"]) == {"+budget=campaign"}  # GAVA's model override is not the table's setting
    found = runinfo.runs_of_variant(left_out, runs["setting"].iloc[0], published)
    assert [Path(d).name for d in found["run_dir"]] == ["p1"]
    assert runinfo.runs_of_variant(left_out.iloc[0:0], "", published).empty


def test_a_figures_default_run_comes_from_the_main_setting(tmp_path):
    """GAVA at 60% AVs has the lowest 5 s RMSE, but Fig. 3 and the explorer default to the best
    GAVA run of the setting the Table I and II runs share; another setting only when that is all."""
    from gava_lab.reporting import explorer

    rate = "simulation.vehicles.av_penetration=0.6"
    rows = [("g1", "GAVA", "table1_gava", [], 5.5), ("g2", "GAVA", "table1_gava", [], 5.4),
            ("s1", "STDAN", "table1_stdan", [], 5.6), ("v1", "GAVA (-VM)", "table2_no_vm", [], 5.45),
            ("m1", "GAVA", "table1_gava", [rate], 5.2), ("m2", "GAVA (-VM)", "table2_no_vm", [rate], 5.3),
            ("n1", "GAVA (+NVM)", "table2_nvm", [rate], 5.3)]
    frame = pd.DataFrame({
        "run_dir": [_run(tmp_path, name, [f"experiment={exp}", "seed=1", "+budget=campaign", *extra], {})
                    for name, _, exp, extra, _ in rows],
        "model": [r[1] for r in rows], "experiment": [r[2] for r in rows], "rmse_5s": [r[4] for r in rows]})
    main = runinfo.in_main_setting(frame)
    assert [Path(d).name for d in frame["run_dir"][main]] == ["g1", "g2", "s1", "v1"]
    candidates = frame.assign(main_setting=main).sort_values(["model", "rmse_5s"])
    best = explorer.best_runs(candidates, ["GAVA", "GAVA (-VM)", "GAVA (+NVM)", "S-LSTM"])
    assert [Path(d).name if d else None for d in best] == ["g2", "v1", "n1", None]
    assert not runinfo.in_main_setting(frame.iloc[0:0]).any()


# --- Fig. 1 and Fig. 3 helpers -------------------------------------------------------------


def test_visual_matrix_on_grid_is_the_modules_output():
    vm = AdaptiveVisualMatrix()
    speeds = sector.bin_speeds_kmh(vm)
    assert [int(vm.speed_bin(torch.tensor([s / 3.6]))[0]) for s in speeds] == [0, 1, 2, 3]
    grid = sector.visual_matrix_on_grid(vm, speeds, area=CSLSTM_AREA)
    assert len(grid) == 4 * CSLSTM_AREA.n_cells and grid["speed_bin"].nunique() == 4
    centres = torch.as_tensor(CSLSTM_AREA.cell_centres(sector.LANE_WIDTH_M), dtype=torch.float32)
    for speed in speeds:
        expected = vm(torch.cat([torch.zeros(1, 2), centres])[None], torch.tensor([speed / 3.6]))[0, 1:]
        expected[CSLSTM_AREA.ego_cell] = 1.0
        got = grid.loc[grid["speed_kmh"] == speed, "V"].to_numpy()
        assert np.allclose(got, expected.numpy())
    low, high = grid[grid["speed_kmh"] == speeds[0]], grid[grid["speed_kmh"] == speeds[-1]]
    beside = CSLSTM_AREA.n_rows // 2  # left lane (cells 0-12), level with the target
    assert low.loc[low["cell"] == beside, "V"].item() == 1.0  # central at low speed (90 deg)
    assert high.loc[high["cell"] == beside, "V"].item() == pytest.approx(0.3)  # peripheral at high speed (45 + 30 deg)
    params = sector.sector_parameters(vm)
    assert params["central_radius_m"].tolist() == [30.0, 50.0, 70.0, 90.0]
    assert params["fringe_half_angle_deg"].tolist() == [120.0, 105.0, 90.0, 75.0]


def test_sector_figure_draws_over_a_scene():
    batch = synthetic_batch(batch_size=6, seed=1)
    i = sector.busiest_scene(batch)
    scene = sector.scene_from_batch(batch, i)
    assert len(scene.positions) == int(scenes.neighbour_counts(batch)[i]) > 0
    fig, grid = sector.sector_figure(AdaptiveVisualMatrix(), scene, resolution=40, area=CSLSTM_AREA)
    assert len(fig.axes) == 9 and len(grid) == 4 * CSLSTM_AREA.n_cells  # 2 x 4 panels + the colour bar


def test_pick_scenes_uses_labels_to_choose_and_mode_probabilities():
    batch = synthetic_batch(batch_size=16, seed=4)
    batch["lat_label"][:] = 0
    batch["lon_label"][:] = 0
    batch["lat_label"][5] = 2
    batch["lon_label"][9] = 1
    picked, missing = scenes.pick_scenes(batch, ["busiest", "keep lane"])
    kinds = dict(picked)
    assert kinds["lane change"] == 5 and kinds["braking"] == 9 and not missing
    assert len(set(kinds.values())) == len(kinds)
    batch["lon_label"][9] = 0
    assert scenes.pick_scenes(batch, [])[1] == ["braking"]
    lat = torch.tensor([[0.2, 0.5, 0.3]])
    lon = torch.tensor([[0.9, 0.1]])
    probs = prediction.mode_probabilities({"traj": torch.zeros(1, 6, 25, 5), "lat_prob": lat, "lon_prob": lon})
    assert probs.sum().item() == pytest.approx(1.0)
    assert probs[0, 1 * 3 + 2].item() == pytest.approx(0.1 * 0.3)  # mode = lon * n_lat + lat
    assert scenes.mode_name(5, 6) == "right/braking"


def test_ellipse_is_drawn_in_plot_coordinates():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    scenes._ellipse(ax, mu_x=1.0, mu_y=10.0, sx=0.5, sy=3.0, rho=0.0, colour="g", alpha=0.5)
    patch = ax.patches[0]
    assert patch.center == (1.0, 10.0)  # the batch frame: x lateral, y ahead (up)
    assert patch.width == pytest.approx(6.0) and patch.height == pytest.approx(1.0)  # 2 sigma_y, the major axis
    assert patch.angle % 180 == pytest.approx(90.0, abs=1e-6)  # ... along y: up
    plt.close(fig)


# --- outputs and the executor --------------------------------------------------------------


def test_outputs_write_tables_figures_and_missing_notes(tmp_path):
    import matplotlib.pyplot as plt

    out = outputs.NotebookOutputs("nb", tmp_path)
    out.table(pd.DataFrame({"a": [1.0, np.nan], "b": ["x|y", None]}), "t", floatfmt=".1f", title="T")
    fig, _ = plt.subplots()
    out.figure(fig, "f")
    out.missing("runs", "gava-lab train", "none")
    manifest = out.finish()
    assert manifest["written"] == ["f.png", "t.csv", "t.md"]
    assert (tmp_path / "t.md").read_text() == "T\n\n| a | b |\n| --- | --- |\n| 1.0 | x\\|y |\n| - | - |\n"
    assert "gava-lab train" in (tmp_path / "nb_missing.md").read_text()
    assert json.loads((tmp_path / "nb_manifest.json").read_text())["missing"][0]["piece"] == "runs"
    assert not list(tmp_path.glob(".*tmp*"))
    outputs.NotebookOutputs("nb", tmp_path).finish()  # a complete rerun removes the stale note
    assert not (tmp_path / "nb_missing.md").exists()


NOTEBOOK = '''# %% [markdown]
# A test notebook

# %% tags=["parameters"]
A = 1  # a number
B = "text"
C = [1,
     2]

# %%
import os
import sys
with open("seen.json", "w") as f:
    f.write(__import__("json").dumps({"python": sys.executable, "A": A, "B": B, "C": C, "cwd": os.getcwd()}))
'''


def test_inject_parameters_replaces_assignments(tmp_path):
    path = tmp_path / "nb.py"
    path.write_text(NOTEBOOK)
    nb = notebooks.read_notebook(path)
    assert notebooks.parameter_names(nb) == ["A", "B", "C"]
    injected = notebooks.inject_parameters(nb, {"A": 5, "C": [3, 4]})
    source = injected.cells[notebooks.parameters_cell_index(injected)].source
    assert source.splitlines() == ["A = 5  # a number", 'B = "text"', "C = [3, 4]"]
    assert "A = 1" in nb.cells[1].source  # the original is untouched
    with pytest.raises(KeyError, match=r"unknown notebook parameters \['D'\]"):
        notebooks.inject_parameters(nb, {"D": 1})
    with pytest.raises(TypeError, match="not a Python literal"):
        notebooks.inject_parameters(nb, {"A": object()})


def test_run_notebook_uses_this_python_in_the_notebooks_folder(tmp_path):
    folder = tmp_path / "nbs"
    folder.mkdir()
    (folder / "nb.py").write_text(NOTEBOOK)
    out = notebooks.run_notebook(folder / "nb.py", {"A": 7, "B": "x"}, tmp_path / "done" / "nb.ipynb")
    seen = json.loads((folder / "seen.json").read_text())
    assert seen == {"python": sys.executable, "A": 7, "B": "x", "C": [1, 2], "cwd": str(folder.resolve())}
    assert nbformat.read(out, as_version=4).metadata["kernelspec"]["name"] == "python3"

    (folder / "bad.py").write_text(NOTEBOOK + "\n# %%\nraise RuntimeError('boom')\n")
    with pytest.raises(notebooks.NotebookError, match="boom"):
        notebooks.run_notebook(folder / "bad.py", {}, tmp_path / "done" / "bad.ipynb")
    assert (tmp_path / "done" / "bad.failed.ipynb").is_file() and not (tmp_path / "done" / "bad.ipynb").exists()


def test_cli_gives_each_notebook_its_own_parameters_and_rejects_unknown_ones(tmp_path, capsys):
    path = tmp_path / "nb.py"
    path.write_text(NOTEBOOK)
    with pytest.raises(SystemExit):
        notebooks.main([str(path), "-p", "A=2", "-p", "NOPE=1"])
    assert "no notebook defines the parameters ['NOPE']" in capsys.readouterr().err
    assert notebooks._from_cwd("RESULTS_ROOT", "logs") == str((Path.cwd() / "logs").resolve())
    assert notebooks._from_cwd("STORAGE_PATH", "sqlite:///x.db") == "sqlite:///x.db"
    assert notebooks._from_cwd("HORIZON_S", 4) == 4


# --- the experiment metadata comes from conf/ ---------------------------------------------------

import matplotlib.pyplot as plt  # noqa: E402

from gava_lab.reporting import experiments, palette, plots  # noqa: E402


def test_tables_are_read_from_the_experiment_configs():
    assert experiments.table_experiments(1) == {"GAVA": "table1_gava", "STDAN": "table1_stdan",
                                                "STDAN (lr 1e-3)": "table1_stdan_lr_double", "CS-LSTM": "table1_cslstm",
                                                "CS-LSTM (clip 10)": "table1_cslstm_clip10", "CS-LSTM(M)": "table1_cslstm_m",
                                                "S-LSTM": "table1_slstm"}
    # the paper's column order, ours last; GAVA's column is Table I's run (one config, one run)
    assert experiments.table_experiments(2) == {
        "GAVA (-IaM)": "table2_no_iam", "GAVA (-VM)": "table2_no_vm", "GAVA (+NVM)": "table2_nvm",
        "GAVA": "table1_gava", "GAVA (-pairwise)": "table2_no_pairwise", "GAVA (learned VM)": "table2_learned_vm"}
    assert experiments.paper_dataset("ngsim_us101") == "NGSIM" and experiments.paper_dataset("sumo") is None


@pytest.mark.parametrize("preset, table", [("table1_models", 1), ("table2_ablation", 2)])
def test_the_table_presets_sweep_the_experiments_of_their_table(preset, table):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from gava_lab.config import conf_dir

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = hydra_compose("train", [f"+multirun={preset}"], return_hydra_config=True)
    swept = cfg.hydra.sweeper.params.experiment.split(",")
    assert swept == list(experiments.table_experiments(table).values())


def test_membership_is_declared_by_each_experiment_file_alone():
    """The experiment files' own report.tables (read raw, as the presets do) are what composing
    them gives: no experiment inherits another's place in a table."""
    from gava_lab.config import compose, declared_tables

    for name, tables in declared_tables().items():
        composed = compose("train", [f"experiment={name}"]).report.tables or {}
        assert {int(k): int(v) for k, v in composed.items()} == tables, name


def test_task_name_is_the_experiment_file_name():
    from gava_lab.config import compose, declared_tables

    for name in declared_tables():
        assert compose("train", [f"experiment={name}"]).task_name == name


def test_missing_runs_of_the_simulated_data_name_the_campaign_that_trains_them():
    assert experiments.preset_command("av_penetration") == "gava-lab campaign mixed_autonomy"
    assert experiments.preset_command("av_penetration", "NGSIM").startswith("gava-lab train -m +multirun=av_penetration")
    assert experiments.preset_params("av_penetration")["simulation.vehicles.av_penetration"] == "0.0,0.3,0.6,0.9"
    assert experiments.table_command(1, ["STDAN"]) == "gava-lab campaign table1_core"
    # Table II's GAVA column is Table I's GAVA runs: two campaigns
    assert experiments.table_command(2, ["GAVA", "GAVA (-VM)"]) == "gava-lab campaign table1_core && gava-lab campaign table2_core"
    # the rows of campaign 4 of issue 19; the whole table: every campaign with a row of it
    assert experiments.table_command(1, ["CS-LSTM(M)"]) == "gava-lab campaign tables_extra"
    assert experiments.table_command(1) == ("gava-lab campaign baseline_retrain && gava-lab campaign table1_core && "
                                            "gava-lab campaign tables_extra")
    # the rows of the baselines' screened recipes (issue 35)
    assert experiments.table_command(1, ["STDAN (lr 1e-3)", "CS-LSTM (clip 10)"]) == "gava-lab campaign baseline_retrain"
    assert experiments.table_command(1, dataset="NGSIM").startswith("gava-lab train -m +multirun=table1_models")
    assert experiments.table_command(2, ["GAVA (-IaM)", "GAVA (-pairwise)"]) == (
        "gava-lab campaign table2_core && gava-lab campaign tables_extra")
    # a campaign's variants of an experiment (other output form, other data) are not its table row
    assert experiments.table_command(1, ["GAVA", "STDAN"]) == "gava-lab campaign table1_core"
    # the thresholds' campaign rows are replaced by the visual-sector study: the preset's own multirun
    assert experiments.preset_command("speed_thresholds") == "gava-lab train -m +multirun=speed_thresholds"
    assert experiments.preset_command("table1_published") == "gava-lab campaign tables_extra"


def test_rows_no_campaign_trains_get_a_multirun_at_the_campaign_budget(tmp_path):
    import shutil

    from gava_lab.config import CONF_DIR

    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (conf / "campaign" / "tables_extra.yaml").unlink()
    assert experiments.table_command(2, ["GAVA (-IaM)", "GAVA (-pairwise)"], config_dir=conf) == (
        "gava-lab campaign table2_core && gava-lab train -m experiment=table2_no_pairwise seed=1,2,3 +budget=campaign")
    assert experiments.table_command(1, ["CS-LSTM(M)"], config_dir=conf) == (
        "gava-lab train -m experiment=table1_cslstm_m seed=1,2,3")
    assert experiments.table_command(1, config_dir=conf) == "gava-lab train -m +multirun=table1_models"


def test_a_toy_baseline_needs_no_edit_under_reporting(tmp_path):
    """A Table I row from configs alone (docs/contributing.md): a net config and an experiment."""
    import shutil

    from hydra.utils import instantiate

    from gava_lab.config import CONF_DIR, compose

    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    shutil.copy(conf / "model" / "net" / "slstm.yaml", conf / "model" / "net" / "toy.yaml")
    (conf / "experiment" / "table1_toy.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /model: slstm\n  - override /model/net: toy\n\n"
        "task_name: table1_toy\nmodel:\n  name: Toy\nreport:\n  tables: {1: 5}\n")
    rows = experiments.table_experiments(1, conf)
    assert list(rows)[-1] == "Toy" and rows["Toy"] == "table1_toy"
    assert "table1_toy" in experiments.table_command(1, ["Toy", "GAVA"], config_dir=conf)
    assert "Toy" not in experiments.table_experiments(1)  # the real conf/ is untouched
    model = instantiate(compose("train", ["experiment=table1_toy"], conf).model)
    assert model.name == "Toy" and sum(p.numel() for p in model.parameters()) > 0


def test_a_toy_ablation_from_the_contributing_page_is_a_table2_column(tmp_path):
    """docs/contributing.md's Table II recipe with its own YAML blocks filled in: a settings-only
    visual-matrix variant (its group config), its experiment and the campaign for its seeds."""
    import re
    import shutil
    import textwrap

    from gava_lab.campaign import load_campaign
    from gava_lab.config import CONF_DIR, compose

    page = (Path(__file__).resolve().parents[1] / "docs" / "contributing.md").read_text()
    section = page.split("## A vision-module ablation", 1)[1].split("\n## ", 1)[0]
    fill = {"<part>": "visual_matrix", "<variant>": "toy_sight", "<label>": "toy sight", "<place>": "6",
            "<name>": "toy"}
    blocks = []
    for block in re.findall(r"```yaml\n(.*?)```", section, re.S):
        for placeholder, value in fill.items():
            block = block.replace(placeholder, value)
        blocks.append(textwrap.dedent(block))
    group, experiment, campaign = blocks
    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (conf / "model" / "net" / "visual_matrix" / "toy_sight.yaml").write_text(group)
    (conf / "experiment" / "table2_toy_sight.yaml").write_text(experiment)
    (conf / "campaign" / "toy.yaml").write_text(campaign)

    columns = experiments.table_experiments(2, conf)
    assert list(columns)[-1] == "GAVA (toy sight)" and columns["GAVA (toy sight)"] == "table2_toy_sight"
    cfg, gava = compose("train", ["experiment=table2_toy_sight"], conf), compose("train", [], conf)
    assert cfg.task_name == "table2_toy_sight" and cfg.model.name == "GAVA (toy sight)"
    vm, base = cfg.model.net.visual_matrix, gava.model.net.visual_matrix
    assert vm._target_ == base._target_ and list(vm.central_radii_m) != list(base.central_radii_m)
    assert {k: v for k, v in vm.items() if k != "central_radii_m"} == {k: v for k, v in base.items() if k != "central_radii_m"}
    spec = load_campaign(str(conf / "campaign" / "toy.yaml"))
    assert spec["root"] == "results/toy" and spec["experiments"] == {"toy_sight": ["experiment=table2_toy_sight"]}
    assert "GAVA (toy sight)" not in experiments.table_experiments(2)  # the real conf/ is untouched


def test_colours_are_fixed_per_model_whatever_the_figure():
    first = palette.colours(["GAVA", "STDAN", "GAVA (-VM)"])
    second = palette.colours(["GAVA (-VM)", "Constant velocity", "GAVA"])
    assert first["GAVA"] == second["GAVA"] and first["GAVA (-VM)"] == second["GAVA (-VM)"]
    fixed = [palette.colour(m) for m in ("GAVA", "GAVA (-IaM)", "GAVA (-VM)", "GAVA (+NVM)", "STDAN", "CS-LSTM",
                                         "CS-LSTM(M)", "S-LSTM", "Constant velocity")]
    assert len(set(fixed)) == len(fixed)
    # a new name's colour comes from its text, not from the order in which figures meet names
    assert palette.colours(["new model a", "new model b"])["new model b"] == \
        palette.colours(["new model b", "new model a"])["new model b"]


def test_one_seed_draws_no_error_bars_and_says_so():
    summary = pd.DataFrame({"dataset": ["sumo"], "model": ["GAVA"], "n": [1],
                            **{m: [1.0] for m in RMSE}, **{f"{m}_ci95": [np.nan] for m in RMSE}})
    fig = plots.rmse_vs_horizon(summary, title=f"Table I ({plots.ci_phrase(summary)})")
    ax = fig.axes[0]
    assert not [c for c in ax.containers if getattr(c, "has_yerr", False)]
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["GAVA (ours, n = 1, no CI)"] and "no CI" in fig._suptitle.get_text()
    bars = plots.grouped_bars(plots.long_by_horizon(summary), x="horizon", hue="model", metric="value")
    assert not any(c.errorbar for c in bars.containers if hasattr(c, "errorbar"))
    plt.close("all")


def test_penetration_figure_draws_each_model_and_ours_by_automation_type():
    rates = [0.0, 0.3, 0.6]
    by_model = pd.DataFrame({"model": ["GAVA"] * 3 + ["GAVA (-VM)"] * 3 + ["Constant velocity"] * 3,
                             "av_penetration": rates * 3, "rmse_5s": [6.0, 5.5, 5.4, 6.1, 5.4, 5.6, 8.3, 7.4, 8.8],
                             "rmse_5s_ci95": [np.nan, 0.1, np.nan] * 2 + [np.nan] * 3, "n": [1, 3, 1] * 2 + [1] * 3})
    by_automation = pd.DataFrame({"model": ["GAVA"] * 3 + ["GAVA (-VM)"], "group": ["human", "ACC", "human", "human"],
                                  "av_penetration": [0.0, 0.3, 0.6, 0.6], "rmse_5s": [6.0, 5.6, 5.5, 9.9],
                                  "rmse_5s_ci95": [np.nan] * 4, "n": [1] * 4})
    fig = plots.penetration_figure(by_model, by_automation, "rmse_5s", ours="GAVA")
    left, right = fig.axes[:2]
    assert left.get_legend_handles_labels()[1] == ["GAVA", "GAVA (-VM)", "Constant velocity"]
    assert right.get_legend_handles_labels()[1] == ["human", "ACC"]  # GAVA's only: not -VM's 9.9 m
    human = right.lines[0]
    assert list(human.get_xdata()) == [0.0, 0.6] and list(human.get_ydata()) == [6.0, 5.5]
    assert "where n > 1" in fig._suptitle.get_text()
    plt.close("all")


def test_table_layouts_are_the_papers():
    layout = compare.table1_layout(paper.table1(), ["GAVA", "STDAN"])
    assert list(layout.columns) == ["dataset", "time", "GAVA", "STDAN"]
    assert layout["dataset"].tolist() == ["NGSIM"] * 5 + ["HighD"] * 5 + ["MoCAD"] * 5
    assert layout.loc[4, "GAVA"] == "3.13" and layout.loc[4, "time"] == "5 s"
    table2 = compare.table2_layout(paper.table2(), list(experiments.table_experiments(2)))
    assert list(table2.columns) == ["time", "GAVA (-IaM)", "GAVA (-VM)", "GAVA (+NVM)", "GAVA", "GAVA (-pairwise)",
                                    "GAVA (learned VM)"]
    assert table2["time"].tolist() == ["1 s", "2 s", "3 s", "4 s", "5 s"]


def test_measured_layouts_list_the_rows_without_runs():
    summary = pd.DataFrame({"dataset": ["sumo"], "model": ["GAVA"], "n": [3],
                            **{m: [1.0 + i] for i, m in enumerate(results.RMSE_COLUMNS)},
                            **{f"{m}_ci95": [0.1] for m in results.RMSE_COLUMNS}})
    table1 = compare.table1_layout(summary, ["GAVA", "CS-LSTM(M)"], absent="not run")
    assert table1["CS-LSTM(M)"].tolist() == ["not run"] * 6 and table1["GAVA"].tolist()[-1] == "3"
    table2 = compare.table2_layout(summary, ["GAVA (-pairwise)", "GAVA"], absent="not run")
    assert table2["GAVA (-pairwise)"].tolist() == ["not run"] * 6 and table2.loc[4, "GAVA"].startswith("5.00")


def test_the_layouts_take_the_uncertainty_panel():
    panel = results.UNCERTAINTY_PANEL
    summary = pd.DataFrame({"dataset": ["sumo"] * 2, "model": ["GAVA", "CS-LSTM"], "n": [3, 3],
                            **{m: [0.38, np.nan] if "coverage" in m else [9.0, np.nan] for m in panel.values()},
                            **{f"{m}_ci95": [1.34, np.nan] for m in panel.values()},
                            **{f"{m}_lo": [0.21, np.nan] for m in panel.values() if "coverage" in m},
                            **{f"{m}_hi": [0.57, np.nan] for m in panel.values() if "coverage" in m}})
    columns = list(results.uncertainty_panel(summary).values())
    assert columns == list(panel.values())  # no calibrated figures in these rows
    table1 = compare.table1_layout(summary, ["GAVA", "CS-LSTM", "STDAN"], columns, absent="not run")
    assert table1["time"].tolist()[:-1] == list(panel) and table1["time"].tolist()[-1] == "seeds"
    assert table1.loc[0, "GAVA"] == "0.38 [0.21, 0.57]" and table1.loc[len(panel) - 1, "GAVA"] == "9.00 ± 1.34"
    assert table1["CS-LSTM"].tolist()[:-1] == ["-"] * len(panel)
    assert table1["STDAN"].tolist() == ["not run"] * (len(panel) + 1)
    table2 = compare.table2_layout(summary, ["CS-LSTM", "GAVA"], columns, decimals=3)
    assert table2.loc[0, "GAVA"] == "0.380 [0.210, 0.570]"
    # a summary taken without them: no panel; a layout of a metric the summary lacks: '-'
    assert results.uncertainty_panel(summary[["dataset", "model", "n"]]) == {}
    assert compare.table1_layout(summary[["dataset", "model", "n"]], metrics=columns)["GAVA"].tolist()[:-1] == \
        ["-"] * len(panel)


def test_coverage_bars_stay_inside_zero_one():
    from gava_lab.reporting import calibration

    columns = [*calibration.coverage_columns(1), *calibration.coverage_columns(2)]
    summary = results.summarize(pd.DataFrame({"dataset": ["sumo"] * 3, "model": ["GAVA"] * 3, "seed": [1, 2, 3],
                                              **{c: [0.01, 0.05, 0.002] for c in columns}}), metrics=columns)
    fig = calibration.coverage_figure(summary)
    (bars,) = [c for c in fig.axes[0].containers if getattr(c, "has_yerr", False)]
    ends = np.concatenate([segment[:, 1] for segment in bars.lines[2][0].get_segments()])
    assert ends.min() >= 0 and ends.max() <= 1 and ends.min() == pytest.approx(summary[f"{columns[0]}_lo"].iloc[0])
    plt.close("all")


def test_the_scenario_coverage_figure_draws_each_setting_in_its_own_style():
    from gava_lab.reporting import calibration, scenarios

    columns = [*calibration.coverage_columns(1), *calibration.coverage_columns(2)]
    runs = pd.DataFrame([{"setting": setting, "model": model, "seed": seed, **{c: share for c in columns}}
                         for setting, share in (("default", 0.2), ("imperfect", 0.4))
                         for model in ("GAVA", "Constant velocity") for seed in (1, 2, 3)])
    summary = results.summarize(runs, metrics=columns, by=("setting", "model"))
    fig = scenarios.coverage_figure(summary)
    labels = [t.get_text() for t in fig.axes[-1].get_legend().get_texts()]
    assert labels == ["calibrated Gaussian", "GAVA [default] (n = 3)", "GAVA [imperfect] (n = 3)"]
    styles = {bars.get_label(): bars.lines[0].get_linestyle() for bars in fig.axes[0].containers}
    assert len(set(styles.values())) == 2, styles
    plt.close("all")


def test_scenes_show_distinct_vehicles():
    batch = synthetic_batch(batch_size=6, seed=3)
    batch["lat_label"] = torch.tensor([1, 1, 0, 0, 0, 0])
    batch["lon_label"] = torch.tensor([1, 1, 1, 0, 0, 0])
    vehicles = torch.tensor([7, 7, 7, 8, 9, 9])
    picked, _ = scenes.pick_scenes(batch, ("keep lane",), vehicles=vehicles)
    shown = [int(vehicles[i]) for _, i in picked]
    assert len(shown) == len(set(shown)) == 2  # 7 (lane change), then braking only by vehicle 7: skipped; 8 or 9


def _finished_run(run: Path, overrides: list[str], model: str, experiment: str, seed: int, steps: int) -> Path:
    """A run directory as ``gava-lab train`` leaves it, with only what the registry reads."""
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (run / "config.yaml").write_text(yaml.safe_dump({"task_name": experiment, "seed": seed,
                                                     "dataset": {"name": "sumo"}}))
    metrics = {"kind": "train", "experiment": experiment, "seed": seed, "model": model, "global_step": steps,
               "budget": {"epochs": 1, "train_batches": steps, "limit_test_batches": 1.0},
               "models": {model: {"num_samples": 100, "rmse_5s": 5.0 + seed / 10}}}
    (run / "metrics.json").write_text(json.dumps(metrics))
    return run


def test_a_demo_run_in_logs_is_a_row_of_its_own_beside_the_committed_campaigns(tmp_path):
    committed, logs = tmp_path / "results", tmp_path / "logs"
    for model, name, experiment in (("GAVA", "gava", "table1_gava"), ("STDAN", "stdan", "table1_stdan")):
        for seed in (1, 2):
            _finished_run(committed / "table1_core" / name / f"seed{seed}",
                          ["+budget=campaign", f"experiment={experiment}", f"seed={seed}"], model, experiment, seed, 2000)
    _finished_run(logs / "table1_gava" / "runs" / "2026-01-01_00-00-00", [], "GAVA", "table1_gava", 42, 500)  # newest
    toy = _finished_run(logs / "multiruns" / "x" / "0_table1_gava", ["trainer.max_epochs=1", "seed=1"],
                        "GAVA", "table1_gava", 1, 5)

    frame = runinfo.collect_roots(runinfo.results_roots([committed, logs]))
    assert sorted(set(frame["source"])) == ["logs/multiruns", "logs/table1_gava", "results/table1_core"]
    own, beside = runinfo.own_and_beside(frame)
    assert sorted(own["model"]) == ["GAVA", "GAVA", "STDAN", "STDAN"]  # never hidden by the newer demo
    assert sorted(beside["model"]) == ["GAVA (demo, 500 steps, n = 1)", "GAVA (logs, 5 steps, n = 1, trainer.max_epochs=1)"]
    summary = results.summarize(pd.concat([own, beside]))
    assert summary.set_index("model")["n"].to_dict() == {"GAVA": 2, "STDAN": 2, "GAVA (demo, 500 steps, n = 1)": 1,
                                                          "GAVA (logs, 5 steps, n = 1, trainer.max_epochs=1)": 1}
    only_logs, none_beside = runinfo.own_and_beside(runinfo.collect_roots(runinfo.results_roots(logs)))
    assert set(only_logs["model"]) == {"GAVA"} and none_beside.empty  # one root given: its runs are the rows
    assert str(toy) in set(only_logs["run_dir"])


def test_one_run_reached_through_two_paths_is_found_once(tmp_path):
    committed = tmp_path / "results"
    run = _finished_run(committed / "table1_core" / "gava" / "seed1", ["experiment=table1_gava", "seed=1"],
                        "GAVA", "table1_gava", 1, 2000)
    (tmp_path / "link").symlink_to(committed)
    roots = [committed, tmp_path / "notebooks" / ".." / "link", tmp_path / "results" / "table1_core"]
    (tmp_path / "notebooks").mkdir()
    frame = runinfo.collect_roots(roots)
    assert frame["run_dir"].tolist() == [str(run)] and frame["source"].tolist() == ["results/table1_core"]
    assert runinfo.own_and_beside(frame)[1].empty
