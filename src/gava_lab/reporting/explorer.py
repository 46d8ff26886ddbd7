"""Scene explorer (notebook 07): step through the scenes of a split for one or two runs.

A :class:`ScenePool` holds a fixed, evenly spread subset of a split's scenes with their facts
(speed bin, maneuver labels, automation type, neighbours) and, per run, the error of the
evaluated (most probable) mode at 1-5 s and its ADE, computed once in batches. A
:class:`SceneFilter` selects and ranks scenes from the pool ("the 5% worst for run A", "the
5% where A and B differ most"). :func:`view_scene` runs one run on one scene through
:class:`gava_lab.predict.Predictor` and reads, for GAVA-like networks, each neighbour's visual
weight V and the target's graph-attention weights (the vision-aware module's GAT layers,
through forward hooks, so the outputs are the model's own). :func:`scene_figure` draws the
scene at road scale, one column per run, with each mode's 39.3% region at 1-5 s: the raw
1-sigma ellipse, or with ``calibrated`` the region of the run's post-hoc calibration
(``calibration.json``, :mod:`gava_lab.metrics.recalibration`: scaled sigmas, isotonic radius),
a static matplotlib figure for PNGs; :func:`interactive_scene_figure` draws the same views as a
plotly figure (zoom, hover, a time slider over history and future; plotly is imported there
only, so the rest works without it). :class:`SceneExplorer` ties them to ipywidgets; its
methods work without widgets too (e.g. from a script: :meth:`SceneExplorer.save_scenes`).

Frame: metres relative to the target at the present step, x lateral (right +), y ahead; ahead
is up in the drawings; the PNG's lateral axis is stretched, the plotly figure's axes are equal
(lanes drawn ``LANE_WIDTH_M`` wide in both).
"""

from __future__ import annotations

import io
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch, Rectangle, Wedge
from matplotlib.ticker import MaxNLocator

from gava_lab.data.batch import neighbours_present
from gava_lab.data.grid import LANE_WIDTH_M, DetectionArea
from gava_lab.data.prediction import HORIZONS_S, LAT_NAMES, LON_NAMES, STEPS_PER_SECOND, horizon_column, horizon_index, mode_name
from gava_lab.data.prediction import most_probable_mode, select_mode
from gava_lab.data.ngsim_format import AUTOMATION_NAMES
from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH, KMH_PER_MS, speed_bin, speed_bin_labels
from gava_lab.metrics.calibration import expected_coverage
from gava_lab.modules.nodes import SceneNodes
from gava_lab.predict import Prediction, Predictor
from gava_lab.reporting import palette
from gava_lab.reporting.scenes import load_split, neighbour_counts
from gava_lab.reporting.sector import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, draw_road

ERROR_COLUMNS = tuple(horizon_column(s, "error") for s in HORIZONS_S)
ANY = "any"
RANKS = ("split order", "worst first", "largest difference")
ELLIPSES = ("raw", "calibrated")
CALLS = (ANY, "correct", "wrong")  # run A's predicted maneuver class against the label
REGION_LEVEL = expected_coverage(1)  # what a 1-sigma ellipse claims: 39.3%


@dataclass
class ExplorerRun:
    """A run directory's model ready for one-scene answers."""

    label: str
    run_dir: Path
    predictor: Predictor
    model_name: str
    features: tuple[str, ...]
    lon_classes: int
    store_dir: Path | None
    thresholds_kmh: tuple[float, ...]

    @classmethod
    def load(cls, run_dir: str | Path, checkpoint: str = "best", label: str | None = None) -> "ExplorerRun":
        from gava_lab.runs import RunDir, load_run

        model, cfg = load_run(run_dir, checkpoint)
        run = RunDir(run_dir)
        name = str(cfg.model.get("name") or "model")
        thresholds = (cfg.get("metrics") or {}).get("speed_thresholds_kmh") or DEFAULT_SPEED_THRESHOLDS_KMH
        return cls(label or run_label(name, run.experiment, run.seed), Path(run_dir), Predictor(model), name,
                   tuple(cfg.data.features), int(cfg.data.lon_classes), run.store_dir,
                   tuple(float(t) for t in thresholds))

    @property
    def net(self) -> torch.nn.Module:
        return getattr(self.predictor.model, "net", self.predictor.model)


def run_label(model: str, experiment: str | None, seed, source: str | None = None) -> str:
    """``'GAVA (table1_gava, seed 1)'``; with ``source``, ``'GAVA (table1_gava, seed 1, results/table1_core)'``."""
    return f"{model} ({experiment or 'no experiment'}, seed {seed}{f', {source}' if source else ''})"


def label_of(run_dir: str | Path) -> str:
    """:func:`run_label` of a run directory, from its config (no model is built)."""
    from gava_lab.runs import RunDir

    run = RunDir(run_dir)
    return run_label(str((run.config.get("model") or {}).get("name") or "model"), run.experiment, run.seed)


def find_runs(roots: Sequence[str | Path], models: Sequence[str] | None = None,
              experiments: Sequence[str] | None = None) -> pd.DataFrame:
    """:func:`gava_lab.reporting.runinfo.runs_with_checkpoint` of ``roots`` (the best run of each
    model first, ``main_setting`` whether it is of the setting most experiments share; a run
    reached through two roots or paths once) with columns model, experiment, seed, run_dir,
    source, rmse_5s, ade, label (:func:`run_label` with where the run comes from) and main_setting."""
    from gava_lab.reporting.runinfo import runs_with_checkpoint

    columns = ["model", "experiment", "seed", "run_dir", "source", "rmse_5s", "ade", "label", "main_setting"]
    frame = runs_with_checkpoint(roots, experiments, models)
    if frame.empty:
        return pd.DataFrame(columns=columns)
    frame["label"] = [run_label(m, e, s if pd.isna(s) else int(s), source)
                      for m, e, s, source in zip(frame["model"], frame["experiment"], frame["seed"], frame["source"])]
    frame["label"] = _distinct(list(frame["label"]), list(frame["run_dir"]))
    return frame[columns]


def _distinct(labels: list[str], run_dirs: list) -> list[str]:
    """``labels`` with, on every label that more than one run shares (the same experiment and
    seed trained twice, or found in two roots), the run directory below the directories of all
    the runs sharing it."""
    dirs = [Path(d).resolve() for d in run_dirs]
    out = list(labels)
    for label in {label for label in labels if labels.count(label) > 1}:
        where = [i for i, other in enumerate(labels) if other == label]
        common = Path(os.path.commonpath([dirs[i] for i in where]))
        for i in where:
            out[i] = f"{label} · {dirs[i].relative_to(common)}"
    return out


def labelled_runs(candidates: pd.DataFrame, extra: Sequence[str | Path | None] = ()) -> dict[str, str]:
    """``{label: run_dir}`` of the :func:`find_runs` ``candidates`` and of the ``extra`` run
    directories not among them (by resolved path; None skipped); every label distinct."""
    dirs = [str(d) for d in candidates["run_dir"]]
    known = {Path(d).resolve() for d in dirs}
    added = list(dict.fromkeys(str(d) for d in extra if d is not None and Path(d).resolve() not in known))
    labels = _distinct([*candidates["label"], *map(label_of, added)], [*dirs, *added])
    return dict(zip(labels, [*dirs, *added]))


def best_runs(candidates: pd.DataFrame, models: Sequence[str]) -> list[str | None]:
    """:func:`gava_lab.reporting.runinfo.best_run` of each model of ``models``."""
    from gava_lab.reporting.runinfo import best_run

    return [best_run(candidates, m) for m in models]


@torch.inference_mode()
def scene_errors(model: torch.nn.Module, batch: dict[str, torch.Tensor]) -> pd.DataFrame:
    """One row per sample of the batch (B): the evaluated mode's displacement error at 1..5 s
    (``error_1s``..``error_5s``, NaN where the future lacks the step) and its ``ade`` over the
    valid future steps, metres; ``lat_call`` and ``lon_call``: the predicted (most probable)
    lateral and longitudinal classes."""
    output = model(batch)
    xy = select_mode(output["traj"], most_probable_mode(output["lat_prob"], output["lon_prob"]))[..., :2]
    dist = torch.linalg.norm(xy - torch.nan_to_num(batch["fut"]), dim=-1).double()
    mask = batch["fut_mask"]
    at = torch.stack([torch.where(mask[:, horizon_index(s)], dist[:, horizon_index(s)], torch.nan)
                      for s in HORIZONS_S], 1)
    n = mask.sum(1)
    ade = torch.where(n > 0, (dist * mask).sum(1) / n.clamp_min(1), torch.nan)
    frame = pd.DataFrame(torch.cat([at, ade[:, None]], 1).numpy(), columns=[*ERROR_COLUMNS, "ade"])
    frame["lat_call"] = [LAT_NAMES[int(c)] for c in output["lat_prob"].argmax(-1)]
    frame["lon_call"] = [LON_NAMES[int(c)] for c in output["lon_prob"].argmax(-1)]
    return frame


