"""The claims ledger: verdicts from per-seed differences, and the committed ledger of
results/README.md is what `gava-lab claims` computes from the committed runs."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gava_lab.reporting import claims

ROOT = Path(__file__).resolve().parents[1]


def runs(rmse: dict[str, list[float]]) -> pd.DataFrame:
    """Trained runs on the default data: ``{model: [5 s RMSE of seed 1, 2, ...]}``, other
    horizons scaled from it."""
    rows = []
    for model, values in rmse.items():
        for seed, v in enumerate(values, start=1):
            rows.append({"model": model, "seed": seed, "dataset": "sumo",
                         **{f"rmse_{h}s": v * h / 5 for h in (1, 2, 3, 4, 5)}})
    return pd.DataFrame(rows)


def verdicts(frame: pd.DataFrame) -> dict[str, str]:
    return dict(zip([c.key for c in claims.CLAIMS], claims.ledger(frame)["verdict"]))


def test_a_consistent_difference_over_three_seeds_holds_and_its_reverse_does_not():
    better = runs({"GAVA": [5.0, 5.1, 4.9], "STDAN": [6.0, 6.2, 5.9]})
    assert verdicts(better)["gava_below_stdan"] == claims.HOLDS
    row = claims.comparisons(better).iloc[0]
    assert row["paired"] and row["seeds"] == 3
    assert row["difference_m"] == pytest.approx((1.0 + 1.1 + 1.0) / 3)
    assert row["effect"] == pytest.approx(row["difference_m"] / ((6.0 + 6.2 + 5.9) / 3))
    worse = runs({"GAVA": [6.0, 6.2, 5.9], "STDAN": [5.0, 5.1, 4.9]})
    assert verdicts(worse)["gava_below_stdan"] == claims.FAILS


def test_noise_one_seed_or_a_missing_model_is_never_a_verdict():
    noisy = runs({"GAVA": [5.0, 6.0, 5.5], "STDAN": [5.6, 5.4, 5.5]})
    assert verdicts(noisy)["gava_below_stdan"] == claims.INCONCLUSIVE
    one_seed = runs({"GAVA": [5.0], "STDAN": [6.0]})
    assert verdicts(one_seed)["gava_below_stdan"] == claims.INCONCLUSIVE
    assert math.isnan(claims.comparisons(one_seed).iloc[0]["difference_ci95"])
    assert verdicts(runs({"GAVA": [5.0, 5.1]}))["gava_below_stdan"] == claims.NOT_RUN


def test_a_claim_of_several_comparisons_needs_every_one():
    # -IaM worst: it must be worse than GAVA, -VM and +NVM
    base = {"GAVA": [5.0, 5.1, 5.0], "GAVA (-VM)": [5.5, 5.6, 5.5], "GAVA (+NVM)": [5.2, 5.3, 5.2]}
    assert verdicts(runs({**base, "GAVA (-IaM)": [7.0, 7.1, 7.2]}))["no_iam_worst"] == claims.HOLDS
    assert verdicts(runs({**base, "GAVA (-IaM)": [5.3, 5.4, 5.3]}))["no_iam_worst"] == claims.FAILS  # beats -VM
    unpaired = runs({**base, "GAVA (-IaM)": [7.0, 7.1]})  # two seeds against three: Welch's interval
    partial = claims.ledger(runs({"GAVA": [5.0, 5.1, 5.0], "GAVA (-IaM)": [7.0, 7.1, 7.2]}))
    line = partial[partial["claim"].str.startswith("GAVA (-IaM) is the weakest")].iloc[0]
    assert line["verdict"] == claims.NOT_RUN and line["measured"] == "+29.1% over 1 of 3 comparisons (1 hold, 2 not run)"
    assert not claims.comparisons(unpaired).query("claim == 'no_iam_worst'")["paired"].any()


def test_a_baseline_is_beaten_only_if_beaten_in_each_recipe_it_was_trained_with():
    base = {"GAVA": [5.0, 5.1, 4.9], "STDAN": [6.0, 6.2, 5.9]}
    assert verdicts(runs(base))["gava_below_stdan"] == claims.HOLDS  # no retrained STDAN: left out, not "not run"
    retuned = runs({**base, "STDAN (lr 1e-3)": [4.8, 4.9, 4.7]})
    assert verdicts(retuned)["gava_below_stdan"] == claims.FAILS
    rows = claims.comparisons(retuned).query("claim == 'gava_below_stdan'").set_index("worse")
    assert list(rows.index) == ["STDAN", "STDAN (lr 1e-3)"]
    assert rows.loc["STDAN (lr 1e-3)", "paper_effect"] == pytest.approx(rows.loc["STDAN", "paper_effect"])
    assert verdicts(runs({**base, "STDAN (lr 1e-3)": [5.9, 6.1, 5.8]}))["gava_below_stdan"] == claims.HOLDS
    assert verdicts(runs({**base, "STDAN (lr 1e-3)": [5.5]}))["gava_below_stdan"] == claims.INCONCLUSIVE  # one seed


def test_the_retrained_rows_are_the_experiments_model_names():
    import yaml

    names = {yaml.safe_load((ROOT / "conf" / "experiment" / f"{e}.yaml").read_text())["model"]["name"]
             for e in ("table1_stdan_lr_double", "table1_cslstm_clip10")}
    assert names == set(claims.RETRAINED)


def test_the_paper_effect_comes_from_its_reported_tables():
    row = claims.comparisons(runs({})).set_index("claim").loc["gava_below_stdan"]
    assert row["paper_effect"] == pytest.approx((3.67 - 3.13) / 3.67)  # NGSIM, Table I, 5 s


def test_the_committed_ledger_is_what_the_command_computes():
    computed = claims.ledger_markdown(claims.default_runs(ROOT / "results"), "sumo")
    assert claims.read_block(ROOT / "results" / "README.md") == computed, (
        "results/README.md's claims ledger is stale: run gava-lab claims --write results/README.md")


def test_the_committed_imperfect_ledger_is_what_the_command_computes():
    computed = claims.ledger_markdown(claims.default_runs(ROOT / "results", scenario="imperfect"), "sumo", "imperfect")
    assert claims.read_block(ROOT / "results" / "README.md", "imperfect") == computed, (
        "results/README.md's imperfect claims ledger is stale: "
        "run gava-lab claims --scenario imperfect --write results/README.md")


def test_each_scenario_s_ledger_reads_only_its_own_runs():
    imperfect = {(ROOT / p.parent).resolve() for p in (ROOT / "results" / "imperfect").rglob("metrics.json")}
    default = {(ROOT / d).resolve() for d in claims.default_runs(ROOT / "results")["run_dir"]}
    read = {(ROOT / d).resolve() for d in claims.default_runs(ROOT / "results", scenario="imperfect")["run_dir"]}
    assert imperfect and read == imperfect
    assert not default & imperfect
    assert claims.default_runs(ROOT / "results", scenario="no_such_scenario").empty


def test_a_scenario_s_block_is_written_between_its_own_markers(tmp_path):
    doc = tmp_path / "ledger.md"
    begin, end = claims.block_markers("imperfect")
    doc.write_text(f"{claims.BEGIN}\nold default\n{claims.END}\n{begin}\nold\n{end}\ntail\n")
    claims.write_block(doc, "new", "imperfect")
    assert claims.read_block(doc, "imperfect") == "new" and claims.read_block(doc) == "old default"
    with pytest.raises(ValueError, match="no claims ledger block .*highway"):
        claims.write_block(doc, "x", "highway")


def test_the_ledger_reads_one_setting_of_the_committed_runs():
    """Issue 18's GAVA runs at the demo budget (results/time_stride) are GAVA too, but of another
    budget, and the mixed-autonomy runs are of other data: the ledger reads every finished run of
    the Table I and II campaigns (and of the extra rows and the baselines' retrained recipes at
    their setting), and none of those."""
    def finished(campaign: str) -> set[Path]:
        return {p.parent.resolve() for p in (ROOT / "results" / campaign).rglob("metrics.json")}

    frame = claims.default_runs(ROOT / "results")
    whole = frame["train_fraction"] == 1.0
    read = {(ROOT / d).resolve() for d in frame.loc[whole, "run_dir"]}
    assert finished("table1_core") and finished("table2_core")
    assert finished("table1_core") | finished("table2_core") | finished("sector_confirm") <= read
    assert read <= (finished("table1_core") | finished("table2_core") | finished("tables_extra") | finished("sector_confirm")
                    | finished("baseline_retrain"))  # Table I's rows of the screened baseline recipes
    assert not read & (finished("time_stride") | finished("mixed_autonomy"))
    # the runs on shares of the training vehicles are read as such, for our claim alone
    assert {(ROOT / d).resolve() for d in frame.loc[~whole, "run_dir"]} == finished("data_efficiency")


def test_an_interval_that_excludes_the_paper_effect_rejects_it_and_one_that_holds_it_does_not():
    # GAVA 3-4% below STDAN with a tight interval: the paper's 14.7% is outside it
    small = claims.comparisons(runs({"GAVA": [5.0, 5.1, 4.9], "STDAN": [5.2, 5.3, 5.1]})).iloc[0]
    assert small["verdict"] == claims.HOLDS and small["paper"] == claims.REJECTED
    # about the paper's size, but noisy: not rejected (and inconclusive)
    noisy = claims.comparisons(runs({"GAVA": [4.4, 5.6, 4.7], "STDAN": [5.9, 5.5, 5.8]})).iloc[0]
    assert abs(noisy["effect"] - noisy["paper_effect"]) < noisy["effect_ci95"]
    assert noisy["paper"] == claims.NOT_REJECTED
    one_seed = claims.comparisons(runs({"GAVA": [5.0], "STDAN": [6.0]})).iloc[0]
    assert math.isnan(one_seed["detectable"]) and pd.isna(one_seed["paper"])
    line = claims.ledger(runs({"GAVA": [5.0, 5.1, 4.9], "STDAN": [5.2, 5.3, 5.1]})).iloc[0]
    assert line["paper's effect"] == claims.REJECTED


def test_the_minimum_detectable_effect_is_found_four_times_in_five():
    """Paired sets of 3 seeds whose true mean difference is the MDE computed from their true
    spread: the test behind the verdicts rejects about 80% of them."""
    sigma, n = 0.2, 3
    mde = claims.detectable_noncentrality(n - 1) * sigma / math.sqrt(n)
    rng = np.random.default_rng(0)
    found = 0
    draws = 4000
    for d in rng.normal(mde, sigma, (draws, n)):
        diff = claims.difference(pd.Series([0.0] * n), pd.Series(d))
        found += claims.tested_verdict(diff.mean, diff.p_value) == claims.HOLDS
    assert abs(found / draws - claims.POWER) < 0.03
    # the ledger's MDE is that factor times the paired standard error, relative to B's mean
    row = claims.comparisons(runs({"GAVA": [5.0, 5.1, 4.9], "STDAN": [6.0, 6.3, 5.9]})).iloc[0]
    d = np.array([1.0, 1.2, 1.0])
    assert row["detectable_m"] == pytest.approx(claims.detectable_noncentrality(2) * d.std(ddof=1) / math.sqrt(3))
    assert row["detectable"] == pytest.approx(row["detectable_m"] / np.mean([6.0, 6.3, 5.9]))
    assert row["detectable_m"] > row["difference_ci95"]  # 80% power needs more than the half-width


def test_holm_adjusts_over_the_comparisons_with_a_p_value():
    p = pd.Series([0.01, 0.04, 0.03, 0.005, math.nan])
    np.testing.assert_allclose(claims.holm_adjusted(p).to_numpy(), [0.03, 0.06, 0.06, 0.02, math.nan])


def test_a_barely_significant_claim_is_inconclusive_after_holm_and_a_strong_one_still_holds():
    every = {"GAVA": [5.0, 5.1, 4.9], "STDAN": [5.3, 5.25, 5.15], "CS-LSTM": [7.0, 7.1, 7.2],
             "S-LSTM": [8.0, 8.1, 8.2], "GAVA (-IaM)": [9.0, 9.11, 9.19]}
    frame = runs(every)
    parts = claims.comparisons(frame).set_index(["claim", "better", "worse", "horizon_s"])
    weak = parts.loc[("gava_below_stdan", "GAVA", "STDAN", 5)]
    assert weak["verdict"] == claims.HOLDS and 0.01 < weak["p_value"] < 0.05
    assert weak["verdict_holm"] == claims.INCONCLUSIVE and weak["p_holm"] >= 0.05
    line = claims.ledger(frame).set_index("claim")["Holm"]
    keys = [c.key for c in claims.CLAIMS]
    holm = dict(zip(keys, line))
    assert holm["gava_below_stdan"] == claims.INCONCLUSIVE
    assert holm["no_iam_below_slstm"] == claims.HOLDS  # -IaM 1.0 m worse than S-LSTM, spread 0.01 m
    assert set(parts["p_holm"].dropna()) and (parts["p_holm"].dropna() >= parts["p_value"].dropna()).all()


def test_the_committed_ledger_says_what_its_intervals_cover_and_where_each_run_was_tested():
    block = claims.read_block(ROOT / "results" / "README.md")
    assert "training seeds on one simulation (SUMO seed 42)" in block
    frame = claims.default_runs(ROOT / "results")
    gava = frame[(frame["model"] == "GAVA") & (frame["train_fraction"] == 1.0)].sort_values("seed")
    steps = ", ".join(f"s{int(r.seed)} {int(r.tested_step):,}" for r in gava.itertuples())
    assert f"GAVA {steps};" in block


def test_the_tuned_sector_claim_fails_when_the_study_s_best_beats_gava_and_is_not_run_without_it():
    def verdict(tuned):
        return verdicts(runs({"GAVA": [5.0, 5.1, 4.9], claims.TUNED_SECTOR: tuned}))["paper_sector_as_good"]

    assert verdict([4.6, 4.7, 4.5]) == claims.FAILS  # the tuned sector better on every seed
    assert verdict([5.4, 5.5, 5.3]) == claims.HOLDS
    assert verdict([4.7, 5.5, 5.0]) == claims.INCONCLUSIVE
    assert verdicts(runs({"GAVA": [5.0, 5.1, 4.9]}))["paper_sector_as_good"] == claims.NOT_RUN
    row = claims.comparisons(runs({"GAVA": [5.0, 5.1, 4.9], claims.TUNED_SECTOR: [4.6, 4.7, 4.5]})).set_index(
        "claim").loc["paper_sector_as_good"]
    assert row["paired"] and row["seeds"] == 3 and math.isnan(row["paper_effect"])  # ours: no paper number
    assert row["effect"] == pytest.approx((4.6 - 5.0) / 4.6)


def test_the_paired_seeds_set_each_seed_s_two_runs_side_by_side_and_leave_a_lone_seed_unpaired():
    frame = runs({"GAVA": [5.0, 5.1, 4.9], claims.TUNED_SECTOR: [4.6, 4.7]})
    table = claims.paired_seeds(frame, claims.Comparison("GAVA", claims.TUNED_SECTOR))
    assert list(table["seed"]) == [1, 2, 3]
    assert list(table["GAVA"]) == [5.0, 5.1, 4.9]
    np.testing.assert_allclose(table[f"{claims.TUNED_SECTOR} - GAVA"], [-0.4, -0.4, np.nan])
    at_1s = claims.paired_seeds(frame, claims.Comparison("GAVA", claims.TUNED_SECTOR, horizon_s=1))
    np.testing.assert_allclose(at_1s["GAVA"], [1.0, 1.02, 0.98])
    assert claims.paired_seeds(runs({"GAVA": [5.0]}), claims.Comparison("GAVA", claims.TUNED_SECTOR))[
        claims.TUNED_SECTOR].isna().all()


def test_the_tuned_sector_claim_is_not_run_until_the_confirmation_runs_exist():
    line = claims.ledger(claims.default_runs(ROOT / "results")).iloc[-1]
    assert line["claim"].startswith("The paper's speed thresholds are as good as the best found")
    confirmed = list((ROOT / "results" / "sector_confirm").rglob("metrics.json"))
    assert (line["verdict"] == claims.NOT_RUN) == (not confirmed)
    assert "The paper's speed thresholds are as good as the best found" in claims.read_block(ROOT / "results" / "README.md")


def test_confirmation_runs_pair_by_seed_with_table1_core_s_gava(tmp_path):
    """Records of sector_confirm runs (table1_core's GAVA records renamed to the tuned sector, as
    its runs will be: the exported experiment, the same command-line setting) join the ledger's
    runs and pair with GAVA's by seed."""
    import json
    import shutil

    import yaml

    for seed in (1, 2, 3):
        source = ROOT / "results" / "table1_core" / "gava" / f"seed{seed}"
        for campaign, name in (("table1_core/gava", "GAVA"), ("sector_confirm/tuned", claims.TUNED_SECTOR)):
            run = tmp_path / campaign / f"seed{seed}"
            shutil.copytree(source, run, ignore=shutil.ignore_patterns("checkpoints", "*.log", "calibration.json"))
            if name == "GAVA":
                continue
            metrics = json.loads((run / "metrics.json").read_text())
            metrics["model"], metrics["experiment"] = name, "visual_sector"
            metrics["models"][name] = metrics["models"].pop("GAVA")
            metrics["models"][name]["rmse_5s"] -= 0.5  # the tuned sector 0.5 m better at 5 s on every seed
            (run / "metrics.json").write_text(json.dumps(metrics))
            overrides = run / ".hydra" / "overrides.yaml"
            listed = [o if not o.startswith("experiment=") else "experiment=best/visual_sector"
                      for o in yaml.safe_load(overrides.read_text())]
            overrides.write_text(yaml.safe_dump(listed))
    frame = claims.default_runs(tmp_path)
    assert sorted(frame["model"].unique()) == ["GAVA", claims.TUNED_SECTOR]
    row = claims.comparisons(frame).set_index("claim").loc["paper_sector_as_good"]
    assert row["paired"] and row["seeds"] == 3 and row["difference_m"] == pytest.approx(-0.5)
    assert claims.ledger(frame).iloc[-1]["verdict"] == claims.FAILS


