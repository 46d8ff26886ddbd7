"""The SUMO generator (gava_lab.data.sumo): config validation, FCD -> NGSIM conversion and
end-to-end runs of the tiny scenario (a real SUMO run each, about a second)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from gava_lab.config import CONF_DIR
from gava_lab.data.ngsim_format import AUTOMATION_COLUMN, FEET_PER_METRE, INTEGER_COLUMNS, NGSIM_COLUMNS
from gava_lab.data.sumo import (
    OUTPUT_COLUMNS,
    SimulationConfigError,
    SumoError,
    load_scenario,
    read_ngsim_text,
    simulate,
    summarize,
)
from gava_lab.data.sumo.convert import NO_SPEED_TIME_HEADWAY, fcd_to_ngsim
from gava_lab.data.sumo.network import TypeInfo

SIMULATION_CONFIGS = sorted(p.stem for p in (CONF_DIR / "simulation").glob("*.yaml"))


def simulation_cfg(name: str, **changes):
    """Compose ``conf/simulation/<name>.yaml``; ``changes`` are dotted keys (``road__lanes``)."""
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(overrides=[f"+simulation={name}"]).simulation
    OmegaConf.set_struct(cfg, False)  # let tests add misspelt keys
    for key, value in changes.items():
        OmegaConf.update(cfg, key.replace("__", "."), value, merge=False)
    return cfg


def lane_changes(table: pd.DataFrame) -> int:
    t = table.sort_values(["Vehicle_ID", "Frame_ID"])
    same = t["Vehicle_ID"].to_numpy()[1:] == t["Vehicle_ID"].to_numpy()[:-1]
    return int(np.count_nonzero(same & (np.diff(t["Lane_ID"].to_numpy()) != 0)))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> tuple[Path, pd.DataFrame]:
    path = simulate(simulation_cfg("tiny"), tmp_path_factory.mktemp("tiny"), progress=False)
    return path, read_ngsim_text(path)


@pytest.mark.parametrize("name", SIMULATION_CONFIGS)
def test_every_simulation_config_validates(name):
    sc = load_scenario(simulation_cfg(name))
    assert sc.step_length_s == pytest.approx(0.1)
    assert sum(sc.vehicles.kind_probabilities().values()) == pytest.approx(1.0)


def test_tiny_writes_19_plain_columns(tiny):
    path, table = tiny
    lines = path.read_text().splitlines()
    assert len(lines) == len(table) > 1000
    tokens = [line.split(" ") for line in lines[:: max(1, len(lines) // 500)]]
    assert {len(t) for t in tokens} == {19}
    integer_columns = INTEGER_COLUMNS + (AUTOMATION_COLUMN,)
    integer_positions = [OUTPUT_COLUMNS.index(c) for c in integer_columns]
    assert all(t[i].lstrip("-").isdigit() for t in tokens for i in integer_positions)
    assert list(table.columns[:18]) == list(NGSIM_COLUMNS)
    assert not any(p.name.endswith(".tmp") or p.name.startswith(".sumo_") for p in path.parent.iterdir())
    sidecar = json.loads(path.with_suffix(".json").read_text())
    assert sidecar["summary"]["rows"] == len(table)
    assert sidecar["simulation"]["name"] == "tiny"


def test_tiny_tracks_are_consecutive_and_units_plausible(tiny):
    path, t = tiny
    sc = load_scenario(simulation_cfg("tiny"))
    assert (t["Vehicle_ID"] > 0).all() and (t["Frame_ID"] >= 1).all()
    assert not t.duplicated(["Vehicle_ID", "Frame_ID"]).any()
    first = t.groupby("Vehicle_ID")["Frame_ID"].agg(["min", "max", "size"])
    assert (first["max"] - first["min"] + 1 == first["size"]).all()
    assert (t.groupby("Vehicle_ID")["Total_Frames"].first() == first["size"]).all()
    # 10 Hz: Global_Time steps 100 ms with Frame_ID
    elapsed_ms = (t["Frame_ID"] - 1) * 100 + sc.record_start_s * 1000
    assert (t["Global_Time"] - sc.global_time_origin_ms == elapsed_ms).all()
    assert t["v_Vel"].between(0.0, 150.0).all() and t["v_Vel"].mean() > 40.0  # ft/s, not m/s
    assert t["v_Acc"].abs().max() < 40.0  # ft/s^2 (SUMO caps decel at emergencyDecel 9-10 m/s^2)
    study_ft = sc.road.study_length_m * FEET_PER_METRE
    assert t["Local_Y"].between(0.0, study_ft + 1e-3).all() and t["Local_Y"].max() > 0.95 * study_ft
    lane_ft = sc.road.lane_width_m * FEET_PER_METRE
    assert t["Local_X"].between(0.0, sc.road.study_lanes * lane_ft).all()
    assert (t["Lane_ID"] == np.floor(t["Local_X"] / lane_ft).astype(int) + 1).all()
    assert set(t["v_Class"]) <= {1, 2, 3} and set(t[AUTOMATION_COLUMN]) <= {0, 1, 2}
    assert (t.loc[t[AUTOMATION_COLUMN] > 0, "v_Class"] == 2).all()
    cars = t[t["v_Class"] == 2]
    assert cars["v_Length"].between(13.0, 18.0).all() and cars["v_Width"].between(5.5, 6.5).all()


def test_tiny_auxiliary_lane_is_rightmost_and_ramp_vehicles_merge(tiny):
    _, t = tiny
    sc = load_scenario(simulation_cfg("tiny"))
    aux = sc.road.lanes + 1
    assert t["Lane_ID"].max() == aux and t["Lane_ID"].min() == 1
    aux_end_ft = sc.road.onramp.auxiliary_lane_m * FEET_PER_METRE
    assert t.loc[t["Lane_ID"] == aux, "Local_Y"].max() <= aux_end_ft + 1.0
    assert lane_changes(t) >= 3


def test_tiny_neighbours_are_consistent(tiny):
    _, t = tiny
    key = t.set_index(["Vehicle_ID", "Frame_ID"])
    led = t[t["Preceding"] > 0]
    assert len(led) > 0.3 * len(t)
    leader = key.loc[list(zip(led["Preceding"], led["Frame_ID"]))]
    assert (leader["Lane_ID"].to_numpy() == led["Lane_ID"].to_numpy()).all()
    gap = leader["Local_Y"].to_numpy() - led["Local_Y"].to_numpy()
    assert (gap > 0).all()
    np.testing.assert_allclose(led["Space_Headway"].to_numpy(), gap, atol=2e-3)
    moving = led["v_Vel"].to_numpy() > 1.0
    expected = gap[moving] / led["v_Vel"].to_numpy()[moving]
    np.testing.assert_allclose(led["Time_Headway"].to_numpy()[moving], expected, rtol=1e-3, atol=2e-3)
    assert (leader["Following"].to_numpy() == led["Vehicle_ID"].to_numpy()).all()
    free = t[t["Preceding"] == 0]
    assert (free["Space_Headway"] == 0).all() and (free["Time_Headway"] == 0).all()


@pytest.mark.slow  # runs SUMO
def test_same_seed_is_byte_identical_and_reused(tiny, tmp_path):
    path, _ = tiny
    again = simulate(simulation_cfg("tiny"), tmp_path, progress=False)
    assert again.name == path.name
    assert again.read_bytes() == path.read_bytes()
    assert again.with_suffix(".json").read_bytes() == path.with_suffix(".json").read_bytes()
    stamp = again.stat().st_mtime_ns
    assert simulate(simulation_cfg("tiny"), tmp_path, progress=False) == again
    assert again.stat().st_mtime_ns == stamp  # reused, not rewritten
    simulate(simulation_cfg("tiny"), tmp_path, force=True, progress=False)
    assert again.read_bytes() == path.read_bytes()


@pytest.mark.slow  # runs SUMO
def test_other_seed_gives_other_file(tiny, tmp_path):
    path, _ = tiny
    other = simulate(simulation_cfg("tiny", seed=7), tmp_path, progress=False)
    assert other.name != path.name  # the config hash is in the name
    assert other.read_bytes() != path.read_bytes()


@pytest.mark.slow  # runs SUMO
@pytest.mark.parametrize("sumo_lane, lane_id", [(0, 3), (1, 2), (2, 1)])
def test_sumo_insertion_lane_maps_to_ngsim_lane_id(tmp_path, sumo_lane, lane_id):
    """Vehicles inserted on SUMO lane k (0 = rightmost) of 3 lanes enter with Lane_ID 3 - k."""
    cfg = simulation_cfg(
        "tiny",
        duration_s=20,
        record_start_s=0,
        road__warmup_length_m=25.0,
        road__onramp__enabled=False,
        demand__depart_lanes=[sumo_lane],
        demand__phases=[{"duration_s": 20, "mainline_vph_per_lane": 900, "onramp_vph": 0}],
    )
    t = read_ngsim_text(simulate(cfg, tmp_path, progress=False))
    entry = t.sort_values("Frame_ID").groupby("Vehicle_ID").first()
    assert len(entry) >= 3
    assert (entry["Lane_ID"] == lane_id).all()
    lane_ft = 3.66 * FEET_PER_METRE
    centre = (lane_id - 0.5) * lane_ft
    assert (entry["Local_X"] - centre).abs().max() < 0.25 * lane_ft


def test_fcd_conversion_on_hand_made_rows():
    sc = load_scenario(simulation_cfg("tiny"))  # 3 lanes + auxiliary lane, study x in [150, 400]
    w = sc.road.lane_width_m
    rows = [
        # time, id, x, y, speed, accel, type
        (9.9, "a", 199.0, -0.5 * w, 20.0, 0.0, "car_0"),  # before record_start: dropped
        (10.0, "a", 200.0, -0.5 * w, 20.0, 0.5, "car_0"),
        (10.0, "b", 190.0, -0.5 * w, 0.0, -1.0, "car_0"),
        (10.0, "c", 160.0, -3.5 * w, 15.0, 0.0, "acc_0"),
        (10.0, "d", 100.0, -1.5 * w, 15.0, 0.0, "car_0"),  # upstream of the study area: dropped
        (10.1, "a", 202.0, -0.5 * w, 20.0, 0.5, "car_0"),
        (10.1, "b", 190.0, -0.5 * w, 0.0, 0.0, "car_0"),
        (10.1, "c", 161.5, -3.5 * w, 15.0, 0.0, "acc_0"),
        (10.5, "c", 167.5, -3.5 * w, 15.0, 0.0, "acc_0"),  # after a gap: dropped
    ]
    fcd = pd.DataFrame(rows, columns=["time", "sumo_id", "x", "y", "speed", "accel", "type"])
    types = {"car_0": TypeInfo(2, 0, 4.5, 1.8), "acc_0": TypeInfo(2, 1, 4.6, 1.8)}
    t, dropped = fcd_to_ngsim(fcd, sc, types)
    assert dropped == 1 and len(t) == 6 and list(t.columns) == list(OUTPUT_COLUMNS)
    by = t.set_index(["Vehicle_ID", "Frame_ID"])
    a, b, c = 1, 2, 3  # ids by first appearance inside the study area
    assert by.loc[(a, 1), "Lane_ID"] == 1 and by.loc[(c, 1), "Lane_ID"] == 4
    assert by.loc[(c, 1), AUTOMATION_COLUMN] == 1 and by.loc[(a, 1), AUTOMATION_COLUMN] == 0
    assert by.loc[(a, 2), "Local_Y"] == pytest.approx(52.0 * FEET_PER_METRE, abs=1e-3)
    assert by.loc[(a, 1), "Local_X"] == pytest.approx(0.5 * w * FEET_PER_METRE, abs=1e-3)
    assert by.loc[(b, 1), "Preceding"] == a and by.loc[(a, 1), "Following"] == b
    assert by.loc[(b, 2), "Space_Headway"] == pytest.approx(12.0 * FEET_PER_METRE, abs=1e-3)
    assert by.loc[(b, 2), "Time_Headway"] == NO_SPEED_TIME_HEADWAY  # standing follower
    assert by.loc[(a, 1), "Preceding"] == 0 and by.loc[(a, 1), "Time_Headway"] == 0.0
    assert by.loc[(a, 1), "v_Vel"] == pytest.approx(20.0 * FEET_PER_METRE, abs=1e-3)
    assert by.loc[(b, 1), "v_Acc"] == pytest.approx(-1.0 * FEET_PER_METRE, abs=1e-3)
    assert by.loc[(c, 1), "Total_Frames"] == 2
    assert by.loc[(a, 1), "Global_Time"] == sc.global_time_origin_ms + 10_000


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"road__lanse": 3}, "lanse"),
        ({"step_length_s": 0.2}, "step_length_s"),
        ({"vehicles__av_penetration": 0.97}, "av_penetration + truck_share"),
        ({"demand__phases": []}, "demand.phases"),
        ({"vehicles__types__acc__car_follow_model": "IDM"}, "types.acc.car_follow_model"),
        ({"road__lane_drop__enabled": True, "road__lane_drop__lanes_dropped": 3}, "lanes_dropped"),
    ],
)
def test_bad_config_names_the_field(changes, message):
    with pytest.raises(SimulationConfigError, match=message.replace(".", r"\.").replace("+", r"\+")):
        load_scenario(simulation_cfg("tiny", **changes))


@pytest.mark.slow  # runs SUMO
def test_sumo_rejects_a_misspelt_vtype_attribute_and_leaves_nothing_behind(tmp_path):
    cfg = simulation_cfg("tiny", vehicles__types__car__attributes__sigmaa=0.3)
    with pytest.raises(SumoError, match="sigmaa"):
        simulate(cfg, tmp_path, progress=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_av_share_follows_the_penetration_knob(tmp_path):
    cfg = simulation_cfg(
        "tiny",
        duration_s=240,
        vehicles__av_penetration=0.5,
        vehicles__cacc_share=0.4,
        vehicles__truck_share=0.1,
        vehicles__motorcycle_share=0.0,
        demand__phases=[{"duration_s": 240, "mainline_vph_per_lane": 1800, "onramp_vph": 600}],
    )
    path = simulate(cfg, tmp_path, progress=False)
    vehicles = read_ngsim_text(path).drop_duplicates("Vehicle_ID")
    n = len(vehicles)
    assert n > 300
    av = vehicles[AUTOMATION_COLUMN] > 0
    # the binomial standard error of the AV share is < 0.03 at this n; allow ~3.5 of them
    assert av.mean() == pytest.approx(0.5, abs=0.1)
    assert (vehicles.loc[av, AUTOMATION_COLUMN] == 2).mean() == pytest.approx(0.4, abs=0.13)
    assert (vehicles["v_Class"] == 3).mean() == pytest.approx(0.1, abs=0.06)
    assert summarize(path)["vehicles"] == n


@pytest.mark.slow
def test_default_scenario_has_free_flow_congestion_braking_and_lane_changes(tmp_path):
    """The default road and demand, cut after its first free-flow phase and 180 s of peak."""
    cfg = simulation_cfg("default", duration_s=300)
    t = read_ngsim_text(simulate(cfg, tmp_path, progress=False))
    assert (t["v_Vel"] > 80.0).mean() > 0.05  # free flow (> 24 m/s)
    assert (t["v_Vel"] < 20.0).mean() > 0.01  # congestion (< 6 m/s)
    assert (t["v_Acc"] < -3.0 * FEET_PER_METRE).sum() > 100  # braking harder than 3 m/s^2
    assert lane_changes(t) > 50
    assert set(t["Lane_ID"]) == set(range(1, 7))  # 5 lanes + the auxiliary lane
