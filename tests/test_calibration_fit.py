"""Post-hoc calibration (gava_lab.metrics.recalibration, gava-lab calibrate): each method on
synthetic data whose miscalibration is known, the file and its refusals, and a tiny run
calibrated on its validation split, evaluated, made portable and loaded again."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
import torch

from gava_lab.metrics.calibration import ManeuverCalibration, expected_coverage
from gava_lab.metrics.recalibration import (
    GAP_LEVELS,
    HEADS,
    CalibratedScores,
    Calibration,
    ModeResiduals,
    ValidationOutputs,
    conformal_rank,
    fit_calibration,
    fit_regions,
    fit_temperature,
    fit_variance_scale,
    tempered,
)
from gava_lab.data.batch import FUT_STEPS
from gava_lab.data.prediction import HORIZONS_S, horizon_index
from gava_lab.losses.gaussian import mixture_step_nll, mode_log_weights
from gava_lab.runs import CALIBRATION_FILE, read_calibration, run_calibration
from helpers import TINY_GAVA, run_cli

STEPS = FUT_STEPS


def synthetic_outputs(n: int, seed: int, scale=(1.0, 1.0), spread=None, steps: int = STEPS,
                      identical_modes: bool = False):
    """A 6-mode Gaussian mixture output per sample (random means, sigmas 0.3-3 m, rho in
    (-0.8, 0.8), maneuver probabilities) and a future drawn from it with the mode's sigmas times
    ``scale`` (x, y), and times a per-sample factor from ``spread`` (two values, half the samples
    each: a shape one scale cannot fix). Labels are the drawn mode's maneuvers, so the heads are
    calibrated. ``identical_modes``: all modes one Gaussian, so the evaluated mode is the
    distribution of the future. Returns (output, batch)."""
    g = torch.Generator().manual_seed(seed)
    modes = 1 if identical_modes else 6
    mu = (torch.randn(n, modes, steps, 2, generator=g, dtype=torch.float64) * 5).expand(n, 6, steps, 2)
    sigma = (0.3 + 2.7 * torch.rand(n, modes, steps, 2, generator=g, dtype=torch.float64)).expand(n, 6, steps, 2)
    rho = (1.6 * torch.rand(n, modes, steps, 1, generator=g, dtype=torch.float64) - 0.8).expand(n, 6, steps, 1)
    lat = torch.softmax(2 * torch.randn(n, 3, generator=g, dtype=torch.float64), -1)
    lon = torch.softmax(2 * torch.randn(n, 2, generator=g, dtype=torch.float64), -1)
    lat_label = torch.multinomial(lat, 1, generator=g)[:, 0]
    lon_label = torch.multinomial(lon, 1, generator=g)[:, 0]
    mode = lon_label * 3 + lat_label
    factor = torch.ones(n, 1, dtype=torch.float64)
    if spread is not None:
        factor = torch.where(torch.rand(n, 1, generator=g) < 0.5, spread[0], spread[1]).double()
    rows = torch.arange(n)
    sx = sigma[rows, mode, :, 0] * scale[0] * factor
    sy = sigma[rows, mode, :, 1] * scale[1] * factor
    r = rho[rows, mode, :, 0]
    z = torch.randn(n, steps, 2, generator=g, dtype=torch.float64)
    x = mu[rows, mode, :, 0] + sx * z[..., 0]
    y = mu[rows, mode, :, 1] + sy * (r * z[..., 0] + torch.sqrt(1 - r * r) * z[..., 1])
    output = {"traj": torch.cat([mu, sigma, rho], -1), "lat_prob": lat, "lon_prob": lon}
    batch = {"fut": torch.stack([x, y], -1), "fut_mask": torch.ones(n, steps, dtype=torch.bool),
             "lat_label": lat_label, "lon_label": lon_label}
    return output, batch


def validation(output, batch) -> ValidationOutputs:
    return ValidationOutputs(ModeResiduals.of(output, batch["fut"], batch["fut_mask"]), output["lat_prob"],
                             output["lon_prob"], batch["lat_label"], batch["lon_label"])


def fitted(n: int, seed: int, **kwargs) -> tuple[Calibration, dict]:
    """A calibration fitted on two synthetic halves of n samples each."""
    return fit_calibration(validation(*synthetic_outputs(n, seed, **kwargs)),
                           validation(*synthetic_outputs(n, seed + 1, **kwargs)))


def scores(calibration: Calibration, output, batch) -> dict:
    metric = CalibratedScores(calibration)
    metric.update(output, batch)
    return metric.compute()


# --- variance scaling -------------------------------------------------------------------------

@pytest.mark.parametrize("scale", [(2.0, 0.5), (1.0, 1.0), (0.7, 0.7)])
def test_variance_scaling_recovers_a_known_mis_scaling_per_axis(scale):
    output, batch = synthetic_outputs(6000, seed=1, scale=scale, steps=4)
    residuals = ModeResiduals.of(output, batch["fut"], batch["fut_mask"])
    found, before, after = fit_variance_scale(residuals, mode_log_weights(output["lat_prob"], output["lon_prob"]))
    expected = torch.tensor(scale, dtype=torch.float64).expand(4, 2)
    assert torch.allclose(found, expected, rtol=0.04), found
    assert bool((after <= before + 1e-12).all())
    if scale != (1.0, 1.0):
        assert bool((after < before - 0.05).all())


def test_the_scaled_nll_is_the_mixture_nll_of_the_scaled_output():
    output, batch = synthetic_outputs(500, seed=2, scale=(1.5, 0.8))
    calibration, record = fitted(2000, seed=3, scale=(1.5, 0.8))
    calibrated = calibration.apply(output)
    direct = mixture_step_nll(calibrated["traj"], calibrated["lat_prob"], calibrated["lon_prob"], batch["fut"],
                              batch["fut_mask"]).mean(0)
    result = scores(calibration, output, batch)["variance_scaling"]
    for seconds in HORIZONS_S:
        assert result[f"nll_mixture_{seconds}s"] == pytest.approx(float(direct[horizon_index(seconds)]), abs=1e-9)
    # scale 1 is a candidate: never above the tempered heads' NLL on the data it is fitted on
    assert all(cal <= tempered + 1e-12 for tempered, cal in zip(record["nll_mixture_tempered"], record["nll_mixture"]))
    assert all(cal < raw for raw, cal in zip(record["nll_mixture_raw"], record["nll_mixture"]))
    raw = mixture_step_nll(output["traj"], output["lat_prob"], output["lon_prob"], batch["fut"], batch["fut_mask"])
    assert float(direct.mean()) < float(raw.mean(0).mean())  # held-out: the calibrated density is better


# --- isotonic recalibration -------------------------------------------------------------------

def test_isotonic_recalibration_covers_every_level_where_one_scale_cannot():
    """Errors from a mixture of scales (half at 0.4, half at 2.5 times the sigmas): d^2 is heavy
    tailed, so a variance scale that is right on average is wrong at most levels."""
    calibration, _ = fitted(8000, seed=4, spread=(0.4, 2.5))
    result = scores(calibration, *synthetic_outputs(20000, seed=10, spread=(0.4, 2.5)))
    for seconds in HORIZONS_S:
        isotonic = result["isotonic"]["coverage_by_level"][f"{seconds}s"]
        scaled = result["variance_scaling"]["coverage_by_level"][f"{seconds}s"]
        # 20,000 held-out draws: binomial standard error <= 0.35 points; 8,000 fitted: <= 0.56
        assert max(abs(c - p) for c, p in zip(isotonic, GAP_LEVELS)) < 0.025, isotonic
        assert max(abs(c - p) for c, p in zip(scaled, GAP_LEVELS)) > 0.08, scaled
        assert result["isotonic"][f"coverage_1sigma_{seconds}s"] == pytest.approx(expected_coverage(1), abs=0.02)
        assert result["isotonic"][f"coverage_2sigma_{seconds}s"] == pytest.approx(expected_coverage(2), abs=0.015)
        assert result["raw"][f"level_gap_{seconds}s"] > 0.05


def test_a_calibrated_model_keeps_its_regions():
    calibration, _ = fitted(8000, seed=5, identical_modes=True)
    assert torch.allclose(calibration.scale, torch.ones_like(calibration.scale), rtol=0.04)
    for level in (0.2, expected_coverage(1), 0.8, expected_coverage(2)):
        radius = calibration.radius(level)
        assert torch.allclose(radius, torch.full_like(radius, math.sqrt(-2 * math.log(1 - level))), rtol=0.05)


def test_region_thresholds_rise_with_the_level_beyond_the_knots():
    calibration, _ = fitted(1000, seed=6, spread=(0.5, 2.0))
    levels = [0.001, 0.005, 0.01, 0.3, 0.39, 0.3935, 0.5, 0.99, 0.995, 0.999]
    bounds = torch.stack([calibration.threshold(p) for p in levels])
    assert bool((bounds.diff(dim=0) > 0).all())
    with pytest.raises(ValueError, match="in \\(0, 1\\)"):
        calibration.threshold(1.0)


# --- split conformal --------------------------------------------------------------------------

def test_the_conformal_threshold_is_the_ceil_n_plus_1_order_statistic():
    scores_ = torch.arange(1, 20, dtype=torch.float64)[torch.randperm(19, generator=torch.Generator().manual_seed(0))]
    _, thresholds, counts = fit_regions(scores_[:, None], torch.ones(19, 1, dtype=torch.bool), levels=(0.8, 0.95))
    assert conformal_rank(19, 0.8) == 16 and conformal_rank(19, 0.95) == 19
    assert thresholds.tolist() == [[16.0, 19.0]] and counts.tolist() == [19]
    with pytest.raises(ValueError, match="18 calibration samples; expected at least 19"):
        fit_regions(scores_[:18, None], torch.ones(18, 1, dtype=torch.bool), levels=(0.95,))


@pytest.mark.parametrize("level", [0.8, 0.95])
def test_conformal_coverage_lies_within_its_finite_sample_guarantee(level):
    """Exchangeable scores, n = 39 calibration points per trial: the coverage averaged over
    trials lies in [level, level + 1/(n + 1)) up to the trials' own noise."""
    g = torch.Generator().manual_seed(7)
    n, trials, test = 39, 2000, 200
    covered = []
    for _ in range(trials):
        draws = torch.empty(n + test, dtype=torch.float64).exponential_(generator=g) * 6.0
        _, thresholds, _ = fit_regions(draws[:n, None], torch.ones(n, 1, dtype=torch.bool), levels=(level,))
        covered.append(float((draws[n:] <= thresholds[0, 0]).double().mean()))
    mean = sum(covered) / trials
    spread = (sum((c - mean) ** 2 for c in covered) / (trials - 1)) ** 0.5 / trials ** 0.5
    assert level - 4 * spread <= mean < level + 1 / (n + 1) + 4 * spread, (mean, spread)