# --- ours: the visual matrix helps most when data is scarce -----------------------------------

SCARCE = "vm_helps_most_when_scarce"
PAIR = {"GAVA": "table1_gava", "GAVA (-VM)": "table2_no_vm"}


def share_tree(root: Path, rmse: dict[tuple[str, float], list[float]]) -> Path:
    """Finished run directories as the campaigns leave them, with what the ledger reads:
    ``{(model, share): [5 s RMSE of seed 1, 2, ...]}``; share 1.0 is the whole split."""
    import json

    import yaml

    for (model, share), values in rmse.items():
        experiment = PAIR[model]
        for seed, value in enumerate(values, start=1):
            own = [] if share == 1.0 else ["data.min_epoch_batches=500", f"data.train_fraction={share}"]
            run = root / ("table_core" if share == 1.0 else "data_efficiency") / f"{experiment}_{share}" / f"seed{seed}"
            (run / ".hydra").mkdir(parents=True)
            (run / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(
                ["+budget=campaign", *own, f"experiment={experiment}", f"seed={seed}", "ckpt_path=auto"]))
            (run / "config.yaml").write_text(yaml.safe_dump({
                "task_name": experiment, "seed": seed, "dataset": {"name": "sumo"},
                "data": {"train_fraction": None if share == 1.0 else share},
                "simulation": {"name": "default", "seed": 42, "vehicles": {"av_penetration": 0.3}}}))
            (run / "metrics.json").write_text(json.dumps({
                "kind": "train", "experiment": experiment, "seed": seed, "model": model, "global_step": 2000,
                "tested": {"global_step": 1000}, "models": {model: {"num_samples": 100, "rmse_5s": value}}}))
    return root