def worst_scene(facts: pd.DataFrame, errors: pd.DataFrame) -> int | None:
    """The pool row of the largest 5 s error among the scenes with a neighbour (by ADE where none
    of them reaches 5 s); None where no scene with a neighbour has an error."""
    with_neighbours = facts["neighbours"].to_numpy() > 0
    for column in (horizon_column(HORIZONS_S[-1], "error"), "ade"):
        score = np.where(with_neighbours, errors[column].to_numpy(), np.nan)
        if np.isfinite(score).any():
            return int(np.nanargmax(score))
    return None


def ordinal(n: int) -> str:
    """``'1st'``, ``'2nd'``, ``'3rd'``, ``'11th'``, ``'42nd'``, ``'91st'``, ``'113th'``."""
    n = int(n)
    suffix = "th" if n % 100 in (11, 12, 13) else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


class ScenePool:
    """``max_scenes`` scenes of a split spread evenly over it (all when smaller): their facts
    (:attr:`facts`) and, per run, errors (:meth:`errors`), computed once per run."""

    def __init__(self, store_dir: str | Path, split: str = "test", max_scenes: int = 2048,
                 thresholds_kmh: Sequence[float] = DEFAULT_SPEED_THRESHOLDS_KMH, batch_size: int = 256):
        self.store_dir, self.split, self.batch_size = Path(store_dir), split, batch_size
        self.thresholds_kmh = tuple(float(t) for t in thresholds_kmh)
        self._datasets: dict = {}
        self._errors: dict[str, pd.DataFrame] = {}
        dataset = self.dataset()
        if len(dataset) == 0:
            raise ValueError(f"split {split} of {self.store_dir} has no samples")
        self.positions = np.unique(np.linspace(0, len(dataset) - 1, min(max_scenes, len(dataset))).round().astype(int))
        self.facts = self._facts(dataset)

    def dataset(self, features: Sequence[str] | None = None, lon_classes: int = 2):
        key = (tuple(features) if features else None, lon_classes)
        if key not in self._datasets:
            kwargs = {"features": list(features)} if features else {}
            self._datasets[key] = load_split(self.store_dir, self.split, lon_classes=lon_classes, **kwargs)
        return self._datasets[key]

    def _chunks(self, dataset):
        for start in range(0, len(self.positions), self.batch_size):
            yield dataset[self.positions[start:start + self.batch_size].tolist()]

    def _facts(self, dataset) -> pd.DataFrame:
        labels = speed_bin_labels(self.thresholds_kmh)
        rows = []
        for batch in self._chunks(dataset):
            kmh = batch["speed"].numpy().astype(float) * KMH_PER_MS
            bins = speed_bin(batch["speed"], self.thresholds_kmh).numpy()
            rows.append(pd.DataFrame({
                "sample_index": batch["index"].numpy(), "vehicle_id": self._vehicle_ids(batch["index"].numpy(), dataset),
                "speed_kmh": kmh, "speed_bin": [labels[b] for b in bins],
                "lat": [LAT_NAMES[int(v)] for v in batch["lat_label"]],
                "lon": [LON_NAMES[int(v)] for v in batch["lon_label"]],
                "automation": [AUTOMATION_NAMES[int(v)] if 0 <= int(v) < 3 else "unknown" for v in batch["automation"]],
                "neighbours": neighbour_counts(batch).numpy(),
                "future_s": batch["fut_mask"].sum(1).numpy() / STEPS_PER_SECOND,
            }))
        return pd.concat(rows, ignore_index=True).assign(position=self.positions)

    @staticmethod
    def _vehicle_ids(positions: np.ndarray, dataset) -> np.ndarray:
        """(B,) the data's vehicle id of the target of each split position."""
        store = dataset.store
        return np.asarray(store.veh_id)[np.asarray(store.sample_vehicle)[dataset.indices[positions]]]

    def neighbour_ids(self, row: int) -> np.ndarray:
        """(G,) the data's vehicle id in each grid cell of pool row ``row`` (-1: empty)."""
        dataset = self.dataset()
        grid = np.asarray(dataset.store.sample_grid[dataset.indices[self.positions[row]]], dtype=np.int64)
        return np.where(grid >= 0, np.asarray(dataset.store.veh_id)[np.maximum(grid, 0)], -1)

    def scene(self, row: int, run: ExplorerRun | None = None) -> dict[str, torch.Tensor]:
        """Row ``row`` of the pool as a batch of one, with ``run``'s features."""
        dataset = self.dataset(run.features, run.lon_classes) if run else self.dataset()
        return dataset[[int(self.positions[row])]]

    def errors(self, run: ExplorerRun) -> pd.DataFrame:
        """One row per pool scene: :func:`scene_errors` of ``run``."""
        if run.label not in self._errors:
            dataset = self.dataset(run.features, run.lon_classes)
            self._errors[run.label] = pd.concat([scene_errors(run.predictor.model, b) for b in self._chunks(dataset)],
                                                ignore_index=True)
        return self._errors[run.label]


@dataclass(frozen=True)
class SceneFilter:
    """Which pool scenes to show and in which order. Category filters take a value or ``any``;
    ``rank``: ``split order``, ``worst first`` (run A's ADE, descending) or ``largest
    difference`` (``|ADE_A - ADE_B|``, descending); ``top_percent`` keeps that share of the
    filtered scenes (rounded up, at least one) after ranking: ``worst first`` with 5 is the 5%
    worst scenes for run A among those passing the filters. ``lat_call``/``lon_call``
    (``any``, ``correct``, ``wrong``): whether run A's predicted lateral/longitudinal class is
    the scene's label."""

    speed_bin: str = ANY
    lat: str = ANY
    lon: str = ANY
    automation: str = ANY
    min_neighbours: int = 0
    max_neighbours: int | None = None
    rank: str = "split order"
    top_percent: float = 100.0
    lat_call: str = ANY
    lon_call: str = ANY


def select_scenes(facts: pd.DataFrame, scene_filter: SceneFilter, errors_a: pd.DataFrame | None = None,
                  errors_b: pd.DataFrame | None = None) -> np.ndarray:
    """Pool rows passing ``scene_filter``, in its order."""
    f = scene_filter
    if f.rank not in RANKS:
        raise ValueError(f"rank must be one of {RANKS}, got {f.rank!r}")
    if not 0 < f.top_percent <= 100:
        raise ValueError(f"top_percent must lie in (0, 100], got {f.top_percent}")
    keep = facts["neighbours"] >= f.min_neighbours
    if f.max_neighbours is not None:
        keep &= facts["neighbours"] <= f.max_neighbours
    for column in ("speed_bin", "lat", "lon", "automation"):
        value = getattr(f, column)
        if value != ANY:
            keep &= facts[column] == value
    for column in ("lat", "lon"):
        call = getattr(f, f"{column}_call")
        if call not in CALLS:
            raise ValueError(f"{column}_call must be one of {CALLS}, got {call!r}")
        if call != ANY:
            if errors_a is None:
                raise ValueError(f"{column}_call {call!r} needs a run")
            right = errors_a[f"{column}_call"].to_numpy() == facts[column].to_numpy()
            keep &= right if call == "correct" else ~right
    rows = np.flatnonzero(keep.to_numpy())
    if f.rank != "split order":
        if errors_a is None or (f.rank == "largest difference" and errors_b is None):
            raise ValueError(f"rank {f.rank!r} needs {'two runs' if f.rank == 'largest difference' else 'a run'}")
        score = errors_a["ade"].to_numpy()
        if f.rank == "largest difference":
            score = np.abs(score - errors_b["ade"].to_numpy())
        rows = rows[np.isfinite(score[rows])]
        rows = rows[np.argsort(-score[rows], kind="stable")]
    if f.top_percent < 100 and len(rows):
        rows = rows[:max(1, math.ceil(len(rows) * f.top_percent / 100))]
    return rows


@dataclass
class SceneView:
    """One run on one scene (``prediction`` raw or calibrated). Neighbours are the model's nodes
    1..K (present at the present step): ``cells`` (K,) grid cells, ``positions`` (K, 2),
    ``automation`` (K,) (-1 unknown);
    ``visual_weight`` (K,) V of each neighbour and ``attention`` (L, K + 1) the target's weight
    on itself (column 0) and on each neighbour in each GAT layer (mean over heads), or None for
    networks without them; ``sector``: central radius and half-angle, fringe radius and
    half-angle at the target's speed, or None; ``errors`` (6,) as :func:`scene_errors`."""

    label: str
    model_name: str
    prediction: Prediction
    evaluated_mode: int
    errors: np.ndarray
    cells: np.ndarray
    positions: np.ndarray
    automation: np.ndarray
    visual_weight: np.ndarray | None
    attention: np.ndarray | None
    sector: tuple[float, float, float, float] | None
    seconds: float = 0.0