def test_conformal_regions_of_a_mis_scaled_model_cover_their_level():
    calibration, record = fitted(6000, seed=8, scale=(2.0, 0.5), spread=(0.5, 2.0))
    result = scores(calibration, *synthetic_outputs(20000, seed=11, scale=(2.0, 0.5), spread=(0.5, 2.0)))
    held_out = record["held_out_coverage"]
    for seconds in HORIZONS_S:
        assert result["conformal"][f"coverage_80_{seconds}s"] == pytest.approx(0.8, abs=0.015)
        assert result["conformal"][f"coverage_95_{seconds}s"] == pytest.approx(0.95, abs=0.01)
        t = horizon_index(seconds)  # the density half, 6,000 samples the regions were not fitted on
        assert held_out["conformal"]["coverage_80"][t] == pytest.approx(0.8, abs=0.025)
        assert held_out["isotonic"]["coverage_1sigma"][t] == pytest.approx(expected_coverage(1), abs=0.03)


# --- temperature scaling ----------------------------------------------------------------------

@pytest.mark.parametrize("temperature", [2.0, 0.5])
def test_temperature_scaling_recovers_a_known_temperature(temperature):
    g = torch.Generator().manual_seed(9)
    logits = 2.0 * torch.randn(30000, 3, generator=g, dtype=torch.float64)
    label = torch.multinomial(torch.softmax(logits / temperature, -1), 1, generator=g)[:, 0]
    prob = torch.softmax(logits, -1)  # the model's: temperature 1
    found = fit_temperature(prob, label)
    assert found == pytest.approx(temperature, rel=0.05)

    def ece(p):
        metric = ManeuverCalibration(3)
        metric.update(p, label)
        return float(metric.compute()["ece"])

    assert ece(prob) > 0.05 and ece(tempered(prob, found)) < 0.01
    assert torch.equal(tempered(prob, found).argmax(-1), prob.argmax(-1))  # the evaluated mode stays


