"""Paper Fig. 1: the speed-adaptive visual sector and the visual matrix V it produces.

Every V value drawn here comes from the visual matrix module itself (its ``forward``:
:class:`~gava_lab.modules.vision.AdaptiveVisualMatrix` or the learned
:class:`~gava_lab.modules.vision.LearnedVisualMatrix`); the sector outlines from its ``sector``.
Frame of reference as the batch contract (``gava_lab.data.batch``): metres relative to the
target at the present step, x lateral to the right, y ahead; in these plots ahead is up.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from matplotlib.patches import Rectangle, Wedge

from gava_lab.data.batch import neighbours_present
from gava_lab.data.grid import LANE_WIDTH_M, DetectionArea
from gava_lab.data.speed import KMH_PER_MS, speed_bin, speed_bin_labels
from gava_lab.modules.vision import bin_speeds_kmh, sector_geometry, sector_thresholds_kmh

VEHICLE_LENGTH_M = 4.5
VEHICLE_WIDTH_M = 1.8


@dataclass(frozen=True)
class Scene:
    """The target (origin) and its neighbours at the present frame: ``positions`` (K, 2) x, y,
    ``cells`` (K,) grid cell of each neighbour, ``speed`` m/s of the target, ``index`` sample."""

    positions: np.ndarray
    cells: np.ndarray
    speed: float
    index: int


def scene_from_batch(batch: dict[str, torch.Tensor], i: int) -> Scene:
    """Present positions of the neighbours present at the last history step (as the model's
    node mask: ``nbrs_cell_mask`` and the present step valid)."""
    present = (batch["nbrs_cell_mask"][i] & batch["nbrs_mask"][i, :, -1]).numpy()
    cells = np.flatnonzero(present)
    positions = batch["nbrs"][i, cells, -1, :2].numpy().astype(float)
    return Scene(positions, cells, float(batch["speed"][i]), int(batch["index"][i]))


def busiest_scene(batch: dict[str, torch.Tensor]) -> int:
    """Index in the batch of the sample with the most neighbours present (first on ties)."""
    present = neighbours_present(batch).sum(1)
    return int(torch.argmax(present))


def sector_parameters(vm) -> pd.DataFrame:
    """Per speed bin (at its representative speed): the module's
    :func:`~gava_lab.modules.vision.sector_geometry` and its central/fringe/peripheral weights."""
    w_c, w_f, w_p = vm.weights
    return pd.DataFrame(sector_geometry(vm)).assign(central_weight=w_c, fringe_weight=w_f, peripheral_weight=w_p)


@torch.no_grad()
def visual_weights(vm, points: np.ndarray, speed_ms: float) -> np.ndarray:
    """V of neighbours at ``points`` (K, 2) for a target at ``speed_ms``: (K,). Node 0 of the
    module's input is the target itself (weight 1), so the points go in as nodes 1..K."""
    positions = torch.zeros(1, len(points) + 1, 2)
    positions[0, 1:] = torch.as_tensor(np.asarray(points, dtype=np.float32))
    return vm(positions, torch.tensor([float(speed_ms)]))[0, 1:].numpy()


