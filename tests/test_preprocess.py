"""build_store against a direct, loop-by-loop transcription of CS-LSTM's preprocess_data.m."""

import numpy as np
import pandas as pd
import pytest

from gava_lab.data.ngsim_format import METRES_PER_FOOT
from gava_lab.data.grid import CSLSTM_AREA
from gava_lab.data.preprocess import PreprocessSettings, build_store, matlab_round
from gava_lab.data.readers.ngsim import ngsim_to_tracks
from gava_lab.data.synthetic import synthetic_ngsim
from gava_lab.data.tracks import as_track_table

CSLSTM_SETTINGS = PreprocessSettings.default(detection_area=CSLSTM_AREA)  # the MATLAB reference's 13 x 3 grid


def reference(tracks: pd.DataFrame):
    """Per-row loops mirroring the MATLAB code (1-based logic translated literally)."""
    feet = tracks.assign(y_ft=tracks["y"] / METRES_PER_FOOT)
    rows = {}
    by_vehicle = {k: g.reset_index(drop=True) for k, g in feet.groupby(["recording", "vehicle_id"])}
    by_frame = {k: g for k, g in feet.groupby(["recording", "frame"])}
    for (rec, vid), veh in by_vehicle.items():
        lanes, ys, frames = veh["lane"].to_numpy(), veh["y_ft"].to_numpy(), veh["frame"].to_numpy()
        n = len(veh)
        for ind in range(n):
            ub, lb = min(n - 1, ind + 40), max(0, ind - 40)
            if lanes[ub] > lanes[ind] or lanes[ind] > lanes[lb]:
                lat = 2
            elif lanes[ub] < lanes[ind] or lanes[ind] < lanes[lb]:
                lat = 1
            else:
                lat = 0
            ub, lb = min(n - 1, ind + 50), max(0, ind - 30)
            lon = 0
            if ub != ind and lb != ind:
                v_hist = (ys[ind] - ys[lb]) / (ind - lb)
                v_fut = (ys[ub] - ys[ind]) / (ub - ind)
                with np.errstate(divide="ignore", invalid="ignore"):
                    if np.float64(v_fut) / np.float64(v_hist) < 0.8:
                        lon = 1
            if not (ind >= 30 and frames[-1] > frames[ind] + 1):
                continue
            grid = [0] * 39
            frame_rows = by_frame[(rec, frames[ind])]
            for block, offset in enumerate((-1, 0, 1)):
                others = frame_rows[frame_rows["lane"] == lanes[ind] + offset].sort_values("vehicle_id")
                for _, o in others.iterrows():
                    dy = o["y_ft"] - ys[ind]
                    if abs(dy) < 90 and not (offset == 0 and dy == 0):
                        cell = block * 13 + int(matlab_round(np.array((dy + 90) / 15)))
                        if cell != 19:
                            grid[cell] = int(o["vehicle_id"])
            rows[(rec, vid, frames[ind])] = (lat, lon, grid)
    return rows


@pytest.fixture(scope="module")
def tracks():
    raw = synthetic_ngsim(n_vehicles=40, track_frames=160, seed=7, lane_change_share=0.6)
    return ngsim_to_tracks(raw.sort_values(["Vehicle_ID", "Frame_ID"]), recording=1)


@pytest.mark.slow
def test_matches_matlab_transcription(tracks):
    store = build_store(tracks, CSLSTM_SETTINGS, progress=False)
    ref = reference(tracks)
    got_keys = {
        (int(store.veh_recording[v]), int(store.veh_id[v]), int(f))
        for v, f in zip(store.sample_vehicle, store.sample_frame)
    }
    assert got_keys == set(ref)
    ids = np.append(np.asarray(store.veh_id), 0)  # index -1 -> id 0 (empty)
    for k in range(store.num_samples):
        v, f = int(store.sample_vehicle[k]), int(store.sample_frame[k])
        lat, lon, grid = ref[(int(store.veh_recording[v]), int(store.veh_id[v]), f)]
        assert store.sample_lat[k] == lat
        assert store.sample_lon[k] == lon
        assert list(ids[store.sample_grid[k]]) == grid
    assert (np.asarray(store.sample_lat) > 0).any(), "fixture should contain lane changes"
    assert (np.asarray(store.sample_grid) >= 0).any()


