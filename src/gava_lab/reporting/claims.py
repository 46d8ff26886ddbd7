"""The claims ledger: each claim of the paper's experiments (Liao et al., ICRA 2024, Sec. V,
"Experimental Results" and "Ablation Studies") in one line, our measured effect with its 95%
confidence interval over training seeds, and a verdict computed from the runs.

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

    gava-lab claims [results] [--dataset sumo] [--write results/README.md]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from scipy import stats

from gava_lab.data.prediction import HORIZONS_S, horizon_column
from gava_lab.reporting import paper
from gava_lab.results import mean_ci

HOLDS, FAILS, INCONCLUSIVE, NOT_RUN = "holds", "does not hold", "inconclusive", "not run"


@dataclass(frozen=True)
class Comparison:
    better: str  # the model claimed to have the lower RMSE
    worse: str
    horizon_s: int = 5


@dataclass(frozen=True)
class Claim:
    key: str
    text: str  # the claim, in our words, with where the paper makes it
    comparisons: tuple[Comparison, ...]


def _every_horizon(better: str, others: tuple[str, ...]) -> tuple[Comparison, ...]:
    return tuple(Comparison(better, other, h) for other in others for h in HORIZONS_S)


BASELINES = ("STDAN", "CS-LSTM", "S-LSTM")
CLAIMS = (
    Claim("gava_below_stdan", "GAVA's 5 s RMSE is below STDAN's, the best baseline (NGSIM: 15.2% in the text, "
          "14.7% in Table I; Sec. V-A)", (Comparison("GAVA", "STDAN"),)),
    Claim("gava_best_every_horizon", "GAVA is more accurate than every baseline at every horizon (Sec. V-A)",
          _every_horizon("GAVA", BASELINES)),
    Claim("slstm_worst", "S-LSTM, fully connected pooling, is the weakest of the baselines at 5 s (Sec. V-A)",
          (Comparison("CS-LSTM", "S-LSTM"), Comparison("STDAN", "S-LSTM"))),
    Claim("no_iam_worst", "GAVA (-IaM) is the weakest variant at 5 s (Sec. V-C, Table II)",
          (Comparison("GAVA", "GAVA (-IaM)"), Comparison("GAVA (-VM)", "GAVA (-IaM)"),
           Comparison("GAVA (+NVM)", "GAVA (-IaM)"))),
    Claim("no_iam_below_slstm", "GAVA (-IaM) is worse than S-LSTM at 5 s (Sec. V-C)",
          (Comparison("S-LSTM", "GAVA (-IaM)"),)),
    Claim("vm_helps", "Removing the visual matrix hurts: GAVA (-VM) is worse than GAVA at 5 s (Sec. V-C)",
          (Comparison("GAVA", "GAVA (-VM)"),)),
    Claim("nvm_worse", "Adding the features the visual matrix did not weigh makes it worse: GAVA (+NVM) is worse "
          "than GAVA at 5 s (Sec. V-C)", (Comparison("GAVA", "GAVA (+NVM)"),)),
)


def per_seed(frame: pd.DataFrame, model: str, metric: str) -> pd.Series:
    """``metric`` of ``model``'s trained runs by seed (runs of one seed averaged)."""
    if frame.empty or metric not in frame:
        return pd.Series(dtype=float)
    rows = frame[(frame["model"] == model) & frame["seed"].notna()]
    return rows.groupby("seed")[metric].mean().dropna()


def difference_ci(better: pd.Series, worse: pd.Series, confidence: float = 0.95) -> tuple[float, float, int, bool]:
    """(mean of worse - better, CI half-width, seeds, paired) of two per-seed series; the
    half-width is NaN with fewer than 2 seeds."""
    common = better.index.intersection(worse.index)
    if len(common) >= 2 and len(common) == len(better) == len(worse):
        mean, half, n = mean_ci(worse[common] - better[common], confidence)
        return mean, half, n, True
    a, b = better.to_numpy(float), worse.to_numpy(float)
    mean = float(b.mean() - a.mean()) if a.size and b.size else math.nan
    if a.size < 2 or b.size < 2:
        return mean, math.nan, min(a.size, b.size), False
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    dof = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1)) if va + vb > 0 else a.size + b.size - 2
    half = stats.t.ppf(0.5 + confidence / 2, dof) * math.sqrt(va + vb)
    return mean, float(half), min(a.size, b.size), False


def verdict(mean: float, half: float) -> str:
    if math.isnan(mean):
        return NOT_RUN
    if math.isnan(half):
        return INCONCLUSIVE
    return HOLDS if mean - half > 0 else FAILS if mean + half < 0 else INCONCLUSIVE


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
    if comparison.better not in values or comparison.worse not in values:
        return math.nan
    worse = float(values[comparison.worse])
    return (worse - float(values[comparison.better])) / worse


