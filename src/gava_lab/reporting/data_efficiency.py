"""Issue 35's data efficiency: GAVA and GAVA (-VM) trained on shares of the training vehicles
(``data.train_fraction``: ``gava-lab campaign data_efficiency`` trains 5% and 20%; the whole
split is the Table I and II runs), each tested on the whole default test split.

The runs are those the claims ledger judges (:func:`gava_lab.reporting.claims.default_runs`,
which gives each its ``train_fraction``). Every cell says how many of the campaign's seeds it
has: a mean with its 95% Student-t interval over seeds where n >= 2, a point without one where
n = 1; the differences subtract GAVA from GAVA (-VM) seed by seed within a share
(:func:`gava_lab.reporting.groups.paired_gain`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from gava_lab import results
from gava_lab.data.prediction import horizon_label
from gava_lab.reporting import groups
from gava_lab.reporting.palette import colours
from gava_lab.reporting.runinfo import TRAIN_FRACTION_KEY

CAMPAIGN = "data_efficiency"
OURS, REFERENCE = "GAVA", "GAVA (-VM)"
WHOLE = 1.0  # the share of a run on the whole training split
COMMAND = f"gava-lab campaign {CAMPAIGN}"


@lru_cache(maxsize=1)
def planned() -> tuple[tuple[float, ...], int]:
    """The shares the campaign trains, with the whole split, and its number of seeds per share."""
    from gava_lab.campaign import load_campaign

    spec = load_campaign(CAMPAIGN)
    shares = {float(str(o).split("=", 1)[1]) for own in spec["experiments"].values() for o in own
              if str(o).startswith(f"{TRAIN_FRACTION_KEY}=")}
    return tuple(sorted(shares | {WHOLE})), len(spec["seeds"])


def share_label(share: float) -> str:
    """``'5%'`` for 0.05."""
    return f"{share:.0%}"


def shares_of(frame: pd.DataFrame) -> pd.Series:
    """Each row's share of the training vehicles (the whole split where the frame has none)."""
    if "train_fraction" in frame:
        return frame["train_fraction"].astype(float)
    return pd.Series(WHOLE, index=frame.index, dtype=float)


def at_share(frame: pd.DataFrame, share: float) -> pd.DataFrame:
    """The rows of ``frame`` trained on ``share`` of the training vehicles."""
    return frame[np.isclose(shares_of(frame), share)]


