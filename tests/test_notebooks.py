"""Every notebook of notebooks/ (discovered, one parametrised test), executed headless once in
quick mode against tiny real results: a multirun of table1_gava (GAVA in Tables I and II) and
table2_no_vm over 2 seeds, CS-LSTM (table1_cslstm) over 2 seeds and a 3-trial Optuna study. Each must write
what its manifest lists; the per-notebook tests then check the numbers against
gava_lab.results over the same runs."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gava_lab import results
from gava_lab.reporting import claims, compare, data_efficiency, experiments
from gava_lab.reporting.notebooks import run_notebook
from gava_lab.runs import RunDir
from helpers import TINY, TINY_GAVA, run_cli

pytestmark = pytest.mark.slow

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
SWEEP_SPEC = Path(__file__).parent / "data" / "tiny_sweep.yaml"
# the tiny simulation's test split has no 5 s futures, no lane change and no braking event
HORIZON = 4
RMSE = list(results.RMSE_COLUMNS)
TABLE1 = list(experiments.table_experiments(1).values())  # experiment names, from conf/experiment/
TABLE2 = list(experiments.table_experiments(2).values())
PUBLISHED = "model/output_form=published"


def _cli(*args, timeout=600):
    return run_cli(*args, timeout=timeout, check=True)


@pytest.fixture(scope="session")
def tiny_results(tmp_path_factory):
    home = tmp_path_factory.mktemp("results")
    paths = f"paths.root_dir={home}"
    _cli("train", "-m", "experiment=table1_gava,table2_no_vm", "seed=1,2", paths, *TINY_GAVA)
    _cli("train", "-m", "experiment=table1_cslstm", "seed=1,2", paths, *TINY)
    _cli("train", "experiment=table1_cslstm", PUBLISHED, "seed=1", paths, *TINY)  # Table I "as published"
    _cli("sweep", str(SWEEP_SPEC), paths, "--sweep-dir", str(home / "logs" / "sweeps" / "tiny_sweep_test"))
    return home


# parameters of notebooks that need other than the defaults on the tiny results
PARAMETERS = {
    "01_visual_sector": lambda home: {"DATA_DIR": str(home / "data")},
    "02_main_results": lambda home: {"HORIZON_S": HORIZON},
    "04_qualitative": lambda home: {"SPLIT": "train"},
    "06_mixed_autonomy": lambda home: {"HORIZON_S": HORIZON, "SCENARIO": "tiny"},
}
_EXECUTED: dict = {}


def execute(name, home):
    """Run a notebook once per session (later calls reuse the outputs)."""
    if name not in _EXECUTED:
        out_dir = home / "out"
        parameters = {"RESULTS_ROOT": str(home / "logs"), "OUT_DIR": str(out_dir), "QUICK": True,
                      **PARAMETERS.get(name, lambda _: {})(home)}
        run_notebook(NOTEBOOKS / f"{name}.py", parameters, home / "executed" / f"{name}.ipynb")
        manifest = json.loads((out_dir / f"{name}_manifest.json").read_text())
        for file in manifest["written"]:
            assert (out_dir / file).stat().st_size > 0, file
        _EXECUTED[name] = (out_dir, manifest)
    return _EXECUTED[name]


@pytest.mark.parametrize("name", sorted(p.stem for p in NOTEBOOKS.glob("[0-9]*.py")))
def test_every_notebook_runs_headless_and_writes_its_manifest(tiny_results, name):
    _, manifest = execute(name, tiny_results)
    assert manifest["notebook"] == name and manifest["written"]


def expect(manifest, *files):
    missing = sorted(set(files) - set(manifest["written"]))
    assert not missing, f"{manifest['notebook']} did not write {missing}; missing pieces: {manifest['missing']}"


def _summary(home, patterns, published=False, **kw):
    """The registry's summary of the runs of ``patterns`` in the default output form (or, with
    ``published``, in the "as published" one)."""
    frame = compare.select_runs(results.collect(home / "logs"), patterns)
    frame = frame[[(PUBLISHED in (RunDir(d).overrides or [])) == published for d in frame["run_dir"]]]
    return results.summarize(frame, **kw)


def _same(left: pd.DataFrame, right: pd.DataFrame, keys, columns):
    left, right = left.set_index(keys).sort_index(), right.set_index(keys).sort_index()
    assert list(left.index) == list(right.index)
    for c in columns:
        np.testing.assert_allclose(left[c].to_numpy(float), right[c].to_numpy(float), rtol=1e-9, equal_nan=True)


def test_01_visual_sector(tiny_results):
    out, manifest = execute("01_visual_sector", tiny_results)
    expect(manifest, "fig1_visual_sector.png", "fig1_sector_vs_speed.png", "fig1_visual_matrix_grid.csv",
           "fig1_sector_parameters.csv", "fig1_speed_sensitivity.csv", "fig1_fields_wide.csv")
    grid = pd.read_csv(out / "fig1_visual_matrix_grid.csv")
    assert len(grid) == 4 * 190 and grid["V"].between(0, 1).all()  # 4 speed bins x the wide area's cells
    # no probe result under the tiny results: the notebook probes the best GAVA run itself
    expect(manifest, "probes_live.csv", "probes_live.png")
    from gava_lab.reporting import probes, runinfo

    run = runinfo.best_run_with_checkpoint([tiny_results / "logs"], None, "GAVA")
    expected, _ = probes.probe_run(run, samples=256, resamples=200)
    shown = pd.read_csv(out / "probes_live.csv")
    assert shown["probe"].tolist() == expected["probe"].tolist()
    np.testing.assert_allclose(shown["change"], expected["change"], rtol=1e-9, equal_nan=True)
    np.testing.assert_allclose(shown["change_high"], expected["change_high"], rtol=1e-9, equal_nan=True)


def test_02_main_results_match_the_registry(tiny_results):
    out, manifest = execute("02_main_results", tiny_results)
    expect(manifest, "table1_measured.csv", "table1_side_by_side.csv", "table1_improvement.csv",
           "table1_reported.csv", "table1_rmse_vs_horizon.png", "table1_reported_rmse.png")
    table = pd.read_csv(out / "table1_measured.csv")
    trained = table[table["model"].isin(["GAVA", "CS-LSTM"])]
    expected = _summary(tiny_results, TABLE1)
    assert set(expected["model"]) == {"GAVA", "CS-LSTM"} and (expected["n"] == 2).all()
    _same(trained, expected, ["dataset", "model"], [*RMSE, *(f"{m}_ci95" for m in RMSE), "n"])
    assert "Constant velocity" in set(table["model"])  # the baseline tested inside the runs

    improvement = pd.read_csv(out / "table1_improvement.csv")
    mine = improvement[improvement["source"] == "measured"].iloc[0]
    column = f"rmse_{HORIZON}s"
    baselines = table[table["model"] != "GAVA"].set_index("model")[column]
    gava = table.set_index("model").loc["GAVA", column]
    assert mine["best_baseline"] == baselines.idxmin()
    assert mine["improvement"] == pytest.approx((baselines.min() - gava) / baselines.min())
    assert len(pd.read_csv(out / "table1_reported.csv")) == 42

    # the "as published" CS-LSTM run is not a seed of Table I's CS-LSTM: it has its own row
    forms = pd.read_csv(out / "table1_published.csv").set_index("model")
    assert sorted(forms.index) == ["CS-LSTM", "CS-LSTM (as published)", "GAVA"]
    as_published = _summary(tiny_results, ["table1_cslstm"], published=True).set_index("model").loc["CS-LSTM"]
    assert forms.loc["CS-LSTM (as published)", "n"] == 1 == as_published["n"]
    assert forms.loc["CS-LSTM (as published)", column] == pytest.approx(as_published[column])
    assert forms.loc["CS-LSTM", column] == pytest.approx(table.set_index("model").loc["CS-LSTM", column])
    assert not any("as published" in m["piece"] for m in manifest["missing"])
    assert any("NGSIM" in m["piece"] for m in manifest["missing"])


def test_03_ablations_match_the_registry(tiny_results):
    out, manifest = execute("03_ablations", tiny_results)
    expect(manifest, "table2_measured.csv", "table2_side_by_side.csv", "table2_reported.csv", "table2_ablations.png",
           "thresholds_sweep.csv", "thresholds_sweep.png", "claims_ledger.csv")
    ledger = pd.read_csv(out / "claims_ledger.csv")
    verdicts = {claims.HOLDS, claims.FAILS, claims.INCONCLUSIVE, claims.NOT_RUN}
    assert len(ledger) == len(claims.CLAIMS) and set(ledger["verdict"]) | set(ledger["Holm"]) <= verdicts
    computed = claims.ledger(claims.default_runs(tiny_results / "logs"))
    assert ledger["Holm"].tolist() == computed["Holm"].tolist()
    assert ledger["detectable"].fillna("-").tolist() == computed["detectable"].tolist()
    table = pd.read_csv(out / "table2_measured.csv")
    _same(table, _summary(tiny_results, TABLE2), ["dataset", "model"], [*RMSE, "n"])
    assert set(table["model"]) == {"GAVA", "GAVA (-VM)"}
    thresholds = pd.read_csv(out / "thresholds_sweep.csv")
    assert thresholds["thresholds_label"].tolist() == ["30/60/90 km/h"]
    # one threshold setting only: the notebook says which command makes the others
    assert experiments.preset_command("speed_thresholds") in [m["command"] for m in manifest["missing"]]
    # the variant not trained: on the simulated data, the campaign that trains it
    assert experiments.table_command(2, ["GAVA (-IaM)"]) == "gava-lab campaign table2_core"
    assert any(m["command"].startswith("gava-lab campaign table2_core && ") for m in manifest["missing"])


def test_04_qualitative(tiny_results):
    out, manifest = execute("04_qualitative", tiny_results)
    expect(manifest, "fig3_qualitative.png", "fig3_scenes.csv")
    import re

    import nbformat

    executed = nbformat.read(tiny_results / "executed" / "04_qualitative.ipynb", as_version=4)
    printed = "".join(o.get("text", "") for c in executed.cells if c.cell_type == "code" for o in c.get("outputs", []))
    (title,) = re.findall(r"^Fig\. 3: (.*)$", printed, flags=re.M)
    # the model's name, its experiment and seed; no job number, no hash
    assert title.startswith("GAVA (table") and "seed" in title and not re.search(r"[0-9a-f]{8}", title)
    scenes = pd.read_csv(out / "fig3_scenes.csv")
    lane_change = scenes[scenes["kind"] == "lane change"]
    assert len(lane_change) == 1 and lane_change["lat_label"].iloc[0] in ("left", "right")
    assert scenes["sample_index"].is_unique


def test_05_optuna(tiny_results):
    out, manifest = execute("05_optuna", tiny_results)
    trials = pd.read_csv(out / "optuna_tiny_sweep_test_trials.csv")
    assert len(trials) == 3
    assert (trials["state"] == "COMPLETE").sum() >= 2, f"the tiny sweep's trials: {trials['state'].tolist()}"
    expect(manifest, "optuna_tiny_sweep_test_history.png", "optuna_tiny_sweep_test_parallel_coordinate.png",
           "optuna_tiny_sweep_test_importances.png", "optuna_studies.csv")
    (shown,) = pd.read_csv(out / "optuna_studies.csv").to_dict("records")
    assert (shown["study"], shown["target"], shown["finished"], shown["state"]) == ("tiny_sweep_test", 3, 3, "complete")
    assert shown["complete"] == (trials["state"] == "COMPLETE").sum()
    assert not any("unfinished trials" in m["piece"] for m in manifest["missing"])
    # the tiny results have no run of the study's best trial at the campaign budget: it says how to train them
    assert any(m["piece"] == f"runs of {claims.TUNED_SECTOR}" and "gava-lab campaign sector_confirm" in m["command"]
               for m in manifest["missing"])


def test_06_mixed_autonomy(tiny_results):
    out, manifest = execute("06_mixed_autonomy", tiny_results)
    expect(manifest, "speed_bins.csv", "speed_bins.png", "automation.csv", "automation.png", "vm_gain.csv",
           "vm_gain.png")
    column = f"rmse_{HORIZON}s"
    frame = compare.select_runs(results.collect(tiny_results / "logs"), TABLE2).set_index(["model", "seed"])
    expected = np.mean([frame.loc[("GAVA (-VM)", s), column] - frame.loc[("GAVA", s), column] for s in (1, 2)])
    gain = pd.read_csv(out / "vm_gain.csv")
    assert gain.loc[gain["by"] == "overall", "gain"].item() == pytest.approx(expected)
    # every run is at one penetration rate: the notebook names the command for the others
    assert experiments.preset_command("av_penetration") in [m["command"] for m in manifest["missing"]]
    # the whole split's cells of the data-efficiency figure, and the campaign for the other shares
    expect(manifest, "data_efficiency.csv", "data_efficiency.png", "data_efficiency_gain.csv")
    shares = pd.read_csv(out / "data_efficiency.csv")
    assert shares["train_fraction"].tolist() == [1.0, 1.0] and shares["n"].tolist() == [2, 2]
    _same(shares.drop(columns="train_fraction"), _summary(tiny_results, TABLE2, metrics=[column]), ["model"],
          [column, f"{column}_ci95"])
    assert pd.read_csv(out / "data_efficiency_gain.csv")["gain"].item() == pytest.approx(expected)
    assert data_efficiency.COMMAND in [m["command"] for m in manifest["missing"]]


def test_07_scene_explorer(tiny_results):
    out, manifest = execute("07_scene_explorer", tiny_results)
    expect(manifest, "explorer_worst_scenes.csv", "explorer_worst_scenes.md", "explorer_default_scene.html")
    page = (out / "explorer_default_scene.html").read_text()
    assert "Plotly.newPlot" in page and '<script src="http' not in page  # plotly.js inside: opens offline
    pngs = [f for f in manifest["written"] if f.startswith("explorer_worst_") and f.endswith(".png")]
    worst = pd.read_csv(out / "explorer_worst_scenes.csv")
    gava = [c for c in worst.columns if c.startswith("GAVA (") and c.endswith(": ade") and "(-VM)" not in c]
    assert len(gava) == 1 and any("GAVA (-VM)" in c for c in worst.columns)  # run A and run B by default
    assert worst[gava[0]].is_monotonic_decreasing and len(pngs) == min(2, len(worst))
    assert [f"sample{s}" in p for s, p in zip(worst["sample_index"], sorted(pngs))] == [True] * len(pngs)


def test_08_calibration_matches_the_registry(tiny_results):
    out, manifest = execute("08_calibration", tiny_results)
    expect(manifest, "calibration_summary.csv", "calibration_coverage.png", "calibration_reliability.png",
           "calibration_reliability.csv")
    table = pd.read_csv(out / "calibration_summary.csv")
    trained = table[table["model"].isin(["GAVA", "CS-LSTM"])]
    expected = _summary(tiny_results, TABLE1, metrics=results.CALIBRATION_COLUMNS)
    _same(trained, expected, ["dataset", "model"], [*results.CALIBRATION_COLUMNS, "n"])
    assert table["calibration/coverage_1sigma_1s"].between(0, 1).all()
    pooled = pd.read_csv(out / "calibration_reliability.csv")
    gava = pooled[(pooled["model"] == "GAVA") & (pooled["head"] == "lat")]
    assert gava["count"].sum() == 2 * 128 and (gava["runs"] == 2).all()  # two seeds' tiny test splits pooled
    printed = _cli("results", str(tiny_results / "logs"), "--calibration").stdout
    assert "inside the 1-sigma ellipse" in printed and "lon ECE" in printed


def test_the_readme_figures_are_published_from_the_notebook_outputs(tiny_results, tmp_path):
    from gava_lab.reporting import figures

    written = {}
    for name in figures.DOC_FIGURES:
        out, manifest = execute(name, tiny_results)
        written[name] = set(manifest["written"])
    copied, absent = figures.publish(out, tmp_path)
    assert copied and all(p.read_bytes()[:4] == b"\x89PNG" for p in copied)
    for name, stems in figures.DOC_FIGURES.items():
        for stem in stems:
            assert ((tmp_path / f"{stem}.png").is_file()) == (f"{stem}.png" in written[name])
    assert len(copied) + len(absent) == sum(map(len, figures.DOC_FIGURES.values()))
