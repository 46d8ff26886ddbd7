"""The planner-in-the-loop predict path (gava_lab.predict): a run directory in, modes out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from hydra.utils import instantiate
from omegaconf import OmegaConf

from gava_lab.config import compose
from gava_lab.data.grid import DetectionArea
from gava_lab.predict import SCENE_KEYS, Predictor, SceneError
from gava_lab.runs import BEST_CHECKPOINT, save_config
from helpers import synthetic_batch, untrained_run

COMMITTED_RUN = Path(__file__).resolve().parents[1] / "results" / "table1_core" / "gava" / "seed1"
INPUT_KEYS = (*SCENE_KEYS, "automation", "nbrs_automation")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory as training leaves it (config.yaml + checkpoints/best.ckpt), untrained."""
    return untrained_run(tmp_path_factory.mktemp("run"), ["preprocessing/detection_area=cslstm"])


def test_predict_one_scene_equals_the_model_on_the_batch(run_dir):
    predictor = Predictor.from_run(run_dir)
    batch = synthetic_batch(4, seed=1)
    batch["hist"][:, -1, :2] = 0.0  # relative to the present, as scenes are
    with torch.no_grad():
        expected = predictor.model(batch)
    for i in range(4):
        scene = {k: v[i] for k, v in batch.items() if k not in ("fut", "fut_mask", "lat_label", "lon_label")}
        prediction = predictor.predict(scene)
        assert prediction.traj.shape == (6, 25, 5)
        torch.testing.assert_close(prediction.traj, expected["traj"][i], rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(prediction.mode_prob.sum(), torch.tensor(1.0))
        lat, lon = expected["lat_prob"][i], expected["lon_prob"][i]
        torch.testing.assert_close(prediction.mode_prob, (lon[:, None] * lat[None, :]).flatten())
    assert prediction.mode_names[0] == "keep/normal" and len(prediction.mode_names) == 6


def test_predict_takes_numpy_and_a_batch_axis_of_one(run_dir):
    predictor = Predictor.from_run(run_dir)
    batch = synthetic_batch(1, seed=2)
    batch["hist"][:, -1, :2] = 0.0
    as_numpy = {k: batch[k].numpy() for k in SCENE_KEYS}
    torch.testing.assert_close(predictor.predict(as_numpy).traj, predictor.predict(batch).traj)


def test_predict_names_a_missing_key(run_dir):
    predictor = Predictor.from_run(run_dir)
    scene = {k: v[0] for k, v in synthetic_batch(1).items() if k != "nbrs_cell_mask"}
    with pytest.raises(SceneError, match="nbrs_cell_mask: missing"):
        predictor.predict(scene)


def numpy_scene(seed: int = 3, area: DetectionArea | None = None) -> dict[str, np.ndarray]:
    """One synthetic scene without a batch axis, float64 as numpy makes it, its present at the
    origin, with at least one neighbour."""
    batch = synthetic_batch(1, seed=seed, area=area)
    batch["hist"][0, -1, :2] = 0.0
    scene = {k: batch[k][0].numpy() for k in INPUT_KEYS}
    assert scene["nbrs_cell_mask"].any()
    return {k: v.astype(np.float64) if v.dtype == np.float32 else v for k, v in scene.items()}


def first_neighbour(scene: dict) -> int:
    return int(np.flatnonzero(scene["nbrs_cell_mask"])[0])


def set_value(key, index, value):
    def change(scene):
        scene[key][index(scene) if callable(index) else index] = value
    return change


def replace(key, make):
    def change(scene):
        scene[key] = make(scene[key])
    return change


BAD_SCENES = {
    "hist NaN": (set_value("hist", (4, 1), np.nan), "hist: nan at valid step 4"),
    "hist inf": (set_value("hist", (0, 2), np.inf), "hist: inf at valid step 0"),
    "hist 1e30": (set_value("hist", (7, 0), 1e30), r"hist: 1e\+30 at valid step 7"),
    "neighbour NaN": (set_value("nbrs", lambda s: (first_neighbour(s), 3, 0), np.nan), "nbrs: nan at neighbour cell"),
    "neighbour -inf": (set_value("nbrs", lambda s: (first_neighbour(s), 15, 1), -np.inf), "nbrs: -inf at neighbour"),
    "neighbour 1e30": (set_value("nbrs", lambda s: (first_neighbour(s), 0, 2), 1e30), r"nbrs: 1e\+30"),
    "speed NaN": (replace("speed", lambda v: np.float64(np.nan)), r"speed: nan; expected a finite speed in \[0, 90\]"),
    "speed inf": (replace("speed", lambda v: np.float64(np.inf)), "speed: inf"),
    "speed 1e6": (replace("speed", lambda v: np.float64(1e6)), r"speed: 1e\+06"),
    "speed -10": (replace("speed", lambda v: np.float64(-10)), "speed: -10"),
    "hist_mask empty": (replace("hist_mask", lambda v: np.zeros_like(v)), "hist_mask: the present .* invalid"),
    "present masked": (set_value("hist_mask", -1, False), r"hist_mask: the present .* invalid \(15 of 16"),
    "hist offset 100 m": (replace("hist", lambda v: v + np.array([100.0, 100.0, 0.0, 0.0])),
                          r"hist: the present position is \(100, 100\) m; expected positions relative"),
    "hist int64": (replace("hist", lambda v: v.round().astype(np.int64)), "hist: dtype int64 .*expected floating"),
    "hist too short": (replace("hist", lambda v: v[:10]), r"hist: shape \(10, 4\); expected \(16, 4\): \(T_h, F\)"),
    "hist_mask too short": (replace("hist_mask", lambda v: v[:10]), r"hist_mask: shape \(10,\); expected \(16,\)"),
    "nbrs too few cells": (replace("nbrs", lambda v: v[:20]), r"nbrs: shape \(20, 16, 4\); expected \(39, 16, 4\)"),
    "nbrs_mask too few cells": (replace("nbrs_mask", lambda v: v[:20]), r"nbrs_mask: shape \(20, 16\)"),
    "nbrs_cell_mask too long": (replace("nbrs_cell_mask", lambda v: np.r_[v, v]), r"nbrs_cell_mask: shape \(78,\)"),
    "speed as a vector": (replace("speed", lambda v: np.full(3, v)), r"speed: shape \(3,\)"),
    "mask of twos": (replace("hist_mask", lambda v: v * 2), "hist_mask: dtype int64 with values other than 0 and 1"),
    "cell without its history": (set_value("nbrs_mask", lambda s: (first_neighbour(s), 0), False),
                                 "nbrs_cell_mask: cell .* nbrs_mask has invalid steps"),
    "unknown automation": (replace("automation", lambda v: np.int64(7)), "automation: code 7"),
}


@pytest.mark.parametrize("case", list(BAD_SCENES))
def test_a_bad_scene_is_refused_in_one_line_naming_the_key(run_dir, case):
    change, message = BAD_SCENES[case]
    predictor = Predictor.from_run(run_dir)
    scene = numpy_scene()
    predictor.predict(scene)  # the scene before the change is answered
    change(scene)
    with pytest.raises(SceneError, match=f"^scene: {message}") as refused:
        predictor.predict(scene)
    assert "\n" not in str(refused.value) and "expected" in str(refused.value)


def test_float64_int_and_float_masks_equal_the_float32_bool_scene(run_dir):
    predictor = Predictor.from_run(run_dir)
    scene = numpy_scene(seed=5)
    as_float32 = {k: v.astype(np.float32) if v.dtype == np.float64 else v for k, v in scene.items()}
    expected = predictor.predict(as_float32)
    masks = ("hist_mask", "nbrs_mask", "nbrs_cell_mask")
    for mask_dtype in (np.int64, np.int32, np.float64, np.float32, np.uint8):
        converted = {**scene, **{k: scene[k].astype(mask_dtype) for k in masks}}
        assert torch.equal(predictor.predict(converted).traj, expected.traj), mask_dtype
    assert torch.equal(predictor.predict(scene).mode_prob, expected.mode_prob)


def test_invalid_steps_are_read_as_zero_whatever_they_hold(run_dir):
    """The contract's 0 at an invalid step: a NaN placeholder there changes nothing."""
    predictor = Predictor.from_run(run_dir)
    scene = numpy_scene(seed=6)
    scene["hist_mask"][:3] = False
    scene["hist"][:3] = 0.0
    expected = predictor.predict(scene).traj
    scene["hist"][:3] = np.nan
    empty = int(np.flatnonzero(~scene["nbrs_cell_mask"])[0])
    scene["nbrs"][empty] = np.nan
    assert torch.equal(predictor.predict(scene).traj, expected)


@pytest.mark.skipif(not (COMMITTED_RUN / "checkpoints" / BEST_CHECKPOINT).is_file(), reason="no committed GAVA run")
def test_the_committed_gava_run_takes_float64_and_refuses_nan():
    predictor = Predictor.from_run(COMMITTED_RUN)
    assert predictor.spec.grid_cells == 190 and predictor.spec.hist_steps == 16
    scene = numpy_scene(seed=2, area=DetectionArea.from_config(OmegaConf.load(COMMITTED_RUN / "config.yaml")
                                                              .preprocessing.detection_area))
    del scene["automation"], scene["nbrs_automation"]
    as_float32 = {k: torch.from_numpy(v.astype(np.float32) if v.dtype == np.float64 else v) for k, v in scene.items()}
    prediction = predictor.predict(scene)
    assert torch.isfinite(prediction.traj).all()
    assert torch.equal(prediction.traj, predictor.predict(as_float32).traj)
    scene["nbrs"][first_neighbour(scene), 5, 1] = np.nan
    with pytest.raises(SceneError, match="^scene: nbrs: nan at neighbour cell"):
        predictor.predict(scene)


def test_a_slim_checkpoint_rebuilds_the_same_model(tmp_path):
    from gava_lab.runs import load_run, slim_checkpoint

    run_dir = tmp_path / "run"
    (run_dir / "checkpoints").mkdir(parents=True)
    cfg = compose("train", ["preprocessing/detection_area=cslstm", "model.net.d_model=16", f"paths.output_dir={run_dir}"])
    net = instantiate(cfg.model)
    save_config(cfg, run_dir)
    optimizer = torch.optim.Adam(net.parameters())
    full = {"state_dict": net.state_dict(), "optimizer_states": [optimizer.state_dict()], "epoch": 1, "global_step": 7,
            "loops": {"x": torch.zeros(10_000)}, "run_config": OmegaConf.to_container(cfg, resolve=True)}
    path = run_dir / "checkpoints" / "best.ckpt"
    torch.save(full, path)
    before = path.stat().st_size
    slim_checkpoint(path)
    assert path.stat().st_size < before
    slim = torch.load(path, map_location="cpu", weights_only=True)
    assert "optimizer_states" not in slim and "loops" not in slim and slim["global_step"] == 7
    model, _ = load_run(run_dir)
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), net.state_dict().values()))
