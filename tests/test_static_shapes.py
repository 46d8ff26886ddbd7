"""The static-shape inference path (gava_lab.models.static) of every network of the contract gives
the training path's outputs, on scenes covering every neighbour count from 0 to the most there
is, and ``torch.export`` takes it with a dynamic batch dimension."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from hydra.utils import instantiate

from gava_lab.config import compose
from gava_lab.data.batch import neighbours_present
from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.grid import DETECTION_AREAS
from gava_lab.data.preprocess import build_store
from gava_lab.data.readers.ngsim import ngsim_to_tracks
from gava_lab.data.settings import PreprocessSettings
from gava_lab.data.store import SPLITS, SampleStore
from gava_lab.data.synthetic import synthetic_ngsim
from gava_lab.models.static import neighbour_capacity, static_shapes

REPO = Path(__file__).resolve().parents[1]
# every network of the contract, small where the width does not change the code path
NETWORKS = {
    "GAVA": ("table1_gava", ["model.net.d_model=16"]),
    "GAVA (-VM)": ("table2_no_vm", ["model.net.d_model=16"]),
    "GAVA (+NVM)": ("table2_nvm", ["model.net.d_model=16"]),
    "GAVA (-IaM)": ("table2_no_iam", ["model.net.d_model=16"]),
    "GAVA (-pairwise)": ("table2_no_pairwise", ["model.net.d_model=16"]),
    "GAVA (learned VM)": ("table2_learned_vm", ["model.net.d_model=16"]),
    "GAVA (cell adjacency, automation)": ("table1_gava", ["model.net.d_model=16", "model.net.interaction.adjacency=cell",
                                                         "model.net.context.n_automation_types=3"]),
    "STDAN": ("table1_stdan", ["model.net.d_model=16", "model.net.n_automation_types=3"]),
    "CS-LSTM": ("table1_cslstm", []),
    "CS-LSTM(M)": ("table1_cslstm_m", []),
    "S-LSTM": ("table1_slstm", []),
}
# |static - training| <= ATOL + RTOL |training|: float32 rounding of the same arithmetic in
# another order (1 ulp of a 100 m mean is 8e-6 m)
RTOL = ATOL = 1e-5


def build_network(name: str, area: str, seed: int = 0) -> tuple[torch.nn.Module, list[str]]:
    """The run's LightningModule of ``name`` (untrained, seeded) in eval mode, and its features."""
    experiment, overrides = NETWORKS[name]
    cfg = compose("train", [f"experiment={experiment}", f"preprocessing/detection_area={area}", *overrides])
    torch.manual_seed(seed)
    return instantiate(cfg.model).eval(), list(cfg.data.features)


def neighbour_counts(store: SampleStore, split: str = "test") -> tuple[np.ndarray, np.ndarray]:
    """(samples of ``split``, their count of neighbours present with a full history): the cells
    ``neighbours_present`` sets, from the store's grid and track lengths (tracks have no gaps)."""
    indices = np.flatnonzero(np.asarray(store.sample_split()) == SPLITS.index(split))
    grid = np.asarray(store.sample_grid[indices], dtype=np.int64)
    v = np.maximum(grid, 0)
    frame = np.asarray(store.sample_frame)[indices][:, None]
    first = np.asarray(store.veh_first_frame)[v]
    t_h = store.meta["settings"]["t_h"]
    present = (grid >= 0) & (frame - t_h >= first) & (frame < first + np.asarray(store.veh_num_frames)[v])
    if store.meta["split"]["restrict_neighbours_to_split"]:
        present &= np.asarray(store.veh_split)[v] == SPLITS.index(split)
    return indices, present.sum(1)


def spread_batch(store: SampleStore, features, per_count: int = 1) -> tuple[dict, np.ndarray]:
    """Test scenes with every neighbour count from 0 to the split's largest (``per_count`` of each
    count that exists), and the counts."""
    dataset = StoreBatches(store, "test", features)
    indices, counts = neighbour_counts(store)
    position = {int(i): p for p, i in enumerate(dataset.indices)}
    chosen = np.concatenate([np.flatnonzero(counts == c)[:per_count] for c in range(int(counts.max()) + 1)])
    batch = dataset[[position[int(i)] for i in indices[chosen]]]
    assert neighbours_present(batch).sum(1).tolist() == counts[chosen].tolist()
    return batch, counts[chosen]


def static_outputs(model: torch.nn.Module, batch: dict, capacity: int | None = None, chunk: int = 8) -> dict:
    """The static path's outputs on ``batch``, ``chunk`` scenes at a time (the wide area's dense
    pairs are large), the model left on the training path."""
    static_shapes(model, capacity)
    try:
        with torch.inference_mode():
            parts = [model({k: v[i:i + chunk] for k, v in batch.items()}) for i in range(0, len(batch["hist"]), chunk)]
    finally:
        static_shapes(model, enabled=False)
    return {k: torch.cat([p[k] for p in parts]) for k in parts[0]}


