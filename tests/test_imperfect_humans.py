"""Issue 33: the imperfect-human scenario (``simulation=imperfect``). Each part has its own switch
and a test that fails without it: lane-keeping wander (human lateral spread above the AVs'),
perception errors (the driver state device on human vTypes only, and it changes the traffic),
measurement (noise of the configured sigma, smoothing, derived speeds; same seed, same bytes);
and the statistics compared with real NGSIM rows."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from gava_lab.config import CONF_DIR
from gava_lab.data.readers.ngsim import ngsim_to_tracks, read_ngsim_raw
from gava_lab.data.sumo import SimulationConfigError, load_scenario, read_ngsim_text, scenario_hash, simulate
from gava_lab.data.sumo.measurement import backward_difference, central_difference, exponential_smoothing, measure
from gava_lab.data.sumo.network import write_routes
from gava_lab.data.sumo.scenario import Measurement, PositionNoise, Smoothing
from gava_lab.data.traffic_stats import lane_change_durations, trajectory_statistics

REPO = Path(__file__).resolve().parents[1]
REAL_MINUTE = REPO.parent / "shared" / "data" / "ngsim-i80-first-minute" / "i80-0400-first-minute-interp10hz.txt"
needs_real_minute = pytest.mark.skipif(not REAL_MINUTE.is_file(),
                                       reason=f"the real NGSIM minute is absent ({REAL_MINUTE})")


def tiny_imperfect(**changes):
    """``simulation=tiny`` with the imperfect scenario's human and measurement sections and its
    sublane resolution; ``changes`` are dotted keys with ``__`` (``humans__perception__enabled``)."""
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        tiny = compose(overrides=["+simulation=tiny"]).simulation
        imperfect = compose(overrides=["+simulation=imperfect"]).simulation
    cfg = OmegaConf.merge(OmegaConf.to_container(tiny), {"name": "tiny_imperfect", "lane_change": imperfect.lane_change,
                                 "humans": imperfect.humans, "measurement": imperfect.measurement})
    OmegaConf.set_struct(cfg, False)
    for key, value in changes.items():
        OmegaConf.update(cfg, key.replace("__", "."), value, merge=False)
    return cfg


def tracks_of(path: Path) -> pd.DataFrame:
    return ngsim_to_tracks(read_ngsim_raw(path), 1)


def lateral_spread_by_automation(tracks: pd.DataFrame) -> tuple[float, float]:
    """Median within-stint lateral spread (m) of human-driven and of automated vehicles."""
    human = trajectory_statistics(tracks, humans_only=True)["lateral_spread_m"]
    automated = trajectory_statistics(tracks.assign(automation=np.where(tracks["automation"] > 0, 0, 1)),
                                      humans_only=True)["lateral_spread_m"]
    return human, automated


@pytest.fixture(scope="module")
def truth(tmp_path_factory):
    """The tiny scenario with wander and perception, without the measurement: true positions."""
    return simulate(tiny_imperfect(measurement__enabled=False), tmp_path_factory.mktemp("truth"), progress=False)


@pytest.mark.slow  # runs SUMO
def test_lane_keeping_wander_spreads_humans_and_not_the_automated_vehicles(truth, tmp_path):
    human, automated = lateral_spread_by_automation(tracks_of(truth))
    assert automated < 0.01 < 0.03 < human
    still = simulate(tiny_imperfect(measurement__enabled=False, humans__lateral_wander__enabled=False), tmp_path,
                     progress=False)
    human_still, _ = lateral_spread_by_automation(tracks_of(still))
    assert human_still < 0.01


def test_perception_puts_the_driver_state_device_on_human_vtypes_only(tmp_path):
    sc = load_scenario(tiny_imperfect())
    from gava_lab.data.sumo.network import write_plain_network

    _, _, _, layout = write_plain_network(sc, tmp_path)
    write_routes(sc, layout, tmp_path / "demand.rou.xml")
    devices = {v.get("id"): {p.get("key"): p.get("value") for p in v.iter("param")}
               for v in ET.parse(tmp_path / "demand.rou.xml").getroot().iter("vType")}
    for type_id, params in devices.items():
        human = type_id.startswith(("car", "truck", "motorcycle"))
        assert (params.get("has.driverstate.device") == "true") == human, type_id
        assert (params.get("device.driverstate.initialAwareness") == "0.600") == human, type_id
    lc_sigma = {v.get("id"): v.get("lcSigma") for v in ET.parse(tmp_path / "demand.rou.xml").getroot().iter("vType")}
    assert {k for k, v in lc_sigma.items() if v} == {k for k in lc_sigma if k.startswith(("car", "truck", "motorcycle"))}
    sc_off = load_scenario(tiny_imperfect(humans__perception__enabled=False))
    write_routes(sc_off, layout, tmp_path / "off.rou.xml")
    assert "driverstate" not in (tmp_path / "off.rou.xml").read_text()


@pytest.mark.slow  # runs SUMO
def test_perception_errors_change_how_humans_follow(truth, tmp_path):
    aware = simulate(tiny_imperfect(measurement__enabled=False, humans__perception__enabled=False), tmp_path,
                     progress=False)
    with_errors, without = read_ngsim_text(truth), read_ngsim_text(aware)
    assert len(with_errors) != len(without) or not np.allclose(with_errors["Local_Y"], without["Local_Y"])


def test_measured_noise_equals_the_configured_sigma():
    n, vehicle = 200_000, np.repeat(np.arange(100), 2_000)
    lon, lat = np.tile(np.arange(2_000) * 2.0, 100).astype(float), np.full(n, 5.0)
    m = Measurement(enabled=True, seed=3, position_noise=PositionNoise(0.3, 0.1), smoothing=Smoothing(0.0, 0.0, 0.0))
    measured_lon, measured_lat, _, _ = measure(vehicle, lon, lat, m)
    assert np.std(measured_lon - lon) == pytest.approx(0.3, rel=0.01)
    assert np.std(measured_lat - lat) == pytest.approx(0.1, rel=0.01)
    smoothed = measure(vehicle, lon, lat, Measurement(enabled=True, seed=3, position_noise=PositionNoise(0.3, 0.1)))
    assert np.std(smoothed[1] - lat) < 0.05  # the smoothing takes most of it out


def test_speeds_and_accelerations_are_derived_from_the_positions():
    """Without noise, a track accelerating at 1 m/s^2 from 10 m/s reads its true speed and
    acceleration away from its ends (and the moving average keeps a straight line straight)."""
    t = np.arange(300) / 10.0
    vehicle = np.zeros(300, dtype=int)
    lon = 10.0 * t + 0.5 * t**2
    _, _, speed, accel = measure(vehicle, lon, np.full(300, 2.0), Measurement(enabled=True, seed=0))
    np.testing.assert_allclose(speed[40:260], 10.0 + t[40:260], atol=0.01)
    np.testing.assert_allclose(accel[60:240], 1.0, atol=0.01)
    np.testing.assert_allclose(speed, 10.0 + t, atol=0.35)  # near the ends too
    np.testing.assert_allclose(exponential_smoothing(10.0 * t, vehicle, 0.5), 10.0 * t, atol=1e-9)  # lines stay lines
    np.testing.assert_allclose(central_difference(t, vehicle), 1.0, atol=1e-9)


def test_the_smoothing_stays_inside_each_track():
    vehicle = np.repeat([1, 2], 50)
    values = np.r_[np.zeros(50), np.full(50, 100.0)]
    np.testing.assert_allclose(exponential_smoothing(values, vehicle, 0.5), values, atol=1e-9)


def accelerating_tracks() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two tracks of 300 frames accelerating at 1 m/s^2 from 10 m/s: (vehicle, t, lon, lat) [600]."""
    t = np.tile(np.arange(300) / 10.0, 2)
    return np.repeat([4, 9], 300), t, 10.0 * t + 0.5 * t**2, np.full(600, 2.0)


