"""The live-scene builder (gava_lab.data.live): raw tracks at one time -> the model inputs of every
vehicle, equal bit for bit to what preprocessing and the DataModule build for the same samples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from gava_lab.data.batch import DEFAULT_FEATURES, STATE_FEATURES
from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.grid import DETECTION_AREAS
from gava_lab.data.live import SceneBuilder
from gava_lab.data.ngsim_format import FRAME_RATE_HZ
from gava_lab.data.pipeline import settings_from_config
from gava_lab.data.preprocess import build_store
from gava_lab.data.readers.ngsim import ngsim_to_tracks
from gava_lab.data.scene_checks import OPTIONAL_KEYS, SCENE_KEYS, SceneError
from gava_lab.data.settings import PreprocessSettings
from gava_lab.data.store import SPLITS, SampleStore
from gava_lab.data.synthetic import synthetic_ngsim

REPO = Path(__file__).resolve().parents[1]
COMMITTED_RUN = REPO / "results" / "table1_core" / "gava" / "seed1"
REAL_MINUTE = REPO.parent / "shared" / "data" / "ngsim-i80-first-minute" / "i80-0400-first-minute-interp10hz.txt"
INPUT_KEYS = (*SCENE_KEYS, *OPTIONAL_KEYS)


def live_tracks(tracks: pd.DataFrame) -> pd.DataFrame:
    """A track table in the builder's columns (time in seconds)."""
    out = tracks.rename(columns={"vehicle_id": "id"}).drop(columns=["frame", "recording"])
    out["time"] = tracks["frame"].to_numpy() / FRAME_RATE_HZ
    return out


def store_samples_equal_builder(store: SampleStore, tracks: pd.DataFrame, features, split: str = "test",
                                max_frames: int | None = None, seed: int = 0) -> tuple[int, int]:
    """Every sample of ``split`` at each of its frames (or ``max_frames`` drawn of them) built by
    the builder from ``tracks`` and compared key by key, bit for bit, with StoreBatches.

    The one difference allowed: a neighbour on the very edge of the detection area (its present
    dy within 1 mm of -reach_behind or +reach_ahead, i.e. exactly on it in the data's own units)
    that the builder keeps and the store left out. Preprocessing finds candidates with a sorted
    search over keys of the whole recording, whose float64 rounding (of ``rank * span + y``) can
    put a vehicle exactly on the edge outside where the comparison ``dy > -reach_behind`` puts it
    inside; the builder applies the comparison. Returns (samples compared, edge cells)."""
    dataset = StoreBatches(store, split, features)
    builder = SceneBuilder(settings_from_config(store.meta["settings"]), tuple(features))
    area = builder.settings.detection_area
    frames = np.asarray(store.sample_frame)[dataset.indices]
    vehicles = np.asarray(store.veh_id)[np.asarray(store.sample_vehicle)[dataset.indices]]
    chosen = np.unique(frames)
    if max_frames is not None and chosen.size > max_frames:
        chosen = np.sort(np.random.default_rng(seed).choice(chosen, max_frames, replace=False))
    split_code = SPLITS.index(split)
    restricted = store.meta["split"]["restrict_neighbours_to_split"]
    allowed = np.unique(np.asarray(store.veh_id)[np.asarray(store.veh_split) == split_code]) if restricted else None
    live = live_tracks(tracks)
    compared = edge_cells = 0
    for frame in chosen:
        positions = np.flatnonzero(frames == frame)
        scene = builder.build(live, frame / FRAME_RATE_HZ, ids=vehicles[positions], neighbour_ids=allowed)
        expected = dataset[positions]
        assert scene.ids.tolist() == vehicles[positions].tolist()
        got, want = scene.batch, expected
        for key in INPUT_KEYS:
            assert got[key].dtype == want[key].dtype and got[key].shape == want[key].shape, key
        differs = ((got["nbrs"] != want["nbrs"]).flatten(2).any(-1) | (got["nbrs_mask"] != want["nbrs_mask"]).any(-1)
                   | (got["nbrs_cell_mask"] != want["nbrs_cell_mask"])
                   | (got["nbrs_automation"] != want["nbrs_automation"]))  # (B, G)
        dy = got["nbrs"][..., -1, 1]
        on_edge = (((dy + area.reach_behind_m).abs() < 1e-3) | ((dy - area.reach_ahead_m).abs() < 1e-3)) \
            & got["nbrs_mask"][..., -1] & ~want["nbrs_mask"].any(-1)
        if (differs & ~on_edge).any():
            row, cell = (int(i) for i in torch.nonzero(differs & ~on_edge)[0])
            raise AssertionError(f"frame {frame}, vehicle {vehicles[positions][row]}: neighbour cell {cell} differs")
        for key in ("hist", "hist_mask", "speed", "automation"):
            if not torch.equal(got[key], want[key]):
                row = int(torch.nonzero((got[key] != want[key]).reshape(len(positions), -1).any(1))[0])
                raise AssertionError(f"frame {frame}, vehicle {vehicles[positions][row]}: {key} differs")
        edge_cells += int(differs.sum())
        # every other vehicle with a full history is a target too when no ids are given
        everyone = builder.build(live, frame / FRAME_RATE_HZ, neighbour_ids=allowed)
        assert set(vehicles[positions]) <= set(everyone.ids.tolist())
        compared += positions.size
    return compared, edge_cells


def synthetic_tracks(seed: int = 3, gaps: bool = True) -> pd.DataFrame:
    """A synthetic recording with overlapping vehicles (cells shared) and, with ``gaps``, missing
    frames in some tracks."""
    tracks = ngsim_to_tracks(synthetic_ngsim(n_vehicles=60, track_frames=200, seed=seed), recording=1)
    if gaps:
        rng = np.random.default_rng(seed)
        drop = rng.choice(len(tracks), 40, replace=False)
        tracks = tracks.drop(index=drop).reset_index(drop=True)
    return tracks