def labelled_by_share(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy, the whole split's rows first, with ``model`` named by its share where that is not
    the whole split (``'GAVA at 5%'``), so that notes by model keep the shares apart."""
    shares = shares_of(frame)
    out = frame.assign(model=[m if math.isclose(s, WHOLE) else f"{m} at {share_label(s)}"
                              for m, s in zip(frame["model"], shares)])
    return out.iloc[np.argsort(-shares.to_numpy(), kind="stable")]


def pair_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The trained runs of GAVA and GAVA (-VM), with their shares."""
    pair = runs[runs["model"].isin([OURS, REFERENCE]) & runs["seed"].notna()]
    return pair.assign(train_fraction=shares_of(pair))


def share_summary(runs: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per model and share: the mean of ``metric``, its 95% interval half-width and ``n`` seeds."""
    pair = pair_runs(runs)
    if pair.empty:
        return pd.DataFrame(columns=["model", "train_fraction", metric, f"{metric}_ci95", "n"])
    summary = results.summarize(pair, metrics=[metric], by=("model", "train_fraction"))
    return summary.sort_values(["model", "train_fraction"]).reset_index(drop=True)


def paired_by_share(runs: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per share: GAVA (-VM) minus GAVA (``gain``, metres; positive where the visual matrix
    helps), paired by seed, with its 95% interval half-width and the ``pairs``."""
    pair = pair_runs(runs)
    if pair.empty:
        return pd.DataFrame(columns=["train_fraction", "gain", "gain_ci95", "relative_gain", "pairs"])
    gains = groups.paired_gain(pair, None, OURS, REFERENCE, metric, pair_on=("dataset", "train_fraction", "seed"))
    return gains.drop(columns=["dataset", "group"]).sort_values("train_fraction").reset_index(drop=True)


def seeds_done(summary: pd.DataFrame) -> dict[tuple[str, float], int]:
    """``{(model, share): seeds}`` for both models at every planned share, 0 where none ran."""
    shares, _ = planned()
    done = {(m, s): 0 for m in (OURS, REFERENCE) for s in shares}
    for row in summary.itertuples():
        done[row.model, float(row.train_fraction)] = int(row.n)
    return done


def unfinished(summary: pd.DataFrame) -> list[str]:
    """The cells with fewer seeds than the campaign plans: ``'GAVA at 20%: 0 of 3 seeds'``."""
    _, seeds = planned()
    return [f"{model} at {share_label(share)}: {n} of {seeds} seeds"
            for (model, share), n in seeds_done(summary).items() if n < seeds]


def _n_label(n: int, seeds: int) -> str:
    return f"n = {n} of {seeds}" + (", no CI" if n == 1 else "")


def _draw(ax, x, mean, half, n: int, seeds: int, colour, label=None, offset: float = 1.0) -> None:
    """One cell: a point with its interval where it has one, its seed count beside it, on the
    side the point is offset to (so that two models' labels at one share do not overlap)."""
    ax.errorbar([x * offset], [mean], yerr=None if math.isnan(half) else [half], marker="o", capsize=3,
                color=colour, label=label, linestyle="none")
    left = offset < 1.0
    ax.annotate(_n_label(n, seeds), (x * offset, mean), textcoords="offset points", xytext=(-7 if left else 7, -2),
                ha="right" if left else "left", fontsize=6, color=colour)


def _share_axis(ax, shares) -> None:
    ax.set_xscale("log")
    ax.set_xticks(list(shares), [share_label(s) for s in shares])
    ax.minorticks_off()
    ax.set_xlim(min(shares) / 1.6, max(shares) * 1.6)
    ax.set_xlabel("share of the training vehicles (log scale)")
    ax.grid(alpha=0.3)


def figure(summary: pd.DataFrame, gains: pd.DataFrame, metric: str):
    """Two panels against the share of the training vehicles: ``metric`` of GAVA and GAVA (-VM)
    (:func:`share_summary`), and GAVA (-VM) minus GAVA paired by seed (:func:`paired_by_share`);
    each cell labelled with its seeds of the campaign's, a share without runs left empty."""
    shares, seeds = planned()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.9))
    cmap = colours([OURS, REFERENCE])
    done = seeds_done(summary)
    for model, offset in ((OURS, 0.94), (REFERENCE, 1.06)):
        part = summary[summary["model"] == model]
        counts = ", ".join(f"{share_label(s)} {done[model, s]}" for s in shares)
        for i, row in enumerate(part.itertuples()):
            _draw(left, row.train_fraction, getattr(row, metric), getattr(row, f"{metric}_ci95"), int(row.n), seeds,
                  cmap[model], label=f"{model} (seeds of {seeds}: {counts})" if i == 0 else None, offset=offset)
    _share_axis(left, shares)
    left.set_ylabel(f"RMSE at {horizon_label(metric)} (m)")
    left.set_title(f"test RMSE at {horizon_label(metric)} ({results.ci_scope(summary['n'])})", fontsize=9)
    if len(summary):
        left.legend(fontsize=7, loc="upper right")  # the RMSE falls with the share: that corner is empty
    for row in gains.itertuples():
        _draw(right, row.train_fraction, row.gain, row.gain_ci95, int(row.pairs), seeds, "black")
    right.axhline(0, color="black", linewidth=0.8)
    _share_axis(right, shares)
    right.set_ylabel(f"{REFERENCE} minus {OURS} (m)")
    right.set_title(f"paired by seed within a share ({results.ci_scope(gains['pairs'])});\nabove 0: the visual "
                    "matrix helps", fontsize=9)
    missing = [share_label(s) for s in shares if not any(done[m, s] for m in (OURS, REFERENCE))]
    fig.suptitle(f"{OURS} and {REFERENCE} against the share of the training vehicles, tested on the whole test split"
                 + (f"; not run yet: {', '.join(missing)}" if missing else ""), fontsize=10)
    fig.tight_layout()
    return fig