@pytest.mark.parametrize("causal", [False, True])
def test_causal_measurement_never_reads_a_later_true_position(causal):
    """Move every true position after frame 150 of the first track: with ``causal`` no measured
    value at frames 1..150 changes (frame 0 takes frame 1's speed); two-sided smoothing changes
    the frames before 150 it reaches."""
    vehicle, _, lon, lat = accelerating_tracks()
    m = Measurement(enabled=True, seed=5, position_noise=PositionNoise(0.3, 0.1), smoothing=Smoothing(0.3, 0.2, 0.2),
                    causal=causal)
    moved_lon, moved_lat = lon.copy(), lat.copy()
    moved_lon[151:300] += np.linspace(0.0, 30.0, 149)
    moved_lat[151:300] -= 1.5
    before, after = measure(vehicle, lon, lat, m), measure(vehicle, moved_lon, moved_lat, m)
    unchanged = [np.array_equal(a[1:151], b[1:151]) for a, b in zip(before, after)]
    assert all(unchanged) if causal else not any(unchanged)
    assert all(np.array_equal(a[300:], b[300:]) for a, b in zip(before, after))  # the other track


def test_causal_measurement_reads_true_speeds_and_accelerations():
    """Without noise, the one-sided fits keep lines straight and read speed and acceleration of
    the accelerating tracks (the lag of a backward difference: half a frame)."""
    vehicle, t, lon, lat = accelerating_tracks()
    m = Measurement(enabled=True, seed=0, smoothing=Smoothing(0.3, 0.2, 0.2), causal=True)
    measured_lon, measured_lat, speed, accel = measure(vehicle, lon, lat, m)
    np.testing.assert_allclose(exponential_smoothing(10.0 * t, vehicle, 0.5, causal=True), 10.0 * t, atol=1e-9)
    np.testing.assert_allclose(backward_difference(t, vehicle), 1.0, atol=1e-9)
    np.testing.assert_allclose(measured_lat, 2.0, atol=1e-9)
    inside = (t > 2.0)
    np.testing.assert_allclose(measured_lon[inside], lon[inside], atol=0.05)
    np.testing.assert_allclose(speed[inside], 10.0 + t[inside] - 0.05, atol=0.02)
    np.testing.assert_allclose(accel[inside], 1.0, atol=0.01)