def gat_layers(net: torch.nn.Module) -> list[torch.nn.Module]:
    """The GAT layers of a network's vision-aware module (none for other networks)."""
    layers = getattr(getattr(net, "vision", None), "layers", None)
    return [layer for layer in layers if hasattr(layer, "attention")] if layers is not None else []


def view_scene(run: ExplorerRun, scene: dict[str, torch.Tensor], calibrated: bool = False) -> SceneView:
    """``run`` on ``scene`` (a batch of one with its future): prediction (``calibrated``: with
    the run's calibration), error at 1-5 s, V, the target's attention and the sector."""
    start = time.perf_counter()
    captured: list[torch.Tensor] = []
    hooks = [layer.register_forward_hook(lambda module, args, out: captured.append(module.attention(*args)))
             for layer in gat_layers(run.net)]
    try:
        prediction = run.predictor.predict(scene, calibrated=calibrated)
    finally:
        for hook in hooks:
            hook.remove()
    batch = Predictor.as_batch(scene)
    mode = int(most_probable_mode(prediction.lat_prob[None], prediction.lon_prob[None])[0])
    xy = prediction.traj[mode, :, :2]
    dist = torch.linalg.norm(xy - torch.nan_to_num(scene["fut"][0]), dim=-1).double()
    mask = scene["fut_mask"][0]
    errors = [float(dist[horizon_index(s)]) if mask[horizon_index(s)] else math.nan for s in HORIZONS_S]
    errors.append(float(dist[mask].mean()) if mask.any() else math.nan)

    area = getattr(run.net, "area", None)
    vision = getattr(run.net, "vision", None)
    present = neighbours_present(batch)[0]
    cells = torch.nonzero(present).flatten()
    positions = batch["nbrs"][0, cells, -1, :2]
    automation = batch["nbrs_automation"][0, cells] if "nbrs_automation" in batch else torch.full_like(cells, -1)
    visual = attention = sector = None
    if area is not None and vision is not None and getattr(run.net, "use_neighbours", True):
        with torch.inference_mode():
            nodes = SceneNodes.from_batch(batch, area)
            cells = nodes.slots[0, 1:][nodes.node_mask[0, 1:]]
            positions = nodes.positions[0, 1:][nodes.node_mask[0, 1:]]
            automation = nodes.automation[0, 1:][nodes.node_mask[0, 1:]]
            visual = vision.visual_matrix(nodes.positions, batch["speed"])[0, 1:][nodes.node_mask[0, 1:]].numpy()
        if captured:
            attention = torch.stack([a[0].mean(0)[0, : len(cells) + 1] for a in captured]).numpy()
        vm = vision.visual_matrix
        if hasattr(vm, "sector"):
            with torch.inference_mode():
                r, a = (float(v[0]) for v in vm.sector(batch["speed"]))
            sector = (r, a, r * vm.fringe_radius_factor, min(a + vm.fringe_extra_half_angle_deg, 180.0))
    return SceneView(run.label, run.model_name, prediction, mode, np.asarray(errors), cells.numpy(),
                     positions.numpy().astype(float), automation.numpy(), visual, attention, sector,
                     time.perf_counter() - start)


def ellipse(mu: Sequence[float], sigma_x: float, sigma_y: float, rho: float, k: float = 1.0, **style) -> Ellipse:
    """The k-sigma ellipse of N(mu, [[sx^2, rho sx sy], [rho sx sy, sy^2]]) in (x, y) axes."""
    cov = np.array([[sigma_x ** 2, rho * sigma_x * sigma_y], [rho * sigma_x * sigma_y, sigma_y ** 2]])
    values, vectors = np.linalg.eigh(cov)
    values = np.clip(values, 0.0, None)
    angle = np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1]))
    return Ellipse(tuple(mu), 2 * k * np.sqrt(values[1]), 2 * k * np.sqrt(values[0]), angle=angle, **style)


def automation_colour(code: int):
    return palette.colour(AUTOMATION_NAMES[code]) if 0 <= code < len(AUTOMATION_NAMES) else "white"


def _vehicle(ax, x: float, y: float, colour, zorder: int = 4, edge: str = "black") -> None:
    ax.add_patch(Rectangle((x - VEHICLE_WIDTH_M / 2, y - VEHICLE_LENGTH_M / 2), VEHICLE_WIDTH_M, VEHICLE_LENGTH_M,
                           facecolor=colour, edgecolor=edge, linewidth=0.7, zorder=zorder))


def draw_road_scene(ax, scene: dict[str, torch.Tensor], view: SceneView, area: DetectionArea,
                    lane_width_m: float = LANE_WIDTH_M, top_k: int = 8) -> None:
    """One run's panel: lanes and the detection area, the visual sector at the target's speed,
    neighbours coloured by automation type with their V, the target's attention on its ``top_k``
    most attended neighbours as line widths,
    the 3 s histories, the ground truth and every mode with its probability and its 39.3% region
    at 1-5 s (raw: the 1-sigma ellipse; calibrated: the calibration's region)."""
    y_lo = -area.reach_behind_m - area.cell_m
    traj = view.prediction.traj.numpy()
    fut = scene["fut"][0].numpy()[scene["fut_mask"][0].numpy()]
    y_hi = max(area.reach_ahead_m + area.cell_m, float(np.nanmax(traj[:, :, 1])) + 5,
               float(fut[:, 1].max()) + 5 if len(fut) else 0.0)
    draw_road(ax, area, lane_width_m, (y_lo, y_hi))
    if view.sector is not None:
        r, a, fr, fa = view.sector
        ax.add_patch(Wedge((0, 0), fr, 90 - fa, 90 + fa, fill=False, edgecolor="tab:purple", linestyle="--",
                           linewidth=1.0))
        ax.add_patch(Wedge((0, 0), r, 90 - a, 90 + a, fill=False, edgecolor="tab:purple", linewidth=1.4))
    nbrs, nbrs_mask = scene["nbrs"][0, :, :, :2].numpy(), scene["nbrs_mask"][0].numpy()
    neighbour_attention = view.attention[-1, 1:] if view.attention is not None else None
    top = float(neighbour_attention.max()) if neighbour_attention is not None and len(neighbour_attention) else 1.0
    attended = set(top_attention(view, top_k).tolist())
    for k, (cell, (x, y), code) in enumerate(zip(view.cells, view.positions, view.automation)):
        track = nbrs[cell][nbrs_mask[cell]]
        ax.plot(track[:, 0], track[:, 1], color="dimgrey", linewidth=0.7, alpha=0.8, zorder=3)
        if k in attended:
            ax.plot([0, x], [0, y], color="tab:orange", alpha=0.8, zorder=3,
                    linewidth=0.3 + 4.0 * float(neighbour_attention[k]) / max(top, 1e-9))
        _vehicle(ax, x, y, automation_colour(int(code)))
        if view.visual_weight is not None:
            ax.annotate(f"V {view.visual_weight[k]:.1f}", (x + VEHICLE_WIDTH_M / 2, y), fontsize=6,
                        xytext=(1, 0), textcoords="offset points", va="center", zorder=6)
    hist = scene["hist"][0, :, :2].numpy()[scene["hist_mask"][0].numpy()]
    ax.plot(hist[:, 0], hist[:, 1], color="black", linewidth=1.5, zorder=5)
    if len(fut):
        ax.plot(fut[:, 0], fut[:, 1], color="red", linestyle="--", linewidth=1.6, zorder=7)
    probs = view.prediction.mode_prob.numpy()
    radius = view.prediction.radius(REGION_LEVEL).numpy()
    n_modes = traj.shape[0]
    for m in np.argsort(-probs):
        name = mode_name(int(m), n_modes)
        colour = palette.colour(name)
        strength = 0.3 + 0.7 * float(probs[m]) / max(float(probs.max()), 1e-9)
        ax.plot(traj[m, :, 0], traj[m, :, 1], color=colour, alpha=strength, zorder=6,
                linewidth=2.4 if m == view.evaluated_mode else 1.0,
                label=f"{name}: p={probs[m]:.2f}" + (" (evaluated)" if m == view.evaluated_mode else ""))
        for s in HORIZONS_S:
            mx, my, sx, sy, rho = traj[m, horizon_index(s)]
            ax.add_patch(ellipse((mx, my), sx, sy, rho, k=float(radius[horizon_index(s)]), facecolor=colour,
                                 edgecolor=colour, alpha=0.2 * strength, linewidth=0.6, zorder=5))
    _vehicle(ax, 0.0, 0.0, "yellow", zorder=8)
    half = area.n_lanes * lane_width_m / 2 + 2.0
    ax.set_xlim(-half, half)
    ax.set_ylim(y_lo, y_hi)
    ax.set_xlabel("lateral x (m, stretched)", fontsize=7)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.tick_params(labelsize=6)
    modes = [(h, label) for h, label in zip(*ax.get_legend_handles_labels()) if ": p=" in label]
    regions = "calibrated 39.3% regions" if view.prediction.calibration is not None else "raw 1-sigma ellipses"
    ax.legend(*zip(*modes), fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              title=f"modes\n({regions})", title_fontsize=8)


