"""The claims ledger: each claim of the paper's experiments (Liao et al., ICRA 2024, Sec. V,
"Experimental Results" and "Ablation Studies") in one line, our measured effect with its 95%
confidence interval over training seeds, and a verdict computed from the runs; then the claims
of ours (marked so), judged the same way.

A claim compares the test RMSE at one horizon of model A against model B (A below B: A is
better). The effect is ``(B - A) / B`` of the seed means; its interval comes from the per-seed
differences ``B - A`` (paired by seed where both models ran the same seeds on the same data, as
every campaign does; Welch's interval otherwise), divided by B's mean. Verdicts:

- ``holds``: the interval of ``B - A`` lies above 0;
- ``does not hold``: it lies below 0;
- ``inconclusive``: it contains 0, or a model has fewer than 2 seeds (no interval);
- ``not run``: a model has no run in the results.

A claim over several comparisons (``A`` worst of several, ``A`` best at every horizon) holds
when each of its comparisons holds, does not hold when any does not, and is inconclusive
otherwise.

A baseline is compared in each recipe it was trained with: the recipe GAVA's screen chose
(``STDAN``, ``CS-LSTM``) and, where its own recipe screen found a better one (issue 35,
``baseline_retrain``), that one too (:data:`RETRAINED`: ``STDAN (lr 1e-3)``, ``CS-LSTM (clip
10)``), against the paper's figure of the same model. A claim that GAVA beats a baseline must
hold against the baseline as well trained as we could; a retrained row without runs (another
dataset) is left out of its claim rather than counted as not run.

Two claims are ours, not the paper's (no paper effect is set beside them). One is that GAVA's
default visual sector (the paper's speed thresholds and end sectors, Sec. III-C) is as good as
the best sector of the Optuna study (``sweeps/visual_sector.yaml``; its best trial trained at
the campaign budget by the campaign ``sector_confirm``, model :data:`TUNED_SECTOR`), paired by
seed with ``table1_core``'s GAVA. As every comparison it is judged by the sign of the interval:
it does not hold when the tuned sector is better, holds when it is worse, and an inconclusive
verdict says that these seeds see no difference, within the minimum detectable effect beside it.
The other is that the visual matrix helps most when data is scarce. Its comparisons are of runs
trained on a share of the training vehicles (``data.train_fraction``,
:mod:`gava_lab.reporting.data_efficiency`; the paper's claims are all on the whole split), and
one of them is a contrast of two shares: each seed's relative effect at a share is its ``B - A``
over B's mean at that share (over the seeds where both models ran there, so that their mean is
the comparison's effect), and the contrast is the effects at one share minus those at the other,
paired by seed where both shares have the same seeds (Welch's interval otherwise); it holds when
that interval lies above 0. Beside the verdict:

- the paper's effect: ``rejected`` when the interval of our relative effect excludes the one
  the paper's NGSIM tables give (our data and budget are not the paper's, so this says that
  the paper's size does not carry over here, not that it is wrong on NGSIM);
- the minimum detectable effect: the true mean difference that a two-sided test at 5% on these
  seeds would detect with 80% power, ``MDE = lambda * SE`` with ``SE = s_d / sqrt(n)`` (paired;
  Welch's ``sqrt(s_a^2 / n_a + s_b^2 / n_b)`` otherwise) and ``lambda`` the noncentrality at
  which the noncentral t with the test's degrees of freedom exceeds ``t_{0.975}`` in absolute
  value with probability 0.8 (Cohen, *Statistical Power Analysis for the Behavioral Sciences*,
  1988, ch. 2; 5.65 x SE at n = 3 seeds, where the CI half-width is 4.30 x SE). ``s_d`` is
  itself estimated from the few seeds, so the MDE is as uncertain as the interval;
- the verdict after Holm's step-down correction (Holm, "A simple sequentially rejective
  multiple test procedure", Scand. J. Statist. 6, 1979) over every comparison of every claim
  that has an interval: the two-sided p-values of the t-tests behind the intervals are adjusted
  so that the chance of any false verdict in the whole ledger stays below 5%, then combined per
  claim by the same rule as the raw verdicts.

Every interval is over training seeds on one simulation and its one test split: it measures how
much training varies, not how much another simulation (or real data) would.

    gava-lab claims [results] [--dataset sumo] [--write results/README.md]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import optimize, stats

from gava_lab import results
from gava_lab.data.prediction import HORIZONS_S, horizon_column
from gava_lab.reporting import data_efficiency, paper

HOLDS, FAILS, INCONCLUSIVE, NOT_RUN = "holds", "does not hold", "inconclusive", "not run"
REJECTED, NOT_REJECTED = "rejected", "not rejected"  # the paper's effect size against our interval
ALPHA, POWER = 0.05, 0.8


@dataclass(frozen=True)
class Comparison:
    better: str  # the model claimed to have the lower RMSE
    worse: str
    horizon_s: int = 5
    share: float = data_efficiency.WHOLE  # of the training vehicles both models trained on
    against: float | None = None  # another share: the claim is that the effect at ``share`` exceeds the one here
    optional: bool = False  # left out of its claim where a model has no runs (a retrained baseline's recipe)


@dataclass(frozen=True)
class Claim:
    key: str
    text: str  # the claim, in our words, with where the paper makes it
    comparisons: tuple[Comparison, ...]
    ours: bool = False  # a claim of ours, not the paper's: no paper effect to set beside it


BASELINES = ("STDAN", "CS-LSTM", "S-LSTM")
# model.name of the Table I rows of the baselines' screened recipes (conf/experiment/table1_stdan_lr_double.yaml,
# table1_cslstm_clip10.yaml; campaign baseline_retrain) -> the baseline whose paper figures they share
RETRAINED = {"STDAN (lr 1e-3)": "STDAN", "CS-LSTM (clip 10)": "CS-LSTM"}


def _every_horizon(better: str, others: tuple[str, ...]) -> tuple[Comparison, ...]:
    return tuple(Comparison(better, other, h, optional=other in RETRAINED) for other in others for h in HORIZONS_S)


def _against_each_recipe(better: str, baseline: str, horizon_s: int = 5) -> tuple[Comparison, ...]:
    """``better`` against ``baseline`` in the inherited recipe and in each retrained one."""
    return (Comparison(better, baseline, horizon_s),
            *(Comparison(better, name, horizon_s, optional=True) for name, base in RETRAINED.items() if base == baseline))


TUNED_SECTOR = "GAVA (tuned sector)"  # model.name of the visual-sector study's trials and best trial
SCARCE = 0.05  # the share of the training vehicles our data-efficiency claim calls scarce
CLAIMS = (
    Claim("gava_below_stdan", "GAVA's 5 s RMSE is below STDAN's, the best baseline (NGSIM: 15.2% in the text, "
          "14.7% in Table I; Sec. V-A), in each recipe STDAN was trained with", _against_each_recipe("GAVA", "STDAN")),
    Claim("gava_best_every_horizon", "GAVA is more accurate than every baseline at every horizon (Sec. V-A)",
          _every_horizon("GAVA", (*BASELINES, *RETRAINED))),
    Claim("slstm_worst", "S-LSTM, fully connected pooling, is the weakest of the baselines at 5 s (Sec. V-A)",
          (Comparison("CS-LSTM", "S-LSTM"), Comparison("STDAN", "S-LSTM"),
           *(Comparison(name, "S-LSTM", optional=True) for name in RETRAINED))),
    Claim("no_iam_worst", "GAVA (-IaM) is the weakest variant at 5 s (Sec. V-C, Table II)",
          (Comparison("GAVA", "GAVA (-IaM)"), Comparison("GAVA (-VM)", "GAVA (-IaM)"),
           Comparison("GAVA (+NVM)", "GAVA (-IaM)"))),
    Claim("no_iam_below_slstm", "GAVA (-IaM) is worse than S-LSTM at 5 s (Sec. V-C)",
          (Comparison("S-LSTM", "GAVA (-IaM)"),)),
    Claim("vm_helps", "Removing the visual matrix hurts: GAVA (-VM) is worse than GAVA at 5 s (Sec. V-C)",
          (Comparison("GAVA", "GAVA (-VM)"),)),
    Claim("nvm_worse", "Adding the features the visual matrix did not weigh makes it worse: GAVA (+NVM) is worse "
          "than GAVA at 5 s (Sec. V-C)", (Comparison("GAVA", "GAVA (+NVM)"),)),
    Claim("vm_helps_most_when_scarce", "Ours, not the paper's: the visual matrix helps most when data is scarce. "
          f"Trained on {SCARCE:.0%} of the training vehicles, GAVA (-VM) is worse than GAVA at 5 s, and by more than "
          f"on all of them: the effect at {SCARCE:.0%} minus the effect at 100%, each seed's B - A over B's mean at "
          "its share, is above 0 (issue 35)",
          (Comparison("GAVA", "GAVA (-VM)", share=SCARCE),
           Comparison("GAVA", "GAVA (-VM)", share=SCARCE, against=data_efficiency.WHOLE)), ours=True),
    Claim("paper_sector_as_good", "The paper's speed thresholds are as good as the best found: GAVA (tuned sector), "
          "the best trial of the Optuna study of the visual sector, is no better than GAVA at 5 s (ours; Sec. III-C)",
          (Comparison("GAVA", TUNED_SECTOR),), ours=True),
)


def claim_models() -> list[str]:
    """The models the claims compare, in the order they first appear."""
    return list(dict.fromkeys(m for claim in CLAIMS for c in claim.comparisons for m in (c.better, c.worse)))


def per_seed(frame: pd.DataFrame, model: str, metric: str, share: float = data_efficiency.WHOLE) -> pd.Series:
    """``metric`` of ``model``'s trained runs on ``share`` of the training vehicles by seed (runs
    of one seed averaged)."""
    if frame.empty or metric not in frame:
        return pd.Series(dtype=float)
    rows = data_efficiency.at_share(frame, share)
    rows = rows[(rows["model"] == model) & rows["seed"].notna()]
    return rows.groupby("seed")[metric].mean().dropna()


def relative_effects(frame: pd.DataFrame, c: Comparison, share: float) -> pd.Series:
    """Per seed where both models ran on ``share``: ``B - A`` over B's mean over those seeds."""
    metric = horizon_column(c.horizon_s)
    better, worse = per_seed(frame, c.better, metric, share), per_seed(frame, c.worse, metric, share)
    common = better.index.intersection(worse.index)
    return (worse[common] - better[common]) / worse[common].mean()


