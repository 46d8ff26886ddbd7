"""highD reader: exact conversion of generated highD-layout recordings (never real highD rows).

The fixtures are built in highD's image coordinates (bounding-box corner, x to the right, y
downwards, upper carriageway driving leftwards) from a description in road terms (distance
travelled, lane counted from the median), so the tests check the reader against geometry, not
against its own formulas.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from gava_lab.data.errors import DataFormatError
from gava_lab.data.ngsim_format import METRES_PER_FOOT
from gava_lab.data.grid import CSLSTM_AREA
from gava_lab.data.preprocess import PreprocessSettings, build_store
from gava_lab.data.readers.highd import (
    RECORDING_META_COLUMNS,
    TRACKS_COLUMNS,
    TRACKS_META_COLUMNS,
    HighDSource,
    find_recordings,
    highd_file_and_direction,
    highd_recording,
)
from gava_lab.data.synthetic import write_highd_recording

UPPER = [2.0, 5.75, 9.5, 13.25]  # three upper lanes (driving leftwards), median side last
LOWER = [16.0, 19.75, 23.5, 27.25]  # three lower lanes (driving rightwards), median side first
LANE_WIDTH = 3.75
LENGTH, WIDTH = 4.5, 1.8
X_IMAGE_END = 420.0
FT = 1 / METRES_PER_FOOT


def lateral_from_median(direction, lane):
    """Distance of a lane centre from the median-side edge (lane 1 = next to the median)."""
    return (lane - 0.5) * LANE_WIDTH


def image_centre_y(direction, lateral):
    return LOWER[0] + lateral if direction == 2 else UPPER[-1] - lateral


def highd_lane_id(centre_y):
    """highD's laneId: lanes counted from the top of the image over both carriageways."""
    return 1 + np.searchsorted(np.array(UPPER + LOWER), centre_y)


def vehicle(vid, direction, s0, speed, lane_from, lane_to=None, t_change=None, accel=0.0, frames=None):
    """highD rows of one vehicle: s = distance travelled (front bumper), lateral lane change
    over 2 s centred on ``t_change`` (cosine profile)."""
    frames = np.arange(1, 351) if frames is None else frames
    t = frames / 25.0
    s = s0 + speed * t + 0.5 * accel * t**2
    v = speed + accel * t
    lat0 = lateral_from_median(direction, lane_from)
    if lane_to is None:
        lateral, d_lateral = np.full(t.shape, lat0), np.zeros(t.shape)
    else:
        span = lateral_from_median(direction, lane_to) - lat0
        p = np.clip((t - t_change + 1.0) / 2.0, 0, 1)
        lateral = lat0 + span * (0.5 - 0.5 * np.cos(np.pi * p))
        d_lateral = np.where((p > 0) & (p < 1), span * 0.5 * np.pi * np.sin(np.pi * p) / 2.0, 0.0)
    centre = image_centre_y(direction, lateral)
    sign = 1.0 if direction == 2 else -1.0
    front_x = s if direction == 2 else X_IMAGE_END - s
    return pd.DataFrame(
        {
            "frame": frames,
            "id": vid,
            "x": front_x - LENGTH if direction == 2 else front_x,
            "y": centre - WIDTH / 2,
            "width": LENGTH,
            "height": WIDTH,
            "xVelocity": sign * v,
            "yVelocity": d_lateral if direction == 2 else -d_lateral,
            "xAcceleration": sign * accel,
            "yAcceleration": 0.0,
            "laneId": highd_lane_id(centre),
        }
    )


def write(tmp_path, rows, classes, file_id=1, **kw):
    return write_highd_recording(tmp_path, file_id, pd.concat(rows, ignore_index=True), classes, UPPER, LOWER, **kw)


# Scenario with lane changes in both directions; distances are exact multiples of 15 ft.
S0 = X_IMAGE_END - 30 * 0.3048 - 350 / 25 * 25.0  # B (30 ft ahead of A) reaches x = 420 at the end
SCENARIO = {
    # lower carriageway (drivingDirection 2, recording 2): A changes left (towards the median)
    1: dict(direction=2, s0=S0, lane_from=2, lane_to=1, t_change=7.05),  # A
    2: dict(direction=2, s0=S0 + 30 * 0.3048, lane_from=1),  # B: left lane, 30 ft ahead
    3: dict(direction=2, s0=S0 - 45 * 0.3048, lane_from=3),  # C: right lane, 45 ft behind
    4: dict(direction=2, s0=S0 - 60 * 0.3048, lane_from=2),  # D: own lane, 60 ft behind
    # upper carriageway (drivingDirection 1, recording 1): E changes right; E is 20 ft ahead of A
    5: dict(direction=1, s0=S0 + 20 * 0.3048, lane_from=2, lane_to=3, t_change=11.05),  # E
    6: dict(direction=1, s0=S0 + (20 - 30) * 0.3048, lane_from=3),  # F: 30 ft behind E
    7: dict(direction=1, s0=S0 + (20 + 45) * 0.3048, lane_from=1),  # G: 45 ft ahead of E
}
CLASSES = {1: "Car", 2: "Truck", 3: "Car", 4: "Car", 5: "Car", 6: "Truck", 7: "Car"}


