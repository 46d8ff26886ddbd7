"""Facts about run directories beyond ``results.collect``'s columns, read through
:class:`gava_lab.runs.RunDir` (config values, overrides, store, checkpoints)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gava_lab.reporting.sector_seeds import LEARNED_VISUAL_MATRIX, VISUAL_MATRIX_TARGET_KEY
from gava_lab.runs import NOT_A_SETTING, NOT_A_SETTING_PREFIXES, RunDir

THRESHOLDS_KEY = "model.net.visual_matrix.speed_thresholds_kmh"
AV_PENETRATION_KEY = "simulation.vehicles.av_penetration"
TRAIN_FRACTION_KEY = "data.train_fraction"
# what makes a run's share of the training vehicles: the share, and the epochs kept as long as the
# whole split's (a no-op on the whole split)
SHARE_KEYS = (TRAIN_FRACTION_KEY, "data.min_epoch_batches")


def run_config(run_dir: str | Path) -> dict:
    return RunDir(run_dir).config


def config_value(cfg: Mapping, dotted: str, default: Any = None) -> Any:
    """``cfg['a']['b']['c']`` for ``'a.b.c'``; ``default`` where a key is absent."""
    node: Any = cfg
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return default
        node = node[part]
    return node


def add_config_columns(frame: pd.DataFrame, columns: Mapping[str, str]) -> pd.DataFrame:
    """A copy of a ``collect`` frame with ``{column: dotted config key}`` read per run."""
    out = frame.copy()
    configs = {d: run_config(d) for d in out["run_dir"].unique()} if len(out) else {}
    for column, key in columns.items():
        out[column] = [config_value(configs[d], key) for d in out["run_dir"]]
    return out


RECIPE_KEYS = {"optimizer": "model.optimizer._target_", "lr": "model.optimizer.lr",
               "decay": "model.scheduler.gamma", "clip": "trainer.gradient_clip_val",
               "mse_epochs": "model.loss.pretrain_epochs", "epoch_steps": "trainer.limit_train_batches"}


def recipe_label(config: Mapping) -> str:
    """What a run's training recipe sets that models may differ in, from its config:
    ``'Adam 5e-4, x0.91 per 500 steps, clip 100, 500 MSE steps'``."""
    value = {name: config_value(config, key) for name, key in RECIPE_KEYS.items()}
    steps = value["epoch_steps"] if isinstance(value["epoch_steps"], int) else None
    parts = [f"{str(value['optimizer'] or '?').rsplit('.', 1)[-1]} {value['lr']:g}" if value["lr"] is not None else "?"]
    if value["decay"] is not None:
        parts.append(f"x{value['decay']:g} per {steps} steps" if steps else f"x{value['decay']:g} per epoch")
    if value["clip"] is not None:
        parts.append(f"clip {value['clip']:g}")
    if value["mse_epochs"]:
        parts.append(f"{value['mse_epochs'] * steps} MSE steps" if steps else f"{value['mse_epochs']} MSE epochs")
    return ", ".join(parts)


def recipe_labels(frame: pd.DataFrame) -> dict[str, str]:
    """``{model: recipe}`` of a ``collect`` frame's trained runs (:func:`recipe_label`; the
    labels of a model's runs joined with " / " where its seeds differ)."""
    trained = frame[frame["kind"] == "trained"] if "kind" in frame else frame
    labels: dict[str, list[str]] = {}
    for model, run_dir in zip(trained["model"], trained["run_dir"]):
        label = recipe_label(run_config(run_dir))
        labels.setdefault(model, [])
        if label not in labels[model]:
            labels[model].append(label)
    return {model: " / ".join(found) for model, found in labels.items()}


