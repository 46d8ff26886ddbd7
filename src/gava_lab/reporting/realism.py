"""``gava-lab realism [--out results/realism]``: simulated drivers beside real NGSIM rows.

Simulates (or reuses) each scenario of ``--simulations`` (default: ``default`` and ``imperfect``),
reads the real minute of NGSIM I-80 (``../shared/data/ngsim-i80-first-minute/``, never copied
into the repo), and writes, for the human-driven vehicles of each simulation and for every vehicle
of the real minute, the statistics of :mod:`gava_lab.data.traffic_stats` in two regimes: every
row, and rows slower than 10 m/s (the real minute is 97% congested, so the congested rows are the
like-for-like comparison). Each statistic's distance to the real one is the 1-Wasserstein
distance (in the statistic's unit) and the two-sample Kolmogorov-Smirnov statistic.

Output (small, committed): ``statistics.csv`` (one row per regime x statistic x source),
``histograms.json`` (densities for notebook 09's figure) and ``provenance.json`` (files, their
SHA-256, the commit)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import ks_2samp, wasserstein_distance

from gava_lab.data.pipeline import file_digest
from gava_lab.data.traffic_stats import CONGESTED_MPS, STATISTICS, UNITS, statistic_samples
from gava_lab.files import write_atomic

REAL_SOURCE = "NGSIM I-80 (real minute)"
REGIMES = {"all rows": None, f"congested (< {CONGESTED_MPS:g} m/s)": CONGESTED_MPS}
HISTOGRAM_RANGES = {"lateral_spread": (0.0, 0.8), "lateral_speed": (0.0, 0.6), "speed": (0.0, 35.0),
                    "accel": (-4.0, 4.0), "jerk": (-8.0, 8.0), "time_headway": (0.0, 8.0),
                    "lane_change_duration": (0.0, 6.0)}
HISTOGRAM_BINS = 40


def default_real_minute() -> Path:
    from gava_lab.config import CONF_DIR

    return CONF_DIR.parent.parent / "shared" / "data" / "ngsim-i80-first-minute" / "i80-0400-first-minute-interp10hz.txt"


def _tracks(path: Path) -> pd.DataFrame:
    from gava_lab.data.readers.ngsim import ngsim_to_tracks, read_ngsim_raw

    return ngsim_to_tracks(read_ngsim_raw(path), 1)


def source_samples(files: dict[str, Path], real: str = REAL_SOURCE) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """regime -> source -> statistic -> samples; simulated sources keep their human drivers."""
    tracks = {name: _tracks(path) for name, path in files.items()}
    return {regime: {name: statistic_samples(t, humans_only=name != real, max_speed_mps=limit)
                     for name, t in tracks.items()}
            for regime, limit in REGIMES.items()}


def statistics_table(samples: dict[str, dict[str, dict[str, np.ndarray]]], real: str = REAL_SOURCE) -> pd.DataFrame:
    """One row per regime x statistic x source: n, mean, std, p05, p50, p95 and the 1-Wasserstein
    distance and KS statistic to the real source's samples (NaN for the real source itself)."""
    rows = []
    for regime, by_source in samples.items():
        for statistic in STATISTICS:
            reference = by_source[real][statistic]
            for source, values in by_source.items():
                v = values[statistic]
                other = source != real and v.size and reference.size
                rows.append({
                    "regime": regime, "statistic": statistic, "unit": UNITS[statistic], "source": source,
                    "n": int(v.size),
                    **{k: float(f(v)) if v.size else float("nan") for k, f in (
                        ("mean", np.mean), ("std", np.std), ("p05", lambda a: np.percentile(a, 5)),
                        ("p50", np.median), ("p95", lambda a: np.percentile(a, 95)))},
                    "w1_to_real": float(wasserstein_distance(reference, v)) if other else float("nan"),
                    "ks_to_real": float(ks_2samp(reference, v).statistic) if other else float("nan"),
                })
    return pd.DataFrame(rows)


def histograms(samples: dict[str, dict[str, dict[str, np.ndarray]]]) -> dict:
    """regime -> statistic -> {"edges": [...], source: densities [...]} over HISTOGRAM_RANGES."""
    out: dict = {}
    for regime, by_source in samples.items():
        out[regime] = {}
        for statistic in STATISTICS:
            edges = np.linspace(*HISTOGRAM_RANGES[statistic], HISTOGRAM_BINS + 1)
            entry = {"edges": [round(float(e), 6) for e in edges], "unit": UNITS[statistic]}
            for source, values in by_source.items():
                v = np.clip(values[statistic], edges[0], edges[-1])
                density, _ = np.histogram(v, bins=edges, density=bool(v.size))
                entry[source] = [round(float(d), 6) for d in density]
            out[regime][statistic] = entry
    return out


def nearer_than(table: pd.DataFrame, candidate: str, baseline: str, regime: str, measure: str = "w1_to_real") -> pd.Series:
    """Per statistic of ``regime``: whether ``candidate`` is nearer the real minute than ``baseline``."""
    t = table[table["regime"] == regime].pivot(index="statistic", columns="source", values=measure)
    return (t[candidate] < t[baseline]).reindex(list(STATISTICS))


def simulated_files(names: list[str], data_dir: Path) -> dict[str, Path]:
    """``simulation=<name>`` of each name, simulated into ``data_dir`` (or reused from it)."""
    from gava_lab.config import compose
    from gava_lab.data.sumo import simulate

    return {f"SUMO {name}": simulate(compose("simulate", [f"simulation={name}"]).simulation, data_dir, progress=False)
            for name in names}