def test_hand_built_lane_change_and_braking():
    frames = np.arange(1, 121)
    # vehicle 1 moves from lane 2 to lane 3 (to the right) at frame 60, brakes from 20 to 8 m/s at 70
    speed = np.where(frames < 70, 20.0, 8.0)
    y = np.cumsum(speed) * 0.1
    lane = np.where(frames < 60, 2, 3)
    ego = dict(recording=1, vehicle_id=1, frame=frames, x=lane * 3.7 - 1.85, y=y, speed=speed, accel=0.0,
               lane=lane, vehicle_class=2, automation=0, length=4.5, width=1.8)
    ahead = dict(ego, vehicle_id=2, y=y + 10.0, lane=3, x=9.25, automation=2)  # 10 m ahead, lane 3
    beside = dict(ego, vehicle_id=3, y=y + 0.5, lane=1, x=1.85, automation=1)  # alongside, lane 1
    tracks = as_track_table(pd.concat([pd.DataFrame(d) for d in (ego, ahead, beside)], ignore_index=True))
    store = build_store(tracks, CSLSTM_SETTINGS, progress=False)
    ego_rows = np.flatnonzero(np.asarray(store.sample_vehicle) == 0)
    at = dict(zip(np.asarray(store.sample_frame)[ego_rows].tolist(), ego_rows))
    assert min(at) == 31 and max(at) == 118  # 30 rows of history; a frame beyond t + 1
    assert store.sample_lat[at[31]] == 2  # lane 40 rows ahead is further right
    assert store.sample_lat[at[99]] == 2  # lane 40 rows behind was further left
    assert store.sample_lat[at[100]] == 0  # no change within 40 rows either side
    assert store.sample_lon[at[60]] == 1  # future mean speed well below 0.8 x past
    assert store.sample_lon[at[100]] == 0
    # frame 40: ego in lane 2, vehicle 2 in the right lane 32.8 ft ahead, vehicle 3 in the left lane
    grid = np.asarray(store.sample_grid[at[40]])
    assert grid[26 + 8] == 1 and grid[0 + 6] == 2 and (grid >= 0).sum() == 2
    # frame 100: ego in lane 3 behind vehicle 2 in the same lane; lane 1 is out of reach
    grid = np.asarray(store.sample_grid[at[100]])
    assert grid[13 + 8] == 1 and (grid >= 0).sum() == 1


def test_split_by_vehicle_id_and_restriction(tracks):
    store = build_store(tracks, CSLSTM_SETTINGS, progress=False)
    top = int(np.asarray(store.veh_id).max())
    ul1, ul2 = matlab_round(np.array(0.7 * top)), matlab_round(np.array(0.8 * top))
    expected = np.where(store.veh_id <= ul1, 0, np.where(store.veh_id <= ul2, 1, 2))
    assert np.array_equal(store.veh_split, expected)
    assert store.meta["split"]["restrict_neighbours_to_split"] is True


def test_settings_validation():
    with pytest.raises(ValueError, match="split"):
        PreprocessSettings.default(split="random")
    with pytest.raises(ValueError, match="sum"):
        PreprocessSettings.default(split_fractions=(0.5, 0.1, 0.1))
    with pytest.raises(ValueError, match=r"split_fractions: every split \(train, val, test\) needs a share > 0"):
        PreprocessSettings.default(split_fractions=(0.7, 0.3, 0.0))
    with pytest.raises(ValueError, match=r"preprocessing.t_h: expected a number of frames >= 1, got -6"):
        PreprocessSettings.default(t_h=-6)
    with pytest.raises(ValueError, match=r"preprocessing.d_s: expected a number of frames >= 1, got 0"):
        PreprocessSettings.default(d_s=0)


def test_track_with_a_gap_is_split_there():
    """A 1 s gap (frames 91-100 missing) at constant speed: the pieces either side are tracks of
    their own, so no label compares speeds across the gap (row offsets would see braking and
    accelerating there) and no history or future spans it."""
    frames = np.setdiff1d(np.arange(1, 241), np.arange(91, 101))
    speed = np.full(frames.size, 20.0)
    ego = dict(recording=1, vehicle_id=1, frame=frames, x=1.85, y=frames * 2.0, speed=speed, accel=0.0, lane=1,
               vehicle_class=2, automation=0, length=4.5, width=1.8)
    other = dict(ego, vehicle_id=2, y=frames * 2.0 + 20.0)
    tracks = as_track_table(pd.concat([pd.DataFrame(d) for d in (ego, other)], ignore_index=True))
    store = build_store(tracks, PreprocessSettings.default(detection_area=CSLSTM_AREA, split_fractions=(0.5, 0.25, 0.25)), progress=False)
    assert np.asarray(store.veh_id).tolist() == [1, 1, 2, 2]
    assert np.asarray(store.veh_first_frame).tolist() == [1, 101, 1, 101]
    assert np.asarray(store.veh_num_frames).tolist() == [90, 140, 90, 140]
    assert store.meta["track_gaps_split"] == 2
    first = np.asarray(store.veh_first_frame)[np.asarray(store.sample_vehicle)]
    last = first + np.asarray(store.veh_num_frames)[np.asarray(store.sample_vehicle)] - 1
    frame = np.asarray(store.sample_frame)
    assert (frame - 30 >= first).all() and (frame < last).all()
    assert not ((frame > 90) & (frame < 131)).any()  # 3 s of history after the gap first
    assert (np.asarray(store.sample_lon) == 0).all() and (np.asarray(store.sample_lon3) == 0).all()