@dataclass(frozen=True)
class Difference:
    """``worse - better`` of two per-seed series: its mean, standard error and the t-test's
    degrees of freedom (NaN with fewer than 2 seeds), the seeds and whether they are paired."""

    mean: float
    se: float
    dof: float
    seeds: int
    paired: bool

    def half_width(self, confidence: float = 0.95) -> float:
        return float(stats.t.ppf(0.5 + confidence / 2, self.dof) * self.se) if self.dof > 0 else math.nan

    @property
    def p_value(self) -> float:
        """Two-sided p-value of the t-test of ``mean = 0`` (NaN without an interval)."""
        if not self.dof > 0:
            return math.nan
        if self.se == 0:
            return 0.0 if self.mean != 0 else 1.0
        return float(2 * stats.t.sf(abs(self.mean) / self.se, self.dof))

    @property
    def detectable(self) -> float:
        """The minimum detectable difference (m): ``noncentrality(dof) * se``."""
        return detectable_noncentrality(self.dof) * self.se if self.dof > 0 else math.nan


def difference(better: pd.Series, worse: pd.Series) -> Difference:
    """The paired difference by seed when both series hold the same seeds (at least 2), else
    Welch's for two independent samples."""
    common = better.index.intersection(worse.index)
    if len(common) >= 2 and len(common) == len(better) == len(worse):
        d = (worse[common] - better[common]).to_numpy(float)
        return Difference(float(d.mean()), float(d.std(ddof=1) / math.sqrt(d.size)), d.size - 1, d.size, True)
    a, b = better.to_numpy(float), worse.to_numpy(float)
    mean = float(b.mean() - a.mean()) if a.size and b.size else math.nan
    if a.size < 2 or b.size < 2:
        return Difference(mean, math.nan, math.nan, min(a.size, b.size), False)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    dof = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1)) if va + vb > 0 else a.size + b.size - 2
    return Difference(mean, math.sqrt(va + vb), float(dof), min(a.size, b.size), False)


