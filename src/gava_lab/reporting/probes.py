"""Probes of a trained GAVA run: what its visual matrix V, the target's speed bin and the
neighbours of each visual field do to its test error.

Each probe changes one input of the trained network at test time and leaves its weights and
code as they are: the V probes through forward hooks on the network's visual matrix, removed
when the probe ends; the field probes by leaving neighbours out of the batch, so that no module
sees them.

- ``v_one``: V = 1 for every node (what GAVA (-VM) is given);
- ``v_permuted``: each scene's V values shuffled among its present neighbours (the target keeps
  its 1), so the weights stay but no longer follow the sector;
- ``speed_lowest`` / ``speed_highest``: V computed as if the target drove at a speed of the
  lowest / highest speed bin (the visual matrix is the only part of GAVA that reads the speed);
- ``no_leader``, ``no_central``, ``no_fringe``, ``no_peripheral``: the scene without its leader
  (the nearest vehicle ahead in the target's lane), without the other vehicles of the central
  field, of the fringe, of the peripheral field; fields at the target's true speed by the run's
  own sector, or by the configured sector (``conf/model/net/visual_matrix/adaptive.yaml``) for
  a run without one (-VM), so that the groups are the same vehicles in both.

For each, the change in RMSE (the protocol's mode, the most probable maneuver pair) at 1-5 s
against the unprobed network on the same samples, with a 95% percentile interval from a paired
bootstrap over target vehicles: a resample draws vehicles with replacement and takes all their
samples, probed and unprobed together, so that the interval allows for the correlation of one
vehicle's successive samples (the cluster bootstrap of Davison & Hinkley, *Bootstrap Methods and
their Application*, 1997, Sec. 3.8). Also the share of samples the probe changes anything for,
and the change at 5 s among those samples alone.

    gava-lab probe <run dir> [--split test] [--samples N] [--resamples 1000] [--seed 0] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch import nn

from gava_lab.data.batch import neighbours_present
from gava_lab.data.grid import DetectionArea
from gava_lab.data.prediction import HORIZONS_S, evaluated_modes, horizon_index, select_mode
from gava_lab.losses.trajectory import squared_error

PROBES: dict[str, str] = {
    "v_one": "V = 1 for every node",
    "v_permuted": "V shuffled among each scene's neighbours",
    "speed_lowest": "V of the lowest speed bin",
    "speed_highest": "V of the highest speed bin",
    "no_leader": "without the leader",
    "no_central": "without the other central vehicles",
    "no_fringe": "without the fringe vehicles",
    "no_peripheral": "without the peripheral vehicles",
}
V_PROBES = ("v_one", "v_permuted", "speed_lowest", "speed_highest")
FIELD_PROBES = ("no_leader", "no_central", "no_fringe", "no_peripheral")
TABLE_FILE, MARKDOWN_FILE, FACTS_FILE = "probes.csv", "probes.md", "probe.json"


def vision_module(model: nn.Module) -> nn.Module:
    """The vision-aware module of a run's model (a LightningModule around GAVA, or GAVA), or a
    ``ValueError`` naming what was expected."""
    vision = getattr(getattr(model, "net", model), "vision", None)
    if vision is None or not hasattr(vision, "visual_matrix"):
        raise ValueError(f"probe: the model is {getattr(model, 'name', type(model).__name__)}; expected a GAVA run "
                         "(a network with a vision module and a visual matrix)")
    return vision


def reference_sector(visual_matrix: nn.Module) -> nn.Module:
    """The sector that assigns the fields: the run's own, or the configured adaptive one for a
    visual matrix without fields (-VM)."""
    if hasattr(visual_matrix, "fields"):
        return visual_matrix
    from hydra.utils import instantiate

    from gava_lab.models.gava import compose_net_config

    return instantiate(compose_net_config()["visual_matrix"])


def permute_among(visual: torch.Tensor, present: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """V (B, N) with each row's values at its present nodes other than node 0 (``present``
    (B, N) bool) shuffled among those nodes; every other entry as it was."""
    eligible = present.clone()
    eligible[:, 0] = False
    keys = torch.rand(visual.shape, generator=generator).to(visual.device)
    slots = torch.argsort(torch.where(eligible, 0, 1), dim=1, stable=True)  # eligible nodes first, in place
    sources = torch.argsort(torch.where(eligible, keys, 2.0), dim=1, stable=True)  # them first, shuffled
    return visual.clone().scatter_(1, slots, visual.gather(1, sources))


@contextmanager
def visual_intervention(vision: nn.Module, probe: str, seed: int = 0):
    """Within the block, the vision module's visual matrix gives the V of ``probe`` (one of
    :data:`V_PROBES`); its hooks are removed on leaving."""
    vm = vision.visual_matrix
    handles = []
    if probe == "v_one":
        handles.append(vm.register_forward_hook(lambda module, args, out: torch.ones_like(out)))
    elif probe == "v_permuted":
        generator, present = torch.Generator().manual_seed(seed), {}

        def keep_mask(module, args, kwargs):  # VisionAwareModule(h_conv, positions, speed, node_mask)
            present["mask"] = kwargs["node_mask"] if "node_mask" in kwargs else args[3]

        handles.append(vision.register_forward_pre_hook(keep_mask, with_kwargs=True))
        handles.append(vm.register_forward_hook(lambda module, args, out: permute_among(out, present["mask"], generator)))
    elif probe in ("speed_lowest", "speed_highest"):
        speed = reference_sector(vm).extreme_speeds_ms()[probe == "speed_highest"]
        handles.append(vm.register_forward_pre_hook(lambda module, args: (args[0], torch.full_like(args[1], speed))))
    else:
        raise ValueError(f"probe: {probe!r} is not a V probe; expected one of {V_PROBES}")
    try:
        yield
    finally:
        for handle in handles:
            handle.remove()


REUSED_PARTS = ("context", "interaction")  # GAVA's modules that neither V nor the speed reaches


class _Replay(nn.Module):
    """Gives back one recorded output whatever it is called with."""

    def __init__(self, output) -> None:
        super().__init__()
        self.output = output

    def forward(self, *args, **kwargs):
        return self.output


@contextmanager
def recording(net: nn.Module, outputs: dict):
    """Within the block, the outputs of ``net``'s :data:`REUSED_PARTS` go into ``outputs``."""
    handles = [getattr(net, name).register_forward_hook(lambda module, args, out, name=name: outputs.__setitem__(name, out))
               for name in REUSED_PARTS]
    try:
        yield outputs
    finally:
        for handle in handles:
            handle.remove()


