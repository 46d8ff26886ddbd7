"""The benchmark scripts' own logic (their figures come from running them, never from tests)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("area", ["cslstm", "wide"])
def test_model_speed_builds_variants_from_overrides(area):
    build = _script("model_speed").build
    name, net, features = build("table1_gava", area, 2)
    variant_name, variant, variant_features = build("table1_gava@model.net.interaction.time_stride=2", area, 2)
    assert (name, variant_name) == ("GAVA", "GAVA time_stride=2")
    assert net.interaction.time_stride == 1 and variant.interaction.time_stride == 2
    assert features == variant_features


def test_operator_count_counts_each_dispatched_operator():
    import torch

    count = _script("model_speed").operators_per_call
    x = torch.ones(3)
    assert count(lambda t: t + 1, [x]) == 1
    assert count(lambda t: (t * 2).sum().neg(), [x, x, x]) == 3


def test_deploy_speed_picks_frames_whose_vehicles_have_a_full_history():
    import numpy as np
    import pandas as pd

    busy_frames = _script("deploy_speed").busy_frames
    starts = {1: 0, 2: 0, 3: 0, 4: 20}  # vehicle -> first frame; every track runs to frame 99
    tracks = pd.DataFrame([{"id": v, "frame": f} for v, s in starts.items() for f in range(s, 100)])
    frames = busy_frames(tracks, t_h=30, count=100, min_vehicles=4, seed=0)
    assert [f for f, _, _ in frames] == list(range(50, 100))  # vehicle 4 has 3 s of history from frame 50
    frame, window, vehicles = frames[0]
    assert vehicles == 4 and window["frame"].between(frame - 30, frame).all()
    assert np.array_equal(np.sort(window["id"].unique()), [1, 2, 3, 4])
    with pytest.raises(SystemExit, match="no frame has 5 vehicles"):
        busy_frames(tracks, t_h=30, count=3, min_vehicles=5, seed=0)


def test_deploy_speed_records_name_no_machine_path(tmp_path):
    script = _script("deploy_speed")
    assert script.repo_relative(script.REPO / "results" / "table1_core") == "results/table1_core"
    assert script.repo_relative(tmp_path / "store") == "store"


def test_calibration_shift_bootstraps_coverage_over_vehicles():
    import numpy as np
    import torch

    coverage_with_interval = _script("calibration_shift").coverage_with_interval
    steps = 25
    vehicles = np.repeat(np.arange(10), 20)  # 10 vehicles of 20 samples
    inside = torch.zeros(200, steps, dtype=torch.bool)
    inside[vehicles < 4] = True  # vehicles 0-3 always inside, the others never
    mask = torch.ones(200, steps, dtype=torch.bool)
    mask[:, 10:] = torch.arange(200)[:, None] % 2 == 0  # later steps: half the samples exist
    rng = np.random.default_rng(0)
    every = coverage_with_interval(inside & mask, mask, vehicles, np.arange(200), draws=500, rng=rng)
    assert every["samples"] == 200 and every["vehicles"] == 10
    for horizon in ("1s", "5s"):
        point, lo, hi = every[horizon]
        assert point == 0.4 and lo < point < hi and lo >= 0.0 and hi <= 1.0
    # whole vehicles resampled: with 10 vehicles the 95% interval of a 4-in-10 share is wide
    assert every["1s"][2] - every["1s"][1] > 0.3
    some = coverage_with_interval(inside & mask, mask, vehicles, np.flatnonzero(vehicles < 4), draws=50, rng=rng)
    assert some["1s"] == [1.0, 1.0, 1.0] and some["vehicles"] == 4