def key_handles() -> list:
    """Legend entries of what every road panel shares (one figure legend, not one per panel)."""
    line = lambda **style: Line2D([], [], **style)  # noqa: E731
    return [
        line(color="black", linewidth=1.5, label="history (3 s)"),
        line(color="red", linestyle="--", linewidth=1.6, label="ground truth"),
        line(color="tab:purple", linewidth=1.4, label="central sector"),
        line(color="tab:purple", linestyle="--", linewidth=1.0, label="fringe sector"),
        line(color="gold", linestyle=":", linewidth=1.4, label="detection area"),
        line(color="tab:orange", linewidth=2.5, label="target's attention"),
        Patch(facecolor="yellow", edgecolor="black", label="target"),
        *[Patch(facecolor=automation_colour(code), edgecolor="black", label=name)
          for code, name in enumerate(AUTOMATION_NAMES)],
    ]


def draw_errors(ax, views: Sequence[SceneView]) -> None:
    """The evaluated mode's error at 1-5 s of each run, grouped bars (one colour per run)."""
    width = 0.8 / max(len(views), 1)
    for j, (view, colour) in enumerate(zip(views, palette.distinct_colours(v.model_name for v in views))):
        ax.bar(np.arange(len(HORIZONS_S)) + (j - (len(views) - 1) / 2) * width, view.errors[:5], width,
               color=colour, label=view.label)
    ax.set_xticks(range(len(HORIZONS_S)), [f"{s} s" for s in HORIZONS_S], fontsize=7)
    ax.yaxis.set_major_locator(MaxNLocator(3))
    ax.set_ylabel("error (m)", fontsize=7)
    ax.set_title("this scene: error of the evaluated mode", fontsize=8)
    ax.tick_params(labelsize=6)
    ax.legend(fontsize=6)


def draw_attention(ax, view: SceneView, area: DetectionArea, top_k: int = 8) -> None:
    """The target's attention on itself and on its ``top_k`` most attended neighbours in the last
    GAT layer, with V."""
    if view.attention is None:
        ax.text(0.5, 0.5, f"{view.model_name}: no graph attention", ha="center", va="center", fontsize=7,
                transform=ax.transAxes)
        ax.set_axis_off()
        return
    chosen = top_attention(view, top_k)
    names = ["target"] + [f"lane {view.cells[k] // area.n_rows - area.lanes_each_side:+d}, {view.positions[k, 1]:+.0f} m"
                          + (f", V {view.visual_weight[k]:.1f}" if view.visual_weight is not None else "") for k in chosen]
    weights = np.concatenate([view.attention[-1, :1], view.attention[-1, 1:][chosen]])
    colours = ["yellow"] + [automation_colour(int(view.automation[k])) for k in chosen]
    ax.barh(range(len(weights)), weights, color=colours, edgecolor="black", linewidth=0.4)
    ax.set_yticks(range(len(weights)), names, fontsize=6)
    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.invert_yaxis()
    shown = f"top {len(chosen)} of {len(view.cells)} neighbours" if len(chosen) < len(view.cells) else "all neighbours"
    ax.set_xlabel(f"target's attention ({shown}; GAT layer {len(view.attention)}, mean of heads)", fontsize=6)
    ax.tick_params(labelsize=6)


def scene_figure(scene: dict[str, torch.Tensor], views: Sequence[SceneView], area: DetectionArea,
                 title: str = "", lane_width_m: float = LANE_WIDTH_M, top_k: int = 8):
    """The runs side by side (each titled in its own colour): per run its road panel above its
    attention bars (``top_k`` neighbours); the per-scene errors of all runs at the bottom. A
    plain ``Figure`` (outside pyplot)."""
    n = len(views)
    width = 7.5 * n
    fig = Figure(figsize=(width, 9.5))  # not pyplot's: no figure is left open or shown twice
    # fixed margins (no tight bbox: it draws the figure twice): the key on top, mode legends right
    grid = fig.add_gridspec(3, n, height_ratios=[4.2, 1.4, 1.0], hspace=0.45, wspace=0.95,
                            left=1.3 / width, right=1 - 2.7 / width, top=0.86, bottom=0.05)
    for j, (view, colour) in enumerate(zip(views, palette.distinct_colours(v.model_name for v in views))):
        ax = fig.add_subplot(grid[0, j])
        draw_road_scene(ax, scene, view, area, lane_width_m, top_k)
        sector = ("sector: central {:.0f} m, ±{:.0f}°; fringe {:.0f} m, ±{:.0f}°".format(*view.sector)
                  if view.sector is not None else "no visual sector" if view.visual_weight is None
                  or (view.visual_weight == 1).all() else "")
        ax.set_title(f"{view.label}\n{sector}", fontsize=7, color=colour)
        if j == 0:
            ax.set_ylabel("longitudinal y (m, ahead +)", fontsize=7)
        draw_attention(fig.add_subplot(grid[1, j]), view, area, top_k)
    draw_errors(fig.add_subplot(grid[2, :]), views)
    fig.legend(handles=key_handles(), loc="upper center", ncol=5, fontsize=8, bbox_to_anchor=(0.5, 0.965),
               frameon=False)
    if title:
        fig.suptitle(title, fontsize=9, y=0.995)
    return fig