@contextmanager
def replaying(net: nn.Module, outputs: dict):
    """Within the block, ``net``'s :data:`REUSED_PARTS` give back ``outputs`` (recorded by
    :func:`recording` on the same batch) instead of computing them again: exact for the V probes,
    whose changes start after those parts."""
    originals = {name: getattr(net, name) for name in REUSED_PARTS}
    try:
        for name in REUSED_PARTS:
            setattr(net, name, _Replay(outputs[name]))
        yield
    finally:
        for name, module in originals.items():
            setattr(net, name, module)


def scene_positions(batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """(B, 1 + G, 2): the target (node 0, at the origin) and every grid cell's neighbour at the
    present step, in the input layout of a visual matrix."""
    nbrs = batch["nbrs"][:, :, -1, :2]
    return torch.cat([nbrs.new_zeros(nbrs.shape[0], 1, 2), nbrs], 1)


def neighbour_groups(batch: dict[str, torch.Tensor], sector: nn.Module, area: DetectionArea) -> dict[str, torch.Tensor]:
    """The neighbours of each field probe, (B, G) bool over the grid cells: the leader (the
    present vehicle nearest ahead in the target's lane), and the other present vehicles by the
    field ``sector`` puts them in at the target's speed (central, fringe, peripheral)."""
    present = neighbours_present(batch)
    g = present.shape[1]
    positions = scene_positions(batch)
    with torch.no_grad():
        fields = sector.fields(positions, batch["speed"])[:, 1:]
    cell = torch.arange(g, device=present.device)
    lane, row = cell // area.n_rows, cell % area.n_rows
    ahead = present & (lane == area.lanes_each_side) & (row > area.cells_behind)
    nearest = torch.where(ahead, row, area.n_rows).min(1).values
    leader = ahead & (row == nearest[:, None])
    others = present & ~leader
    return {"no_leader": leader, "no_central": others & (fields == 0), "no_fringe": others & (fields == 1),
            "no_peripheral": others & (fields == 2)}


def without(batch: dict[str, torch.Tensor], drop: torch.Tensor) -> dict[str, torch.Tensor]:
    """The batch with the neighbours of ``drop`` (B, G) bool removed: their cells empty, as the
    batch contract writes a cell without a vehicle."""
    out = dict(batch)
    out["nbrs_cell_mask"] = batch["nbrs_cell_mask"] & ~drop
    out["nbrs_mask"] = batch["nbrs_mask"] & ~drop[..., None]
    out["nbrs"] = batch["nbrs"] * (~drop)[..., None, None]
    if "nbrs_automation" in batch:
        out["nbrs_automation"] = torch.where(drop, -1, batch["nbrs_automation"])
    return out


def horizon_errors(model: nn.Module, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """(B, H) float64 squared error of the protocol's mode at each horizon of :data:`HORIZONS_S`
    (0 where the future step is missing)."""
    output = model(batch)
    xy = select_mode(output["traj"], evaluated_modes(output, batch)["predicted"])[..., :2]
    steps = [horizon_index(h) for h in HORIZONS_S]
    return squared_error(xy[:, steps], batch["fut"][:, steps], batch["fut_mask"][:, steps].bool()).double()


def _touched_by_v(vm: nn.Module, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """(B,) bool per V probe: the scenes in which it changes some present neighbour's V."""
    present = neighbours_present(batch)
    positions = scene_positions(batch)
    speed = batch["speed"]
    with torch.no_grad():
        v = vm(positions, speed)[:, 1:]
        low, high = reference_sector(vm).extreme_speeds_ms()
        forced = {p: vm(positions, torch.full_like(speed, s))[:, 1:] for p, s in (("speed_lowest", low),
                                                                                 ("speed_highest", high))}
    spread = torch.where(present, v, -torch.inf).amax(1) - torch.where(present, v, torch.inf).amin(1)
    return {"v_one": (present & (v != 1)).any(1), "v_permuted": present.sum(1).ge(2) & (spread > 0),
            **{p: (present & (f != v)).any(1) for p, f in forced.items()}}


@dataclass
class ProbeErrors:
    """Per scored sample: ``vehicle`` (S,) target vehicle, ``valid`` (S, H) future step exists,
    ``base`` (S, H) squared error unprobed, ``probed`` {probe: (S, H)}, ``touched`` {probe: (S,) bool}."""

    vehicle: np.ndarray
    valid: np.ndarray
    base: np.ndarray
    probed: dict[str, np.ndarray] = field(default_factory=dict)
    touched: dict[str, np.ndarray] = field(default_factory=dict)


def probe_errors(model: nn.Module, dataset, positions: np.ndarray, batch_size: int = 512, seed: int = 0,
                 probes=tuple(PROBES), reuse: bool = True, progress=None) -> ProbeErrors:
    """Squared errors of the unprobed and the probed network on the samples ``positions`` of
    ``dataset`` (a :class:`~gava_lab.data.datamodule.StoreBatches`). ``reuse``: the V probes
    reuse the unprobed pass's context and interaction outputs (:func:`replaying`);
    ``progress(done, total)`` is called after each batch."""
    vision = vision_module(model)
    net = getattr(model, "net", model)
    reuse = reuse and all(hasattr(net, name) for name in REUSED_PARTS)
    sector = reference_sector(vision.visual_matrix)
    unknown = sorted(set(probes) - set(PROBES))
    if unknown:
        raise ValueError(f"probe: unknown probes {unknown}; expected some of {list(PROBES)}")
    parts: dict[str, list] = {"valid": [], "base": [], **{p: [] for p in probes}, **{f"touched/{p}": [] for p in probes}}
    with torch.inference_mode():
        for start in range(0, len(positions), batch_size):
            batch = dataset[positions[start:start + batch_size].tolist()]
            parts["valid"].append(batch["fut_mask"][:, [horizon_index(h) for h in HORIZONS_S]].bool().numpy())
            with recording(net, {}) if reuse else nullcontext({}) as unprobed:
                parts["base"].append(horizon_errors(model, batch).numpy())
            groups = neighbour_groups(batch, sector, dataset.detection_area)
            touched = {**_touched_by_v(vision.visual_matrix, batch), **{p: d.any(1) for p, d in groups.items()}}
            for probe in probes:
                if probe in V_PROBES:
                    with replaying(net, unprobed) if reuse else nullcontext(), \
                            visual_intervention(vision, probe, seed + start):
                        errors = horizon_errors(model, batch)
                else:
                    errors = horizon_errors(model, without(batch, groups[probe]))
                parts[probe].append(errors.numpy())
                parts[f"touched/{probe}"].append(touched[probe].numpy())
            if progress is not None:
                progress(min(start + batch_size, len(positions)), len(positions))
    joined = {k: np.concatenate(v) for k, v in parts.items()}
    vehicle = np.asarray(dataset.store.sample_vehicle)[dataset.indices[positions]]
    return ProbeErrors(vehicle, joined["valid"], joined["base"], {p: joined[p] for p in probes},
                       {p: joined[f"touched/{p}"] for p in probes})


def _by_vehicle(values: np.ndarray, codes: np.ndarray, n: int) -> np.ndarray:
    """(S, H) -> (V, H) sums per vehicle code."""
    out = np.zeros((n, values.shape[1]))
    np.add.at(out, codes, values)
    return out


def bootstrap_changes(errors: ProbeErrors, resamples: int = 1000, seed: int = 0,
                      confidence: float = 0.95) -> pd.DataFrame:
    """One row per probe and horizon: RMSE unprobed and probed (m), the change with its paired
    vehicle-bootstrap interval, the share of samples touched, and the change among those
    samples with its interval (the same resamples for every probe)."""
    _, codes = np.unique(errors.vehicle, return_inverse=True)
    n = int(codes.max()) + 1 if codes.size else 0
    weights = np.random.default_rng(seed).multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(float)
    tails = [100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2]

    def change(rows: np.ndarray, probed: np.ndarray):
        count = _by_vehicle(errors.valid[rows].astype(float), codes[rows], n)
        base, other = (_by_vehicle(e[rows], codes[rows], n) for e in (errors.base, probed))
        with np.errstate(invalid="ignore", divide="ignore"):
            rmse = [np.sqrt(s.sum(0) / count.sum(0)) for s in (base, other)]
            drawn = np.sqrt((weights @ other) / (weights @ count)) - np.sqrt((weights @ base) / (weights @ count))
        low, high = np.full((2, count.shape[1]), np.nan)
        finite = np.isfinite(drawn).any(0)  # a horizon without a valid future step has no interval
        if finite.any():
            low[finite], high[finite] = np.nanpercentile(drawn[:, finite], tails, axis=0)
        return rmse[0], rmse[1], low, high

    everything = np.ones(len(errors.vehicle), dtype=bool)
    rows = []
    for probe, probed in errors.probed.items():
        touched = errors.touched[probe]
        base, other, low, high = change(everything, probed)
        t_base, t_other, t_low, t_high = change(touched, probed)
        for k, h in enumerate(HORIZONS_S):
            rows.append({"probe": probe, "what": PROBES[probe], "horizon_s": h, "rmse": base[k], "rmse_probed": other[k],
                         "change": other[k] - base[k], "change_low": low[k], "change_high": high[k],
                         "touched_share": float(touched.mean()) if touched.size else np.nan,
                         "touched_samples": int(touched.sum()), "touched_change": t_other[k] - t_base[k],
                         "touched_low": t_low[k], "touched_high": t_high[k]})
    return pd.DataFrame(rows)


def _interval(mean: float, low: float, high: float) -> str:
    return "-" if np.isnan(mean) else f"{mean:+.3f} [{low:+.3f}, {high:+.3f}]"


def probe_table(changes: pd.DataFrame) -> pd.DataFrame:
    """The readable table: per probe, the samples it touches, the change in RMSE (m) at each
    horizon with its interval, and the change at the last horizon among the touched samples."""
    last = max(HORIZONS_S)
    lines = []
    for probe, part in changes.groupby("probe", sort=False):
        part = part.set_index("horizon_s")
        line = {"probe": PROBES[probe], "touched": f"{100 * part['touched_share'].iloc[0]:.1f}%"}
        for h in HORIZONS_S:
            line[f"{h} s"] = _interval(*part.loc[h, ["change", "change_low", "change_high"]])
        line[f"{last} s, touched only"] = _interval(*part.loc[last, ["touched_change", "touched_low", "touched_high"]])
        lines.append(line)
    return pd.DataFrame(lines)


def unprobed_rmse(changes: pd.DataFrame) -> dict[int, float]:
    """RMSE (m) of the unprobed network per horizon."""
    first = changes[changes["probe"] == changes["probe"].iloc[0]]
    return dict(zip(first["horizon_s"].astype(int), first["rmse"].astype(float)))


def load_split(run_dir: str | Path, split: str = "test", checkpoint: str = "best"):
    """(model, config, dataset, store directory) of a GAVA run: its network in eval mode and a
    split of the store it was tested on (an unfinished run: the store of its config)."""
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.data.pipeline import prepare_store
    from gava_lab.runs import METRICS_FILE, RunDir, load_run

    model, cfg = load_run(run_dir, checkpoint)
    vision_module(model)
    finished = (Path(run_dir) / METRICS_FILE).is_file()
    store_dir = (RunDir(run_dir).store_dir if finished else None) or prepare_store(cfg)
    dataset = TrajectoryDataModule(store_dir, features=list(cfg.data.features),
                                   lon_classes=int(cfg.data.lon_classes)).dataset(split)
    return model, cfg, dataset, Path(store_dir)


def probe_run(run_dir: str | Path, split: str = "test", samples: int | None = None, resamples: int = 1000,
              seed: int = 0, checkpoint: str = "best", batch_size: int = 512,
              probes=tuple(PROBES), progress=None) -> tuple[pd.DataFrame, dict]:
    """(:func:`bootstrap_changes` frame, facts) of the run's network on ``split`` of its own
    store (``samples``: a seeded random subset of that many; None: the whole split)."""
    from gava_lab.record import git_state
    from gava_lab.runs import METRICS_FILE, RunDir

    if resamples < 1 or (samples is not None and samples < 1) or batch_size < 1:
        raise ValueError(f"probe: resamples, samples and batch_size must be >= 1, got {resamples}, {samples}, "
                         f"{batch_size}")
    started = time.perf_counter()
    model, cfg, dataset, store_dir = load_split(run_dir, split, checkpoint)
    run = RunDir(run_dir)
    finished = (Path(run_dir) / METRICS_FILE).is_file()
    positions = np.arange(len(dataset))
    if samples is not None and samples < len(dataset):
        positions = np.sort(np.random.default_rng(seed).choice(len(dataset), samples, replace=False))
    errors = probe_errors(model, dataset, positions, batch_size, seed, probes, progress=progress)
    changes = bootstrap_changes(errors, resamples, seed)
    tested = (run.metrics.get("tested") or {}) if finished and checkpoint == "best" else {}
    facts = {"run": str(run_dir), "model": getattr(model, "name", None), "experiment": run.experiment if finished
             else cfg.get("task_name"), "training_seed": cfg.get("seed"), "checkpoint": checkpoint,
             "checkpoint_step": tested.get("global_step"), "store": Path(store_dir).name, "split": split,
             "samples": int(len(positions)),
             "split_samples": int(len(dataset)), "vehicles": int(len(np.unique(errors.vehicle))),
             "samples_with_future": {f"{h}s": int(errors.valid[:, k].sum()) for k, h in enumerate(HORIZONS_S)},
             "resamples": resamples, "seed_of_subset_bootstrap_and_permutation": seed, "batch_size": batch_size,
             "sector_of_the_fields": type(reference_sector(vision_module(model).visual_matrix)).__name__,
             "git": git_state(), "threads": torch.get_num_threads(),
             "wall_s": round(time.perf_counter() - started, 1)}
    return changes, facts


def markdown(changes: pd.DataFrame, facts: dict) -> str:
    """The table with its caption: the run, the data, the sample and resample counts."""
    from gava_lab.reporting.outputs import to_markdown

    base = ", ".join(f"{v:.3f}" for v in unprobed_rmse(changes).values())
    step = f", tested step {facts['checkpoint_step']:,}" if facts.get("checkpoint_step") is not None else ""
    caption = (f"Probes of `{facts['run']}` ({facts['model']}, {facts['checkpoint']} checkpoint{step}) on the "
               f"{facts['split']} split of store `{facts['store']}`: {facts['samples']:,} samples of "
               f"{facts['vehicles']:,} target vehicles. Change in RMSE (m) against the unprobed network "
               f"(RMSE {base} m at {', '.join(f'{h}' for h in HORIZONS_S)} s), mean [95% interval of a paired "
               f"bootstrap over target vehicles, {facts['resamples']:,} resamples]; touched: the share of samples "
               f"whose input the probe changes; fields by {facts['sector_of_the_fields']}.")
    return caption + "\n\n" + to_markdown(probe_table(changes))


def write(out_dir: str | Path, changes: pd.DataFrame, facts: dict) -> Path:
    """``probes.csv`` (every number), ``probes.md`` (the table) and ``probe.json`` (the facts)."""
    from gava_lab.files import write_atomic

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(out_dir / TABLE_FILE, changes.to_csv(index=False))
    write_atomic(out_dir / MARKDOWN_FILE, markdown(changes, facts) + "\n")
    write_atomic(out_dir / FACTS_FILE, json.dumps(facts, indent=2) + "\n")
    return out_dir


def read(directory: str | Path) -> tuple[pd.DataFrame, dict]:
    """What :func:`write` wrote into ``directory``."""
    directory = Path(directory)
    return pd.read_csv(directory / TABLE_FILE), json.loads((directory / FACTS_FILE).read_text())


def find_results(root: str | Path) -> list[Path]:
    """The probe results under ``root`` (directories holding ``probe.json``), in path order;
    none for a missing root."""
    root = Path(root)
    return sorted(p.parent for p in root.rglob(FACTS_FILE)) if root.is_dir() else []


def probe_figure(changes: pd.DataFrame, title: str):
    """The change in RMSE against the horizon with its interval: the V probes on the left, the
    field probes on the right."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, group, label in ((axes[0], V_PROBES, "V and the speed bin"), (axes[1], FIELD_PROBES, "neighbours removed")):
        shown = [p for p in group if p in set(changes["probe"])]
        for k, probe in enumerate(shown):
            part = changes[changes["probe"] == probe]
            x = part["horizon_s"].to_numpy(float) + 0.08 * (k - (len(shown) - 1) / 2)
            err = np.abs(part[["change_low", "change_high"]].to_numpy(float).T - part["change"].to_numpy(float))
            ax.errorbar(x, part["change"], yerr=err, marker="o", markersize=3, capsize=2, label=PROBES[probe])
        ax.axhline(0, color="grey", linewidth=0.7)
        ax.set(xlabel="horizon (s)", title=label, xticks=list(HORIZONS_S))
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("change in RMSE (m), probed - unprobed")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab probe", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", help="a GAVA run directory with a checkpoint")
    parser.add_argument("--split", default="test", choices=["train", "val", "test"])
    parser.add_argument("--samples", type=int, default=None, help="a seeded random subset of this many samples")
    parser.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the subset, the bootstrap and the permutation")
    parser.add_argument("--checkpoint", default="best")
    parser.add_argument("--batch-size", type=int, default=512)
    parser.add_argument("--probes", nargs="+", default=list(PROBES), metavar="PROBE",
                        help=f"some of {', '.join(PROBES)} (default: all)")
    parser.add_argument("--out", type=Path, default=None, help="write probes.csv, probes.md and probe.json here")
    args = parser.parse_args(argv)
    def progress(done: int, total: int) -> None:
        if done == total or (done // args.batch_size) % 20 == 0:
            print(f"probe: {done:,} / {total:,} samples", file=sys.stderr, flush=True)

    changes, facts = probe_run(args.run_dir, args.split, args.samples, args.resamples, args.seed, args.checkpoint,
                               args.batch_size, tuple(args.probes), progress)
    print(markdown(changes, facts))
    if args.out is not None:
        print(f"\nwritten to {write(args.out, changes, facts)}")