def test_the_causal_scenario_has_its_own_file_and_the_others_keep_theirs():
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        names = {sim: load_scenario(compose(overrides=[f"+simulation={sim}"]).simulation)
                 for sim in ("imperfect", "imperfect_causal")}
    assert names["imperfect_causal"].measurement.causal and not names["imperfect"].measurement.causal
    assert names["imperfect_causal"].measurement.position_noise == names["imperfect"].measurement.position_noise
    assert names["imperfect_causal"].measurement.seed == names["imperfect"].measurement.seed
    imperfect_off = load_scenario(tiny_imperfect())
    explicit_off = load_scenario(tiny_imperfect(measurement__causal=False))
    assert scenario_hash(imperfect_off, "1.0") == scenario_hash(explicit_off, "1.0")
    assert scenario_hash(load_scenario(tiny_imperfect(measurement__causal=True)), "1.0") != scenario_hash(imperfect_off, "1.0")


@pytest.mark.slow  # runs SUMO
def test_same_seed_same_bytes_and_the_noise_has_its_own_seed(truth, tmp_path):
    first = simulate(tiny_imperfect(), tmp_path / "a", progress=False)
    again = simulate(tiny_imperfect(), tmp_path / "b", progress=False)
    assert first.read_bytes() == again.read_bytes()
    reseeded = simulate(tiny_imperfect(measurement__seed=8), tmp_path / "c", progress=False)
    a, b = read_ngsim_text(first), read_ngsim_text(reseeded)
    assert len(a) == len(b) and not np.allclose(a["Local_X"], b["Local_X"])  # same traffic, other noise
    np.testing.assert_allclose(a["Local_Y"], b["Local_Y"], atol=1.5 * 3.28)  # within the noise
    true = read_ngsim_text(truth)
    assert len(true) == len(a) and not np.array_equal(true["Local_X"], a["Local_X"])


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"lane_change__lateral_resolution_m": None}, "lateral_wander.enabled: lcSigma acts only in SUMO's sublane"),
        ({"humans__perception__driverstate": {"awareness": 0.5}}, "perception.driverstate.awareness: unknown"),
        ({"humans__perception__driverstate": {"initialAwareness": 0.0}}, "initialAwareness: expected > 0"),
        ({"measurement__enabled": "maybe"}, "measurement.enabled: expected true or false"),
        ({"measurement__causal": "yes"}, "measurement.causal: expected true or false"),
        ({"measurement__position_noise__lateral_m": -0.1}, "position_noise.lateral_m: expected >= 0"),
        ({"humans__lateral_wander__sigma": 0.3}, "humans.lateral_wander: unknown key"),
    ],
)
def test_bad_imperfection_settings_name_the_key(changes, message):
    with pytest.raises(SimulationConfigError, match=message.replace(".", r"\.")):
        load_scenario(tiny_imperfect(**changes))