def figure_png(fig, dpi: int = 90) -> bytes:
    """The figure as PNG bytes (shown in the Output widget whatever the kernel's backend)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, pil_kwargs={"compress_level": 1})
    return buffer.getvalue()


# the interactive figure (plotly) -----------------------------------------------------------
def top_attention(view: SceneView, k: int) -> np.ndarray:
    """Indices into ``view.cells`` of the (at most) ``k`` neighbours the target attends to most
    in the last GAT layer, largest first; empty for a network without attention."""
    if view.attention is None:
        return np.zeros(0, dtype=int)
    return np.argsort(-view.attention[-1, 1:], kind="stable")[:k]


def mode_errors(traj: np.ndarray, fut: np.ndarray, fut_mask: np.ndarray) -> np.ndarray:
    """(M, 2) each mode's RMSE over the valid future steps and its FDE at the last valid one
    (metres; NaN without a future): ``traj`` (M, T_f, >=2), ``fut`` (T_f, 2), ``fut_mask`` (T_f,)."""
    if not fut_mask.any():
        return np.full((traj.shape[0], 2), np.nan)
    dist = np.linalg.norm(traj[:, fut_mask, :2] - fut[fut_mask], axis=-1)
    return np.stack([np.sqrt((dist ** 2).mean(1)), dist[:, -1]], 1)


def ellipse_outline(mu: Sequence[float], sigma_x: float, sigma_y: float, rho: float, k: float = 1.0,
                    points: int = 36) -> np.ndarray:
    """(points + 1, 2) the closed k-sigma ellipse of N(mu, [[sx^2, rho sx sy], [rho sx sy, sy^2]])."""
    angle = np.linspace(0.0, 2 * np.pi, points + 1)
    root = np.array([[sigma_x, 0.0], [rho * sigma_y, sigma_y * math.sqrt(max(1.0 - rho ** 2, 0.0))]])
    return np.asarray(mu, dtype=float)[None] + k * (root @ np.stack([np.cos(angle), np.sin(angle)])).T


def _joined(polylines: Sequence[np.ndarray]) -> tuple[list, list]:
    """x and y of (n, 2) polylines joined into one trace, None between them."""
    xs: list = []
    ys: list = []
    for line in polylines:
        xs += [*map(float, line[:, 0]), None]
        ys += [*map(float, line[:, 1]), None]
    return xs, ys


def _box(x: float, y: float) -> np.ndarray:
    """(5, 2) the closed outline of a vehicle centred at (x, y), ahead up."""
    dx, dy = VEHICLE_WIDTH_M / 2, VEHICLE_LENGTH_M / 2
    return np.array([[x - dx, y - dy], [x + dx, y - dy], [x + dx, y + dy], [x - dx, y + dy], [x - dx, y - dy]])


def _wedge(radius: float, half_angle_deg: float) -> np.ndarray:
    """(n, 2) the closed outline of a sector ahead of the origin (ahead is +y)."""
    angle = np.radians(np.linspace(90 - half_angle_deg, 90 + half_angle_deg, 60))
    arc = radius * np.stack([np.cos(angle), np.sin(angle)], 1)
    return np.vstack([[0.0, 0.0], arc, [0.0, 0.0]])


def automation_name(code: int) -> str:
    return AUTOMATION_NAMES[code] if 0 <= code < len(AUTOMATION_NAMES) else "unknown automation"


def _node_facts(view: SceneView, cell: int) -> str:
    """``'V 0.83, attention 0.112 (2nd of 9)'``: what one run makes of the neighbour in ``cell``."""
    where = np.flatnonzero(view.cells == cell)
    if not len(where):
        return "not among its nodes"
    k = int(where[0])
    visual = f"V {view.visual_weight[k]:.2f}" if view.visual_weight is not None else "no visual matrix"
    if view.attention is None:
        return f"{visual}, no graph attention"
    weights = view.attention[-1, 1:]
    return f"{visual}, attention {weights[k]:.3f} ({ordinal(1 + int((weights > weights[k]).sum()))} of {len(weights)})"


def neighbour_hover(scene: dict[str, torch.Tensor], views: Sequence[SceneView], area: DetectionArea,
                    neighbour_ids: np.ndarray | None = None) -> tuple[np.ndarray, list[str]]:
    """The grid cells (N,) of the neighbours present at the present step and a hover text for
    each: its vehicle id (``neighbour_ids`` (G,); else its cell), lane and offset, speed over
    the last history step, automation type and, per run, its V and the target's attention on it
    (last GAT layer, with its rank)."""
    cells = torch.nonzero(neighbours_present(scene)[0]).flatten().numpy()
    tracks = scene["nbrs"][0, :, :, :2].numpy()
    texts = []
    for cell in cells:
        kmh = float(np.linalg.norm(tracks[cell, -1] - tracks[cell, -2])) * STEPS_PER_SECOND * KMH_PER_MS
        code = int(scene["nbrs_automation"][0, cell]) if "nbrs_automation" in scene else -1
        name = f"vehicle {int(neighbour_ids[cell])}" if neighbour_ids is not None else f"in cell {cell}"
        lines = [f"<b>neighbour {name}</b> (cell {cell}: lane {cell // area.n_rows - area.lanes_each_side:+d}, "
                 f"{tracks[cell, -1, 1]:+.1f} m)", f"speed {kmh:.0f} km/h, {automation_name(code)}"]
        texts.append("<br>".join([*lines, *(f"{view.label}: {_node_facts(view, cell)}" for view in views)]))
    return cells, texts


def _road_traces(go, scene: dict[str, torch.Tensor], area: DetectionArea, lane_width_m: float,
                 y_range: tuple[float, float], cells: np.ndarray) -> list:
    """Lanes, the detection area, the 3 s histories, the ground truth and the vehicles at the
    present step (the target yellow, the neighbours by automation type)."""
    half = area.n_lanes * lane_width_m / 2
    lanes = [np.array([[-half + k * lane_width_m, y_range[0]], [-half + k * lane_width_m, y_range[1]]])
             for k in range(area.n_lanes + 1)]
    y0, y1 = -area.reach_behind_m - area.cell_m / 2, area.reach_ahead_m + area.cell_m / 2
    tracks, track_mask = scene["nbrs"][0, :, :, :2].numpy(), scene["nbrs_mask"][0].numpy()
    hist = scene["hist"][0, :, :2].numpy()[scene["hist_mask"][0].numpy()]
    fut = scene["fut"][0].numpy()[scene["fut_mask"][0].numpy()]
    codes = scene["nbrs_automation"][0].numpy() if "nbrs_automation" in scene else np.full(len(tracks), -1)
    line = lambda xy, name, part, **style: go.Scatter(  # noqa: E731
        x=xy[0], y=xy[1], mode="lines", name=name, hoverinfo="skip", meta={"part": part}, **style)
    traces = [
        line(_joined(lanes), "lanes", "lanes", line={"color": "lightgrey", "width": 1, "dash": "dash"},
             showlegend=False),
        line(_joined([np.array([[-half, y0], [half, y0], [half, y1], [-half, y1], [-half, y0]])]),
             f"detection area ({area.name})", "area", line={"color": "gold", "width": 2, "dash": "dot"}),
        line(_joined([tracks[c][track_mask[c]] for c in cells]), "neighbours' histories", "histories",
             line={"color": "dimgrey", "width": 1}),
        line(_joined([hist]), "history (3 s)", "history", line={"color": "black", "width": 2.5}),
        line(_joined([fut]), "ground truth", "truth", line={"color": "red", "width": 2.5, "dash": "dash"}),
    ]
    for code in sorted({int(codes[c]) for c in cells}):
        boxes = [_box(*tracks[c, -1]) for c in cells if codes[c] == code]
        traces.append(line(_joined(boxes), automation_name(code), "vehicles", fill="toself",
                           fillcolor=to_hex(automation_colour(code)), line={"color": "black", "width": 1}))
    traces.append(line(_joined([_box(0.0, 0.0)]), "target", "vehicles", fill="toself", fillcolor="yellow",
                       line={"color": "black", "width": 1}))
    return traces


def _mode_hover(view: SceneView, m: int, errors: np.ndarray) -> list[str]:
    """The hover text of each future step of mode ``m`` of ``view``."""
    n_modes = view.prediction.traj.shape[0]
    probs = view.prediction.mode_prob.numpy()
    rmse, fde = errors[m]
    fit = f"RMSE {rmse:.2f} m, FDE {fde:.2f} m" if np.isfinite(rmse) else "no ground truth to compare"
    head = (f"<b>{view.label}</b><br>{mode_name(m, n_modes)}: p = {probs[m]:.2f}"
            f"{' (evaluated)' if m == view.evaluated_mode else ''}<br>{fit}")
    return [f"{head}<br>t +{(t + 1) / STEPS_PER_SECOND:.1f} s: ({x:+.1f}, {y:+.1f}) m"
            for t, (x, y) in enumerate(view.prediction.traj[m, :, :2].numpy())]


def _run_traces(go, view: SceneView, colour: str, dash: str, scene: dict[str, torch.Tensor],
                top_k: int) -> list:
    """One run's traces, all in its colour: its visual sector, each mode's 39.3% regions at 1-5 s
    and mean (hover: probability, RMSE and FDE), and lines to the ``top_k`` neighbours the target
    attends to most (width: the attention)."""
    group = {"legendgroup": view.label, "showlegend": False}
    traces = []
    if view.sector is not None:
        r, a, fr, fa = view.sector
        xy = _joined([_wedge(fr, fa), _wedge(r, a)])
        traces.append(go.Scatter(x=xy[0], y=xy[1], mode="lines", name=f"{view.label}: visual sector",
                                 line={"color": colour, "width": 1, "dash": "dot"}, hoverinfo="skip",
                                 meta={"run": view.label, "part": "sector"}, **group))
    traj = view.prediction.traj.numpy()
    probs = view.prediction.mode_prob.numpy()
    radius = view.prediction.radius(REGION_LEVEL).numpy()
    errors = mode_errors(traj, scene["fut"][0].numpy(), scene["fut_mask"][0].numpy())
    for m in np.argsort(-probs):
        strength = 0.3 + 0.7 * float(probs[m]) / max(float(probs.max()), 1e-9)
        rings = [ellipse_outline(traj[m, i, :2], *traj[m, i, 2:5], k=float(radius[i]))
                 for i in map(horizon_index, HORIZONS_S)]
        xy = _joined(rings)
        traces.append(go.Scatter(x=xy[0], y=xy[1], mode="lines", fill="toself", opacity=0.35 * strength,
                                 line={"color": colour, "width": 0.5}, fillcolor=colour, hoverinfo="skip",
                                 name=f"{view.label}: {mode_name(int(m), len(probs))} regions",
                                 meta={"run": view.label, "part": "regions"}, **group))
        traces.append(go.Scatter(x=traj[m, :, 0], y=traj[m, :, 1], mode="lines", opacity=strength,
                                 line={"color": colour, "width": 4 if m == view.evaluated_mode else 1.5, "dash": dash},
                                 name=view.label, text=_mode_hover(view, int(m), errors),
                                 hovertemplate="%{text}<extra></extra>", meta={"run": view.label, "part": "mode"},
                                 **{**group, "showlegend": bool(m == view.evaluated_mode)}))
    chosen = top_attention(view, top_k)
    weights = view.attention[-1, 1:] if view.attention is not None else None
    for rank, k in enumerate(chosen):
        x, y = view.positions[k]
        traces.append(go.Scatter(
            x=[0.0, x], y=[0.0, y], mode="lines", opacity=0.7, hoverinfo="skip",
            line={"color": colour, "width": 1 + 6 * float(weights[k]) / max(float(weights.max()), 1e-9), "dash": dash},
            name=f"{view.label}: attention (top {len(chosen)} of {len(weights)})",
            meta={"run": view.label, "part": "attention", "cell": int(view.cells[k])},
            **{**group, "showlegend": rank == 0}))
    return traces


def _xy(points: np.ndarray, known: np.ndarray) -> dict[str, list]:
    """``{'x': [...], 'y': [...]}`` of (N, 2) points, None where not ``known`` (N,)."""
    return {"x": [float(p[0]) if ok else None for p, ok in zip(points, known)],
            "y": [float(p[1]) if ok else None for p, ok in zip(points, known)]}


def moving_positions(scene: dict[str, torch.Tensor], cells: np.ndarray,
                     views: Sequence[SceneView]) -> list[list[dict[str, list]]]:
    """Per step of the history and the future (T_h + T_f), the positions of the moving markers:
    the neighbours in ``cells`` (N,) (known in their histories only), the target (its history,
    then its true future) and each run's modes (their predicted means in the future)."""
    hist, hist_mask = scene["hist"][0, :, :2].numpy(), scene["hist_mask"][0].numpy()
    fut, fut_mask = scene["fut"][0].numpy(), scene["fut_mask"][0].numpy()
    tracks, track_mask = scene["nbrs"][0, cells, :, :2].numpy(), scene["nbrs_mask"][0, cells].numpy()
    steps = []
    for t in range(len(hist) + len(fut)):
        past, ahead = t < len(hist), t - len(hist)
        nobody = np.zeros(len(cells), dtype=bool)
        neighbours = _xy(tracks[:, t] if past else tracks[:, -1], track_mask[:, t] if past else nobody)
        target = _xy(hist[t:t + 1] if past else fut[ahead:ahead + 1], hist_mask[t:t + 1] if past else fut_mask[ahead:ahead + 1])
        modes = [_xy(v.prediction.traj[:, max(ahead, 0), :2].numpy(), np.full(v.prediction.traj.shape[0], not past))
                 for v in views]
        steps.append([neighbours, target, *modes])
    return steps