@pytest.mark.parametrize("regions_overconfident", [True, False])
def test_a_temperature_is_kept_only_where_it_lowers_the_other_halfs_ece(regions_overconfident):
    """Heads made overconfident (probabilities tempered by 1/2) in the density half: the fit finds
    T ~ 2 there; kept where the regions half is as overconfident, dropped (T = 1) where its heads
    are calibrated and T = 2 would raise their ECE."""
    def overconfident(output):
        return {**output, **{key: tempered(output[key], 0.5) for key in ("lat_prob", "lon_prob")}}

    density_output, density_batch = synthetic_outputs(20000, 31)
    regions_output, regions_batch = synthetic_outputs(20000, 32)
    if regions_overconfident:
        regions_output = overconfident(regions_output)
    calibration, record = fit_calibration(validation(overconfident(density_output), density_batch),
                                          validation(regions_output, regions_batch))
    for head in HEADS:
        ece = record["ece"][head]
        assert ece["fitted_temperature"] == pytest.approx(2.0, rel=0.1)
        assert ece["kept"] is regions_overconfident
        assert (ece["tempered"] < ece["raw"]) is regions_overconfident
        assert calibration.temperature[head] == (ece["fitted_temperature"] if regions_overconfident else 1.0)


# --- the file ---------------------------------------------------------------------------------