def write_realism(out: Path, files: dict[str, Path]) -> pd.DataFrame:
    """Compute and write ``statistics.csv``, ``histograms.json`` and ``provenance.json`` under ``out``."""
    from gava_lab.record import git_state

    samples = source_samples(files)
    table = statistics_table(samples)
    write_atomic(out / "statistics.csv", table.to_csv(index=False, float_format="%.4f"))
    write_atomic(out / "histograms.json", json.dumps(histograms(samples)))
    provenance = {"git": git_state(), "rate_hz": 2.0, "simulated_sources_keep": "human-driven vehicles",
                  "files": {name: {"file": path.name, "sha256": file_digest(path)} for name, path in files.items()}}
    write_atomic(out / "provenance.json", json.dumps(provenance, indent=2))
    return table


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab realism", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/realism", help="where the tables go (default results/realism)")
    parser.add_argument("--simulations", nargs="+", default=["default", "imperfect"], help="conf/simulation names")
    parser.add_argument("--real", default=None, help="the real NGSIM file (default: the I-80 minute in ../shared)")
    parser.add_argument("--data-dir", default="data/sumo", help="where simulated files are written or reused")
    args = parser.parse_args(argv)
    real = Path(args.real) if args.real else default_real_minute()
    if not real.is_file():
        raise FileNotFoundError(f"{real}: the real NGSIM minute is absent; pass --real <an NGSIM trajectory file>")
    files = {**simulated_files(args.simulations, Path(args.data_dir)), REAL_SOURCE: real}
    table = write_realism(Path(args.out), files)
    from gava_lab.reporting.outputs import to_markdown

    for regime in REGIMES:
        t = table[table["regime"] == regime]
        print(f"\n{regime}:")
        print(to_markdown(t.drop(columns=["regime"]), floatfmt=".3f"))
    print(f"\nwrote {args.out}/statistics.csv, histograms.json, provenance.json")


def read_realism(directory: str | Path) -> tuple[pd.DataFrame, dict, dict]:
    """The committed ``statistics.csv``, ``histograms.json`` and ``provenance.json`` of ``directory``."""
    directory = Path(directory)
    return (pd.read_csv(directory / "statistics.csv"), json.loads((directory / "histograms.json").read_text()),
            json.loads((directory / "provenance.json").read_text()))


def comparison(table: pd.DataFrame, regime: str, value: str = "p50") -> pd.DataFrame:
    """One row per statistic of ``regime``: ``value`` (e.g. p50, std) of each source, then each
    simulated source's 1-Wasserstein distance and KS statistic to the real minute."""
    t = table[table["regime"] == regime]
    values = t.pivot(index="statistic", columns="source", values=value)
    values.columns = [f"{value} {c}" for c in values.columns]
    simulated = [s for s in t["source"].unique() if s != REAL_SOURCE]
    distances = [t[t["source"] == s].set_index("statistic")[["w1_to_real", "ks_to_real"]]
                 .rename(columns={"w1_to_real": f"W1 {s}", "ks_to_real": f"KS {s}"}) for s in simulated]
    units = t.drop_duplicates("statistic").set_index("statistic")["unit"]
    out = pd.concat([units, values, *distances], axis=1).reindex(list(STATISTICS))
    return out.reset_index().rename(columns={"index": "statistic"})


def plot_histograms(hist: dict, regime: str, title: str | None = None):
    """A panel per statistic: each source's density over the regime's samples."""
    import matplotlib.pyplot as plt

    from gava_lab.reporting.palette import colours as palette

    panels = hist[regime]
    fig, axes = plt.subplots(2, 4, figsize=(15, 6.5))
    sources = [k for k in next(iter(panels.values())) if k not in ("edges", "unit")]
    colours = palette(sources)
    for ax, (statistic, entry) in zip(axes.flat, panels.items()):
        edges = np.asarray(entry["edges"])
        for source in sources:
            ax.stairs(entry[source], edges, label=source, color=colours[source],
                      linewidth=2.2 if source == REAL_SOURCE else 1.4, fill=False)
        ax.set_title(statistic.replace("_", " "), fontsize=11)
        ax.set_xlabel(entry["unit"])
        ax.tick_params(labelsize=9)
    axes.flat[-1].axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    axes.flat[-1].legend(handles, labels, loc="center", fontsize=11, frameon=False)
    fig.suptitle(title or f"Simulated human drivers beside the real I-80 minute: {regime}", fontsize=13)
    fig.tight_layout()
    return fig


def summary_table(table: pd.DataFrame, regime: str) -> pd.DataFrame:
    """One row per statistic of ``regime``: "median (std)" of each source, then W1 and KS of each
    simulated source to the real minute (the table of docs/simulation.md)."""
    t = table[table["regime"] == regime]
    cells = t.assign(cell=[f"{m:.3g} ({s:.3g})" for m, s in zip(t["p50"], t["std"])])
    out = cells.pivot(index="statistic", columns="source", values="cell")
    sources = [REAL_SOURCE, *[s for s in t["source"].unique() if s != REAL_SOURCE]]
    out = out[sources].rename(columns=lambda c: f"{c}: median (std)")
    for measure, label in (("w1_to_real", "W1"), ("ks_to_real", "KS")):
        for source in sources[1:]:
            out[f"{label} {source}"] = t[t["source"] == source].set_index("statistic")[measure].round(3)
    units = t.drop_duplicates("statistic").set_index("statistic")["unit"]
    return pd.concat([units, out], axis=1).reindex(list(STATISTICS)).reset_index().rename(columns={"index": "statistic"})