def _moving_traces(go, views: Sequence[SceneView], colours: Sequence[str], neighbour_colours: list[str],
                   neighbour_text: list[str], first: list[dict[str, list]]) -> list:
    """The markers the time slider moves, at step ``first``'s positions; the neighbours' carry
    their hover text."""
    traces = [go.Scatter(**first[0], mode="markers", name="neighbours", text=neighbour_text,
                         hovertemplate="%{text}<extra></extra>", showlegend=False, meta={"part": "neighbours"},
                         marker={"size": 11, "color": neighbour_colours, "line": {"color": "black", "width": 1}}),
              go.Scatter(**first[1], mode="markers", name="target", hoverinfo="skip", showlegend=False,
                         meta={"part": "target"}, marker={"size": 13, "color": "yellow", "symbol": "diamond",
                                                          "line": {"color": "black", "width": 1}})]
    for view, colour, where in zip(views, colours, first[2:]):
        names = view.prediction.mode_names
        probs = view.prediction.mode_prob.numpy()
        traces.append(go.Scatter(**where, mode="markers", name=f"{view.label}: modes now", legendgroup=view.label,
                                 showlegend=False, text=[f"{view.label}<br>{n}: p = {p:.2f}" for n, p in zip(names, probs)],
                                 hovertemplate="%{text}<extra></extra>", meta={"run": view.label, "part": "modes now"},
                                 marker={"size": 8 + 10 * probs / max(float(probs.max()), 1e-9), "color": colour,
                                         "line": {"color": "black", "width": 1}}))
    return traces


def _time_controls(names: list[str], present: int) -> dict:
    """The layout's slider over the frames ``names`` (starting at ``present``) and play/pause."""
    jump = lambda frames, duration: [frames, {"frame": {"duration": duration, "redraw": False},  # noqa: E731
                                              "mode": "immediate", "transition": {"duration": 0}}]
    return {
        "sliders": [{"active": present, "currentvalue": {"prefix": "time "}, "pad": {"t": 40},
                     "steps": [{"label": name, "method": "animate", "args": jump([name], 0)} for name in names]}],
        "updatemenus": [{"type": "buttons", "direction": "left", "x": 0.0, "y": 0.0, "xanchor": "right",
                         "yanchor": "top", "pad": {"t": 40, "r": 10},
                         "buttons": [{"label": "▶", "method": "animate", "args": jump(None, 200)},
                                     {"label": "❚❚", "method": "animate", "args": jump([None], 0)}]}],
    }


def interactive_scene_figure(scene: dict[str, torch.Tensor], views: Sequence[SceneView], area: DetectionArea,
                             title: str = "", neighbour_ids: np.ndarray | None = None, top_k: int = 8,
                             lane_width_m: float = LANE_WIDTH_M):
    """The runs on one road at road scale (equal axes, ahead up; zoom and pan), each in its own
    colour (two runs of one model too), as a ``plotly.graph_objects.Figure``. Hover: each
    neighbour's id (``neighbour_ids`` (G,) vehicle ids per grid cell; else its cell), speed,
    automation type and each run's V and attention; each mode's probability, RMSE and FDE
    against the ground truth. The regions are :func:`draw_road_scene`'s (raw 1-sigma or
    calibrated); the target's attention is drawn to its ``top_k`` neighbours. A time slider
    over the 3 s history and 5 s future (one frame per step) moves the target, the neighbours
    (in their histories) and every mode's predicted position."""
    import plotly.graph_objects as go

    traj_y = np.concatenate([v.prediction.traj[:, :, 1].numpy().ravel() for v in views])
    fut = scene["fut"][0].numpy()[scene["fut_mask"][0].numpy()]
    y_range = (-area.reach_behind_m - area.cell_m,
               max(area.reach_ahead_m + area.cell_m, float(traj_y.max()) + 5, float(fut[:, 1].max()) + 5 if len(fut) else 0.0))
    colours = [to_hex(c) for c in palette.distinct_colours(v.model_name for v in views)]
    cells, neighbour_text = neighbour_hover(scene, views, area, neighbour_ids)
    traces = _road_traces(go, scene, area, lane_width_m, y_range, cells)
    for j, (view, colour) in enumerate(zip(views, colours)):
        traces += _run_traces(go, view, colour, "solid" if j == 0 else "dot", scene, top_k)
    steps = moving_positions(scene, cells, views)
    present = scene["hist"].shape[1] - 1
    names = [f"{(t - present) / STEPS_PER_SECOND:+.1f} s" for t in range(len(steps))]
    codes = scene["nbrs_automation"][0].numpy() if "nbrs_automation" in scene else np.full(scene["nbrs"].shape[1], -1)
    moving = _moving_traces(go, views, colours, [to_hex(automation_colour(int(codes[c]))) for c in cells],
                            neighbour_text, steps[present])
    moving_index = list(range(len(traces), len(traces) + len(moving)))
    fig = go.Figure(data=traces + moving, frames=[
        go.Frame(name=name, traces=moving_index, data=[go.Scatter(**where) for where in step])
        for name, step in zip(names, steps)])
    regions = "calibrated 39.3% regions" if views and views[0].prediction.calibration is not None else "raw 1-sigma ellipses"
    half = area.n_lanes * lane_width_m / 2 + 2.0
    fig.update_layout(
        title={"text": f"{title}<br><sup>modes with their {regions} at 1-5 s; hover a vehicle or a mode</sup>",
               "font": {"size": 14}},
        height=900, template="plotly_white", hovermode="closest", hoverlabel={"font": {"size": 12}},
        legend={"font": {"size": 12}, "groupclick": "togglegroup"}, margin={"l": 60, "r": 20, "t": 80, "b": 40},
        xaxis={"title": "lateral x (m, right +)", "range": [-half, half], "zeroline": False},
        yaxis={"title": "longitudinal y (m, ahead +)", "range": list(y_range), "scaleanchor": "x", "scaleratio": 1},
        **_time_controls(names, present))
    return fig


def scene_title(facts: pd.Series, split: str) -> str:
    return (f"{split} sample {int(facts['sample_index'])} (vehicle {int(facts['vehicle_id'])}): "
            f"{facts['speed_kmh']:.0f} km/h ({facts['speed_bin']}), "
            f"{facts['automation']}, labels {facts['lat']}/{facts['lon']}, {int(facts['neighbours'])} neighbours")