def scarce_line(root: Path) -> pd.Series:
    frame = claims.default_runs(root)
    return claims.ledger(frame).set_index(pd.Index([c.key for c in claims.CLAIMS])).loc[SCARCE]


WHOLE = {("GAVA", 1.0): [5.40, 5.45, 5.50], ("GAVA (-VM)", 1.0): [5.41, 5.47, 5.50]}  # removing V: +0.2%
SCARCE_HURTS = {("GAVA", 0.05): [6.00, 6.05, 6.10], ("GAVA (-VM)", 0.05): [6.50, 6.52, 6.60]}  # +7.6%


def test_our_claim_holds_when_removing_the_matrix_hurts_most_on_the_scarce_share(tmp_path):
    tree = share_tree(tmp_path, {**WHOLE, **SCARCE_HURTS})
    line = scarce_line(tree)
    assert line["verdict"] == claims.HOLDS and line["claim"].startswith("Ours, not the paper's")
    assert line["paper"] == line["paper's effect"] == "-"
    assert line["seeds"] == "5%: 3 of 3, 100%: 3 of 3 (paired)"
    assert line["detectable"].startswith("5%: ") and line["detectable"].endswith(" pp")
    # the contrast is the 5% effect minus the 100% one, each the ledger's (B - A) / B
    every = {**WHOLE, **SCARCE_HURTS}
    effect = {share: 1 - np.mean(every["GAVA", share]) / np.mean(every["GAVA (-VM)", share]) for share in (0.05, 1.0)}
    parts = claims.comparisons(claims.default_runs(tree))
    rows = parts[parts["claim"] == SCARCE]
    assert rows["effect"].tolist() == pytest.approx([effect[0.05], effect[0.05] - effect[1.0]])
    assert rows["paired"].all() and rows["difference_m"].isna().tolist() == [False, True]
    # the paper's claims read the whole split only
    assert parts.set_index("claim").loc["vm_helps", "effect"] == pytest.approx(effect[1.0])


