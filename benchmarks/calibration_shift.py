"""Why a calibration fitted on validation misses on test: the two splits' traffic, and the
regions' coverage per traffic state (issue 34).

For each run (a finished training run with a ``calibration.json``): the model's outputs on the
validation and the test split (all samples, or ``--samples`` of each), then per split

- the traffic: target speed (mean and the share per speed bin of the visual sector), the
  neighbours present per scene;
- the coverage of the raw 1- and 2-sigma ellipses, of the run's calibrated regions (isotonic
  39.3% and 86.5%, conformal 80% and 95%) per horizon, overall and per speed bin, with a 95%
  interval from a bootstrap over vehicles (samples of one vehicle are strongly correlated);
- the same regions refitted per speed bin ("Mondrian" split conformal, Vostrikova & Vovk; Vovk
  et al. 2005, Sec. 4.5) on the run's own regions half of the validation vehicles, applied to
  test by each sample's bin: conditional on the bin, the guarantee no longer needs the two
  periods to share their mix of traffic states, only the states themselves.

Nothing is fitted on test. Run it alone on an idle machine for timings (it prints none).
  python benchmarks/calibration_shift.py results/table1_core/gava/seed1 [...] --out results/calibration_shift/<name>.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import torch

from gava_lab.calibrate import split_by_vehicle, validation_outputs
from gava_lab.data.batch import neighbours_present
from gava_lab.data.datamodule import TrajectoryDataModule
from gava_lab.data.prediction import HORIZONS_S, horizon_index
from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH, speed_bin, speed_bin_labels
from gava_lab.files import write_atomic
from gava_lab.metrics.calibration import expected_coverage
from gava_lab.metrics.recalibration import Calibration, chi2_quantile, fit_regions
from gava_lab.runs import CALIBRATION_FILE, RunDir, load_run

REGIONS = ("raw_1sigma", "raw_2sigma", "isotonic_1sigma", "isotonic_2sigma", "conformal_80", "conformal_95")
NOMINAL = {"raw_1sigma": expected_coverage(1), "raw_2sigma": expected_coverage(2),
           "isotonic_1sigma": expected_coverage(1), "isotonic_2sigma": expected_coverage(2),
           "conformal_80": 0.8, "conformal_95": 0.95}


def split_outputs(model, dataset, positions: np.ndarray, batch_size: int) -> dict:
    """Outputs of the model on ``positions`` of ``dataset`` as the calibration reads them, with
    each sample's vehicle, speed (m/s) and neighbours present."""
    outputs, vehicles = validation_outputs(model, dataset, positions, batch_size)
    speeds, neighbours = [], []
    for start in range(0, len(positions), batch_size):
        batch = dataset[positions[start:start + batch_size].tolist()]
        speeds.append(batch["speed"].double())
        neighbours.append(neighbours_present(batch).sum(1))
    return {"outputs": outputs, "vehicle": vehicles, "speed": torch.cat(speeds), "neighbours": torch.cat(neighbours)}


def bounds(calibration: Calibration) -> dict[str, tuple[bool, torch.Tensor]]:
    """Per region: (scored on the scaled sigmas?, (T,) bound on d^2)."""
    steps = calibration.steps
    return {
        "raw_1sigma": (False, chi2_quantile(expected_coverage(1)).expand(steps)),
        "raw_2sigma": (False, chi2_quantile(expected_coverage(2)).expand(steps)),
        "isotonic_1sigma": (True, calibration.threshold(expected_coverage(1))),
        "isotonic_2sigma": (True, calibration.threshold(expected_coverage(2))),
        "conformal_80": (True, calibration.conformal_threshold(0.8)),
        "conformal_95": (True, calibration.conformal_threshold(0.95)),
    }


def inside_by_region(split: dict, calibration: Calibration, region_bounds: dict) -> dict[str, torch.Tensor]:
    """Per region (N, T) bool: the sample's position is inside (False where the step is missing)."""
    residuals = split["outputs"].residuals
    d2 = {False: residuals.evaluated_d2(torch.ones_like(calibration.scale)),
          True: residuals.evaluated_d2(calibration.scale)}
    return {name: (d2[scaled] <= bound) & residuals.mask for name, (scaled, bound) in region_bounds.items()}


