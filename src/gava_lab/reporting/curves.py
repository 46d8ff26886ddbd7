"""Learning curves of training runs: what ``<run>/csv/version_<n>/metrics.csv`` logged, every
invocation of a resumed run joined in step order (a later invocation's rows win where steps
overlap, as they belong to the weights that went on).

- :func:`read_curves`: one frame per run, a ``step`` column and one column per logged key.
- :func:`run_figure`: one run in six panels: validation RMSE at 5 s and 1 s for the predicted
  mode, the true maneuver's mode and the best of the modes; maneuver accuracy and balanced
  accuracy and cross-entropy beside the base-rate values; gradient norms per module before
  clipping (with the clip); the training loss and learning rate. A run with a learned visual
  sector gets a row of two more: its central radius and half-angle per speed bin.
- :func:`study_figure`, :func:`study_table`: several runs (a recipe study) side by side.
- :func:`sector_over_training`, :func:`sector_table`: the learned sector's logged geometry; ``--table``
  over several seeds of a learned run also prints whether it moved beyond their spread
  (:func:`~gava_lab.reporting.sector_seeds.learned_sector_across_seeds`).

``gava-lab curves <run> [<run> ...] [--out PNG] [--table]`` draws them from the command line.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import yaml

from gava_lab.data.prediction import READING_PREFIXES, horizon_column
from gava_lab.modules.vision import SECTOR_QUANTITIES, parse_sector_metric_key

READINGS = {READING_PREFIXES[reading]: label for reading, label in
            (("predicted", "predicted mode"), ("true", "true maneuver's mode"), ("oracle", "best of the modes"))}
HEADS = {"lat": "lateral", "lon": "longitudinal"}


def read_curves(run_dir: str | Path) -> pd.DataFrame:
    """Every logged row of a run, ``step`` ascending; values of one step merged into one row.
    Raises ``FileNotFoundError`` naming the run when it logged nothing."""
    run_dir = Path(run_dir)
    files = sorted((run_dir / "csv").glob("version_*/metrics.csv"), key=lambda p: int(p.parent.name.split("_")[1]))
    if not files:
        raise FileNotFoundError(f"{run_dir}: no csv/version_*/metrics.csv (not a run directory, or nothing logged yet)")
    frames = []
    for order, path in enumerate(files):
        frame = pd.read_csv(path)
        if "step" not in frame:
            raise ValueError(f"{path}: expected a 'step' column (Lightning's CSVLogger), got {list(frame.columns)}")
        frames.append(frame.assign(_version=order))
    joined = pd.concat(frames, ignore_index=True)
    # a resumed invocation repeats the steps after its checkpoint: keep the newest invocation's
    last = joined.groupby("step")["_version"].transform("max")
    joined = joined[joined["_version"] == last].drop(columns="_version")
    return joined.groupby("step", as_index=False).first().sort_values("step").reset_index(drop=True)


def _series(curves: pd.DataFrame, key: str) -> pd.DataFrame:
    return curves[["step", key]].dropna() if key in curves else pd.DataFrame(columns=["step", key])


def _plot(ax, curves: pd.DataFrame, key: str, **style) -> None:
    data = _series(curves, key)
    if len(data):
        ax.plot(data["step"], data[key], **style)


def _clip_value(run_dir: Path) -> float | None:
    path = run_dir / "config.yaml"
    if not path.is_file():
        return None
    value = (yaml.safe_load(path.read_text()).get("trainer") or {}).get("gradient_clip_val")
    return float(value) if value else None


def sector_over_training(curves: pd.DataFrame) -> pd.DataFrame:
    """The learned sector's geometry as logged at each validation (``sector/<quantity>/<speed>kmh``
    columns of :func:`read_curves` or of a ``validation_history``) in long form: columns step,
    speed_kmh and the :data:`SECTOR_QUANTITIES`, one row per validation and speed bin, speed then
    step ascending; empty for a run that logged none."""
    logged = {key: parsed for key in curves.columns if (parsed := parse_sector_metric_key(key)) is not None}
    parts = []
    for speed in sorted({speed for _, speed in logged.values()}):
        names = {key: quantity for key, (quantity, at) in logged.items() if at == speed}
        part = curves[["step", *names]].rename(columns=names).dropna(how="all", subset=list(names.values()))
        parts.append(part.assign(speed_kmh=speed).reindex(columns=["step", "speed_kmh", *SECTOR_QUANTITIES]))
    if not parts:
        return pd.DataFrame(columns=["step", "speed_kmh", *SECTOR_QUANTITIES])
    return pd.concat(parts, ignore_index=True).sort_values(["speed_kmh", "step"], ignore_index=True)


def draw_sector_over_training(ax_radius, ax_angle, sector: pd.DataFrame) -> None:
    """The central radius and half-angle of :func:`sector_over_training` against step, one line
    per speed bin (the fringe follows them by the module's fixed factor and margin)."""
    for speed, rows in sector.groupby("speed_kmh"):
        ax_radius.plot(rows["step"], rows["central_radius_m"], marker="o", ms=3, label=f"{speed:g} km/h")
        ax_angle.plot(rows["step"], rows["central_half_angle_deg"], marker="o", ms=3, label=f"{speed:g} km/h")
    ax_radius.set(title="learned sector: central radius (validation)", xlabel="step", ylabel="m")
    ax_angle.set(title="learned sector: central half-angle (validation)", xlabel="step", ylabel="degrees")
    ax_radius.legend(fontsize=7, title="target speed", title_fontsize=7)


def sector_training_figure(sector: pd.DataFrame, title: str = ""):
    """The two panels of :func:`draw_sector_over_training` on their own."""
    fig, (ax_radius, ax_angle) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    draw_sector_over_training(ax_radius, ax_angle, sector)
    fig.suptitle(title)
    return fig


def _panels(with_sector: bool):
    """A figure, its 2 x 3 panels and, ``with_sector``, a row of two more below them."""
    rows = 3 if with_sector else 2
    fig = plt.figure(figsize=(15, 4 * rows), constrained_layout=True)
    grid = fig.add_gridspec(rows, 6)
    axes = np.array([[fig.add_subplot(grid[row, 2 * col:2 * col + 2]) for col in range(3)] for row in range(2)])
    extra = (fig.add_subplot(grid[2, :3]), fig.add_subplot(grid[2, 3:])) if with_sector else ()
    return fig, axes, extra


def run_figure(run_dir: str | Path, title: str | None = None):
    """The learning-curve figure of one run: six panels, eight with a learned sector (see the
    module docstring)."""
    run_dir = Path(run_dir)
    curves = read_curves(run_dir)
    sector = sector_over_training(curves)
    fig, axes, sector_axes = _panels(with_sector=len(sector) > 0)
    if sector_axes:
        draw_sector_over_training(*sector_axes, sector)
    for ax, horizon in zip(axes[0, :2], (5, 1)):
        for (prefix, label), colour in zip(READINGS.items(), ("C0", "C1", "C2")):
            _plot(ax, curves, "val/" + horizon_column(horizon, prefix), color=colour, marker="o", ms=3, label=label)
        ax.set(title=f"validation RMSE at {horizon} s", xlabel="step", ylabel="m")
        ax.legend(fontsize=8)
    ax = axes[0, 2]
    for (head, name), colour in zip(HEADS.items(), ("C0", "C3")):
        _plot(ax, curves, f"val/{head}_bacc", color=colour, marker="o", ms=3, label=f"{name} balanced accuracy")
        _plot(ax, curves, f"val/{head}_acc", color=colour, ls=":", label=f"{name} accuracy")
        _plot(ax, curves, f"val/{head}_acc_base", color=colour, ls="--", lw=0.8, label=f"{name} base rate")
    ax.set(title="maneuver heads (validation)", xlabel="step", ylim=(0, 1.02))
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    for (head, name), colour in zip(HEADS.items(), ("C0", "C3")):
        _plot(ax, curves, f"val/{head}_ce", color=colour, marker="o", ms=3, label=f"{name}")
        _plot(ax, curves, f"val/{head}_ce_base", color=colour, ls="--", lw=0.8, label=f"{name} base rate")
    ax.set(title="maneuver cross-entropy (validation)", xlabel="step", ylabel="nats")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    norms = sorted(k for k in curves if k.startswith("train/grad_norm/"))
    for key in norms:
        _plot(ax, curves, key, lw=1.5 if key.endswith("/total") else 0.9,
              color="black" if key.endswith("/total") else None, label=key.rsplit("/", 1)[1])
    clip = _clip_value(run_dir)
    if clip:
        ax.axhline(clip, color="grey", ls="--", lw=0.8, label=f"clip {clip:g}")
    if norms:
        ax.set_yscale("log")
    ax.set(title="gradient norm before clipping", xlabel="step")
    ax.legend(fontsize=7)
    ax = axes[1, 2]
    _plot(ax, curves, "train/loss_step", color="C0", lw=0.8, label="training loss (step)")
    _plot(ax, curves, "val/loss", color="C1", marker="o", ms=3, label="validation loss")
    ax.set(title="loss", xlabel="step")
    ax.legend(fontsize=7, loc="upper right")
    lr_key = next((k for k in curves if k.startswith("lr-")), None)
    if lr_key:
        twin = ax.twinx()
        _plot(twin, curves, lr_key, color="grey", ls="--", lw=0.8)
        twin.set_ylabel("learning rate (dashed)")
    fig.suptitle(title or str(run_dir))
    return fig


STUDY_PANELS = (
    ("val/rmse_5s", "5 s RMSE, predicted mode (m)"),
    ("val/rmse_true_5s", "5 s RMSE, true maneuver's mode (m)"),
    ("val/rmse_1s", "1 s RMSE, predicted mode (m)"),
    ("val/lat_bacc", "lateral balanced accuracy"),
    ("val/lon_bacc", "longitudinal balanced accuracy"),
    ("train/grad_norm/total", "gradient norm before clipping"),
)


def study_figure(run_dirs: Sequence[str | Path], labels: Sequence[str] | None = None, title: str = ""):
    """Several runs, one line each, in the panels of :data:`STUDY_PANELS`."""
    # a campaign's run <experiment>/seed<k> is labelled "<experiment> seed<k>"
    labels = list(labels) if labels is not None else [f"{Path(r).parent.name} {Path(r).name}" if Path(r).name.startswith("seed")
                                                       else Path(r).name for r in run_dirs]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8), constrained_layout=True)
    for run_dir, label, colour in zip(run_dirs, labels, (f"C{i}" for i in range(100))):
        curves = read_curves(run_dir)
        for ax, (key, _) in zip(axes.flat, STUDY_PANELS):
            grad = key.startswith("train/")
            _plot(ax, curves, key, color=colour, lw=0.8 if grad else 1.4, marker=None if grad else "o", ms=3,
                  label=label)
    for ax, (key, name) in zip(axes.flat, STUDY_PANELS):
        ax.set(title=name, xlabel="step")
        if key.startswith("train/"):
            ax.set_yscale("log")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