def test_our_claim_does_not_hold_where_the_matrix_helps_less_or_hurts_on_the_scarce_share(tmp_path):
    helps_at_whole = {("GAVA", 1.0): [5.00, 5.05, 5.10], ("GAVA (-VM)", 1.0): [5.50, 5.52, 5.60]}  # +8.6%
    smaller = share_tree(tmp_path / "a", {**helps_at_whole, ("GAVA", 0.05): [6.00, 6.05, 6.10],
                                          ("GAVA (-VM)", 0.05): [6.10, 6.16, 6.20]})  # +1.7%: helps, but less
    parts = claims.comparisons(claims.default_runs(smaller))
    rows = parts[parts["claim"] == SCARCE]
    assert rows["verdict"].tolist() == [claims.HOLDS, claims.FAILS]
    assert scarce_line(smaller)["verdict"] == claims.FAILS
    hurts = share_tree(tmp_path / "b", {**WHOLE, ("GAVA", 0.05): SCARCE_HURTS["GAVA (-VM)", 0.05],
                                        ("GAVA (-VM)", 0.05): SCARCE_HURTS["GAVA", 0.05]})
    assert scarce_line(hurts)["verdict"] == claims.FAILS


def test_our_claim_is_inconclusive_with_one_seed_and_not_run_without_the_share(tmp_path):
    one_seed = share_tree(tmp_path / "a", {**WHOLE, ("GAVA", 0.05): [6.00], ("GAVA (-VM)", 0.05): [6.50]})
    line = scarce_line(one_seed)
    assert line["verdict"] == line["Holm"] == claims.INCONCLUSIVE
    assert line["seeds"] == "5%: 1 of 3, 100%: 3 of 3"
    assert line["measured"].startswith("5%: +7.7% (n = 1, no CI); 100%: +0.2% ± ")
    assert line["measured"].endswith("5% minus 100%: +7.5 pp (n = 1, no CI)") and line["detectable"] == "-"
    # no interval, no p-value: Holm's family is the paper's comparisons alone
    parts = claims.comparisons(claims.default_runs(one_seed))
    assert parts.loc[parts["claim"] == SCARCE, "p_value"].isna().all()
    line = scarce_line(share_tree(tmp_path / "b", WHOLE))
    assert line["verdict"] == claims.NOT_RUN and line["seeds"] == "5%: 0 of 3, 100%: 3 of 3"
    assert line["measured"] == "5%: not run; 100%: +0.2% ± 0.5; 5% minus 100%: not run"