@pytest.fixture()
def scenario(tmp_path):
    rows = [vehicle(vid, speed=25.0, **spec) for vid, spec in SCENARIO.items()]
    return write(tmp_path, rows, CLASSES)


def test_layout_written_is_highd(scenario):
    assert tuple(pd.read_csv(scenario.recording_meta).columns) == RECORDING_META_COLUMNS
    assert tuple(pd.read_csv(scenario.tracks_meta).columns) == TRACKS_META_COLUMNS
    assert tuple(pd.read_csv(scenario.tracks).columns) == TRACKS_COLUMNS
    meta = pd.read_csv(scenario.tracks_meta).set_index("id")
    assert meta.loc[1, "drivingDirection"] == 2 and meta.loc[5, "drivingDirection"] == 1
    assert meta.loc[1, "numLaneChanges"] == 1 and meta.loc[2, "numLaneChanges"] == 0


def test_recording_ids_per_carriageway():
    assert highd_recording(1, 1) == 1 and highd_recording(1, 2) == 2 and highd_recording(60, 2) == 120
    for rec in range(1, 121):
        assert highd_recording(*highd_file_and_direction(rec)) == rec


def test_exact_resampling_and_frame_of_reference(tmp_path):
    """Accelerating vehicles in both directions: every 10 Hz value is the linear interpolation of
    the 25 Hz rows at t = k / 10 s, turned into front-centre road coordinates."""
    a = vehicle(1, 2, s0=40.0, speed=20.0, accel=0.8, lane_from=3, lane_to=2, t_change=6.03)
    b = vehicle(2, 1, s0=30.0, speed=30.0, accel=-0.5, lane_from=1, lane_to=2, t_change=5.03, frames=np.arange(7, 300))
    files = write(tmp_path, [a, b], {1: "Car", 2: "Truck"}, file_id=7)
    out = HighDSource([str(files.tracks)]).read()
    x_ref = max((a.x + a.width).max(), (b.x + b.width).max())
    for raw, direction in ((a, 2), (b, 1)):
        got = out[out.vehicle_id == raw.id.iloc[0]]
        assert set(got.recording) == {highd_recording(7, direction)}
        k = got.frame.to_numpy()
        f = raw.frame.to_numpy()
        # 10 Hz instants inside the track, no more, no less
        assert k[0] == int(np.ceil(f[0] * 0.4)) and k[-1] == int(np.floor(f[-1] * 0.4))
        assert np.array_equal(np.diff(k), np.ones(k.size - 1))
        s = k * 2.5

        def at(col):
            return np.interp(s, f, raw[col].to_numpy())

        centre = at("y") + WIDTH / 2
        if direction == 2:
            np.testing.assert_allclose(got.y, at("x") + LENGTH, atol=1e-9)
            np.testing.assert_allclose(got.x, centre - LOWER[0], atol=1e-9)
        else:
            np.testing.assert_allclose(got.y, x_ref - at("x"), atol=1e-9)
            np.testing.assert_allclose(got.x, UPPER[-1] - centre, atol=1e-9)
        # even k fall on a highD frame, odd k half-way: the mean of the two frames
        box_x = raw.set_index("frame").x
        front = (lambda x: x + LENGTH) if direction == 2 else (lambda x: x_ref - x)
        even, odd = k % 2 == 0, k % 2 == 1
        np.testing.assert_allclose(got.y.to_numpy()[even], front(box_x.loc[s[even].astype(int)].to_numpy()), atol=1e-9)
        below, above = np.floor(s[odd]).astype(int), np.ceil(s[odd]).astype(int)
        mean = 0.5 * (box_x.loc[below].to_numpy() + box_x.loc[above].to_numpy())
        np.testing.assert_allclose(got.y.to_numpy()[odd], front(mean), atol=1e-9)
        np.testing.assert_allclose(got.speed, np.hypot(at("xVelocity"), at("yVelocity")), rtol=1e-6)
        v, acc = at("xVelocity"), at("xAcceleration")
        expected_acc = (v * acc) / np.hypot(v, at("yVelocity"))
        np.testing.assert_allclose(got.accel, expected_acc, rtol=1e-5, atol=1e-6)
        assert np.sign(got.accel.mean()) == (1 if raw is a else -1)  # speeding up / slowing down
        expected_lane = np.ceil(got.x.to_numpy() / LANE_WIDTH)
        np.testing.assert_array_equal(got.lane, expected_lane)
        assert got.length.iloc[0] == pytest.approx(LENGTH) and got.width.iloc[0] == pytest.approx(WIDTH)
    assert set(out[out.vehicle_id == 1].vehicle_class) == {2} and set(out[out.vehicle_id == 2].vehicle_class) == {3}
    assert (out.automation == 0).all()
    # the track table contract: dtypes, order
    assert list(out.columns)[:3] == ["recording", "vehicle_id", "frame"]
    assert out.equals(out.sort_values(["recording", "vehicle_id", "frame"]).reset_index(drop=True))