def write_record(path: Path, calibration: Calibration, **changes) -> Path:
    record = {"format": 1, "fitted_on": {"split": "val"}, "weights_sha256": "0", **calibration.to_dict()}
    for dotted, value in changes.items():
        node = record
        *parents, last = dotted.split(".")
        for key in parents:
            node = node[key]
        if value is KeyError:
            del node[last]
        else:
            node[last] = value
    path.write_text(json.dumps(record))
    return path


def test_the_file_round_trips(tmp_path):
    calibration, _ = fitted(500, seed=12)
    loaded, _ = read_calibration(write_record(tmp_path / CALIBRATION_FILE, calibration))
    for name in ("scale", "knots", "quantiles", "conformal"):
        assert torch.equal(getattr(loaded, name), getattr(calibration, name))
    assert loaded.temperature == calibration.temperature and loaded.classes == calibration.classes


@pytest.mark.parametrize("change, message", [
    ({"fitted_on.split": "test"}, "fitted_on.split is 'test'; expected 'val'"),
    ({"format": 7}, "format is 7; expected 1"),
    ({"variance_scaling.sigma_scale": KeyError}, "no key 'variance_scaling.sigma_scale'"),
    ({"variance_scaling.sigma_scale": [[1.0, 1.0, 1.0]] * STEPS}, "sigma_scale is not a list of rows of 2 numbers"),
    ({"variance_scaling.sigma_scale": [[1.0, -1.0]] * STEPS}, "sigma_scale holds values that are not finite and > 0"),
    ({"temperature.lat.temperature": 0}, "temperature.lat.temperature is 0; expected a number > 0"),
    ({"temperature.lon.classes": "two"}, "temperature.lon.classes is 'two'; expected an integer >= 2"),
    ({"isotonic.d2_quantiles": [[2.0, 1.0] + [3.0] * 97] * STEPS}, "d2_quantiles must not decrease"),
    ({"conformal.d2_threshold": [[1.0, 2.0]] * (STEPS - 1)}, "cover different numbers of future steps"),
])
def test_a_bad_calibration_file_is_refused_in_one_line_naming_the_key(tmp_path, change, message):
    calibration, _ = fitted(500, seed=13)
    path = write_record(tmp_path / CALIBRATION_FILE, calibration, **change)
    with pytest.raises(ValueError) as err:
        read_calibration(path)
    assert message in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_file_that_is_not_json_is_refused(tmp_path):
    path = tmp_path / CALIBRATION_FILE
    path.write_text("{ half written")
    with pytest.raises(ValueError, match="not JSON"):
        read_calibration(path)


# --- a tiny run -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A tiny trained GAVA run (GAVA_LAB_HOME-style root with its data) and its calibration."""
    home = tmp_path_factory.mktemp("calibrated")
    run = home / "run"
    run_cli("train", *TINY_GAVA, "seed=1", f"paths.root_dir={home}", f"hydra.run.dir={run}", check=True)
    result = run_cli("calibrate", f"run_dir={run}", f"paths.root_dir={home}", check=True)
    assert "calibration:" in result.stdout
    return home, run