def comparisons(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per comparison of every claim: measured difference (m), its interval, the
    relative effect and its interval, the paper's relative effect, seeds, pairing, verdict."""
    rows, reported = [], _reported_ngsim()
    for claim in CLAIMS:
        for c in claim.comparisons:
            metric = horizon_column(c.horizon_s)
            better, worse = per_seed(frame, c.better, metric), per_seed(frame, c.worse, metric)
            mean, half, n, paired = difference_ci(better, worse)
            base = float(worse.mean()) if len(worse) else math.nan
            rows.append({"claim": claim.key, "better": c.better, "worse": c.worse, "horizon_s": c.horizon_s,
                         "difference_m": mean, "difference_ci95": half, "effect": mean / base if base else math.nan,
                         "effect_ci95": half / base if base else math.nan, "paper_effect": _paper_effect(c, reported),
                         "seeds": n, "paired": paired, "verdict": verdict(mean, half)})
    return pd.DataFrame(rows)


def ledger(frame: pd.DataFrame) -> pd.DataFrame:
    """One line per claim: the claim, our effect (the first comparison's, or the range over its
    comparisons), the paper's, the seeds and the verdict."""
    parts = comparisons(frame)
    lines = []
    for claim in CLAIMS:
        part = parts[parts["claim"] == claim.key]
        lines.append({"claim": claim.text, "measured": _effect_text(part), "paper": _paper_text(part),
                      "seeds": _seeds_text(part), "verdict": _combined(list(part["verdict"]))})
    return pd.DataFrame(lines)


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
    if len(part) == 1:
        return f"{100 * effects.iloc[0]:+.1f}%"
    return f"{100 * effects.min():+.1f}% to {100 * effects.max():+.1f}%"


def _seeds_text(part: pd.DataFrame) -> str:
    seeds = sorted(set(int(n) for n in part["seeds"]))
    return ", ".join(map(str, seeds)) + (" (paired)" if part["paired"].all() and seeds and seeds[0] > 1 else "")


def ledger_markdown(frame: pd.DataFrame, dataset: str) -> str:
    """The ledger as a markdown table with its caption."""
    from gava_lab.reporting.outputs import to_markdown

    caption = (f"Claims ledger on `{dataset}` (`gava-lab claims`): effect = (B - A) / B of the 5 s test RMSE of "
               "the claim's better model A against B, mean ± 95% CI over training seeds; paper: the same from "
               "its reported NGSIM tables.")
    return caption + "\n\n" + to_markdown(ledger(frame)).rstrip("\n")


BEGIN, END = "<!-- claims ledger: gava-lab claims --write results/README.md -->", "<!-- end of the claims ledger -->"


def write_block(path: str | Path, text: str) -> Path:
    """Replace the ledger block of a markdown file (between :data:`BEGIN` and :data:`END`)."""
    from gava_lab.files import write_atomic

    path = Path(path)
    doc = path.read_text()
    if BEGIN not in doc or END not in doc:
        raise ValueError(f"{path}: no claims ledger block ({BEGIN} ... {END}) to replace")
    head, rest = doc.split(BEGIN, 1)
    return write_atomic(path, head + BEGIN + "\n" + text + "\n" + END + rest.split(END, 1)[1])


def read_block(path: str | Path) -> str:
    """The ledger block of a markdown file, as :func:`write_block` wrote it."""
    return Path(path).read_text().split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab claims", description=__doc__.split("\n\n")[0])
    parser.add_argument("root", nargs="?", default="results", type=Path, help="runs root (default: results)")
    parser.add_argument("--dataset", default="sumo", help="our dataset name of the runs to judge (default: sumo)")
    parser.add_argument("--write", type=Path, default=None, help="replace the ledger block of this markdown file")
    args = parser.parse_args(argv)
    text = ledger_markdown(default_runs(args.root, args.dataset), args.dataset)
    if args.write:
        print(f"claims ledger written to {write_block(args.write, text)}")
    else:
        print(text)


def default_runs(root: str | Path, dataset: str = "sumo") -> pd.DataFrame:
    """The trained runs of ``root`` on ``dataset`` that make one comparison: on the simulated
    data only those at the default AV penetration (the mixed-autonomy runs at other rates are
    another study), and of those only the runs of the main setting
    (:func:`~gava_lab.reporting.runinfo.comparable_runs`: the overrides besides experiment, seed
    and each model's recipe shared by the most experiments), so that no claim averages runs of
    another budget or option, e.g. issue 18's GAVA runs at the demo budget beside the campaign's."""
    from gava_lab import results
    from gava_lab.config import compose
    from gava_lab.reporting.runinfo import NOT_A_SETTING_PREFIXES, PER_MODEL_RECIPE, comparable_runs

    frame = results.collect(root) if Path(root).exists() else pd.DataFrame(columns=["dataset", "model", "seed"])
    frame = frame[frame["dataset"] == dataset]
    if dataset == "sumo" and "av_penetration" in frame:
        default = float(compose("train").simulation.vehicles.av_penetration)
        frame = frame[frame["av_penetration"].astype(float).sub(default).abs() < 1e-9]
    if "run_dir" in frame and len(frame):
        frame = comparable_runs(frame, ignore_prefixes=(*NOT_A_SETTING_PREFIXES, *PER_MODEL_RECIPE))[0]
        frame = frame.drop(columns="setting")
    return frame.reset_index(drop=True)