def test_lanes_count_from_the_median_in_both_directions(scenario):
    out = HighDSource([str(scenario.tracks.parent)]).read()
    lanes = out.groupby("vehicle_id").lane.agg(["first", "last"])
    assert lanes.loc[1].tolist() == [2, 1]  # A: towards the median = left
    assert lanes.loc[5].tolist() == [2, 3]  # E: away from the median = right
    assert lanes.loc[7].tolist() == [1, 1] and lanes.loc[6].tolist() == [3, 3]
    # x grows to the right of the direction of travel in both directions
    assert out[out.vehicle_id == 5].x.iloc[-1] > out[out.vehicle_id == 5].x.iloc[0]
    assert out[out.vehicle_id == 1].x.iloc[-1] < out[out.vehicle_id == 1].x.iloc[0]
    # y grows along the direction of travel in both directions, at the same rate
    for vid in (1, 5):
        y = out[out.vehicle_id == vid].y.to_numpy()
        np.testing.assert_allclose(np.diff(y), 2.5, atol=1e-9)


def test_lane_changes_in_both_directions_through_build_store(scenario):
    tracks = HighDSource([str(scenario.tracks)]).read()
    store = build_store(tracks, PreprocessSettings.default(detection_area=CSLSTM_AREA), progress=False)
    rec = np.asarray(store.veh_recording)[store.sample_vehicle]
    vid = np.asarray(store.veh_id)[store.sample_vehicle]
    ids = np.asarray(store.veh_id)

    def sample(vehicle_id, frame):
        i = np.flatnonzero((vid == vehicle_id) & (store.sample_frame == frame))
        assert i.size == 1, (vehicle_id, frame)
        return int(i[0])

    def grid_of(i):
        g = store.sample_grid[i]
        return {int(c): int(ids[g[c]]) for c in np.flatnonzero(g >= 0)}

    assert set(rec[vid <= 4]) == {2} and set(rec[vid >= 5]) == {1}
    # A crosses into lane 1 between frames 70 and 71: "left" within 40 frames of it, else keep
    assert [store.sample_lat[sample(1, k)] for k in (40, 70, 71, 110, 111, 130)] == [1, 1, 1, 1, 0, 0]
    # E crosses into lane 3 between frames 110 and 111: "right"
    assert [store.sample_lat[sample(5, k)] for k in (40, 70, 71, 110, 130, 138)] == [0, 0, 2, 2, 2, 2]
    assert all(store.sample_lat[sample(v, 80)] == 0 for v in (2, 3, 4, 6, 7))
    # grid cells (0-based, CS-LSTM order: left lane 0-12, own 13-25, right 26-38, behind to ahead):
    # before the change A is in lane 2: B left +30 ft, D own -60 ft, C right -45 ft
    assert grid_of(sample(1, 50)) == {8: 2, 15: 4, 29: 3}
    # after it A is in lane 1: B own +30 ft, D right -60 ft; C is two lanes away
    assert grid_of(sample(1, 100)) == {21: 2, 28: 4}
    # E (other carriageway, 20 ft ahead of A) never shows in A's grid, nor A in E's
    assert grid_of(sample(5, 50)) == {9: 7, 30: 6}
    assert grid_of(sample(5, 130)) == {17: 6}
    # the geometry the cells come from: dy in feet
    y = tracks.set_index(["vehicle_id", "frame"]).y
    assert (y[(2, 50)] - y[(1, 50)]) * FT == pytest.approx(30)
    assert (y[(7, 50)] - y[(5, 50)]) * FT == pytest.approx(45)
    assert abs(y[(5, 50)] - y[(1, 50)]) * FT == pytest.approx(20)


def test_hydra_config_instantiates(scenario):
    from hydra.utils import instantiate

    cfg = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "dataset" / "highd.yaml")
    cfg.paths = [str(scenario.tracks.parent)]
    source = instantiate(cfg, _convert_="partial")
    assert isinstance(source, HighDSource)
    assert [f.name for f in source.files()] == ["01_recordingMeta.csv", "01_tracksMeta.csv", "01_tracks.csv"]
    assert len(source.read()) > 0