def with_av_penetration(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy with ``av_penetration`` (``simulation.vehicles.av_penetration`` of SUMO runs, as
    ``collect`` reads it) as floats, NaN for other datasets, so that it sorts and plots."""
    out = frame.copy()
    values = out["av_penetration"] if "av_penetration" in out else pd.Series([None] * len(out), index=out.index)
    out["av_penetration"] = pd.to_numeric(values, errors="coerce").astype(float)
    return out


def with_train_fraction(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy with ``train_fraction``: the share of the training vehicles each run trained on
    (``data.train_fraction``; 1.0 where unset: the whole split)."""
    out = add_config_columns(frame, {"train_fraction": TRAIN_FRACTION_KEY})
    out["train_fraction"] = pd.to_numeric(out["train_fraction"], errors="coerce").fillna(1.0).astype(float)
    return out


def thresholds_label(thresholds) -> str | None:
    """``[20.0, 50.0, 80.0]`` -> ``'20/50/80 km/h'``; None for a run without an adaptive matrix."""
    if thresholds is None:
        return None
    return "/".join(f"{float(t):g}" for t in thresholds) + " km/h"


def with_speed_thresholds(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy with ``speed_thresholds`` (tuple of km/h, None without an adaptive visual matrix)
    and ``thresholds_label`` read from each run's config."""
    out = add_config_columns(frame, {"_thr": THRESHOLDS_KEY, "_vm": VISUAL_MATRIX_TARGET_KEY})
    adaptive = out["_vm"].map(lambda t: isinstance(t, str) and t.endswith("AdaptiveVisualMatrix"))
    out["speed_thresholds"] = [tuple(float(v) for v in t) if a and t is not None else None
                               for t, a in zip(out["_thr"], adaptive)]
    out["thresholds_label"] = out["speed_thresholds"].map(thresholds_label)
    return out.drop(columns=["_thr", "_vm"])


def has_checkpoint(run_dir: str | Path) -> bool:
    return RunDir(run_dir).has_checkpoint


# each model's own training recipe (STDAN's learning-rate decay): the claims compare runs that
# differ in it, while an override of the network (model.net.*) makes a variant
PER_MODEL_RECIPE = ("model.optimizer.", "model.scheduler.")


def with_setting(frame: pd.DataFrame, ignore: tuple[str, ...] = NOT_A_SETTING,
                 ignore_prefixes: tuple[str, ...] = NOT_A_SETTING_PREFIXES) -> pd.DataFrame:
    """A copy with ``setting``: the run's overrides other than ``ignore`` keys and
    ``ignore_prefixes`` (where files go, how progress shows), sorted and space-joined (``''``
    when none, None without a record). Runs with the same setting differ only in the ignored
    keys, e.g. experiment and seed."""
    out = frame.copy()
    settings = {d: RunDir(d).setting(ignore, ignore_prefixes) for d in (out["run_dir"].unique() if len(out) else [])}
    out["setting"] = [settings[d] for d in out["run_dir"]] if len(out) else []
    return out


def main_setting(frame: pd.DataFrame, spread: str = "experiment") -> str | None:
    """The ``setting`` (see :func:`with_setting`) shared by the most distinct ``spread`` values,
    then by the most runs: the runs that make one comparable table."""
    known = frame[frame["setting"].notna()]
    if known.empty:
        return None
    counts = known.groupby("setting").agg(spread=(spread, "nunique"), runs=("run_dir", "nunique"))
    return str(counts.sort_values(["spread", "runs"], ascending=False).index[0])


def comparable_runs(frame: pd.DataFrame, spread: str = "experiment", ignore: tuple[str, ...] = NOT_A_SETTING,
                    ignore_prefixes: tuple[str, ...] = NOT_A_SETTING_PREFIXES) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Split a ``collect`` frame into the runs of its :func:`main_setting` and the rest (each
    with a ``setting`` column), so that a table never averages runs of different settings,
    e.g. Table II's GAVA with runs of other speed thresholds. Without any override record,
    every run is kept. Table I, whose rows are different models, passes ``model.`` among
    ``ignore_prefixes``: model-specific overrides may differ between its rows."""
    tagged = with_setting(frame, ignore=ignore, ignore_prefixes=ignore_prefixes)
    if tagged.empty:
        return tagged, tagged
    main = main_setting(tagged, spread)
    if main is None:
        return tagged, tagged.iloc[0:0]
    keep = tagged["setting"] == main
    return tagged[keep].reset_index(drop=True), tagged[~keep].reset_index(drop=True)


def one_setting_per_row(frame: pd.DataFrame, row: str = "model",
                        ignore_prefixes: tuple[str, ...] = (*NOT_A_SETTING_PREFIXES, *PER_MODEL_RECIPE)
                        ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Within each ``row`` (e.g. a Table I model), keep the runs of one setting and split off the
    rest, so that a row never averages its model with a variant of it (GAVA at other speed
    thresholds, ``model.net.*``). The kept setting is the one with the fewest overrides (the
    experiment as its config defines it), then the most runs. For a table whose rows may differ
    in model overrides: :func:`comparable_runs` with ``model.`` ignored first, then this."""
    tagged = with_setting(frame, ignore_prefixes=ignore_prefixes)
    if tagged.empty:
        return tagged, tagged
    keep = pd.Series(True, index=tagged.index)
    for _, part in tagged[tagged["setting"].notna()].groupby(row, sort=False):
        counts = part.groupby("setting")["run_dir"].nunique().to_frame("runs")
        counts["overrides"] = [len(s.split()) for s in counts.index]
        chosen = counts.sort_values(["overrides", "runs"], ascending=[True, False]).index[0]
        keep[part.index[part["setting"] != chosen]] = False
    return tagged[keep].reset_index(drop=True), tagged[~keep].reset_index(drop=True)


def table1_runs(frame: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """The runs of one Table I from a ``collect`` frame of its experiments: ``(runs, left_out,
    variants)``. ``runs`` share one setting across the rows (the rows are different models, so
    model overrides are not compared across them) and, within each row, the setting of the
    model as its experiment defines it; ``left_out``: runs of another setting (another budget,
    AV penetration or output form); ``variants``: a row's model with other model overrides
    (GAVA at other speed thresholds). Each frame has a ``setting`` column: for ``runs`` and
    ``left_out`` with model overrides not counted (what :func:`runs_of_variant` compares), for
    ``variants`` with them (what sets each apart)."""
    across, left_out = comparable_runs(frame, ignore_prefixes=(*NOT_A_SETTING_PREFIXES, "model."))
    runs, variants = one_setting_per_row(across)
    runs["setting"] = runs["run_dir"].map(dict(zip(across["run_dir"], across["setting"]))) if len(runs) else []
    return runs, left_out, variants


def in_main_setting(frame: pd.DataFrame) -> pd.Series:
    """Per row of a ``collect`` frame, whether its run is among :func:`table1_runs`' runs of the
    whole frame (the setting most experiments share, each model as its experiment defines it):
    where a figure's default run is chosen, so that it never silently comes from another AV
    penetration, budget or output form, or from a variant of the model."""
    if frame.empty:
        return pd.Series(False, index=frame.index, dtype=bool)
    kept = set(table1_runs(frame)[0]["run_dir"])
    return frame["run_dir"].isin(kept)


def runs_of_variant(frame: pd.DataFrame, setting: str | None, override: str) -> pd.DataFrame:
    """The runs of a :func:`with_setting` frame whose setting is ``setting`` plus ``override``:
    e.g. Table I "as published" (``model/output_form=published``) beside the Table I runs."""
    if frame.empty:
        return frame
    wanted = set((setting or "").split()) | {override}
    return frame[frame["setting"].map(lambda s: isinstance(s, str) and set(s.split()) == wanted)].reset_index(drop=True)




def newest_learned_run(roots) -> Path | None:
    """The newest finished run directory under ``roots`` trained with the learned visual sector
    (its config names :class:`~gava_lab.modules.vision.LearnedVisualMatrix`) that holds its best
    checkpoint or records the sector in ``metrics.json``, or None. A run still training (no
    ``metrics.json`` yet) is passed over."""
    found = [run.path for root in map(Path, roots) if root.is_dir() for run in RunDir.find(root)
             if run.value(VISUAL_MATRIX_TARGET_KEY) == LEARNED_VISUAL_MATRIX
             and (run.has_checkpoint or run.learned_sector)]
    return max(found, key=lambda d: d.stat().st_mtime) if found else None


def learned_visual_matrix(run_dir):
    """The trained visual matrix of a run (``load_run``) when it is learned, else None."""
    from gava_lab.runs import load_run

    model, _ = load_run(run_dir)
    return model.learned_visual_matrix()


def learned_sector(run_dir) -> tuple[pd.DataFrame, Any]:
    """A learned run's sector per speed bin (the rows of
    :func:`~gava_lab.modules.vision.sector_geometry`) and its trained visual matrix: from the best
    checkpoint where the run holds it, else from ``metrics.json``'s record (visual matrix None)."""
    from gava_lab.modules.vision import sector_geometry

    run = RunDir(run_dir)
    if run.has_checkpoint:
        vm = learned_visual_matrix(run_dir)
        if vm is None:
            raise ValueError(f"{run_dir}: its network has no learned visual sector (visual_matrix=learned)")
        return pd.DataFrame(sector_geometry(vm)), vm
    if run.learned_sector:
        return pd.DataFrame(run.learned_sector), None
    raise FileNotFoundError(f"{run_dir}: neither a best checkpoint nor a learned_sector record in metrics.json "
                            f"(train it with gava-lab train experiment=table2_learned_vm)")


def learned_sector_history(run_dir) -> pd.DataFrame:
    """The learned sector at each validation of a run, from ``metrics.json``'s
    ``validation_history`` (:func:`~gava_lab.reporting.curves.sector_over_training`'s frame;
    empty for runs recorded before training logged it)."""
    from gava_lab.reporting.curves import sector_over_training

    return sector_over_training(pd.DataFrame(RunDir(run_dir).metrics.get("validation_history") or []))


def runs_with_checkpoint(roots, experiments=None, models=None) -> pd.DataFrame:
    """The training runs under the existing ``roots`` (:func:`collect_roots`) of ``experiments``
    (fnmatch patterns) and ``models`` (None: any) that still hold their best checkpoint, with
    ``main_setting`` (:func:`in_main_setting` over every run of the roots); the best (lowest
    5 s RMSE, then ADE) of each model first."""
    from gava_lab.reporting.compare import select_runs

    every = collect_roots(roots)
    if every.empty:
        return pd.DataFrame(columns=["model", "experiment", "seed", "run_dir", "source", "rmse_5s", "ade",
                                     "main_setting"])
    frame = select_runs(every.assign(main_setting=in_main_setting(every)), experiments, models)
    frame = frame[[RunDir(d).has_checkpoint for d in frame["run_dir"]]] if len(frame) else frame
    frame = frame.assign(rmse_5s=frame.get("rmse_5s", np.nan), ade=frame.get("ade", np.nan))
    return frame.sort_values(["model", "rmse_5s", "ade"], na_position="last").reset_index(drop=True)


def best_run(candidates: pd.DataFrame, model: str) -> str | None:
    """The first run of ``model`` in :func:`runs_with_checkpoint` ``candidates`` of the main
    setting, or of any setting where the model has none there; None where it has no run."""
    of_model = candidates[candidates["model"] == model]
    main = of_model[of_model["main_setting"].astype(bool)]
    chosen = main if len(main) else of_model
    return str(chosen["run_dir"].iloc[0]) if len(chosen) else None


def best_run_with_checkpoint(roots, experiments, model: str) -> str | None:
    """:func:`best_run` of ``model`` among the ``experiments``' runs under ``roots`` with a checkpoint."""
    return best_run(runs_with_checkpoint(roots, experiments, [model]), model)


NOTEBOOK_ROOTS = ("../results", "../logs")  # the committed campaigns, then the runs made here


def results_roots(given=None) -> list[Path]:
    """The roots a notebook reads: ``given`` (one directory or a list of them), else
    :data:`NOTEBOOK_ROOTS`. The first root's runs make the tables' rows; the runs of the others
    are rows of their own beside them (:func:`own_and_beside`), so that a run just trained here
    never hides a committed campaign."""
    roots = NOTEBOOK_ROOTS if given is None else [given] if isinstance(given, (str, Path)) else given
    return [Path(r) for r in roots]


def run_source(run_dir: str | Path, root: str | Path) -> str:
    """Where a run comes from: its root's name and the first folder below it
    (``results/table1_core``, ``logs/table1_gava``, ``logs/multiruns``)."""
    root = Path(root).resolve()
    inside = Path(run_dir).resolve().relative_to(root).parts
    return "/".join([root.name, *inside[:1]]) if len(inside) > 1 else root.name


def collect_roots(roots, **collect_kw) -> pd.DataFrame:
    """``results.collect`` of each existing root of ``roots`` in one frame, with ``source``
    (:func:`run_source`) and ``root_rank`` (the root's place in ``roots``, 0 the first). A run
    is one run however it is reached: found under two roots, or twice through different paths
    (same resolved directory), it is read once, from the first root."""
    from gava_lab import results

    frames = []
    for rank, root in enumerate(map(Path, roots)):
        if root.is_dir():
            frame = results.collect(root, **collect_kw)
            frames.append(frame.assign(source=[run_source(d, root) for d in frame["run_dir"]], root_rank=rank))
    if not frames:
        return pd.DataFrame(columns=[*results.ID_COLUMNS, "source", "root_rank", *results.RMSE_COLUMNS])
    every = pd.concat([f for f in frames if len(f)] or frames[:1], ignore_index=True)
    resolved = every["run_dir"].map(lambda d: str(Path(d).resolve()))
    once = ~pd.DataFrame({"dir": resolved, "model": every.get("model"), "kind": every.get("kind")}).duplicated()
    return every[once].reset_index(drop=True)


def collect_runs(roots, out, command: str, **collect_kw) -> pd.DataFrame:
    """:func:`collect_roots` for a notebook; when no root exists, an empty frame with the
    registry's columns, and ``out`` (``NotebookOutputs``) records the missing piece with the
    ``command`` that makes it."""
    roots = [Path(r) for r in roots]
    if not any(r.exists() for r in roots):
        out.missing(f"results root {' or '.join(map(str, roots))}", command, "No such folder.")
    return collect_roots(roots, **collect_kw)


def own_and_beside(frame: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Split a :func:`collect_roots` frame into the first root's runs (with the baselines tested
    inside any run: a deterministic baseline on one test split is one measurement) and the
    trained runs of the other roots, each row's ``model`` renamed by :func:`beside_label`: one
    row of a table per root, model and setting, never averaged with the first root's runs."""
    if frame.empty or "root_rank" not in frame:
        return frame, frame.iloc[0:0]
    beside = (frame["root_rank"] > 0) & (frame.get("kind", "trained") == "trained")
    return frame[~beside].reset_index(drop=True), beside_label(frame[beside].reset_index(drop=True))


def beside_label(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy of trained runs with ``model`` renamed by where and how they ran, one name per
    root, model and setting (:func:`with_setting`): ``'GAVA (demo, 500 steps, n = 1)'`` for the
    main job's runs without overrides (what ``make demo`` trains), else ``'GAVA (logs, 5 steps,
    n = 1, <overrides>)'``; the steps (the trained steps of its runs) and ``n`` (their distinct
    seeds) come from the run records."""
    from gava_lab.runs import main_experiment

    if frame.empty:
        return frame.assign(setting=[])
    out = with_setting(frame)
    out["_root"] = out["source"].str.split("/").str[0]
    names = {}
    for (root, model, setting), part in out.groupby(["_root", "model", out["setting"].fillna("?")], sort=False):
        steps = sorted({int(s) for s in part["global_step"].dropna()})
        trained = "?" if not steps else f"{steps[0]:,}" + (f"-{steps[-1]:,}" if len(steps) > 1 else "")
        where = "demo" if setting == "" and set(part["experiment"]) == {main_experiment()} else root
        facts = [where, f"{trained} steps", f"n = {part['seed'].nunique()}", *([setting] if setting else [])]
        names[root, model, setting] = f"{model} ({', '.join(facts)})"
    out["model"] = [names[r, m, s] for r, m, s in zip(out["_root"], out["model"], out["setting"].fillna("?"))]
    return out.drop(columns="_root")


def say_left_out(left_out: pd.DataFrame, what: str = "with other overrides") -> None:
    """Print how many runs :func:`comparable_runs` left out, per setting."""
    if len(left_out):
        print(f"left out {left_out['run_dir'].nunique()} run(s) {what}:",
              left_out.groupby("setting")["run_dir"].nunique().to_dict())