def coverage_with_interval(inside: torch.Tensor, mask: torch.Tensor, vehicles: np.ndarray, rows: np.ndarray,
                           draws: int, rng: np.random.Generator) -> dict:
    """Coverage per horizon of ``rows`` and a 95% percentile interval over ``draws`` bootstrap
    resamples of their vehicles."""
    steps = [horizon_index(s) for s in HORIZONS_S]
    ins = inside[rows][:, steps].double().numpy()
    ok = mask[rows][:, steps].double().numpy()
    unique, group = np.unique(vehicles[rows], return_inverse=True)
    per_vehicle_in = np.zeros((len(unique), len(steps)))
    per_vehicle_ok = np.zeros((len(unique), len(steps)))
    np.add.at(per_vehicle_in, group, ins)
    np.add.at(per_vehicle_ok, group, ok)
    point = per_vehicle_in.sum(0) / np.maximum(per_vehicle_ok.sum(0), 1)
    counts = rng.multinomial(len(unique), np.full(len(unique), 1 / len(unique)), size=draws)  # (draws, V)
    boot = (counts @ per_vehicle_in) / np.maximum(counts @ per_vehicle_ok, 1)
    lo, hi = np.percentile(boot, [2.5, 97.5], axis=0)
    return {"samples": int(len(rows)), "vehicles": int(len(unique)),
            **{f"{s}s": [round(float(point[i]), 4), round(float(lo[i]), 4), round(float(hi[i]), 4)]
               for i, s in enumerate(HORIZONS_S)}}


def mondrian_thresholds(val: dict, calibration: Calibration, region_rows: np.ndarray,
                        bins: torch.Tensor, n_bins: int) -> dict[int, dict[str, torch.Tensor]]:
    """Per speed bin with validation samples in the regions half: the isotonic 1/2-sigma and
    conformal 80/95% bounds (T,) refitted on that bin's samples only."""
    residuals = val["outputs"].residuals
    d2 = residuals.evaluated_d2(calibration.scale)
    out = {}
    for b in range(n_bins):
        rows = region_rows[bins[region_rows].numpy() == b]
        if len(rows) == 0 or int(residuals.mask[rows].sum(0).min()) < 20:
            continue
        knots = calibration.knots.tolist()
        quantiles, thresholds, _ = fit_regions(d2[rows], residuals.mask[rows], knots=knots)
        refit = Calibration(calibration.scale, calibration.temperature, calibration.classes, calibration.knots,
                            quantiles, calibration.conformal_levels, thresholds)
        out[b] = {name: bound for name, (_, bound) in bounds(refit).items() if not name.startswith("raw")}
    return out


def traffic(split: dict, bins: torch.Tensor, labels: list[str]) -> dict:
    return {"samples": int(len(bins)), "vehicles": int(len(np.unique(split["vehicle"]))),
            "speed_mean_ms": round(float(split["speed"].mean()), 3),
            "neighbours_mean": round(float(split["neighbours"].double().mean()), 3),
            "speed_bin_share": {labels[b]: round(float((bins == b).double().mean()), 4) for b in range(len(labels))}}