def test_folder_of_several_recordings(tmp_path):
    for file_id in (3, 12):
        write(tmp_path, [vehicle(1, 2, 50.0, 20.0, 1), vehicle(2, 1, 50.0, 20.0, 2)], {1: "Car", 2: "Car"}, file_id)
    out = HighDSource(str(tmp_path)).read()
    assert sorted(out.recording.unique()) == [5, 6, 23, 24]
    assert [r.file_id for r in find_recordings([tmp_path / "12_tracksMeta.csv"])] == [12]


# ---------------------------------------------------------------------------------------------
# Errors name the file and the column


@pytest.fixture()
def small(tmp_path):
    return write(tmp_path, [vehicle(1, 2, 50.0, 20.0, 1), vehicle(2, 1, 50.0, 20.0, 2)], {1: "Car", 2: "Truck"})


def rewrite(path, edit):
    frame = pd.read_csv(path)
    frame = edit(frame)
    frame.to_csv(path, index=False)


def test_missing_file(small):
    small.tracks_meta.unlink()
    with pytest.raises(FileNotFoundError, match="01_tracksMeta.csv"):
        HighDSource([str(small.tracks)]).files()


def test_missing_path(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        HighDSource([str(tmp_path / "nowhere")]).files()


def test_wrong_file_name(tmp_path):
    (tmp_path / "tracks.csv").write_text("frame,id\n")
    with pytest.raises(DataFormatError, match="tracks.csv: not a highD file name"):
        HighDSource([str(tmp_path / "tracks.csv")]).files()


@pytest.mark.parametrize(
    "which,column",
    [("tracks", "laneId"), ("tracks", "xVelocity"), ("tracks_meta", "drivingDirection"),
     ("tracks_meta", "class"), ("recording_meta", "lowerLaneMarkings"), ("recording_meta", "frameRate")],
)
def test_missing_column(small, which, column):
    path = getattr(small, which)
    rewrite(path, lambda f: f.drop(columns=[column]))
    with pytest.raises(DataFormatError, match=rf"{path.name}.*{column}") as err:
        HighDSource([str(small.tracks)]).read()
    assert err.value.field == column and err.value.path == str(path)


def test_non_numeric_value(small):
    rewrite(small.tracks, lambda f: f.assign(x=f.x.astype(object).where(f.index != 5, "abc")))
    with pytest.raises(DataFormatError, match=r"01_tracks.csv, line 7, field x: expected a number, found 'abc'"):
        HighDSource([str(small.tracks)]).read()


def test_gap_in_frames(small):
    rewrite(small.tracks, lambda f: f.drop(index=20))
    with pytest.raises(DataFormatError, match=r"01_tracks.csv.*field frame: vehicle 1: frames must be consecutive"):
        HighDSource([str(small.tracks)]).read()


def test_vehicle_missing_from_meta(small):
    rewrite(small.tracks_meta, lambda f: f[f.id != 2])
    with pytest.raises(DataFormatError, match="vehicle 2 is not listed in 01_tracksMeta.csv"):
        HighDSource([str(small.tracks)]).read()


def test_unknown_class(small):
    rewrite(small.tracks_meta, lambda f: f.assign(**{"class": ["Car", "Bicycle"]}))
    with pytest.raises(DataFormatError, match=r"01_tracksMeta.csv, line 3, field class: expected class Car or Truck"):
        HighDSource([str(small.tracks)]).read()


def test_bad_lane_markings(small):
    rewrite(small.recording_meta, lambda f: f.assign(upperLaneMarkings="2.0;x;9.5"))
    with pytest.raises(DataFormatError, match="field upperLaneMarkings: expected ';'-separated numbers"):
        HighDSource([str(small.tracks)]).read()


def test_markings_of_another_recording(small):
    """Lane markings that do not fit the tracks: laneId disagrees with the computed lanes."""
    rewrite(small.recording_meta, lambda f: f.assign(upperLaneMarkings="0.5;3.0;5.5;7.0"))
    with pytest.raises(DataFormatError, match="field laneId: lane ids computed from 01_recordingMeta.csv"):
        HighDSource([str(small.tracks)]).read()


def test_direction_contradicts_velocity(small):
    rewrite(small.tracks_meta, lambda f: f.assign(drivingDirection=[1, 2]))
    with pytest.raises(DataFormatError, match="move against their vehicle's drivingDirection"):
        HighDSource([str(small.tracks)]).read()


def test_recording_id_disagrees_with_file_name(small):
    rewrite(small.recording_meta, lambda f: f.assign(id=4))
    with pytest.raises(DataFormatError, match="recording id 4 disagrees with the file name"):
        HighDSource([str(small.tracks)]).read()