STUDY_COLUMNS = ("rmse_1s", "rmse_5s", "rmse_true_5s", "rmse_oracle_5s", "lat_bacc", "lon_bacc", "lat_ce", "lon_ce")


def _table_labels(run_dirs: Sequence[str | Path], labels: Sequence[str] | None) -> list[str]:
    return list(labels) if labels else [Path(r).parent.name for r in run_dirs]


def study_table(run_dirs: Sequence[str | Path], labels: Sequence[str] | None = None) -> pd.DataFrame:
    """One row per run: steps trained, the step of the lowest validation 5 s RMSE (predicted
    mode), and at the last validation the :data:`STUDY_COLUMNS` and the heads' base rates."""
    rows = []
    for run_dir, label in zip(run_dirs, _table_labels(run_dirs, labels)):
        curves = read_curves(run_dir)
        val = curves.dropna(subset=["val/rmse_5s"]) if "val/rmse_5s" in curves else curves.iloc[:0]
        row = {"run": label, "steps": int(curves["step"].max())}
        if len(val):
            best = val.loc[val["val/rmse_5s"].idxmin()]
            last = val.iloc[-1]
            row["best_rmse_5s"] = float(best["val/rmse_5s"])
            row["best_step"] = int(best["step"])
            row.update({c: float(last[f"val/{c}"]) if f"val/{c}" in last and not math.isnan(last[f"val/{c}"])
                        else None for c in STUDY_COLUMNS})
            for head in HEADS:
                key = f"val/{head}_ce_base"
                row[f"{head}_ce_base"] = float(last[key]) if key in last else None
        rows.append(row)
    return pd.DataFrame(rows)


