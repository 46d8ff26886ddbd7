"""The planner-in-the-loop predict path (gava_lab.predict): a run directory in, modes out."""

from __future__ import annotations

import pytest
import torch
from hydra.utils import instantiate
from omegaconf import OmegaConf

from gava_lab.config import compose
from gava_lab.predict import SCENE_KEYS, Predictor
from gava_lab.runs import BEST_CHECKPOINT, CHECKPOINT_DIR, save_config
from helpers import synthetic_batch


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory as training leaves it (config.yaml + checkpoints/best.ckpt), untrained."""
    run = tmp_path_factory.mktemp("run")
    cfg = compose("train", overrides=["preprocessing/detection_area=cslstm", "paths.output_dir=" + str(run)])
    torch.manual_seed(0)
    model = instantiate(cfg.model)
    save_config(cfg, run)
    (run / CHECKPOINT_DIR).mkdir()
    torch.save({"state_dict": model.state_dict()}, run / CHECKPOINT_DIR / BEST_CHECKPOINT)
    return run


def test_predict_one_scene_equals_the_model_on_the_batch(run_dir):
    predictor = Predictor.from_run(run_dir)
    batch = synthetic_batch(4, seed=1)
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
    as_numpy = {k: batch[k].numpy() for k in SCENE_KEYS}
    torch.testing.assert_close(predictor.predict(as_numpy).traj, predictor.predict(batch).traj)


def test_predict_names_a_missing_key(run_dir):
    predictor = Predictor.from_run(run_dir)
    scene = {k: v[0] for k, v in synthetic_batch(1).items() if k != "nbrs_cell_mask"}
    with pytest.raises(KeyError, match="nbrs_cell_mask"):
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