def detectable_noncentrality(dof: float, alpha: float = ALPHA, power: float = POWER) -> float:
    """The noncentrality lambda at which a two-sided t-test at level ``alpha`` with ``dof``
    degrees of freedom rejects with probability ``power``: the minimum detectable effect in
    units of the standard error."""
    critical = stats.t.ppf(1 - alpha / 2, dof)

    def shortfall(lam: float) -> float:  # the lower tail is negligible (scipy gives NaN far out)
        return stats.nct.sf(critical, dof, lam) + np.nan_to_num(stats.nct.cdf(-critical, dof, lam)) - power

    return float(optimize.brentq(shortfall, 0.0, 10 * critical + 10))


def holm_adjusted(p_values: pd.Series) -> pd.Series:
    """Holm's step-down adjusted p-values (Holm 1979) over the non-NaN entries: the i-th
    smallest of m is ``max over j <= i of min(1, (m - j + 1) p_(j))``; NaN stays NaN."""
    valid = p_values.dropna().sort_values(kind="stable")
    m = len(valid)
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * valid.to_numpy(float)))
    return pd.Series(adjusted, index=valid.index).reindex(p_values.index)


def paper_verdict(effect: float, half: float, paper_effect: float) -> str:
    """``rejected`` when the interval ``effect ± half`` excludes the paper's effect; NaN where
    either is missing."""
    if any(math.isnan(v) for v in (effect, half, paper_effect)):
        return math.nan
    return REJECTED if abs(paper_effect - effect) > half else NOT_REJECTED