@pytest.mark.parametrize("area", ["wide", "cslstm"])
@pytest.mark.parametrize("split", ["vehicle_id", "test_only"])
def test_builder_equals_the_store_bit_for_bit_on_synthetic_tracks(area, split):
    tracks = synthetic_tracks()
    settings = PreprocessSettings.default(detection_area=DETECTION_AREAS[area], split=split)
    store = build_store(tracks, settings, progress=False)
    features = STATE_FEATURES if split == "test_only" else DEFAULT_FEATURES
    compared, edge_cells = store_samples_equal_builder(store, tracks, features, max_frames=40)
    assert compared > 200 and edge_cells == 0


def test_builder_takes_every_vehicle_with_a_full_history_and_refuses_others():
    tracks = live_tracks(synthetic_tracks(gaps=False))
    builder = SceneBuilder(PreprocessSettings.default(), DEFAULT_FEATURES)
    time = 12.0
    scene = builder.build(tracks, time)
    now = tracks[np.isclose(tracks["time"], time)]
    history = tracks[np.isclose(tracks["time"], time - 3.0)]
    assert scene.ids.tolist() == sorted(set(now["id"]) & set(history["id"]))
    assert scene.batch["hist"].shape == (len(scene.ids), 16, 4) and scene.batch["nbrs"].shape[1] == 190
    assert torch.equal(scene.batch["hist"][:, -1, :2], torch.zeros(len(scene.ids), 2))
    row = now.set_index("id").loc[scene.ids]
    np.testing.assert_array_equal(scene.origin, row[["x", "y"]].to_numpy())
    young = sorted(set(now["id"]) - set(history["id"]))
    with pytest.raises(SceneError, match=f"^scene: ids: vehicle {young[0]} has .* s of track; expected 3 s"):
        builder.build(tracks, time, ids=[young[0]])


BAD_TRACKS = {
    "missing lane": (lambda t: t.drop(columns=["lane"]), "tracks.lane: missing"),
    "NaN x": (lambda t: t.assign(x=np.where(np.arange(len(t)) == 5, np.nan, t["x"])), "tracks.x: nan in row 5"),
    "time off the grid": (lambda t: t.assign(time=t["time"] + 0.03), r"tracks.time: .* off the 10 Hz grid"),
    "fractional lane": (lambda t: t.assign(lane=t["lane"] + 0.5), r"tracks.lane: .*; expected whole numbers"),
    "speed in km/h": (lambda t: t.assign(speed=t["speed"] * 3.6 + 100), r"tracks.speed: .*expected speeds in \[0, 90\]"),
    "a row twice": (lambda t: pd.concat([t, t.iloc[[100]]]), "tracks.time: vehicle .* has two rows"),
    "UTM coordinates": (lambda t: t.assign(y=t["y"] + 4.2e6), r"tracks.y: .*; expected a local frame"),
    "negative id": (lambda t: t.assign(id=t["id"] - 1000), r"tracks.id: -\d+ in row 0; expected vehicle ids 0"),
}


@pytest.mark.parametrize("case", list(BAD_TRACKS))
def test_bad_tracks_are_refused_in_one_line_naming_the_column(case):
    change, message = BAD_TRACKS[case]
    tracks = live_tracks(synthetic_tracks(gaps=False))
    builder = SceneBuilder(PreprocessSettings.default(), DEFAULT_FEATURES)
    builder.build(tracks, 12.0)
    with pytest.raises(SceneError, match=f"^scene: {message}") as refused:
        builder.build(change(tracks), 12.0)
    assert "\n" not in str(refused.value)


@pytest.mark.slow
@pytest.mark.skipif(not REAL_MINUTE.is_file(), reason="no ../shared/data/ngsim-i80-first-minute/ next to the repository")
def test_builder_equals_the_store_on_the_real_ngsim_minute():
    from gava_lab.data.readers.ngsim import NGSIMSource

    tracks = NGSIMSource([str(REAL_MINUTE)]).read()
    settings = PreprocessSettings.default(split="test_only")
    store = build_store(tracks, settings, progress=False)
    compared, edge_cells = store_samples_equal_builder(store, tracks, DEFAULT_FEATURES)
    assert compared == store.num_samples > 10_000
    assert edge_cells <= compared // 1000, f"{edge_cells} neighbours on the area's edge in {compared} samples"
    print(f"real NGSIM minute: {compared} samples equal bit for bit; {edge_cells} neighbour(s) on the area's edge")


@pytest.mark.slow
def test_builder_equals_the_default_data_store_on_its_test_split():
    """At least 1,000 test samples of the default data (the committed GAVA run's store), from the
    raw simulated rows the store was built from."""
    from gava_lab.data.readers.ngsim import NGSIMSource
    from gava_lab.runs import RunDir

    store_dir = RunDir(COMMITTED_RUN).store_dir if COMMITTED_RUN.is_dir() else None
    if store_dir is None:
        pytest.skip("the default data's store is not built here (gava-lab preprocess)")
    store = SampleStore.load(store_dir)
    raw = store_dir.parent.parent / "sumo" / store.meta["inputs"][0]["file"]
    if not raw.is_file():
        pytest.skip(f"the default data's raw rows ({raw.name}) are not here (gava-lab simulate)")
    tracks = NGSIMSource([str(raw)]).read()
    compared, edge_cells = store_samples_equal_builder(store, tracks, DEFAULT_FEATURES, max_frames=25)
    assert compared >= 1000 and edge_cells <= compared // 1000, (compared, edge_cells)
    print(f"default data, test split: {compared} samples equal bit for bit; {edge_cells} neighbour(s) on the edge")