def analyse(run_dir: Path, samples: int | None, batch_size: int, draws: int, seed: int) -> dict:
    run = RunDir(run_dir)
    calibration_path = run_dir / CALIBRATION_FILE
    if not calibration_path.is_file():
        raise FileNotFoundError(f"{calibration_path}: no calibration; run gava-lab calibrate run_dir={run_dir} first")
    record = json.loads(calibration_path.read_text())
    calibration = Calibration.from_dict(record, source=str(calibration_path))
    model, cfg = load_run(run_dir, "best")
    store = run.store_dir
    module = TrajectoryDataModule(store, features=list(cfg.data.features), lon_classes=int(cfg.data.lon_classes))
    rng = np.random.default_rng(seed)
    labels = speed_bin_labels(DEFAULT_SPEED_THRESHOLDS_KMH)
    thresholds = torch.tensor(DEFAULT_SPEED_THRESHOLDS_KMH)
    splits, bins = {}, {}
    for name in ("val", "test"):
        dataset = module.dataset(name)
        positions = np.arange(len(dataset))
        if name == "test" and samples is not None and samples < len(dataset):
            positions = np.sort(rng.choice(len(dataset), samples, replace=False))
        if name == "val" and record["fitted_on"].get("sample_seed") is not None:
            raise ValueError(f"{calibration_path}: fitted on a validation subset; this analysis needs the whole split")
        splits[name] = split_outputs(model, dataset, positions, batch_size)
        bins[name] = speed_bin(splits[name]["speed"], thresholds)
    region_bounds = bounds(calibration)
    _, region_rows = split_by_vehicle(splits["val"]["vehicle"], int(record["fitted_on"]["half_seed"]))
    region_rows = region_rows.numpy()
    mondrian = mondrian_thresholds(splits["val"], calibration, region_rows, bins["val"], len(labels))
    shown_store = store.relative_to(Path.cwd()) if store.is_relative_to(Path.cwd()) else store
    result = {"run": str(run_dir), "model": run.model, "seed": run.seed, "store": str(shown_store),
              "speed_bins": labels, "bootstrap_draws": draws,
              "traffic": {name: traffic(splits[name], bins[name], labels) for name in splits},
              "coverage": {}, "coverage_by_speed_bin": {}, "mondrian": {}}
    for name, split in splits.items():
        inside = inside_by_region(split, calibration, region_bounds)
        mask = split["outputs"].residuals.mask
        # validation: the regions half only (the other half fitted the density the score uses)
        rows = region_rows if name == "val" else np.arange(len(split["vehicle"]))
        result["coverage"][name] = {r: coverage_with_interval(inside[r], mask, split["vehicle"], rows, draws, rng)
                                    for r in REGIONS}
        result["coverage_by_speed_bin"][name] = {
            labels[b]: {r: coverage_with_interval(inside[r], mask, split["vehicle"], rows[bins[name][rows].numpy() == b],
                                                  draws, rng) for r in ("isotonic_1sigma", "conformal_80")}
            for b in range(len(labels)) if (bins[name][rows] == b).any()}
    test = splits["test"]
    residuals = test["outputs"].residuals
    d2 = residuals.evaluated_d2(calibration.scale)
    test_bins = bins["test"].numpy()
    covered = test_bins >= 0
    for b in range(len(labels)):
        if b not in mondrian and (test_bins == b).any():
            covered &= test_bins != b  # a bin validation did not have: left out, and said so
    result["mondrian"]["test_samples_without_a_fitted_bin"] = int((~covered).sum())
    for region in ("isotonic_1sigma", "isotonic_2sigma", "conformal_80", "conformal_95"):
        bound = torch.full_like(d2, math.inf)
        for b, fitted in mondrian.items():
            bound[torch.from_numpy(test_bins == b)] = fitted[region]
        inside = (d2 <= bound) & residuals.mask
        result["mondrian"][region] = coverage_with_interval(inside, residuals.mask, test["vehicle"],
                                                            np.flatnonzero(covered), draws, rng)
    return result


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--samples", type=int, default=None, help="test samples per run (default: all)")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--draws", type=int, default=1000, help="bootstrap resamples of vehicles")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    torch.set_grad_enabled(False)
    results = [analyse(run, args.samples, args.batch_size, args.draws, args.seed) for run in args.runs]
    text = json.dumps({"format": 1, "runs": results}, indent=1) + "\n"
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(args.out, text)
        print(f"written: {args.out}")
    for r in results:
        print(f"\n{r['run']} ({r['model']}, seed {r['seed']})")
        for name, t in r["traffic"].items():
            print(f"  {name}: {t}")
        for name in ("val", "test"):
            for region in REGIONS:
                cov = r["coverage"][name][region]
                print(f"  {name:4s} {region:16s} " + "  ".join(f"{cov[f'{s}s'][0]:.3f}[{cov[f'{s}s'][1]:.3f},"
                                                               f"{cov[f'{s}s'][2]:.3f}]" for s in HORIZONS_S))
        for region in ("isotonic_1sigma", "isotonic_2sigma", "conformal_80", "conformal_95"):
            cov = r["mondrian"][region]
            print(f"  test mondrian {region:16s} " + "  ".join(f"{cov[f'{s}s'][0]:.3f}" for s in HORIZONS_S))


if __name__ == "__main__":
    main()