def verdict(mean: float, half: float) -> str:
    if math.isnan(mean):
        return NOT_RUN
    if math.isnan(half):
        return INCONCLUSIVE
    return HOLDS if mean - half > 0 else FAILS if mean + half < 0 else INCONCLUSIVE


def tested_verdict(mean: float, p_value: float, alpha: float = ALPHA) -> str:
    """The verdict of a two-sided test at ``alpha`` (the same as :func:`verdict` for the
    unadjusted p-value, up to rounding at the boundary)."""
    if math.isnan(mean):
        return NOT_RUN
    if math.isnan(p_value) or p_value >= alpha:
        return INCONCLUSIVE
    return HOLDS if mean > 0 else FAILS


def _combined(verdicts: list[str]) -> str:
    if NOT_RUN in verdicts:
        return NOT_RUN
    if FAILS in verdicts:
        return FAILS
    return HOLDS if all(v == HOLDS for v in verdicts) else INCONCLUSIVE


def _reported_ngsim() -> pd.DataFrame:
    """The paper's NGSIM rows of Tables I and II, one per model (GAVA's from Table I)."""
    reported = pd.concat([paper.table1(), paper.table2()], ignore_index=True)
    return reported[reported["dataset"] == "NGSIM"].drop_duplicates("model").set_index("model")