def visual_matrix_on_grid(vm, speeds_kmh, lane_width_m: float = LANE_WIDTH_M,
                          area: DetectionArea | None = None) -> pd.DataFrame:
    """V at every cell centre of the detection area for each speed: columns speed_kmh, speed_bin,
    cell, lane (0 leftmost), row (0 behind), x, y, V. The target's own cell is V=1 as node 0."""
    area = DetectionArea.from_config(area)
    thresholds = sector_thresholds_kmh(vm)
    labels = speed_bin_labels(thresholds)
    centres = area.cell_centres(lane_width_m)
    rows = []
    for speed in speeds_kmh:
        v = visual_weights(vm, centres, speed / KMH_PER_MS)
        v[area.ego_cell] = 1.0
        b = int(speed_bin(float(speed) / KMH_PER_MS, thresholds))
        for cell, ((x, y), value) in enumerate(zip(centres, v)):
            rows.append({"speed_kmh": float(speed), "speed_bin": labels[b], "cell": cell,
                         "lane": cell // area.n_rows, "row": cell % area.n_rows, "x": x, "y": y, "V": float(value)})
    return pd.DataFrame(rows)


def _vehicle(ax, x: float, y: float, colour, edge="black", zorder=3) -> None:
    ax.add_patch(Rectangle((x - VEHICLE_WIDTH_M / 2, y - VEHICLE_LENGTH_M / 2), VEHICLE_WIDTH_M, VEHICLE_LENGTH_M,
                           facecolor=colour, edgecolor=edge, linewidth=0.6, zorder=zorder))


def draw_road(ax, area: DetectionArea, lane_width_m: float, y_range: tuple[float, float]) -> None:
    """Lane boundaries of the detection area's lanes (grey dashed) and its extent (yellow)."""
    half = area.n_lanes * lane_width_m / 2
    for k in range(area.n_lanes + 1):
        x = -half + k * lane_width_m
        ax.plot([x, x], y_range, color="lightgrey", linewidth=0.8 if k in (0, area.n_lanes) else 0.5,
                linestyle="-" if k in (0, area.n_lanes) else "--", zorder=2)
    ax.add_patch(Rectangle((-half, -area.reach_behind_m - area.cell_m / 2), 2 * half,
                           area.reach_behind_m + area.reach_ahead_m + area.cell_m, fill=False, edgecolor="gold",
                           linestyle=":", linewidth=1.4, zorder=2, label=f"detection area ({area.name})"))


def draw_sectors(ax, vm, scene: Scene, speed_kmh: float, extent_m: float, resolution: int = 200,
                 show_colorbar: bool = False, area: DetectionArea | None = None,
                 lane_width_m: float = LANE_WIDTH_M, legend: bool = True):
    """One panel at road scale: V over the plane (the module evaluated on a raster) for a target
    at ``speed_kmh``, the central and fringe sector outlines, the lanes and the extent of the
    detection area, and the scene's vehicles (coloured by their V). ``extent_m``: the largest
    distance ahead to show. Returns the raster image."""
    area = DetectionArea.from_config(area)
    half_x = max(area.n_lanes * lane_width_m / 2 + 6.0, 0.25 * extent_m)
    y_lo, y_hi = -max(area.reach_behind_m + 8.0, 0.2 * extent_m), extent_m
    xs = np.linspace(-half_x, half_x, max(resolution // 3, 20))
    ys = np.linspace(y_lo, y_hi, resolution)
    gx, gy = np.meshgrid(xs, ys)
    field = visual_weights(vm, np.stack([gx.ravel(), gy.ravel()], 1), speed_kmh / KMH_PER_MS).reshape(gx.shape)
    image = ax.imshow(field, origin="lower", extent=(-half_x, half_x, y_lo, y_hi), cmap="viridis",
                      vmin=0.0, vmax=1.0, alpha=0.75, interpolation="nearest", aspect="auto")
    radius, angle = vm.sector(torch.tensor([speed_kmh / KMH_PER_MS]))
    r, a = float(radius[0]), float(angle[0])
    fr, fa = r * vm.fringe_radius_factor, min(a + vm.fringe_extra_half_angle_deg, 180.0)
    # matplotlib angles are counter-clockwise from +x; the heading (+y) is 90 degrees
    ax.add_patch(Wedge((0, 0), fr, 90 - fa, 90 + fa, fill=False, edgecolor="white", linestyle="--", linewidth=1.2,
                       label=f"fringe: r={fr:.0f} m, ±{fa:.0f}°"))
    ax.add_patch(Wedge((0, 0), r, 90 - a, 90 + a, fill=False, edgecolor="red", linewidth=1.5,
                       label=f"central: r={r:.0f} m, ±{a:.0f}°"))
    draw_road(ax, area, lane_width_m, (y_lo, y_hi))
    weights = visual_weights(vm, scene.positions, speed_kmh / KMH_PER_MS) if len(scene.positions) else []
    cmap = plt.get_cmap("viridis")
    for (x, y), w in zip(scene.positions, weights):
        _vehicle(ax, x, y, cmap(float(w)), edge="red")
    _vehicle(ax, 0.0, 0.0, "yellow")
    ax.set_xlim(-half_x, half_x)
    ax.set_ylim(y_lo, y_hi)
    ax.set_xlabel("lateral x (m)")
    if legend:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=6, framealpha=0.9, ncol=1)
    if show_colorbar:
        plt.colorbar(image, ax=ax, fraction=0.046, label="V")
    return image


def draw_grid_heatmap(ax, grid: pd.DataFrame, scene: Scene | None, vm=None, lane_width_m: float = LANE_WIDTH_M,
                      annotate: bool | None = None, area: DetectionArea | None = None):
    """V on the detection area's grid (one speed's rows of :func:`visual_matrix_on_grid`), ahead
    up, leftmost lane left; the scene's neighbours as dots at their true positions, coloured by
    their own V. Cells are annotated with their value when the grid is small."""
    area = DetectionArea.from_config(area)
    values = np.full((area.n_rows, area.n_lanes), np.nan)
    for _, r in grid.iterrows():
        values[int(r["row"]), int(r["lane"])] = r["V"]
    half_w = area.n_lanes * lane_width_m / 2
    lo, hi = -area.reach_behind_m - area.cell_m / 2, area.reach_ahead_m + area.cell_m / 2
    image = ax.imshow(values, origin="lower", extent=(-half_w, half_w, lo, hi), cmap="viridis",
                      vmin=0.0, vmax=1.0, aspect="auto")
    if annotate if annotate is not None else area.n_cells <= 60:
        for row in range(area.n_rows):
            for lane in range(area.n_lanes):
                x = (lane - area.lanes_each_side) * lane_width_m
                y = (row - area.cells_behind) * area.cell_m
                ax.text(x, y, f"{values[row, lane]:.1f}", ha="center", va="center", fontsize=6,
                        color="white" if values[row, lane] < 0.6 else "black")
    if scene is not None and vm is not None and len(scene.positions):
        speed = float(grid["speed_kmh"].iloc[0])
        w = visual_weights(vm, scene.positions, speed / KMH_PER_MS)
        ax.scatter(scene.positions[:, 0], scene.positions[:, 1], c=w, cmap="viridis", vmin=0, vmax=1, s=30,
                   edgecolors="red", linewidths=1.0, zorder=3)
    ax.add_patch(Rectangle((-lane_width_m / 2, -area.cell_m / 2), lane_width_m, area.cell_m, fill=False,
                           edgecolor="yellow", linewidth=1.5))
    k = area.lanes_each_side
    ax.set_xticks([(j - k) * lane_width_m for j in range(area.n_lanes)],
                  [("own" if j == k else f"{j - k:+d}") for j in range(area.n_lanes)], fontsize=7)
    return image


def sector_figure(vm, scene: Scene, lane_width_m: float = LANE_WIDTH_M, resolution: int = 200, speeds_kmh=None,
                  scene_label: str | None = None, area: DetectionArea | None = None):
    """Fig. 1 for one scene: top row, the sectors per speed bin over the scene at road scale with
    the lanes and the detection area drawn; bottom row, V on the detection area's grid for the
    same speed. Returns (figure, grid frame)."""
    area = DetectionArea.from_config(area)
    speeds = list(speeds_kmh) if speeds_kmh is not None else bin_speeds_kmh(vm)
    thresholds = sector_thresholds_kmh(vm)
    labels = speed_bin_labels(thresholds)

    def bin_of(speed_ms: float) -> int:
        return int(speed_bin(speed_ms, thresholds))

    actual_bin = bin_of(scene.speed)
    radii = vm.sector(torch.tensor(speeds) / KMH_PER_MS)[0]
    extent = max(1.05 * float(radii.max()) * vm.fringe_radius_factor, area.reach_ahead_m + 10.0)
    grid = visual_matrix_on_grid(vm, speeds, lane_width_m, area)
    fig, axes = plt.subplots(2, len(speeds), figsize=(3.3 * len(speeds), 10.5),
                             gridspec_kw={"height_ratios": [1.35, 1.0], "hspace": 0.45, "wspace": 0.35},
                             squeeze=False)
    for j, speed in enumerate(speeds):
        b = bin_of(speed / KMH_PER_MS)
        draw_sectors(axes[0, j], vm, scene, speed, extent, resolution, area=area, lane_width_m=lane_width_m)
        mark = " (scene's bin)" if b == actual_bin else ""
        axes[0, j].set_title(f"{labels[b]}{mark}\nV at {speed:g} km/h", fontsize=9)
        image = draw_grid_heatmap(axes[1, j], grid[grid["speed_kmh"] == speed], scene, vm, lane_width_m, area=area)
        axes[1, j].set_title(f"V per cell, {labels[b]}", fontsize=9)
        if j == 0:
            axes[0, j].set_ylabel("longitudinal y (m, ahead +)")
            axes[1, j].set_ylabel("y (m, ahead +)")
    fig.colorbar(image, ax=axes.ravel().tolist(), fraction=0.02, pad=0.02, label="visual weight V")
    fig.suptitle(f"{type(vm).__name__} over {scene_label or f'sample {scene.index}'}: target (yellow) at "
                 f"{scene.speed * KMH_PER_MS:.0f} km/h, {len(scene.positions)} neighbours in the "
                 f"{area.name} detection area\n(x stretched: lanes {lane_width_m:g} m wide)", fontsize=10)
    return fig, grid


def sector_curves(vm, speeds_kmh=None) -> pd.DataFrame:
    """Central radius and half-angle of a visual matrix against speed: columns speed_kmh,
    central_radius_m, central_half_angle_deg, fringe_radius_m (the module's ``sector``)."""
    speeds = np.asarray(speeds_kmh if speeds_kmh is not None else np.linspace(0, 130, 261), dtype=float)
    with torch.no_grad():
        radius, angle = vm.sector(torch.as_tensor(speeds / KMH_PER_MS, dtype=torch.float32))
    return pd.DataFrame({"speed_kmh": speeds, "central_radius_m": radius.numpy().astype(float),
                         "central_half_angle_deg": angle.numpy().astype(float),
                         "fringe_radius_m": radius.numpy().astype(float) * vm.fringe_radius_factor})


def sector_parameter_figure(vms, max_speed_kmh: float | None = None):
    """Central radius and half-angle against the target speed for one visual matrix or a
    ``{label: visual matrix}`` of several (e.g. hand-set and learned), each from its ``sector``.
    A value may also be a per-bin table (:func:`~gava_lab.modules.vision.sector_geometry`'s rows,
    e.g. a run's ``learned_sector`` record), drawn as points at its bins' speeds."""
    vms = vms if isinstance(vms, dict) else {"hand-set": vms}
    top = max_speed_kmh or 130.0
    speeds = np.linspace(0, top, 400)
    fig, (ax_r, ax_a) = plt.subplots(1, 2, figsize=(9.0, 3.4))
    styles = ["-", "--", "-.", ":"]
    for k, (label, vm) in enumerate(vms.items()):
        table = isinstance(vm, pd.DataFrame)
        curves = vm if table else sector_curves(vm, speeds)
        style = {"linestyle": "none", "marker": "o"} if table else {"linestyle": styles[k % 4]}
        ax_r.plot(curves["speed_kmh"], curves["central_radius_m"], color="tab:red", label=label, **style)
        ax_a.plot(curves["speed_kmh"], curves["central_half_angle_deg"], color="tab:blue", label=label, **style)
        for v in getattr(vm, "thresholds_kmh", []):
            ax_r.axvline(float(v), color="grey", linewidth=0.5, linestyle=":")
    ax_r.set(xlabel="target speed (km/h)", ylabel="central radius r (m)", title="radius")
    ax_a.set(xlabel="target speed (km/h)", ylabel="central half-angle θ (°)", title="half-angle")
    for ax in (ax_r, ax_a):
        ax.legend(fontsize=7, loc="best", framealpha=0.9)
    fig.suptitle("Visual sector against speed", fontsize=10)
    fig.tight_layout()
    return fig
