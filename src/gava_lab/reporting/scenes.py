"""Paper Fig. 3: test scenes with the target, its neighbours, the history, the ground truth and
every predicted mode with its probability and 1-sigma ellipses.

Scenes are picked with the labels (a lane change, a braking event): the labels choose WHICH
scenes to show and are never given to the model, which sees the batch contract's history keys
only (see ``gava_lab.data.batch``). Plots are drawn in the batch frame, x lateral (right +) and
y ahead, with ahead up, as notebooks 01 and 07 draw their scenes.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from matplotlib.patches import Ellipse, Rectangle

from gava_lab.data.batch import DEFAULT_FEATURES, neighbours_present
from gava_lab.data.datamodule import StoreBatches, TrajectoryDataModule
from gava_lab.data.grid import CSLSTM_AREA
from gava_lab.data.speed import KMH_PER_MS
from gava_lab.data.prediction import HORIZONS_S, LAT_NAMES, LON_NAMES, STEPS_PER_SECOND, mode_name, mode_probabilities
from gava_lab.reporting import palette
from gava_lab.reporting.sector import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M



def load_split(store_dir: str | Path, split: str = "test", features: Sequence[str] = DEFAULT_FEATURES,
               lon_classes: int = 2) -> StoreBatches:
    """The batches of one split of a sample store (as the DataModule builds them)."""
    return TrajectoryDataModule(store_dir, features=list(features), lon_classes=lon_classes).dataset(split)


def stores_by_area(data_dir: str | Path) -> dict[str, Path]:
    """The newest complete cached SUMO sample store of each detection area under
    ``<data_dir>/cache``: ``{area name: store directory}``."""
    from gava_lab.data.store import incomplete_reason

    found: dict[str, tuple[float, Path]] = {}
    for meta in (Path(data_dir) / "cache").glob("sumo-*/meta.json"):
        if incomplete_reason(meta.parent) is not None:
            continue
        settings = json.loads(meta.read_text()).get("settings", {})
        area = (settings.get("detection_area") or {}).get("name", CSLSTM_AREA.name)
        if area not in found or meta.stat().st_mtime > found[area][0]:
            found[area] = (meta.stat().st_mtime, meta.parent)
    return {area: path for area, (_, path) in found.items()}


def first_samples(dataset: StoreBatches, n: int) -> dict[str, torch.Tensor]:
    """One batch of the first ``n`` samples of the split (fewer if the split is smaller)."""
    if len(dataset) == 0:
        raise ValueError(f"split {dataset.split} of the store has no samples")
    return dataset[list(range(min(n, len(dataset))))]


def subset(batch: dict[str, torch.Tensor], indices: Sequence[int]) -> dict[str, torch.Tensor]:
    idx = torch.as_tensor(list(indices), dtype=torch.long)
    return {k: v[idx] for k, v in batch.items()}


def neighbour_counts(batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """(B,) neighbours present at the present step (the model's node mask minus the target)."""
    return neighbours_present(batch).sum(1)


def sample_vehicles(dataset: StoreBatches, positions: Sequence[int] | torch.Tensor) -> torch.Tensor:
    """(B,) store vehicle index of the target of each sample (``batch['index']`` positions)."""
    positions = np.asarray(positions, dtype=np.int64)
    return torch.from_numpy(np.asarray(dataset.store.sample_vehicle[dataset.indices[positions]], dtype=np.int64))


def pick_scenes(batch: dict[str, torch.Tensor], extra: Sequence[str] = ("busiest",),
                vehicles: torch.Tensor | None = None) -> tuple[list[tuple[str, int]], list[str]]:
    """Scenes to show: ``lane change`` (lat_label != 0), ``braking`` (lon_label == 1), then the
    ``extra`` kinds (``busiest``: most neighbours; ``keep lane``: lat 0 and lon 0). Among the
    candidates of a kind, the one with a complete 5 s future and the most neighbours wins;
    with ``vehicles`` ((B,) target vehicle of each sample, :func:`sample_vehicles`) every scene
    shows another vehicle, never the same one a few frames apart.
    Returns ([(kind, batch index)], [kinds with no candidate])."""
    full = batch["fut_mask"].all(1)
    nbrs = neighbour_counts(batch)
    lat, lon = batch["lat_label"], batch["lon_label"]
    kinds = {
        "lane change": lat != 0,
        "braking": lon == 1,
        "keep lane": (lat == 0) & (lon == 0),
        "busiest": torch.ones_like(lat, dtype=torch.bool),
    }
    owner = vehicles.tolist() if vehicles is not None else list(range(len(lat)))
    picked, missing, used = [], [], set()
    for kind in ["lane change", "braking", *extra]:
        if kind not in kinds:
            raise ValueError(f"unknown scene kind {kind!r}; choose from {sorted(kinds)}")
        candidates = [i for i in torch.nonzero(kinds[kind]).flatten().tolist() if owner[i] not in used]
        if not candidates:
            missing.append(kind)
            continue
        best = max(candidates, key=lambda i: (bool(full[i]), int(nbrs[i]), -i))
        picked.append((kind, best))
        used.add(owner[best])
    return picked, missing


@torch.no_grad()
def predict(model: torch.nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The model's output (means and sigmas in metres) for a batch, in eval mode."""
    model.eval()
    return model(batch)


def _xy(track: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return track[..., 0], track[..., 1]


def _ellipse(ax, mu_x, mu_y, sx, sy, rho, colour, alpha) -> None:
    """1-sigma ellipse of N((mu_x, mu_y), [[sx^2, rho sx sy], [rho sx sy, sy^2]])."""
    cov = np.array([[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]])
    values, vectors = np.linalg.eigh(cov)
    values = np.clip(values, 0.0, None)
    angle = np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1]))
    ax.add_patch(Ellipse((mu_x, mu_y), 2 * np.sqrt(values[1]), 2 * np.sqrt(values[0]), angle=angle,
                         facecolor=colour, edgecolor=colour, alpha=alpha, linewidth=0.8))