def test_calibrate_fits_on_the_validation_split_only(tiny_run, monkeypatch):
    from gava_lab.calibrate import calibrate
    from gava_lab.config import compose
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.runs import RunDir

    home, run = tiny_run
    record = json.loads((run / CALIBRATION_FILE).read_text())
    module = TrajectoryDataModule(RunDir(run).store_dir)
    assert record["fitted_on"]["split"] == "val"
    assert record["fitted_on"]["samples"] == len(module.dataset("val")) != len(module.dataset("test"))
    halves = record["fitted_on"]["halves"]
    assert halves["density"]["samples"] + halves["regions"]["samples"] == record["fitted_on"]["samples"]
    assert not [p for p in run.iterdir() if ".tmp" in p.name]

    requested = []
    original = TrajectoryDataModule.dataset
    monkeypatch.setattr(TrajectoryDataModule, "dataset", lambda self, split: requested.append(split) or
                        original(self, split))
    copy = home / "copy"
    shutil.copytree(run, copy)
    calibrate(compose("calibrate", [f"run_dir={copy}", f"paths.root_dir={home}", "samples=400"]))
    assert set(requested) == {"val"}


def test_a_failed_write_leaves_the_old_file(tiny_run, monkeypatch):
    import gava_lab.calibrate as calibrate_module
    from gava_lab.config import compose

    home, run = tiny_run
    before = (run / CALIBRATION_FILE).read_text()
    real_fit = calibrate_module.fit_calibration

    def fit_with_nan(*args):
        calibration, record = real_fit(*args)
        record["nll_mixture"][0] = float("nan")
        return calibration, record

    monkeypatch.setattr(calibrate_module, "fit_calibration", fit_with_nan)
    with pytest.raises(ValueError):
        calibrate_module.calibrate(compose("calibrate", [f"run_dir={run}", f"paths.root_dir={home}"]))
    assert (run / CALIBRATION_FILE).read_text() == before
    assert not [p for p in run.iterdir() if ".tmp" in p.name]


def test_eval_reports_raw_and_calibrated_and_keeps_a_copy(tiny_run):
    home, run = tiny_run
    out = home / "eval"
    run_cli("eval", f"run_dir={run}", f"paths.root_dir={home}", f"hydra.run.dir={out}", check=True)
    summary = json.loads((out / "metrics.json").read_text())
    gava = summary["models"][summary["model"]]
    assert summary["calibration"] == CALIBRATION_FILE
    assert (out / CALIBRATION_FILE).read_text() == (run / CALIBRATION_FILE).read_text()
    assert "coverage_1sigma_1s" in gava["calibration"] and "nll_mixture_1s" in gava
    calibrated = gava["calibrated"]
    for method in ("variance_scaling", "isotonic"):
        assert 0 <= calibrated[method]["coverage_1sigma_1s"] <= 1
    assert set(calibrated["conformal"]) >= {"coverage_80_1s", "coverage_95_5s"}
    assert calibrated["lat"]["temperature"] > 0 and 0 <= calibrated["lon"]["ece"] <= 1
    assert math.isfinite(calibrated["variance_scaling"]["nll_mixture"])
    # the baselines tested beside it have no calibration
    assert all("calibrated" not in m for name, m in summary["models"].items() if name != summary["model"])

    result = run_cli("calibrate", f"run_dir={out}", f"paths.root_dir={home}")
    assert result.returncode == 1
    line = result.stderr.strip().splitlines()[-1]
    assert line.startswith("gava-lab calibrate: error: ") and "is a gava-lab eval directory" in line


@pytest.mark.parametrize("override, message", [
    ("run_dir={home}/nowhere", "not a finished run directory"),
    ("samples=0", "samples=0; expected null or an integer >= 1"),
])
def test_calibrate_errors_are_one_line(tiny_run, override, message):
    home, run = tiny_run
    args = [override.format(home=home)] + ([] if override.startswith("run_dir") else [f"run_dir={run}"])
    result = run_cli("calibrate", *args, f"paths.root_dir={home}")
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [result.stderr.strip().splitlines()[-1]]
    assert result.stderr.startswith("gava-lab calibrate: error: ") and message in result.stderr


