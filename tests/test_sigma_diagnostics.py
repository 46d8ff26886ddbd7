"""benchmarks/sigma_diagnostics.py's tables on synthetic Gaussian errors whose sigma mis-scaling
per axis and step is known."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "sigma_diagnostics.py"


@pytest.fixture(scope="module")
def diagnostics():
    spec = importlib.util.spec_from_file_location("sigma_diagnostics", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _synthetic(scale: np.ndarray, rho: float, n: int = 40_000, seed: int = 0):
    """mu, sigma, rho, target (N, T) of predictions whose true error spread per step and axis
    is ``scale`` (T, 2) times the predicted sigma, errors correlated by ``rho``."""
    rng = np.random.default_rng(seed)
    steps = scale.shape[0]
    sigma = np.exp(rng.normal(-1.0, 0.5, size=(n, steps, 2)))  # a spread of sigmas over samples
    u = rng.standard_normal((n, steps, 2))
    u[..., 1] = rho * u[..., 0] + math.sqrt(1 - rho * rho) * u[..., 1]
    mu = rng.normal(0.0, 3.0, size=(n, steps, 2))
    return mu, sigma, np.full((n, steps), rho), mu + u * sigma * scale


def test_the_sigma_scale_of_each_axis_and_step_is_recovered(diagnostics):
    scale = np.array([[0.5, 1.0], [1.0, 2.0], [1.5, 0.8]])
    mu, sigma, rho, target = _synthetic(scale, rho=0.0)
    mask = np.ones(mu.shape[:2], dtype=bool)
    tables = diagnostics.sigma_tables(mu, sigma, rho, target, mask)
    assert tables["samples"] == [len(mu)] * 3
    for a, axis in enumerate(("x", "y")):
        stats = tables[axis]
        for t, factor in enumerate(scale[:, a]):
            for key in ("z_rms", "z_robust", "z_q68"):
                assert stats[key][t] == pytest.approx(factor, rel=0.03), (axis, t, key)
            assert stats["z_mean"][t] == pytest.approx(0.0, abs=0.03 * factor)
            assert stats["coverage_1sigma"][t] == pytest.approx(math.erf(1 / (factor * math.sqrt(2))), abs=0.01)
            assert stats["sigma_median"][t] == pytest.approx(math.exp(-1.0), rel=0.03)
    joint = tables["joint"]
    for t in range(3):
        assert joint["coverage_1sigma_both_rescaled"][t] == pytest.approx(diagnostics.NOMINAL_JOINT[1], abs=0.01)
        assert joint["coverage_2sigma_both_rescaled"][t] == pytest.approx(diagnostics.NOMINAL_JOINT[2], abs=0.01)
    # step 0: x too wide (0.5) only; rescaling x alone makes it nominal, rescaling y changes nothing
    assert joint["coverage_1sigma"][0] > diagnostics.NOMINAL_JOINT[1] + 0.15
    assert joint["coverage_1sigma_x_rescaled"][0] == pytest.approx(diagnostics.NOMINAL_JOINT[1], abs=0.01)
    assert joint["coverage_1sigma_y_rescaled"][0] == pytest.approx(joint["coverage_1sigma"][0], abs=0.01)


def test_the_correlation_is_part_of_the_joint_coverage(diagnostics):
    mu, sigma, rho, target = _synthetic(np.ones((1, 2)), rho=0.8)
    tables = diagnostics.sigma_tables(mu, sigma, rho, target, np.ones(mu.shape[:2], dtype=bool))
    joint = tables["joint"]
    assert joint["rho_median"][0] == pytest.approx(0.8)
    assert joint["coverage_1sigma"][0] == pytest.approx(diagnostics.NOMINAL_JOINT[1], abs=0.01)
    # the circle of the right sigmas without rho holds more of the correlated errors than the ellipse
    assert joint["coverage_1sigma_rho0"][0] > diagnostics.NOMINAL_JOINT[1] + 0.05


def test_a_step_without_samples_has_no_statistics(diagnostics):
    mu, sigma, rho, target = _synthetic(np.ones((2, 2)), rho=0.0, n=100)
    mask = np.ones(mu.shape[:2], dtype=bool)
    mask[:, 1] = False
    mask[:10, 0] = False
    tables = diagnostics.sigma_tables(mu, sigma, rho, target, mask)
    assert tables["samples"] == [90, 0]
    assert tables["x"]["z_rms"][1] is None and tables["joint"]["coverage_1sigma"][1] is None
    assert tables["y"]["z_rms"][0] is not None