def test_rows_split_convention_of_stdan(tracks):
    first = tracks.index[tracks["vehicle_id"] == tracks["vehicle_id"].min()][:7]
    tracks = tracks.drop(index=first).reset_index(drop=True)  # unequal tracks: boundaries fall inside one
    by_vehicle = build_store(tracks, CSLSTM_SETTINGS, progress=False)
    by_rows = build_store(tracks, PreprocessSettings.default(detection_area=CSLSTM_AREA, split="rows"), progress=False)
    assert by_rows.meta["split"]["restrict_neighbours_to_split"] is False
    n = by_rows.num_samples
    assert n == by_vehicle.num_samples
    split = np.asarray(by_rows.sample_split())
    ul1, ul2 = int(matlab_round(np.array(0.7 * n))), int(matlab_round(np.array(0.8 * n)))
    assert (split[:ul1] == 0).all() and (split[ul1:ul2] == 1).all() and (split[ul2:] == 2).all()
    # same samples, same labels, same neighbours (by vehicle id), only the split differs
    ids = lambda st, idx: np.asarray(st.veh_id)[np.asarray(idx)]  # noqa: E731
    assert np.array_equal(ids(by_rows, by_rows.sample_vehicle), ids(by_vehicle, by_vehicle.sample_vehicle))
    assert np.array_equal(by_rows.sample_lat, by_vehicle.sample_lat)
    grid_ids = lambda st: np.where(np.asarray(st.sample_grid) >= 0, ids(st, np.maximum(st.sample_grid, 0)), 0)  # noqa: E731
    assert np.array_equal(grid_ids(by_rows), grid_ids(by_vehicle))
    owner = np.asarray(by_vehicle.sample_vehicle)
    expected = sum(owner[b - 1] == owner[b] for b in (ul1, ul2))
    assert expected >= 1
    assert by_rows.num_vehicles - by_vehicle.num_vehicles == expected, "a straddling vehicle appears per split"
    # each copy points at the same dense rows as the original
    vid = np.asarray(by_rows.veh_id)
    twin = np.flatnonzero(vid[1:] == vid[:-1])[0]
    assert by_rows.veh_offset[twin] == by_rows.veh_offset[twin + 1]
    assert by_rows.veh_split[twin] != by_rows.veh_split[twin + 1]


def brute_force_grid(tracks: pd.DataFrame, store, area) -> np.ndarray:
    """Each sample's neighbours found one by one: every vehicle of the same recording and frame
    within the lane offsets and the longitudinal reach, in the cell of its offset; the larger
    vehicle index wins a shared cell."""
    veh_of = {(r, v): k for k, (r, v) in enumerate(zip(np.asarray(store.veh_recording), np.asarray(store.veh_id)))}
    rows = tracks.assign(veh=[veh_of[(r, v)] for r, v in zip(tracks.recording, tracks.vehicle_id)])
    by_frame = {key: g for key, g in rows.groupby(["recording", "frame"])}
    out = np.full((store.num_samples, area.n_cells), -1)
    for s, (veh, frame) in enumerate(zip(np.asarray(store.sample_vehicle), np.asarray(store.sample_frame))):
        rec = int(store.veh_recording[veh])
        scene = by_frame[(rec, frame)]
        me = scene[scene.veh == veh].iloc[0]
        for other in scene.itertuples():
            if other.veh == veh:
                continue
            offset, dy = int(other.lane - me.lane), other.y - me.y
            if abs(offset) > area.lanes_each_side or not -area.reach_behind_m < dy < area.reach_ahead_m:
                continue
            if offset == 0 and dy == 0:
                continue
            cell = (offset + area.lanes_each_side) * area.n_rows + int(matlab_round((dy + area.reach_behind_m) / area.cell_m))
            if cell != area.ego_cell:
                out[s, cell] = max(out[s, cell], other.veh)
    return out


def test_wide_detection_area_finds_every_neighbour_in_reach(tracks):
    from gava_lab.data.grid import DETECTION_AREAS

    area = DETECTION_AREAS["wide"]
    store = build_store(tracks, PreprocessSettings.default(detection_area=area), progress=False)
    grid = np.asarray(store.sample_grid)
    assert grid.shape == (store.num_samples, area.n_cells)
    pick = np.random.default_rng(0).choice(store.num_samples, size=min(300, store.num_samples), replace=False)
    sub = type("Sub", (), {})()
    sub.veh_recording, sub.veh_id = store.veh_recording, store.veh_id
    sub.sample_vehicle, sub.sample_frame = np.asarray(store.sample_vehicle)[pick], np.asarray(store.sample_frame)[pick]
    sub.num_samples = pick.size
    expected = brute_force_grid(tracks, sub, area)
    assert np.array_equal(grid[pick], expected)
    assert (expected >= 0).sum(1).max() > (np.asarray(build_store(tracks, CSLSTM_SETTINGS, progress=False).sample_grid) >= 0).sum(1).max()
    assert store.meta["detection_area"]["name"] == "wide"