class SceneExplorer:
    """One or two runs over a :class:`ScenePool`; ``filter`` and ``show`` change the state, and
    :meth:`widget` binds them to ipywidgets (``controls`` holds the widgets by name).

    ``candidates``: ``{label: run_dir}`` offered for run A and run B; ``run_a``/``run_b`` labels
    of it (``run_b`` None: one run). The runs must share a sample store. ``calibrated``: draw
    the modes with the runs' calibrations (:meth:`set_calibrated` switches). ``interactive``:
    the widget shows :func:`interactive_scene_figure` (else :func:`scene_figure`'s PNG);
    ``top_k``: the neighbours whose attention is drawn.
    """

    NONE = "(none)"

    def __init__(self, candidates: dict[str, str | Path], run_a: str, run_b: str | None = None, split: str = "test",
                 max_scenes: int = 2048, checkpoint: str = "best", lane_width_m: float = LANE_WIDTH_M,
                 dpi: int = 90, calibrated: bool = False, interactive: bool = True, top_k: int = 8):
        if not candidates:
            raise ValueError("SceneExplorer: no runs to explore")
        self.candidates = {label: Path(d) for label, d in candidates.items()}
        self.checkpoint, self.max_scenes, self.lane_width_m, self.dpi = checkpoint, max_scenes, lane_width_m, dpi
        self.interactive, self.top_k = interactive, top_k
        self._runs: dict[str, ExplorerRun] = {}
        self._pools: dict[tuple, ScenePool] = {}
        self.scene_filter = SceneFilter()
        self.split = split
        self.controls: dict = {}
        self.last_figure = None
        self.last_views: list[SceneView] = []
        self.last_seconds = 0.0
        self.calibrated = False
        self.set_runs(run_a, run_b)
        self.set_calibrated(calibrated)

    # state ----------------------------------------------------------------------------------
    def run(self, label: str) -> ExplorerRun:
        if label not in self._runs:
            if label not in self.candidates:
                raise KeyError(f"unknown run {label!r}; candidates: {sorted(self.candidates)}")
            self._runs[label] = ExplorerRun.load(self.candidates[label], self.checkpoint, label)
        return self._runs[label]

    @property
    def runs(self) -> list[ExplorerRun]:
        return [self.run(self.run_a)] + ([self.run(self.run_b)] if self.run_b else [])

    @property
    def pool(self) -> ScenePool:
        first = self.run(self.run_a)
        key = (first.store_dir, self.split, first.thresholds_kmh)
        if key not in self._pools:
            if first.store_dir is None:
                raise FileNotFoundError(f"{first.run_dir}: its sample store no longer exists")
            self._pools[key] = ScenePool(first.store_dir, self.split, self.max_scenes, first.thresholds_kmh)
        return self._pools[key]

    @property
    def area(self) -> DetectionArea:
        return self.pool.dataset().detection_area

    def set_runs(self, run_a: str, run_b: str | None = None) -> None:
        """Run A (and B, or None); B must share A's sample store."""
        run_b = None if run_b in (None, self.NONE, run_a) else run_b
        a = self.run(run_a)
        if run_b is not None and self.run(run_b).store_dir != a.store_dir:
            raise ValueError(f"{run_b} was tested on {self.run(run_b).store_dir}, {run_a} on {a.store_dir}: "
                             "side by side needs one sample store")
        if self.calibrated:
            missing = [label for label in (run_a, run_b) if label and self.run(label).predictor.calibration is None]
            if missing:
                raise ValueError(f"no calibration for {', '.join(missing)}; switch the ellipses to raw first")
        self.run_a, self.run_b = run_a, run_b
        if self.scene_filter.rank == "largest difference" and run_b is None:
            self.scene_filter = replace(self.scene_filter, rank="split order")
        self.refresh()

    def set_calibrated(self, calibrated: bool) -> None:
        """Draw raw or calibrated regions; calibrated needs every shown run's calibration."""
        missing = [run.label for run in self.runs if calibrated and run.predictor.calibration is None]
        if missing:
            raise ValueError(f"no calibration for {', '.join(missing)}: gava-lab calibrate run_dir=<run> writes "
                             "<run>/calibration.json")
        self.calibrated = bool(calibrated)

    def set_split(self, split: str) -> None:
        self.split = split
        self.refresh()

    def filter(self, scene_filter: SceneFilter) -> int:
        """Apply a filter; returns the number of scenes selected (the view goes to the first)."""
        self.scene_filter = scene_filter
        self.refresh()
        return len(self.selection)

    def refresh(self) -> None:
        errors = [self.pool.errors(r) for r in self.runs]
        self.selection = select_scenes(self.pool.facts, self.scene_filter, errors[0],
                                       errors[1] if len(errors) > 1 else None)
        self.position = 0

    def scene_facts(self, k: int | None = None) -> pd.Series:
        """Facts and each run's errors of the k-th selected scene (default: the current)."""
        row = int(self.selection[self.position if k is None else k])
        facts = self.pool.facts.iloc[row].copy()
        for run in self.runs:
            errors = self.pool.errors(run).iloc[row]
            share = (self.pool.errors(run)["ade"] <= errors["ade"]).mean()
            facts[f"{run.label}: ade"] = errors["ade"]
            facts[f"{run.label}: ade percentile"] = 100 * share
        return facts

    def _answer(self, k: int) -> int:
        """Run every run on the k-th selected scene (:attr:`last_views`); returns its pool row."""
        if not len(self.selection):
            raise IndexError("no scene passes the filter")
        if not 0 <= k < len(self.selection):
            raise IndexError(f"scene {k} of {len(self.selection)} selected")
        self.position = k
        row = int(self.selection[k])
        self.last_views = [view_scene(run, self.pool.scene(row, run), self.calibrated) for run in self.runs]
        return row

    def show(self, k: int):
        """Draw the k-th selected scene for every run as :func:`scene_figure` (matplotlib)."""
        start = time.perf_counter()
        row = self._answer(k)
        self.last_figure = scene_figure(self.pool.scene(row), self.last_views, self.area,
                                        scene_title(self.pool.facts.iloc[row], self.split), self.lane_width_m,
                                        self.top_k)
        self.last_seconds = time.perf_counter() - start
        return self.last_figure

    def show_interactive(self, k: int):
        """The k-th selected scene for every run as :func:`interactive_scene_figure` (plotly)."""
        start = time.perf_counter()
        row = self._answer(k)
        self.last_figure = interactive_scene_figure(
            self.pool.scene(row), self.last_views, self.area, scene_title(self.pool.facts.iloc[row], self.split),
            self.pool.neighbour_ids(row), self.top_k, self.lane_width_m)
        self.last_seconds = time.perf_counter() - start
        return self.last_figure

    def default_position(self) -> int:
        """Where the selection opens: at :func:`worst_scene` of run A where it is selected, else
        at its first scene."""
        row = worst_scene(self.pool.facts, self.pool.errors(self.runs[0]))
        where = np.flatnonzero(self.selection == row) if row is not None else []
        return int(where[0]) if len(where) else 0

    def find_sample(self, sample_id: int) -> int:
        """The position in the selection of split sample ``sample_id``; the filters are cleared
        (all scenes) where they leave it out, a KeyError names the nearest pool samples where
        the pool lacks it."""
        samples = self.pool.facts["sample_index"].to_numpy()
        rows = np.flatnonzero(samples == sample_id)
        if not len(rows):
            nearest = samples[np.argsort(np.abs(samples - sample_id), kind="stable")[:2]]
            raise KeyError(f"sample {sample_id} is not in the pool of {len(samples)} {self.split} scenes; "
                           f"the nearest are {sorted(int(s) for s in nearest)}")
        if rows[0] not in self.selection:
            self.filter(SceneFilter())
        return int(np.flatnonzero(self.selection == rows[0])[0])

    def selection_table(self) -> pd.DataFrame:
        """The selected scenes in order: their facts and every run's errors."""
        rows = self.selection
        parts = [self.pool.facts.iloc[rows].reset_index(drop=True)]
        for run in self.runs:
            parts.append(self.pool.errors(run).iloc[rows].reset_index(drop=True).add_prefix(f"{run.label}: "))
        return pd.concat(parts, axis=1)

    def save_scenes(self, out_dir: str | Path, count: int = 10, stem: str = "scene", dpi: int = 100) -> list[Path]:
        """PNGs of the first ``count`` selected scenes (e.g. after ``rank='worst first'``)."""
        from gava_lab.reporting.outputs import save_figure

        paths = []
        for k in range(min(count, len(self.selection))):
            fig = self.show(k)
            paths.append(save_figure(fig, Path(out_dir) / f"{stem}_{k + 1:02d}_sample{int(self.scene_facts(k)['sample_index'])}.png", dpi))
        return paths

    # widgets --------------------------------------------------------------------------------
    def widget(self):
        """The explorer as ipywidgets: runs, split, filters (run A's wrong maneuver calls too),
        ranking, a scene slider with previous/next buttons, a jump to a sample id, a status line
        and the figure (a plain Output widget), opened at :meth:`default_position`."""
        import ipywidgets as w

        facts = self.pool.facts
        options = lambda column: [ANY, *sorted(facts[column].unique())]  # noqa: E731
        c = self.controls
        c["run_a"] = w.Dropdown(options=list(self.candidates), value=self.run_a, description="run A")
        c["run_b"] = w.Dropdown(options=[self.NONE, *self.candidates], value=self.run_b or self.NONE,
                                description="run B")
        c["split"] = w.Dropdown(options=["train", "val", "test"], value=self.split, description="split")
        c["ellipses"] = w.ToggleButtons(options=list(ELLIPSES), value=ELLIPSES[int(self.calibrated)],
                                        description="ellipses")
        c["speed_bin"] = w.Dropdown(options=[ANY, *speed_bin_labels(self.pool.thresholds_kmh)], description="speed")
        c["lat"] = w.Dropdown(options=[ANY, *LAT_NAMES], description="lateral")
        c["lon"] = w.Dropdown(options=options("lon"), description="longitudinal")
        c["automation"] = w.Dropdown(options=[ANY, *AUTOMATION_NAMES], description="automation")
        c["lat_call"] = w.Dropdown(options=list(CALLS), description="A's lateral")
        c["lon_call"] = w.Dropdown(options=list(CALLS), description="A's longit.")
        most = int(facts["neighbours"].max())
        c["neighbours"] = w.IntRangeSlider(value=(0, most), min=0, max=max(most, 1), description="neighbours")
        c["rank"] = w.Dropdown(options=list(RANKS), value=self.scene_filter.rank, description="order")
        c["top_percent"] = w.BoundedFloatText(value=self.scene_filter.top_percent, min=0.1, max=100, step=1,
                                              description="top %")
        c["worst"] = w.Button(description="5% worst of A")
        c["difference"] = w.Button(description="5% largest A-B gap")
        c["all"] = w.Button(description="all scenes")
        c["scene"] = w.IntSlider(value=0, min=0, max=max(len(self.selection) - 1, 0), description="scene")
        c["previous"] = w.Button(description="◀ previous")
        c["next"] = w.Button(description="next ▶")
        c["sample"] = w.IntText(value=int(facts["sample_index"].iloc[0]), description="sample id")
        c["go"] = w.Button(description="go to sample")
        c["status"] = w.HTML()
        c["figure"] = w.Output()
        self._busy = False

        for name in ("speed_bin", "lat", "lon", "automation", "lat_call", "lon_call", "neighbours", "rank",
                     "top_percent"):
            c[name].observe(lambda _: self._on_filter(), names="value")
        c["run_a"].observe(lambda _: self._on_runs(), names="value")
        c["run_b"].observe(lambda _: self._on_runs(), names="value")
        c["split"].observe(lambda change: self._on_split(change["new"]), names="value")
        c["ellipses"].observe(lambda change: self._on_ellipses(change["new"]), names="value")
        c["scene"].observe(lambda change: self._draw(change["new"]), names="value")
        c["previous"].on_click(lambda _: self._step(-1))
        c["next"].on_click(lambda _: self._step(+1))
        c["go"].on_click(lambda _: self._on_sample(c["sample"].value))
        c["worst"].on_click(lambda _: self._preset("worst first", 5.0))
        c["difference"].on_click(lambda _: self._preset("largest difference", 5.0))
        c["all"].on_click(lambda _: self._preset("split order", 100.0))
        self._update_difference_button()
        self._busy = True
        c["scene"].value = self.default_position()
        self._busy = False
        self._draw(c["scene"].value)
        return w.VBox([
            w.HBox([c["run_a"], c["run_b"], c["split"]]),
            c["ellipses"],
            w.HBox([c["speed_bin"], c["lat"], c["lon"], c["automation"]]),
            w.HBox([c["lat_call"], c["lon_call"]]),
            w.HBox([c["neighbours"], c["rank"], c["top_percent"]]),
            w.HBox([c["worst"], c["difference"], c["all"]]),
            w.HBox([c["previous"], c["scene"], c["next"], c["sample"], c["go"]]),
            c["status"], c["figure"],
        ])

    def _read_filter(self) -> SceneFilter:
        c = self.controls
        low, high = c["neighbours"].value
        return SceneFilter(c["speed_bin"].value, c["lat"].value, c["lon"].value, c["automation"].value, low,
                           high, c["rank"].value, float(c["top_percent"].value), c["lat_call"].value,
                           c["lon_call"].value)

    def _on_sample(self, sample_id: int) -> None:
        c = self.controls
        try:
            k = self.find_sample(int(sample_id))
        except KeyError as err:
            c["status"].value = f"<b>{err.args[0]}</b>"
            return
        self._busy = True  # find_sample may have cleared the filters: the controls say so
        for name in ("speed_bin", "lat", "lon", "automation", "lat_call", "lon_call", "rank", "top_percent"):
            c[name].value = getattr(self.scene_filter, name)
        c["neighbours"].value = (self.scene_filter.min_neighbours,
                                 self.scene_filter.max_neighbours if self.scene_filter.max_neighbours is not None
                                 else c["neighbours"].max)
        c["scene"].max = max(len(self.selection) - 1, 0)
        self._busy = False
        if c["scene"].value == k:
            self._draw(k)
        c["scene"].value = k

    def _on_filter(self) -> None:
        if self._busy:
            return
        try:
            self.filter(self._read_filter())
        except ValueError as err:
            self.controls["status"].value = f"<b>{err}</b>"
            return
        self._reset_slider()

    def _preset(self, rank: str, percent: float) -> None:
        self._busy = True
        self.controls["rank"].value, self.controls["top_percent"].value = rank, percent
        self._busy = False
        self._on_filter()

    def _on_runs(self) -> None:
        c = self.controls
        try:
            self.set_runs(c["run_a"].value, c["run_b"].value)
        except (ValueError, FileNotFoundError) as err:
            c["status"].value = f"<b>{err}</b>"
            return
        self._busy = True
        c["rank"].value = self.scene_filter.rank
        self._busy = False
        self._update_difference_button()
        self.filter(self._read_filter())
        self._reset_slider()

    def _on_split(self, split: str) -> None:
        self.set_split(split)
        most = int(self.pool.facts["neighbours"].max())
        self._busy = True  # the new split's neighbour range, all of it selected
        self.controls["neighbours"].max = max(most, 1)
        self.controls["neighbours"].value = (0, most)
        self._busy = False
        self.filter(self._read_filter())
        self._reset_slider()

    def _on_ellipses(self, choice: str) -> None:
        try:
            self.set_calibrated(choice == "calibrated")
        except ValueError as err:
            self.controls["status"].value = f"<b>{err}</b>"
            self._busy = True
            self.controls["ellipses"].value = ELLIPSES[int(self.calibrated)]
            self._busy = False
            return
        self._draw(self.controls["scene"].value)

    def _update_difference_button(self) -> None:
        self.controls["difference"].disabled = self.run_b is None

    def _reset_slider(self) -> None:
        slider = self.controls["scene"]
        self._busy = True
        slider.max = max(len(self.selection) - 1, 0)
        slider.value = 0
        self._busy = False
        self._draw(0)

    def _step(self, delta: int) -> None:
        slider = self.controls["scene"]
        slider.value = min(max(slider.value + delta, slider.min), slider.max)

    def _draw(self, k: int) -> None:
        from IPython.display import Image, display

        if self._busy:
            return
        c = self.controls
        if not len(self.selection):
            c["status"].value = "<b>no scene passes the filters</b>"
            c["figure"].clear_output()
            return
        start = time.perf_counter()
        shown = self.show_interactive(k) if self.interactive else Image(data=figure_png(self.show(k), self.dpi),
                                                                        format="png")
        self.last_seconds = time.perf_counter() - start  # the answer: models and drawing (and PNG)
        facts = self.scene_facts(k)
        errors = "; ".join(f"{r.label}: ADE {facts[f'{r.label}: ade']:.2f} m "
                           f"({ordinal(round(facts[f'{r.label}: ade percentile']))} percentile)" for r in self.runs)
        c["status"].value = (f"scene {k + 1} of {len(self.selection)} selected ({len(self.pool.facts)} in the pool, "
                             f"{self.scene_filter.rank}, top {self.scene_filter.top_percent:g}%): "
                             f"{scene_title(facts, self.split)}<br>{errors}; answered in {self.last_seconds:.2f} s")
        with c["figure"]:
            c["figure"].clear_output(wait=True)
            display(shown)