def _paper_effect(comparison: Comparison, reported: pd.DataFrame) -> float:
    """The paper's relative effect on NGSIM from its reported tables (NaN where it has none)."""
    values = reported[horizon_column(comparison.horizon_s)]
    better, worse = (RETRAINED.get(m, m) for m in (comparison.better, comparison.worse))
    if better not in values or worse not in values:
        return math.nan
    return (float(values[worse]) - float(values[better])) / float(values[worse])


def comparisons(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per comparison of every claim: its share of the training vehicles (and the share
    a contrast sets it against), measured difference (m), its interval, the relative effect and
    its interval, the paper's relative effect and whether our interval rejects it, the minimum
    detectable relative effect, seeds, pairing, the t-test's p-value, the verdict, and the
    p-value and verdict after Holm's correction over every comparison."""
    reported = _reported_ngsim()
    rows = [{"claim": claim.key, **comparison_row(frame, c, math.nan if claim.ours else _paper_effect(c, reported))}
            for claim in CLAIMS for c in claim.comparisons
            if not (c.optional and (per_seed(frame, c.better, horizon_column(c.horizon_s), c.share).empty
                                    or per_seed(frame, c.worse, horizon_column(c.horizon_s), c.share).empty))]
    table = pd.DataFrame(rows)
    table["p_holm"] = holm_adjusted(table["p_value"])
    table["verdict_holm"] = [tested_verdict(e, p) for e, p in zip(table["effect"], table["p_holm"])]
    return table


def comparison_row(frame: pd.DataFrame, c: Comparison, paper_effect: float = math.nan) -> dict:
    """One row of :func:`comparisons` (without the claim and Holm's columns). A contrast of two
    shares has its effects' difference as its effect and no difference in metres."""
    if c.against is not None:
        d = difference(relative_effects(frame, c, c.against), relative_effects(frame, c, c.share))
        half = d.half_width()
        effect = {"difference_m": math.nan, "difference_ci95": math.nan, "effect": d.mean, "effect_ci95": half,
                  "detectable_m": math.nan, "detectable": d.detectable}
    else:
        metric = horizon_column(c.horizon_s)
        better, worse = per_seed(frame, c.better, metric, c.share), per_seed(frame, c.worse, metric, c.share)
        d = difference(better, worse)
        half = d.half_width()
        base = float(worse.mean()) if len(worse) else math.nan
        relative = (lambda v: v / base) if base else (lambda v: math.nan)  # noqa: E731
        effect = {"difference_m": d.mean, "difference_ci95": half, "effect": relative(d.mean),
                  "effect_ci95": relative(half), "detectable_m": d.detectable, "detectable": relative(d.detectable)}
    return {"better": c.better, "worse": c.worse, "horizon_s": c.horizon_s, "share": c.share,
            "against": math.nan if c.against is None else c.against, **effect, "paper_effect": paper_effect,
            "paper": paper_verdict(effect["effect"], effect["effect_ci95"], paper_effect),
            "seeds": d.seeds, "paired": d.paired, "p_value": d.p_value, "verdict": verdict(d.mean, half)}


def paired_seeds(frame: pd.DataFrame, c: Comparison) -> pd.DataFrame:
    """Per seed where either model ran (on ``c.share``): both models' test RMSE at ``c``'s
    horizon and ``worse - better`` (m; NaN where one of them has no run of that seed)."""
    metric = horizon_column(c.horizon_s)
    better, worse = per_seed(frame, c.better, metric, c.share), per_seed(frame, c.worse, metric, c.share)
    table = pd.DataFrame({c.better: better, c.worse: worse}).rename_axis("seed").reset_index()
    table["seed"] = table["seed"].astype(int)
    table[f"{c.worse} - {c.better}"] = table[c.worse] - table[c.better]
    return table


def ledger(frame: pd.DataFrame) -> pd.DataFrame:
    """One line per claim: the claim, our effect (the first comparison's, or the range over its
    comparisons), the paper's and whether our interval rejects it, the minimum detectable
    effect, the seeds, the verdict and the verdict after Holm's correction."""
    parts = comparisons(frame)
    lines = []
    for claim in CLAIMS:
        part = parts[parts["claim"] == claim.key]
        by_share = part["against"].notna().any()
        measured, detectable, seeds = (_share_texts(frame, part) if by_share else
                                       (_effect_text(part), _detectable_text(part), _seeds_text(part)))
        lines.append({"claim": claim.text, "measured": measured, "paper": _paper_text(part),
                      "paper's effect": _paper_verdict_text(part), "detectable": detectable,
                      "seeds": seeds, "verdict": _combined(list(part["verdict"])),
                      "Holm": _combined(list(part["verdict_holm"]))})
    return pd.DataFrame(lines)


def _share_texts(frame: pd.DataFrame, part: pd.DataFrame) -> tuple[str, str, str]:
    """The measured, detectable and seeds cells of a claim contrasting two shares: the effect at
    each share, their difference (percentage points), and the seeds both models ran at each
    share out of the data-efficiency campaign's."""
    contrast = part[part["against"].notna()].iloc[0]
    scarce, whole = float(contrast["share"]), float(contrast["against"])
    at = {share: Comparison(contrast["better"], contrast["worse"], int(contrast["horizon_s"]), share)
          for share in (scarce, whole)}
    rows = {share: comparison_row(frame, c) for share, c in at.items()}
    label = data_efficiency.share_label
    contrast_label = f"{label(scarce)} minus {label(whole)}"

    def cell(mean: float, half: float, unit: str) -> str:
        if math.isnan(mean):
            return NOT_RUN
        return f"{100 * mean:+.1f}{unit}" + (f" ({results.NO_CI})" if math.isnan(half) else f" ± {100 * half:.1f}")

    measured = [f"{label(s)}: {cell(r['effect'], r['effect_ci95'], '%')}" for s, r in rows.items()]
    measured.append(f"{contrast_label}: {cell(contrast['effect'], contrast['effect_ci95'], ' pp')}")
    detectable = [f"{name}: {100 * value:.1f}{unit}" for name, value, unit in (
        (label(scarce), rows[scarce]["detectable"], "%"), (contrast_label, contrast["detectable"], " pp"))
        if not math.isnan(value)]
    _, planned_seeds = data_efficiency.planned()
    seeds = [f"{label(s)}: {len(relative_effects(frame, c, s))} of {planned_seeds}" for s, c in at.items()]
    return ("; ".join(measured), "; ".join(detectable) or "-",
            ", ".join(seeds) + (" (paired)" if contrast["paired"] else ""))


def _paper_verdict_text(part: pd.DataFrame) -> str:
    judged = part["paper"].dropna()
    if judged.empty:
        return "-"
    rejected = int((judged == REJECTED).sum())
    if len(part) == 1:
        return judged.iloc[0]
    return f"{REJECTED} in {rejected} of {len(judged)}"


def _detectable_text(part: pd.DataFrame) -> str:
    values = 100 * part["detectable"].dropna()
    if values.empty:
        return "-"
    if len(values) == 1:
        return f"{values.iloc[0]:.1f}%"
    return f"{values.min():.1f}% to {values.max():.1f}%"


def _effect_text(part: pd.DataFrame) -> str:
    measured = part.dropna(subset=["effect"])
    if measured.empty:
        return "-"
    if len(part) == 1:
        row = part.iloc[0]
        ci = "" if math.isnan(row["effect_ci95"]) else f" ± {100 * row['effect_ci95']:.1f}"
        return f"{100 * row['effect']:+.1f}%{ci}"
    held = int((measured["verdict"] == HOLDS).sum())
    low, high = 100 * measured["effect"].min(), 100 * measured["effect"].max()
    span = f"{low:+.1f}%" if len(measured) == 1 else f"{low:+.1f}% to {high:+.1f}%"
    if len(measured) == len(part):
        return f"{span} over {len(part)} comparisons ({held} hold)"
    return f"{span} over {len(measured)} of {len(part)} comparisons ({held} hold, {len(part) - len(measured)} not run)"


def _paper_text(part: pd.DataFrame) -> str:
    effects = part["paper_effect"].dropna()
    if effects.empty:
        return "-"
    if len(part) == 1 or effects.nunique() == 1:
        return f"{100 * effects.iloc[0]:+.1f}%"
    return f"{100 * effects.min():+.1f}% to {100 * effects.max():+.1f}%"


def _seeds_text(part: pd.DataFrame) -> str:
    seeds = sorted(set(int(n) for n in part["seeds"]))
    return ", ".join(map(str, seeds)) + (" (paired)" if part["paired"].all() and seeds and seeds[0] > 1 else "")


def ledger_markdown(frame: pd.DataFrame, dataset: str, scenario: str | None = None) -> str:
    """The ledger as a markdown table with its caption and the provenance of its runs;
    ``scenario``: the SUMO scenario the runs are of, named in the caption (None: the default)."""
    from gava_lab.reporting.outputs import to_markdown

    parts = comparisons(frame)
    family = int(parts["p_value"].notna().sum())
    where = f"`{dataset}`, scenario `{scenario}`" if scenario else f"`{dataset}`"
    command = f"gava-lab claims --scenario {scenario}" if scenario else "gava-lab claims"
    caption = (f"Claims ledger on {where} (`{command}`): effect = (B - A) / B of the 5 s test RMSE of "
               "the claim's better model A against B, mean ± 95% CI over training seeds; paper: the same from "
               "its reported NGSIM tables; paper's effect: `rejected` where our interval excludes the paper's "
               "effect (its size does not carry over to these data and this budget; it says nothing of NGSIM); "
               "detectable: the smallest true effect a two-sided test at 5% on these seeds finds with 80% power "
               "(noncentral t times the standard error of the difference, Cohen 1988); Holm: the verdict after "
               f"Holm's correction (Holm 1979) over the {family} comparisons with an interval, family-wise 5%. "
               "A claim marked ours is not the paper's: it has no paper effect; one that compares shares of the "
               "training vehicles (`data.train_fraction`) gives each share in its cells with the seeds done of "
               "those its campaign plans.")
    return "\n\n".join([caption, to_markdown(ledger(frame)).rstrip("\n"), *ledger_notes(frame)])


def ledger_notes(frame: pd.DataFrame) -> list[str]:
    """The provenance lines under the ledger: what its intervals cover and the step each run
    of the claims' models was tested at."""
    judged = frame[frame["model"].isin(claim_models())] if "model" in frame else frame
    steps = results.checkpoint_steps_note(data_efficiency.labelled_by_share(judged))
    return [note for note in (seeds_note(judged), steps) if note]


def seeds_note(frame: pd.DataFrame) -> str | None:
    """What the intervals cover: training seeds on the simulations the runs' data came from."""
    if frame.empty or "run_dir" not in frame:
        return None
    from gava_lab.runs import RunDir

    simulations = sorted({str(RunDir(d).value("simulation.seed")) for d in frame["run_dir"].unique()})
    if simulations == ["None"]:
        return "The intervals cover training seeds on one data set and its one test split, not data variation."
    which = (f"one simulation (SUMO seed {simulations[0]})" if len(simulations) == 1
             else f"the simulations of SUMO seeds {', '.join(simulations)}")
    return (f"The intervals cover training seeds on {which} and its one test split: they say how much training "
            "varies, not how much another simulation, another road or real data would.")


BEGIN, END = "<!-- claims ledger: gava-lab claims --write results/README.md -->", "<!-- end of the claims ledger -->"


def block_markers(scenario: str | None = None) -> tuple[str, str]:
    """The comment lines around a ledger block: :data:`BEGIN`, :data:`END` for the default
    scenario, markers naming ``scenario`` for another (each scenario has its own block)."""
    if not scenario:
        return BEGIN, END
    return (f"<!-- claims ledger ({scenario}): gava-lab claims --scenario {scenario} --write results/README.md -->",
            f"<!-- end of the claims ledger ({scenario}) -->")


def write_block(path: str | Path, text: str, scenario: str | None = None) -> Path:
    """Replace the ledger block of ``scenario`` in a markdown file (between its markers)."""
    from gava_lab.files import write_atomic

    path = Path(path)
    begin, end = block_markers(scenario)
    doc = path.read_text()
    if begin not in doc or end not in doc:
        raise ValueError(f"{path}: no claims ledger block ({begin} ... {end}) to replace")
    head, rest = doc.split(begin, 1)
    return write_atomic(path, head + begin + "\n" + text + "\n" + end + rest.split(end, 1)[1])


def read_block(path: str | Path, scenario: str | None = None) -> str:
    """The ledger block of ``scenario`` in a markdown file, as :func:`write_block` wrote it."""
    begin, end = block_markers(scenario)
    return Path(path).read_text().split(begin, 1)[1].split(end, 1)[0].strip("\n")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab claims", description=__doc__.split("\n\n")[0])
    parser.add_argument("root", nargs="?", default="results", type=Path, help="runs root (default: results)")
    parser.add_argument("--dataset", default="sumo", help="our dataset name of the runs to judge (default: sumo)")
    parser.add_argument("--scenario", default=None,
                        help="the SUMO scenario (simulation.name) of the runs to judge (default: the main job's)")
    parser.add_argument("--write", type=Path, default=None, help="replace the ledger block of this markdown file")
    args = parser.parse_args(argv)
    text = ledger_markdown(default_runs(args.root, args.dataset, args.scenario), args.dataset, args.scenario)
    if args.write:
        print(f"claims ledger written to {write_block(args.write, text, args.scenario)}")
    else:
        print(text)


def default_runs(root: str | Path, dataset: str = "sumo", scenario: str | None = None) -> pd.DataFrame:
    """The trained runs of ``root`` on ``dataset`` that make one comparison: on the simulated
    data only those of ``scenario`` (``simulation.name``; None: the main job's, ``default``) at
    the default AV penetration (the mixed-autonomy runs at other rates are another study), and
    of those only the runs of the main setting
    (:func:`~gava_lab.reporting.runinfo.comparable_runs`: the overrides besides experiment, seed,
    each model's recipe and the share of the training vehicles shared by the most experiments), so
    that no claim averages runs of another budget or option, e.g. issue 18's GAVA runs at the demo
    budget beside the campaign's. Each run's share is its ``train_fraction`` (1.0: the whole
    split), and only the claims that name a share read the runs of other shares."""
    from gava_lab.config import compose
    from gava_lab.reporting.runinfo import (NOT_A_SETTING, NOT_A_SETTING_PREFIXES, PER_MODEL_RECIPE, SHARE_KEYS,
                                            add_config_columns, comparable_runs, with_train_fraction)

    frame = results.collect(root) if Path(root).exists() else pd.DataFrame(columns=["dataset", "model", "seed"])
    frame = frame[frame["dataset"] == dataset]
    if dataset == "sumo" and "run_dir" in frame and len(frame):
        frame = add_config_columns(frame, {"simulation": "simulation.name"})
        frame = frame[frame["simulation"] == (scenario or compose("train").simulation.name)].drop(columns="simulation")
    if dataset == "sumo" and "av_penetration" in frame:
        default = float(compose("train").simulation.vehicles.av_penetration)
        frame = frame[frame["av_penetration"].astype(float).sub(default).abs() < 1e-9]
    if "run_dir" in frame and len(frame):
        frame = comparable_runs(frame, ignore=(*NOT_A_SETTING, *SHARE_KEYS),
                                ignore_prefixes=(*NOT_A_SETTING_PREFIXES, *PER_MODEL_RECIPE))[0]
        frame = with_train_fraction(frame.drop(columns="setting"))
    return frame.reset_index(drop=True)