def sector_table(run_dirs: Sequence[str | Path], labels: Sequence[str] | None = None) -> pd.DataFrame:
    """The learned sector at each run's last validation, one row per run and speed bin: run,
    step, speed_kmh and the :data:`SECTOR_QUANTITIES`; runs without a learned sector have none."""
    parts = []
    for run_dir, label in zip(run_dirs, _table_labels(run_dirs, labels)):
        sector = sector_over_training(read_curves(run_dir))
        if len(sector):
            parts.append(sector[sector["step"] == sector["step"].max()].assign(run=label))
    if not parts:
        return pd.DataFrame(columns=["run", "step", "speed_kmh", *SECTOR_QUANTITIES])
    return pd.concat(parts, ignore_index=True)[["run", "step", "speed_kmh", *SECTOR_QUANTITIES]]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab curves", description="learning curves of training runs")
    parser.add_argument("runs", nargs="+", help="run directories (one: its six panels, eight with a learned "
                                                "sector; several: side by side)")
    parser.add_argument("--out", help="PNG to write (default: <run>/curves.png for one run, curves.png for several)")
    parser.add_argument("--labels", nargs="*", help="a label per run (default: the experiment folder's name)")
    parser.add_argument("--table", action="store_true",
                        help="also print the study table (markdown) and, for runs with a learned sector, its "
                             "geometry at the last validation")
    args = parser.parse_args(argv)
    if args.labels and len(args.labels) != len(args.runs):
        raise ValueError(f"--labels: {len(args.labels)} labels for {len(args.runs)} runs")
    from gava_lab.reporting.outputs import save_figure, to_markdown
    from gava_lab.reporting.sector_seeds import learned_sector_across_seeds
    from gava_lab.runs import METRICS_FILE, RunDir

    if len(args.runs) == 1:
        fig = run_figure(args.runs[0])
        out = Path(args.out or Path(args.runs[0]) / "curves.png")
    else:
        fig = study_figure(args.runs, args.labels)
        out = Path(args.out or "curves.png")
    save_figure(fig, out, dpi=90)
    print(f"learning curves: {out}")
    if args.table:
        print(to_markdown(study_table(args.runs, args.labels)))
        sectors = sector_table(args.runs, args.labels)
        if len(sectors):
            print(f"learned sector at the last validation:\n\n{to_markdown(sectors, floatfmt='.2f')}")
        recorded = [run for run in args.runs
                    if (Path(run) / METRICS_FILE).is_file() and RunDir(run).learned_sector]
        if len(recorded) >= 2:
            try:
                movement = learned_sector_across_seeds(recorded)
            except ValueError as reason:
                print(f"learned sector across seeds: not compared ({reason})")
            else:
                print(f"learned sector across seeds (best checkpoints of {len(recorded)} runs; shift = mean minus "
                      f"the initial sector, 95% t interval):\n\n{to_markdown(movement, floatfmt='.2f')}")
