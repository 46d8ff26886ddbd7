"""``gava-lab export`` and the ONNX backend: every model of the contract exports, runs under ONNX
Runtime within 1e-4 of torch, and the Predictor takes it (from_run(backend="onnx"), from_onnx)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from gava_lab.data.batch import neighbours_present
from gava_lab.data.ngsim_format import FRAME_RATE_HZ
from gava_lab.data.readers.ngsim import ngsim_to_tracks
from gava_lab.data.synthetic import synthetic_ngsim
from gava_lab.export import MODEL_FILE, RECORD_FILE, TOLERANCE_M, check_scenes, export_onnx, read_record
from gava_lab.predict import Predictor, SceneError
from gava_lab.runs import BEST_CHECKPOINT, CHECKPOINT_DIR
from helpers import run_cli, untrained_run

pytest.importorskip("onnxruntime", reason="onnxruntime is the deploy extra (pip install -e '.[deploy]')")

REPO = Path(__file__).resolve().parents[1]
COMMITTED_RUN = REPO / "results" / "table1_core" / "gava" / "seed1"
SMALL = ["model.net.d_model=16"]
TABLE1 = {"GAVA": ("table1_gava", SMALL), "STDAN": ("table1_stdan", [*SMALL, "model.net.n_automation_types=3"]),
          "CS-LSTM": ("table1_cslstm", []), "CS-LSTM(M)": ("table1_cslstm_m", []), "S-LSTM": ("table1_slstm", []),
          "Constant velocity": ("table1_gava", ["model=constant_velocity"])}
VARIANTS = {"GAVA (-VM)": ("table2_no_vm", SMALL), "GAVA (+NVM)": ("table2_nvm", SMALL),
            "GAVA (-IaM)": ("table2_no_iam", SMALL), "GAVA (-pairwise)": ("table2_no_pairwise", SMALL),
            "GAVA (learned VM)": ("table2_learned_vm", SMALL),
            "GAVA (automation)": ("table1_gava", [*SMALL, "model.net.context.n_automation_types=3"])}


def make_run(root: Path, experiment: str, overrides, area: str = "cslstm") -> Path:
    """A run directory as training leaves it (config.yaml + checkpoints/best.ckpt), untrained."""
    run = root / "_".join([experiment, *(o.replace("=", "-").replace(".", "-") for o in overrides)])
    return untrained_run(run, [f"experiment={experiment}", f"preprocessing/detection_area={area}", *overrides])


def assert_onnx_equals_torch(run: Path, onnx_path: Path) -> dict:
    """ONNX Runtime against the run's torch model (training path) on the export's check scenes
    and on a batch of one; returns the record."""
    record = read_record(onnx_path)
    torch_predictor, onnx_predictor = Predictor.from_run(run), Predictor.from_onnx(onnx_path, threads=1)
    batch, _ = check_scenes(_config(run), None)
    for rows in (slice(None), slice(0, 1)):
        part = {k: v[rows] for k, v in batch.items()}
        with torch.inference_mode():
            expected = torch_predictor.model(part)
        got = onnx_predictor.model(part)
        for key in expected:
            assert got[key].shape == expected[key].shape
            difference = float((got[key] - expected[key]).abs().max())
            assert difference <= TOLERANCE_M, f"{key}: ONNX Runtime {difference:.2e} from torch"
    return record


def _config(run: Path) -> dict:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(run / "config.yaml"), resolve=True)


class EdgeOperators(torch.nn.Module):
    """The operators :data:`gava_lab.export.ONNX_DECOMPOSITIONS` rewrites, as the models use them."""

    def forward(self, x, y, mask):
        positions = torch.stack([x, y], -1)
        return (torch.rad2deg(torch.atan2(x.abs(), y)), torch.atan2(y, x), torch.hypot(x, y),
                torch.cdist(positions, positions, compute_mode="donot_use_mm_for_euclid_dist"),
                mask.long().flip(-1).cumprod(-1).sum(-1))


def test_the_rewritten_operators_give_torch_s_values_under_onnx_runtime(tmp_path):
    """Bearings of neighbours straight behind (x exactly 0, y < 0: 180 degrees, not -180), signed
    zeros, distances, and the trailing count of valid steps."""
    import onnxruntime

    from gava_lab.export import write_onnx

    values = torch.tensor([0.0, -0.0, 1.0, -1.0, 2.5, -30.0, 1e-20, 7.0])
    x, y = (v.reshape(1, -1) for v in torch.meshgrid(values, values, indexing="ij"))
    mask = torch.rand(1, x.shape[1], generator=torch.Generator().manual_seed(0)) > 0.3
    args = (x.repeat(2, 1), y.repeat(2, 1), mask.repeat(2, 1))
    batch = torch.export.Dim("batch", min=1, max=64)
    program = torch.export.export(EdgeOperators(), args, dynamic_shapes=({0: batch}, {0: batch}, {0: batch}))
    names = ("bearing", "angle", "distance", "pairwise", "trailing")
    write_onnx(program, ["x", "y", "mask"], tmp_path / "ops.onnx", names)
    session = onnxruntime.InferenceSession(str(tmp_path / "ops.onnx"), providers=["CPUExecutionProvider"])
    got = session.run(None, {"x": x.numpy(), "y": y.numpy(), "mask": mask.numpy()})
    for name, value, expected in zip(names, got, EdgeOperators()(x, y, mask)):
        torch.testing.assert_close(torch.from_numpy(value), expected, rtol=1e-6, atol=1e-5, msg=name)
        if name == "bearing":
            assert torch.equal(torch.from_numpy(value) > 90, expected > 90)  # behind stays behind


@pytest.mark.parametrize("name", list(TABLE1))
def test_every_table1_model_exports_and_runs_under_onnx_runtime_within_1e4(tmp_path, name):
    run = make_run(tmp_path, *TABLE1[name])
    path = export_onnx(run, tmp_path / "out")
    assert path == tmp_path / "out" / MODEL_FILE and (tmp_path / "out" / RECORD_FILE).is_file()
    record = assert_onnx_equals_torch(run, path)
    assert record["checked"]["max_abs_difference"] <= TOLERANCE_M and record["checked"]["scenes"] > 10
    inputs = [i["name"] for i in record["inputs"]]
    assert inputs[:6] == ["hist", "hist_mask", "nbrs", "nbrs_mask", "nbrs_cell_mask", "speed"]
    assert ("automation" in inputs) == (name == "STDAN")
    # constant velocity reads no neighbour: no slots to fill (and none to overflow)
    assert record["capacity"] == (None if name == "Constant velocity" else 39)
    assert record["detection_area"]["name"] == "cslstm"
    assert record["outputs"][0] == {"name": "traj", "shape": ["batch", 6, 25, 5], "dtype": "float32"}
    assert record["run"]["dir"] == run.name and record["run"]["checkpoint"] == "checkpoints/best.ckpt"
    assert not list(tmp_path.glob(".*tmp-*")), "a temporary directory was left behind"


@pytest.mark.slow
@pytest.mark.parametrize("name", list(VARIANTS))
def test_every_gava_variant_exports_by_config(tmp_path, name):
    run = make_run(tmp_path, *VARIANTS[name])
    assert_onnx_equals_torch(run, export_onnx(run, tmp_path / "out"))


@pytest.fixture(scope="module")
def exported_run(tmp_path_factory):
    """An untrained CS-LSTM run (the quickest export) exported into its own export/ folder."""
    run = make_run(tmp_path_factory.mktemp("runs"), "table1_cslstm", [], area="wide")
    export_onnx(run)
    return run


def synthetic_live_tracks():
    tracks = ngsim_to_tracks(synthetic_ngsim(n_vehicles=60, track_frames=200, seed=3), recording=1)
    out = tracks.rename(columns={"vehicle_id": "id"}).drop(columns=["frame", "recording"])
    out["time"] = tracks["frame"].to_numpy() / FRAME_RATE_HZ
    return out


def test_both_backends_predict_every_vehicle_of_a_live_scene_in_world_coordinates(exported_run):
    tracks = synthetic_live_tracks()
    time = 15.0
    by_torch = Predictor.from_run(exported_run).predict_scene(tracks, time)
    by_onnx = Predictor.from_run(exported_run, backend="onnx").predict_scene(tracks, time)
    assert len(by_torch) > 10 and by_torch.ids.tolist() == by_onnx.ids.tolist()
    assert (by_torch.traj - by_onnx.traj).abs().max() <= TOLERANCE_M
    # one vehicle's means: its one-scene prediction (relative to its present) plus its position then
    predictor = Predictor.from_run(exported_run)
    scene = predictor.builder.build(tracks, time)
    vehicle = int(scene.ids[3])
    relative = predictor.predict({k: v[3] for k, v in scene.batch.items()})
    position = np.array(tracks[np.isclose(tracks["time"], time)].set_index("id").loc[vehicle, ["x", "y"]], dtype=float)
    one = by_torch.vehicle(vehicle)
    torch.testing.assert_close(one.traj[..., :2], relative.traj[..., :2].double() + torch.from_numpy(position))
    torch.testing.assert_close(one.mode_prob.sum(), torch.tensor(1.0))
    with pytest.raises(KeyError, match="no target"):
        by_torch.vehicle(-5)


def test_the_onnx_predictor_takes_scenes_like_the_torch_one(exported_run):
    from gava_lab.export import OnnxNetwork
    from gava_lab.predict import SCENE_KEYS

    onnx_predictor = Predictor.from_onnx(exported_run / "export" / MODEL_FILE)
    assert isinstance(onnx_predictor.model, OnnxNetwork) and onnx_predictor.spec.grid_cells == 190
    torch_predictor = Predictor.from_run(exported_run)
    scene_batch = onnx_predictor.builder.build(synthetic_live_tracks(), 15.0).batch
    scene = {k: scene_batch[k][0].numpy().astype(np.float64) if scene_batch[k].is_floating_point()
             else scene_batch[k][0].numpy() for k in SCENE_KEYS}
    a, b = onnx_predictor.predict(scene), torch_predictor.predict(scene)
    assert (a.traj - b.traj).abs().max() <= TOLERANCE_M and (a.mode_prob - b.mode_prob).abs().max() <= TOLERANCE_M
    scene["speed"] = np.float64(-3.0)
    with pytest.raises(SceneError, match="^scene: speed: -3"):
        onnx_predictor.predict(scene)


def test_a_stale_or_altered_export_is_refused(exported_run, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(exported_run, run)
    state = torch.load(run / CHECKPOINT_DIR / BEST_CHECKPOINT, weights_only=True)
    state["state_dict"] = {k: v + 1 if v.is_floating_point() else v for k, v in state["state_dict"].items()}
    torch.save(state, run / CHECKPOINT_DIR / BEST_CHECKPOINT)
    with pytest.raises(ValueError, match="exported from other weights than the run's best checkpoint"):
        Predictor.from_run(run, backend="onnx")
    (run / "export" / MODEL_FILE).write_bytes((exported_run / "export" / MODEL_FILE).read_bytes()[:-10])
    with pytest.raises(ValueError, match="its SHA-256 is not the one model.json records"):
        Predictor.from_onnx(run / "export" / MODEL_FILE)
    shutil.rmtree(run / "export")
    with pytest.raises(FileNotFoundError, match="no export of this run; expected the file gava-lab export"):
        Predictor.from_run(run, backend="onnx")
    with pytest.raises(ValueError, match="backend: 'tensorrt'"):
        Predictor.from_run(run, backend="tensorrt")


def test_a_capacity_below_the_cells_refuses_scenes_with_more_neighbours(exported_run, tmp_path):
    run = make_run(tmp_path, "table1_cslstm", [])
    path = export_onnx(run, tmp_path / "out", capacity=3)
    predictor = Predictor.from_onnx(path)
    assert predictor.capacity == 3 and read_record(path)["capacity"] == 3
    assert read_record(exported_run / "export" / MODEL_FILE)["run"]["dir"] == ".."
    static = Predictor.from_run(run, static=True, capacity=3)
    batch, _ = check_scenes(_config(run), None)
    counts = neighbours_present(batch).sum(1)
    crowded = int(torch.nonzero(counts > 3)[0])
    for p in (predictor, static):
        with pytest.raises(SceneError, match=r"^scene: nbrs_cell_mask: \d+ neighbours present; expected at most 3"):
            p.predict({k: v[crowded] for k, v in batch.items()})
    light = int(torch.nonzero(counts <= 3)[0])
    scene = {k: v[light] for k, v in batch.items()}
    assert (predictor.predict(scene).traj - Predictor.from_run(run).predict(scene).traj).abs().max() <= TOLERANCE_M


def test_capacity_tiers_run_each_scene_on_the_smallest_tier_that_holds_it(tmp_path, monkeypatch):
    from gava_lab.export import OnnxNetwork, TieredNetwork

    run = make_run(tmp_path, "table1_cslstm", [])
    path = export_onnx(run, tmp_path / "out", capacity=[3, 1, 5])
    record = read_record(path)
    assert [(t["capacity"], t["file"]) for t in record["tiers"]] == [(1, "model-1.onnx"), (3, "model-3.onnx"),
                                                                       (5, MODEL_FILE)]
    assert record["capacity"] == 5 and all(t["checked"]["max_abs_difference"] <= TOLERANCE_M for t in record["tiers"])
    predictor = Predictor.from_onnx(path, threads=1)
    assert isinstance(predictor.model, TieredNetwork) and predictor.capacity == 5
    batch, _ = check_scenes(_config(run), None)
    counts = neighbours_present(batch).sum(1)
    held = counts <= 5
    assert all(bool(((counts >= low) & (counts <= high)).any()) for low, high in ((0, 1), (2, 3), (4, 5), (6, 190))), \
        "the check scenes span every tier and beyond"
    # which tier ran each row: the rows each network was called on, by their neighbour counts
    calls = []
    original = OnnxNetwork.__call__
    monkeypatch.setattr(OnnxNetwork, "__call__", lambda self, b: calls.append(
        (self.path.name, neighbours_present(b).sum(1).tolist())) or original(self, b))
    part = {k: v[held] for k, v in batch.items()}
    got = predictor.model(part)
    for name, seen in calls:
        low, high = {"model-1.onnx": (0, 1), "model-3.onnx": (2, 3), MODEL_FILE: (4, 5)}[name]
        assert all(low <= c <= high for c in seen), (name, seen)
    assert sum(len(seen) for _, seen in calls) == int(held.sum()) and len(calls) == 3
    with torch.inference_mode():
        expected = Predictor.from_run(run).model(part)
    for key in expected:
        assert float((got[key] - expected[key]).abs().max()) <= TOLERANCE_M, key
    crowded = int(torch.nonzero(~held)[0])
    with pytest.raises(SceneError, match=r"neighbours present; expected at most 5"):
        predictor.predict({k: v[crowded] for k, v in batch.items()})
    with pytest.raises(ValueError, match=r"a scene with \d+ neighbours present; expected at most 5"):
        predictor.model({k: v[crowded:crowded + 1] for k, v in batch.items()})
    (tmp_path / "out" / "model-1.onnx").write_bytes(b"altered")
    with pytest.raises(ValueError, match="model-1.onnx: its SHA-256 is not the one model.json records"):
        Predictor.from_onnx(path)


def test_a_failed_export_leaves_the_previous_one_and_nothing_half_written(exported_run, tmp_path, monkeypatch):
    import shutil

    import gava_lab.export

    run = tmp_path / "run"
    shutil.copytree(exported_run, run)
    before = (run / "export" / MODEL_FILE).read_bytes()

    def killed_half_way(program, inputs, path):
        path.write_bytes(b"half an ONNX file")
        raise KeyboardInterrupt

    monkeypatch.setattr(gava_lab.export, "write_onnx", killed_half_way)
    with pytest.raises(KeyboardInterrupt):
        export_onnx(run)
    assert (run / "export" / MODEL_FILE).read_bytes() == before
    assert read_record(run / "export" / MODEL_FILE)["file"] == MODEL_FILE
    assert sorted(p.name for p in run.iterdir()) == ["checkpoints", "config.yaml", "export"]  # no temporary left
    with pytest.raises(ValueError, match=r"^out_dir: .* holds \['checkpoints', 'config.yaml', 'export'\]; expected a new"):
        export_onnx(run, out_dir=run)  # never replaces a folder of other files
    assert sorted(p.name for p in run.iterdir()) == ["checkpoints", "config.yaml", "export"]


def test_the_export_command(tmp_path):
    run = make_run(tmp_path, "table1_slstm", [])
    result = run_cli("export", f"run_dir={run}", "format=onnx", f"out_dir={tmp_path / 'out'}", check=True)
    assert "model.onnx" in result.stdout and "ONNX Runtime within" in result.stdout
    assert read_record(tmp_path / "out" / MODEL_FILE)["model"]["name"] == "S-LSTM"
    for args, message in (((f"run_dir={run}", "format=tflite"), "format: 'tflite'; expected one of ['onnx']"),
                          (("format=onnx",), "run_dir: missing"),
                          ((f"run_dir={run}", "capacity=many"), "capacity: 'many'; expected a number"),
                          ((f"run_dir={run}", "capacity=8,x"), "capacity: '8,x'; expected a number"),
                          ((f"run_dir={run}", "--fast"), "--fast: expected one of run_dir=..."),
                          ((f"run_dir={tmp_path / 'nowhere'}",), "does not exist")):
        failed = run_cli("export", *args)
        assert failed.returncode == 1, args
        assert failed.stderr.strip().count("\n") == 0 and message in failed.stderr, failed.stderr


@pytest.mark.slow
@pytest.mark.skipif(not (COMMITTED_RUN / CHECKPOINT_DIR / BEST_CHECKPOINT).is_file(), reason="no committed GAVA run")
def test_the_committed_gava_run_exports_on_the_wide_area(tmp_path):
    """The campaign's GAVA (wide area, 190 cells): exported (to a temporary folder, the committed
    run is left as it is) and within 1e-4 of torch on test scenes of its own store when that is
    here (else on synthetic ones)."""
    before = sorted(p.name for p in COMMITTED_RUN.iterdir())
    path = export_onnx(COMMITTED_RUN, tmp_path / "gava", scenes=16)
    record = read_record(path)
    assert record["capacity"] == 190 and record["checked"]["max_abs_difference"] <= TOLERANCE_M
    assert record["model"] == {"name": "GAVA", "experiment": "table1_gava"}
    assert sorted(p.name for p in COMMITTED_RUN.iterdir()) == before
