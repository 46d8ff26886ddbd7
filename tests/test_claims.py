"""The claims ledger: verdicts from per-seed differences, and the committed ledger of
results/README.md is what `gava-lab claims` computes from the committed runs."""

import math
from pathlib import Path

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


def test_the_paper_effect_comes_from_its_reported_tables():
    row = claims.comparisons(runs({})).set_index("claim").loc["gava_below_stdan"]
    assert row["paper_effect"] == pytest.approx((3.67 - 3.13) / 3.67)  # NGSIM, Table I, 5 s


def test_the_committed_ledger_is_what_the_command_computes():
    computed = claims.ledger_markdown(claims.default_runs(ROOT / "results"), "sumo")
    assert claims.read_block(ROOT / "results" / "README.md") == computed, (
        "results/README.md's claims ledger is stale: run gava-lab claims --write results/README.md")


def test_the_ledger_reads_one_setting_of_the_committed_runs():
    """Issue 18's GAVA runs at the demo budget (results/time_stride) are GAVA too, but of another
    budget, and the mixed-autonomy runs are of other data: the ledger reads every finished run of
    the Table I and II campaigns (and of the extra rows at their setting), and none of those."""
    def finished(campaign: str) -> set[Path]:
        return {p.parent.resolve() for p in (ROOT / "results" / campaign).rglob("metrics.json")}

    read = {(ROOT / d).resolve() for d in claims.default_runs(ROOT / "results")["run_dir"]}
    assert finished("table1_core") and finished("table2_core")
    assert finished("table1_core") | finished("table2_core") <= read
    assert read <= finished("table1_core") | finished("table2_core") | finished("tables_extra")
    assert not read & (finished("time_stride") | finished("mixed_autonomy"))