def test_the_calibration_travels_with_make_portable_and_load_run(tiny_run, tmp_path):
    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.predict import Predictor
    from gava_lab.runs import RunDir, load_run, make_portable

    home, run = tiny_run
    moved = tmp_path / "moved"
    shutil.copytree(run, moved)
    make_portable(moved, home)
    assert str(home) not in (moved / CALIBRATION_FILE).read_text()
    model, _ = load_run(moved)
    assert model.calibration is not None
    raw, calibrated = Predictor.from_run(moved), Predictor.from_run(moved, calibrated=True)
    batch = TrajectoryDataModule(RunDir(run).store_dir).dataset("val")[[0]]
    scene = {k: v for k, v in batch.items() if k not in ("fut", "fut_mask", "lat_label", "lon_label")}
    a, b = raw.predict(scene), calibrated.predict(scene)
    scale = model.calibration.scale.float()
    torch.testing.assert_close(b.traj[..., 2:4], a.traj[..., 2:4] * scale)
    torch.testing.assert_close(b.traj[..., :2], a.traj[..., :2])
    assert torch.equal(raw.predict(scene, calibrated=True).traj, b.traj)
    torch.testing.assert_close(a.radius(expected_coverage(1)), torch.ones(a.traj.shape[1], dtype=torch.float64))
    torch.testing.assert_close(b.radius(0.95, conformal=True), model.calibration.conformal_threshold(0.95).sqrt())
    with pytest.raises(ValueError, match="conformal regions need a calibrated prediction"):
        a.radius(0.95, conformal=True)

    with torch.no_grad():  # other weights: the file is not this model's
        next(model.parameters()).add_(1.0)
    assert run_calibration(moved, model) is None
    with pytest.raises(ValueError, match="fitted for other weights"):
        run_calibration(moved, model, required=True)
    (moved / CALIBRATION_FILE).unlink()
    with pytest.raises(FileNotFoundError, match="gava-lab calibrate run_dir="):
        Predictor.from_run(moved, calibrated=True)


def test_the_explorer_switches_between_raw_and_calibrated_regions(tiny_run, tmp_path):
    from matplotlib.patches import Ellipse

    from gava_lab.reporting import explorer as ex

    home, run = tiny_run
    explorer = ex.SceneExplorer({"gava": run}, "gava", split="val", max_scenes=40, interactive=False)  # the PNG's patches
    explorer.widget()
    c = explorer.controls
    raw = explorer.last_views[0]
    assert c["ellipses"].value == "raw" and raw.prediction.calibration is None
    c["ellipses"].value = "calibrated"
    view = explorer.last_views[0]
    assert explorer.calibrated and view.prediction.calibration is not None
    torch.testing.assert_close(view.prediction.traj[..., 2:4],
                               raw.prediction.traj[..., 2:4] * view.prediction.calibration.scale.float())

    def drawn(figure):
        return sorted((round(p.width, 4), round(p.height, 4)) for p in figure.axes[0].patches if isinstance(p, Ellipse))

    def expected(v):
        radius = v.prediction.radius(ex.REGION_LEVEL).numpy()
        return sorted((round(e.width, 4), round(e.height, 4)) for e in (
            ex.ellipse(params[:2], *params[2:], k=float(radius[horizon_index(s)]))
            for m in range(v.prediction.traj.shape[0]) for s in HORIZONS_S
            for params in [v.prediction.traj[m, horizon_index(s)].numpy()]))

    assert drawn(explorer.last_figure) == expected(view) != expected(raw)
    c["ellipses"].value = "raw"
    assert drawn(explorer.last_figure) == expected(raw)

    bare = tmp_path / "bare"
    shutil.copytree(run, bare)
    (bare / CALIBRATION_FILE).unlink()
    with pytest.raises(ValueError, match="no calibration for bare"):
        ex.SceneExplorer({"bare": bare}, "bare", split="val", max_scenes=40, calibrated=True)
    plain = ex.SceneExplorer({"bare": bare}, "bare", split="val", max_scenes=40)
    plain.widget()
    plain.controls["ellipses"].value = "calibrated"
    assert plain.controls["ellipses"].value == "raw" and "no calibration for bare" in plain.controls["status"].value