def test_the_data_efficiency_figure_shows_each_cell_with_its_seeds(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gava_lab.reporting import data_efficiency

    runs = claims.default_runs(share_tree(tmp_path, {**WHOLE, ("GAVA", 0.05): [6.00], ("GAVA (-VM)", 0.05): [6.50]}))
    summary = data_efficiency.share_summary(runs, "rmse_5s")
    gains = data_efficiency.paired_by_share(runs, "rmse_5s")
    assert summary[["model", "train_fraction", "n"]].values.tolist() == [
        ["GAVA", 0.05, 1], ["GAVA", 1.0, 3], ["GAVA (-VM)", 0.05, 1], ["GAVA (-VM)", 1.0, 3]]
    assert gains["gain"].tolist() == pytest.approx([0.5, np.mean([0.01, 0.02, 0.0])])
    assert gains["pairs"].tolist() == [1, 3] and np.isnan(gains["gain_ci95"].iloc[0])
    assert data_efficiency.unfinished(summary) == ["GAVA at 5%: 1 of 3 seeds", "GAVA at 20%: 0 of 3 seeds",
                                                   "GAVA (-VM) at 5%: 1 of 3 seeds", "GAVA (-VM) at 20%: 0 of 3 seeds"]
    fig = data_efficiency.figure(summary, gains, "rmse_5s")
    labels = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert labels.count("n = 1 of 3, no CI") == 3 and labels.count("n = 3 of 3") == 3
    assert "not run yet: 20%" in fig._suptitle.get_text()
    plt.close(fig)