def _vehicle(ax, x: float, y: float, facecolour, zorder: int = 4) -> None:
    ax.add_patch(Rectangle((x - VEHICLE_WIDTH_M / 2, y - VEHICLE_LENGTH_M / 2), VEHICLE_WIDTH_M, VEHICLE_LENGTH_M,
                           facecolor=facecolour, edgecolor="black", linewidth=0.7, zorder=zorder))


def draw_scene(ax, batch: dict[str, torch.Tensor], output: dict[str, torch.Tensor], i: int, title: str = "",
               ellipse_seconds: Sequence[int] = HORIZONS_S) -> None:
    """One scene: neighbours (grey rectangles) and the target (yellow) at the present, their
    histories, the ground truth future (red dashed), every mode's mean (width and opacity by
    probability, legend with the probability) and its 1-sigma ellipses at ``ellipse_seconds``.
    Vehicles are drawn 4.5 m x 1.8 m (the batch carries no sizes)."""
    hist = batch["hist"][i, :, :2].numpy()
    hist_ok = batch["hist_mask"][i].numpy()
    present = (batch["nbrs_cell_mask"][i] & batch["nbrs_mask"][i, :, -1]).numpy()
    for g in np.flatnonzero(present):
        track = batch["nbrs"][i, g, :, :2].numpy()[batch["nbrs_mask"][i, g].numpy()]
        x, y = _xy(track)
        ax.plot(x, y, color="grey", linewidth=0.8, alpha=0.7)
        _vehicle(ax, x[-1], y[-1], "lightgrey")
    x, y = _xy(hist[hist_ok])
    ax.plot(x, y, color="black", linewidth=1.5, label="history (3 s)")
    fut = batch["fut"][i].numpy()[batch["fut_mask"][i].numpy()]
    if len(fut):
        x, y = _xy(fut)
        ax.plot(x, y, color="red", linestyle="--", linewidth=1.8, label="ground truth", zorder=5)
    traj = output["traj"][i].numpy()
    probs = mode_probabilities(output)[i].numpy()
    n_modes = traj.shape[0]
    best = int(np.argmax(probs))
    for m in np.argsort(-probs):
        p = float(probs[m])
        colour = palette.colour(mode_name(int(m), n_modes))  # a mode keeps its colour in every panel
        strength = 0.25 + 0.75 * p / max(float(probs.max()), 1e-9)
        x, y = _xy(traj[m, :, :2])
        ax.plot(x, y, color=colour, linewidth=0.8 + 2.5 * strength if m == best else 0.6 + 1.5 * strength,
                alpha=strength, label=f"{mode_name(int(m), n_modes)}: p={p:.2f}" + (" (most probable)" if m == best else ""))
        for s in ellipse_seconds:
            t = s * STEPS_PER_SECOND - 1
            if t < traj.shape[1]:
                mx, my, sx, sy, rho = traj[m, t]
                _ellipse(ax, mx, my, sx, sy, rho, colour, alpha=0.15 * strength)
    _vehicle(ax, 0.0, 0.0, "yellow", zorder=6)
    ax.set_xlabel("lateral x (m, right +)")
    ax.set_ylabel("longitudinal y (m, ahead ↑)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.08), borderaxespad=0.0)


def qualitative_figure(batch: dict[str, torch.Tensor], output: dict[str, torch.Tensor],
                       titles: Sequence[str], lateral_half_width_m: float = 9.0):
    """One column per scene of ``batch`` (already the picked samples), ahead up."""
    n = batch["hist"].shape[0]
    fig, axes = plt.subplots(1, n, figsize=(3.5 * n, 9.5), squeeze=False)
    for i in range(n):
        draw_scene(axes[0, i], batch, output, i, titles[i])
        axes[0, i].set_xlim(-lateral_half_width_m, lateral_half_width_m)
    fig.tight_layout()
    return fig


def scene_table(batch: dict[str, torch.Tensor], output: dict[str, torch.Tensor], kinds: Sequence[str]) -> pd.DataFrame:
    """Per scene: kind, sample index, speed, labels, neighbours, most probable mode and its
    probability, and its error at the last valid future step (m)."""
    probs = mode_probabilities(output)
    best = probs.argmax(1)
    rows = []
    for i, kind in enumerate(kinds):
        mask = batch["fut_mask"][i]
        pred = output["traj"][i, best[i], :, :2]
        err = torch.linalg.norm(pred - batch["fut"][i], dim=-1)[mask]
        last = int(torch.nonzero(mask).flatten()[-1]) + 1 if mask.any() else 0
        rows.append({
            "kind": kind, "sample_index": int(batch["index"][i]), "speed_kmh": float(batch["speed"][i]) * KMH_PER_MS,
            "lat_label": LAT_NAMES[int(batch["lat_label"][i])], "lon_label": LON_NAMES[int(batch["lon_label"][i])],
            "neighbours": int(neighbour_counts(batch)[i]),
            "most_probable_mode": mode_name(int(best[i]), probs.shape[1]), "probability": float(probs[i, best[i]]),
            "future_s": last / STEPS_PER_SECOND,
            "final_error_m": float(err[-1]) if len(err) else float("nan"),
            "mean_error_m": float(err.mean()) if len(err) else float("nan"),
        })
    return pd.DataFrame(rows)