def assert_static_equals_training(model: torch.nn.Module, batch: dict, capacity: int | None = None) -> None:
    with torch.inference_mode():
        expected = model(batch)
    got = static_outputs(model, batch, capacity)
    for key in expected:
        torch.testing.assert_close(got[key], expected[key], rtol=RTOL, atol=ATOL, msg=lambda m: f"{key}: {m}")


@pytest.fixture(scope="module")
def synthetic_store():
    """A synthetic recording preprocessed with every vehicle in test: scenes from 0 neighbours to
    the most the recording has."""
    tracks = ngsim_to_tracks(synthetic_ngsim(n_vehicles=120, track_frames=200, seed=5), recording=1)
    return {area: build_store(tracks, PreprocessSettings.default(detection_area=DETECTION_AREAS[area],
                                                                split="test_only"), progress=False)
            for area in ("wide", "cslstm")}


@pytest.mark.parametrize("area", ["wide", "cslstm"])
@pytest.mark.parametrize("name", list(NETWORKS))
def test_the_static_path_equals_the_training_path_over_every_neighbour_count(synthetic_store, name, area):
    model, features = build_network(name, area)
    batch, counts = spread_batch(synthetic_store[area], features, per_count=3)
    assert counts.min() == 0 and counts.max() >= (12 if area == "wide" else 5)
    assert len(counts) > 32  # GAVA's training path groups scenes beyond 32: that path is compared too
    assert_static_equals_training(model, batch)
    assert model.net.node_capacity is None  # back on the training path


def test_a_capacity_keeps_the_scenes_it_holds_and_says_what_it_holds(synthetic_store):
    model, features = build_network("GAVA", "wide")
    batch, counts = spread_batch(synthetic_store["wide"], features)
    fits = torch.from_numpy(counts <= 6)
    assert_static_equals_training(model, {k: v[fits] for k, v in batch.items()}, capacity=6)
    assert neighbour_capacity(static_shapes(model, 6)) == 6
    assert neighbour_capacity(static_shapes(model)) == DETECTION_AREAS["wide"].n_cells
    with pytest.raises(ValueError, match=r"^capacity: expected 0 \.\. 190 neighbour slots"):
        static_shapes(model, 191)
    model.train()
    with pytest.raises(ValueError, match="static-shape path .* is for inference"):
        model.net.node_capacity = 6
        model(batch)


@pytest.mark.parametrize("name", ["GAVA", "STDAN", "CS-LSTM"])
def test_torch_export_takes_the_static_path_with_a_dynamic_batch(synthetic_store, name):
    from gava_lab.export import export_program, model_inputs

    model, features = build_network(name, "cslstm")
    batch, _ = spread_batch(synthetic_store["cslstm"], features)
    with torch.inference_mode():
        expected = model(batch)  # the training path
    program = export_program(static_shapes(model), {k: v[:3] for k, v in batch.items()})
    exported, inputs = program.module(), model_inputs(model)
    for b in (1, 5, len(batch["hist"])):
        with torch.no_grad():
            got = exported(*(batch[k][:b] for k in inputs))
        for key, value in zip(("traj", "lat_prob", "lon_prob"), got):
            torch.testing.assert_close(value, expected[key][:b], rtol=RTOL, atol=ATOL)


COMMITTED = {  # committed checkpoints of the default data's and the imperfect scenario's campaigns
    "GAVA": REPO / "results" / "table1_core" / "gava" / "seed1",
    "GAVA (-VM)": REPO / "results" / "imperfect" / "no_vm" / "seed1",
    "STDAN": REPO / "results" / "imperfect" / "stdan" / "seed1",
}


@pytest.mark.slow
def test_the_static_path_equals_the_training_path_on_real_test_scenes():
    """The committed runs' weights (and CS-LSTM, S-LSTM untrained) on test scenes of the default
    data with every neighbour count from 0 to the split's largest, at every cell's capacity."""
    from gava_lab.runs import RunDir, load_run

    run = COMMITTED["GAVA"]
    store_dir = RunDir(run).store_dir if run.is_dir() else None
    if store_dir is None:
        pytest.skip("the default data's store is not built here (gava-lab preprocess)")
    store = SampleStore.load(store_dir)
    batch, counts = spread_batch(store, ["x", "y", "speed", "accel"])
    assert counts.min() == 0 and counts.max() >= 25
    models = {name: load_run(path)[0] for name, path in COMMITTED.items() if (path / "checkpoints").is_dir()}
    models.update({name: build_network(name, "wide")[0] for name in ("CS-LSTM", "CS-LSTM(M)", "S-LSTM")})
    for name, model in models.items():
        assert_static_equals_training(model, batch)