def test_scenarios_without_the_new_sections_keep_their_file_name():
    plain = load_scenario(tiny_imperfect(humans={}, measurement={}, lane_change={"duration_s": 3.0}))
    explicit_off = load_scenario(tiny_imperfect(
        humans={"lateral_wander": {"enabled": False}, "perception": {"enabled": False}},
        measurement={"enabled": False}, lane_change={"duration_s": 3.0}))
    assert scenario_hash(plain, "1.0") == scenario_hash(explicit_off, "1.0")
    assert scenario_hash(load_scenario(tiny_imperfect()), "1.0") != scenario_hash(plain, "1.0")


def test_lane_change_duration_of_a_hand_made_change():
    """A lateral move of one lane width at 1 m/s: its 10-90% transition takes 0.8 x 3.66 s."""
    t = np.arange(200)
    x = np.clip((t - 80) / 10.0, 0.0, 3.66) + 1.83
    lane = np.where(x < 3.66, 1, 2)
    tracks = pd.DataFrame({"vehicle_id": 1, "frame": t + 1, "x": x, "lane": lane})
    assert lane_change_durations(tracks) == pytest.approx([0.8 * 3.66], abs=0.1)


@needs_real_minute
def test_real_minute_statistics_are_those_of_human_traffic():
    stats = trajectory_statistics(tracks_of(REAL_MINUTE))
    assert stats["vehicles"] == 77 and stats["congested_share"] > 0.9
    assert 0.05 < stats["lateral_spread_m"] < 0.5
    assert stats["lane_change_duration_n"] >= 3


def test_realism_table_distances():
    """W1 and KS are 0 for a copy of the real samples and grow with a shift of 1 unit to 1."""
    from gava_lab.data.traffic_stats import STATISTICS
    from gava_lab.reporting.realism import REAL_SOURCE, nearer_than, statistics_table

    rng = np.random.default_rng(0)
    real = {s: rng.normal(size=2000) for s in STATISTICS}
    samples = {"all rows": {REAL_SOURCE: real, "copy": real, "shifted": {s: v + 1.0 for s, v in real.items()}}}
    table = statistics_table(samples).set_index(["source", "statistic"])
    assert (table.loc["copy", "w1_to_real"] == 0).all() and (table.loc["copy", "ks_to_real"] == 0).all()
    np.testing.assert_allclose(table.loc["shifted", "w1_to_real"], 1.0, atol=1e-9)
    assert table.loc[REAL_SOURCE, "w1_to_real"].isna().all()
    assert nearer_than(table.reset_index().assign(regime="all rows"), "copy", "shifted", "all rows").all()


def test_committed_realism_numbers_are_complete():
    """results/realism holds every regime x statistic x source, and the docs table's claim that
    the imperfect scenario is nearer the real minute on lateral spread, acceleration and jerk."""
    from gava_lab.data.traffic_stats import STATISTICS
    from gava_lab.reporting.realism import REGIMES, nearer_than, read_realism

    table, hist, provenance = read_realism(REPO / "results" / "realism")
    assert len(table) == len(REGIMES) * len(STATISTICS) * 3 and set(hist) == set(REGIMES)
    congested = [r for r in REGIMES if "congested" in r][0]
    nearer = nearer_than(table, "SUMO imperfect", "SUMO default", congested)
    assert nearer[["lateral_spread", "accel", "jerk"]].all()
    assert provenance["git"]["dirty"] is False
