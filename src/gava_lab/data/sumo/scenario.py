"""The simulation config (``conf/simulation/*.yaml``), validated into frozen dataclasses.

Every key of a config node must be a field here (a typo is an error naming the key), every
number is checked against its range, and :func:`scenario_hash` fingerprints the resolved config
so that a changed knob produces a new output file.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any

from omegaconf import DictConfig, OmegaConf

from gava_lab.data.ngsim_format import AUTOMATION_ACC, AUTOMATION_CACC, AUTOMATION_HUMAN, FRAME_RATE_HZ

# Bump when the network, demand or FCD -> NGSIM conversion changes what a config produces.
GENERATOR_VERSION = 1
# Bump when gava_lab.data.sumo.measurement changes what an enabled measurement writes (counted in
# the file name only where the measurement is on, so that the other files keep their names).
MEASUREMENT_VERSION = 1

VEHICLE_KINDS = ("car", "truck", "motorcycle", "acc", "cacc")
AUTOMATION_OF_KIND = {
    "car": AUTOMATION_HUMAN,
    "truck": AUTOMATION_HUMAN,
    "motorcycle": AUTOMATION_HUMAN,
    "acc": AUTOMATION_ACC,
    "cacc": AUTOMATION_CACC,
}
NGSIM_CLASS_OF_KIND = {"car": 2, "truck": 3, "motorcycle": 1, "acc": 2, "cacc": 2}
REQUIRED_CAR_FOLLOW_MODEL = {"acc": "ACC", "cacc": "CACC"}
# SUMO vType attributes that the generator sets itself from typed fields.
RESERVED_VTYPE_ATTRIBUTES = ("id", "vClass", "length", "width", "carFollowModel")


class SimulationConfigError(ValueError):
    """A simulation config node has a missing, unknown or out-of-range field."""


@dataclass(frozen=True)
class OnRamp:
    """A one-lane on-ramp joining at the start of the study area through an auxiliary lane.

    The auxiliary (acceleration) lane is an extra lane on the right of the study area
    (Lane_ID ``lanes + 1``) for ``auxiliary_lane_m`` metres; ramp vehicles must merge left
    before it ends.
    """

    enabled: bool = False
    length_m: float = 250.0
    speed_limit_mps: float = 22.0
    auxiliary_lane_m: float = 300.0


@dataclass(frozen=True)
class LaneDrop:
    """The ``lanes_dropped`` rightmost lanes end ``distance_after_study_m`` after the study area."""

    enabled: bool = False
    lanes_dropped: int = 1
    distance_after_study_m: float = 150.0


@dataclass(frozen=True)
class Road:
    lanes: int
    lane_width_m: float
    speed_limit_mps: float
    warmup_length_m: float
    study_length_m: float
    runout_length_m: float
    onramp: OnRamp = field(default_factory=OnRamp)
    lane_drop: LaneDrop = field(default_factory=LaneDrop)

    @property
    def study_lanes(self) -> int:
        """Lanes inside the study area, the auxiliary lane included."""
        return self.lanes + (1 if self.onramp.enabled else 0)


@dataclass(frozen=True)
class DemandPhase:
    duration_s: float
    mainline_vph_per_lane: float
    onramp_vph: float = 0.0


@dataclass(frozen=True)
class Demand:
    """Inflow, as phases cycled from t = 0 until the end of the simulation.

    ``depart_lanes``: SUMO lane indices of the upstream edge (0 = rightmost) that receive
    ``mainline_vph_per_lane`` each; ``None`` = every lane.
    """

    phases: tuple[DemandPhase, ...]
    arrivals: str = "poisson"
    depart_lanes: tuple[int, ...] | None = None
    depart_speed: str = "max"


@dataclass(frozen=True)
class VehicleType:
    """One vehicle kind; ``lengths_m`` are equally likely variants (one SUMO vType each).

    ``attributes`` go verbatim onto the SUMO ``<vType>`` (accel, decel, sigma, tau,
    speedFactor, lc* ...); SUMO's XML schema validation rejects unknown names.
    """

    car_follow_model: str
    sumo_vclass: str
    lengths_m: tuple[float, ...]
    width_m: float
    attributes: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Vehicles:
    """The vehicle mix. Shares are fractions of all inserted vehicles.

    ``av_penetration`` = share of automated vehicles (all of them passenger cars), split into
    CACC (``cacc_share``) and ACC (the rest); humans are cars, trucks and motorcycles.
    """

    av_penetration: float
    cacc_share: float
    truck_share: float
    motorcycle_share: float
    types: Mapping[str, VehicleType]

    def kind_probabilities(self) -> dict[str, float]:
        acc = self.av_penetration * (1.0 - self.cacc_share)
        cacc = self.av_penetration * self.cacc_share
        car = 1.0 - self.av_penetration - self.truck_share - self.motorcycle_share
        return {
            "car": car,
            "truck": self.truck_share,
            "motorcycle": self.motorcycle_share,
            "acc": acc,
            "cacc": cacc,
        }


@dataclass(frozen=True)
class LaneChange:
    """Continuous lane changes taking ``duration_s`` (LC2013), or the sublane model (SL2015)
    when ``lateral_resolution_m`` is set (then ``duration_s`` is not used)."""

    duration_s: float = 3.0
    lateral_resolution_m: float | None = None


# SUMO's driver state device (sumo.dlr.de/docs/Driver_State.html): parameter -> SUMO's default.
# At the defaults the device models a perfectly aware driver (no error); initialAwareness < 1
# turns the perception errors on.
DRIVERSTATE_DEFAULTS = {
    "initialAwareness": 1.0,
    "minAwareness": 0.1,
    "errorTimeScaleCoefficient": 100.0,
    "errorNoiseIntensityCoefficient": 0.2,
    "speedDifferenceErrorCoefficient": 0.15,
    "headwayErrorCoefficient": 0.75,
    "freeSpeedErrorCoefficient": 0.0,
    "speedDifferenceChangePerceptionThreshold": 0.1,
    "headwayChangePerceptionThreshold": 0.1,
    "maximalReactionTime": -1.0,
}


@dataclass(frozen=True)
class LateralWander:
    """Lane-keeping imperfection of human drivers: SL2015's ``lcSigma`` (m) on their vTypes;
    needs the sublane model (``lane_change.lateral_resolution_m``)."""

    enabled: bool = False
    lc_sigma: float = 0.0


@dataclass(frozen=True)
class Perception:
    """Perception errors of human drivers: SUMO's driver state device on their vTypes, with
    ``driverstate`` parameters (names of :data:`DRIVERSTATE_DEFAULTS`; the rest at SUMO's defaults)."""

    enabled: bool = False
    driverstate: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class HumanDrivers:
    """Imperfections of the human-driven kinds (car, truck, motorcycle); automated vehicles
    stay exact. Each part has its own switch."""

    lateral_wander: LateralWander = field(default_factory=LateralWander)
    perception: Perception = field(default_factory=Perception)


@dataclass(frozen=True)
class PositionNoise:
    longitudinal_m: float = 0.0
    lateral_m: float = 0.0


@dataclass(frozen=True)
class Smoothing:
    """Widths (s) of the symmetric exponential moving average (Thiemann, Treiber & Kesting 2008)
    applied to positions, then to the speeds derived from them, then to the accelerations."""

    position_s: float = 0.5
    speed_s: float = 1.0
    acceleration_s: float = 1.0


@dataclass(frozen=True)
class Measurement:
    """What a video-tracking data set does to the true trajectories before they are written:
    Gaussian position noise per frame (its own ``seed``), smoothing, and speeds and accelerations
    derived from the smoothed positions (:mod:`gava_lab.data.sumo.measurement`)."""

    enabled: bool = False
    seed: int = 0
    position_noise: PositionNoise = field(default_factory=PositionNoise)
    smoothing: Smoothing = field(default_factory=Smoothing)
    causal: bool = False  # past frames only, as an online tracker (measurement.py); False: as data sets


@dataclass(frozen=True)
class Scenario:
    name: str
    seed: int
    duration_s: float
    record_start_s: float
    step_length_s: float
    global_time_origin_ms: int
    time_to_teleport_s: float
    road: Road
    demand: Demand
    vehicles: Vehicles
    lane_change: LaneChange = field(default_factory=LaneChange)
    humans: HumanDrivers = field(default_factory=HumanDrivers)
    measurement: Measurement = field(default_factory=Measurement)

    @property
    def x_study_start(self) -> float:
        return self.road.warmup_length_m

    @property
    def x_study_end(self) -> float:
        return self.road.warmup_length_m + self.road.study_length_m

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _build(cls: type, node: Any, where: str) -> Any:
    if not isinstance(node, Mapping):
        raise SimulationConfigError(f"{where}: expected a mapping, got {type(node).__name__}")
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(node) - names)
    if unknown:
        raise SimulationConfigError(f"{where}: unknown key(s) {unknown}; expected some of {sorted(names)}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in node:
            if f.default is MISSING and f.default_factory is MISSING:
                raise SimulationConfigError(f"{where}: missing key '{f.name}'")
            continue
        kwargs[f.name] = node[f.name]
    return cls(**kwargs)


def _number(
    value: Any, where: str, low: float | None = None, high: float | None = None, strict_low: bool = False
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SimulationConfigError(f"{where}: expected a finite number, got {value!r}")
    if low is not None and (value <= low if strict_low else value < low):
        raise SimulationConfigError(f"{where}: expected {'>' if strict_low else '>='} {low}, got {value}")
    if high is not None and value > high:
        raise SimulationConfigError(f"{where}: expected <= {high}, got {value}")
    return float(value)


def _integer(value: Any, where: str, low: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SimulationConfigError(f"{where}: expected an integer, got {value!r}")
    if low is not None and value < low:
        raise SimulationConfigError(f"{where}: expected >= {low}, got {value}")
    return int(value)


def _as_plain(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    return json.loads(json.dumps(cfg))


def load_scenario(cfg: DictConfig | Mapping[str, Any]) -> Scenario:
    """Validate a ``simulation`` config node (or a root config holding one under ``simulation``)."""
    raw = _as_plain(cfg)
    if "simulation" in raw and "road" not in raw:
        raw = raw["simulation"]
    s = "simulation"
    top = dict(raw)
    for key in ("road", "demand", "vehicles", "lane_change", "humans", "measurement"):
        if key in top and not isinstance(top[key], Mapping):
            raise SimulationConfigError(f"{s}.{key}: expected a mapping")

    road_raw = dict(top.get("road") or {})
    road_raw["onramp"] = _build(OnRamp, road_raw.get("onramp", {}), f"{s}.road.onramp")
    road_raw["lane_drop"] = _build(LaneDrop, road_raw.get("lane_drop", {}), f"{s}.road.lane_drop")
    top["road"] = _build(Road, road_raw, f"{s}.road")

    demand_raw = dict(top.get("demand") or {})
    phases = demand_raw.get("phases")
    if not isinstance(phases, list) or not phases:
        raise SimulationConfigError(f"{s}.demand.phases: expected a non-empty list of phases")
    demand_raw["phases"] = tuple(
        _build(DemandPhase, p, f"{s}.demand.phases[{i}]") for i, p in enumerate(phases)
    )
    if demand_raw.get("depart_lanes") is not None:
        demand_raw["depart_lanes"] = tuple(demand_raw["depart_lanes"])
    top["demand"] = _build(Demand, demand_raw, f"{s}.demand")

    veh_raw = dict(top.get("vehicles") or {})
    types_raw = veh_raw.get("types")
    if not isinstance(types_raw, Mapping):
        raise SimulationConfigError(f"{s}.vehicles.types: expected a mapping of {list(VEHICLE_KINDS)}")
    unknown = sorted(set(types_raw) - set(VEHICLE_KINDS))
    missing = sorted(set(VEHICLE_KINDS) - set(types_raw))
    if unknown or missing:
        raise SimulationConfigError(
            f"{s}.vehicles.types: expected exactly {list(VEHICLE_KINDS)}; "
            f"unknown {unknown}, missing {missing}"
        )
    types = {}
    for kind in VEHICLE_KINDS:
        t = dict(types_raw[kind])
        if "lengths_m" in t:
            t["lengths_m"] = tuple(t["lengths_m"])
        t["attributes"] = dict(t.get("attributes") or {})
        types[kind] = _build(VehicleType, t, f"{s}.vehicles.types.{kind}")
    veh_raw["types"] = types
    top["vehicles"] = _build(Vehicles, veh_raw, f"{s}.vehicles")

    top["lane_change"] = _build(LaneChange, top.get("lane_change", {}), f"{s}.lane_change")
    top["humans"] = _build_humans(top.get("humans") or {}, f"{s}.humans")
    top["measurement"] = _build_measurement(top.get("measurement") or {}, f"{s}.measurement")
    scenario = _build(Scenario, top, s)
    _validate(scenario)
    return scenario


def _mapping(node: Any, where: str) -> dict[str, Any]:
    if not isinstance(node, Mapping):
        raise SimulationConfigError(f"{where}: expected a mapping, got {node!r}")
    return dict(node)


def _build_humans(node: Any, where: str) -> HumanDrivers:
    raw = _mapping(node, where)
    raw["lateral_wander"] = _build(LateralWander, raw.get("lateral_wander") or {}, f"{where}.lateral_wander")
    perception = _mapping(raw.get("perception") or {}, f"{where}.perception")
    perception["driverstate"] = _mapping(perception.get("driverstate") or {}, f"{where}.perception.driverstate")
    raw["perception"] = _build(Perception, perception, f"{where}.perception")
    return _build(HumanDrivers, raw, where)


def _build_measurement(node: Any, where: str) -> Measurement:
    raw = _mapping(node, where)
    raw["position_noise"] = _build(PositionNoise, raw.get("position_noise") or {}, f"{where}.position_noise")
    raw["smoothing"] = _build(Smoothing, raw.get("smoothing") or {}, f"{where}.smoothing")
    return _build(Measurement, raw, where)


def _validate(sc: Scenario) -> None:
    """Check every field's range, section by section (the first failure raises)."""
    s = "simulation"
    _validate_run(sc, s)
    _validate_road(sc.road, f"{s}.road")
    _validate_demand(sc.demand, sc.road, f"{s}.demand")
    _validate_vehicles(sc.vehicles, f"{s}.vehicles")
    _validate_lane_change(sc.lane_change, sc.road, f"{s}.lane_change")
    _validate_humans(sc.humans, sc, f"{s}.humans")
    _validate_measurement(sc.measurement, f"{s}.measurement")


def _boolean(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise SimulationConfigError(f"{where}: expected true or false, got {value!r}")
    return value


def _validate_humans(h: HumanDrivers, sc: Scenario, w: str) -> None:
    """The switches; lcSigma only with the sublane model; driver state names and ranges."""
    if _boolean(h.lateral_wander.enabled, f"{w}.lateral_wander.enabled"):
        _number(h.lateral_wander.lc_sigma, f"{w}.lateral_wander.lc_sigma", 0.0, 2.0)
        if sc.lane_change.lateral_resolution_m is None:
            raise SimulationConfigError(
                f"{w}.lateral_wander.enabled: lcSigma acts only in SUMO's sublane model; set "
                f"simulation.lane_change.lateral_resolution_m (e.g. 0.4)"
            )
        for kind in VEHICLE_KINDS:
            if AUTOMATION_OF_KIND[kind] == AUTOMATION_HUMAN and "lcSigma" in sc.vehicles.types[kind].attributes:
                raise SimulationConfigError(
                    f"simulation.vehicles.types.{kind}.attributes.lcSigma: set by {w}.lateral_wander.lc_sigma; remove it"
                )
    if _boolean(h.perception.enabled, f"{w}.perception.enabled"):
        for name, value in h.perception.driverstate.items():
            where = f"{w}.perception.driverstate.{name}"
            if name not in DRIVERSTATE_DEFAULTS:
                raise SimulationConfigError(f"{where}: unknown driver state parameter; expected some of "
                                            f"{sorted(DRIVERSTATE_DEFAULTS)}")
            if name in ("initialAwareness", "minAwareness"):
                _number(value, where, 0.0, 1.0, strict_low=True)
            elif name != "maximalReactionTime":
                _number(value, where, 0.0)
            else:
                _number(value, where)


def _validate_measurement(m: Measurement, w: str) -> None:
    """Seed, noise sigmas, smoothing widths and the causal switch when the measurement is on."""
    if not _boolean(m.enabled, f"{w}.enabled"):
        return
    _boolean(m.causal, f"{w}.causal")
    _integer(m.seed, f"{w}.seed", 0)
    _number(m.position_noise.longitudinal_m, f"{w}.position_noise.longitudinal_m", 0.0, 5.0)
    _number(m.position_noise.lateral_m, f"{w}.position_noise.lateral_m", 0.0, 2.0)
    for name in ("position_s", "speed_s", "acceleration_s"):
        _number(getattr(m.smoothing, name), f"{w}.smoothing.{name}", 0.0, 5.0)


def _validate_run(sc: Scenario, s: str) -> None:
    """Name, seed and the timing fields of the run."""
    if not isinstance(sc.name, str) or not sc.name.replace("_", "").replace("-", "").isalnum():
        raise SimulationConfigError(
            f"{s}.name: expected a short name of letters, digits, '-' or '_', got {sc.name!r}"
        )
    _integer(sc.seed, f"{s}.seed", 0)
    _number(sc.duration_s, f"{s}.duration_s", 0.0, strict_low=True)
    _number(sc.record_start_s, f"{s}.record_start_s", 0.0, sc.duration_s)
    if sc.record_start_s >= sc.duration_s:
        raise SimulationConfigError(
            f"{s}.record_start_s: must be < duration_s ({sc.duration_s}), got {sc.record_start_s}"
        )
    if not math.isclose(_number(sc.step_length_s, f"{s}.step_length_s"), 1.0 / FRAME_RATE_HZ):
        raise SimulationConfigError(
            f"{s}.step_length_s: NGSIM frames are {FRAME_RATE_HZ} Hz, so the step must be "
            f"{1.0 / FRAME_RATE_HZ} s, got {sc.step_length_s}"
        )
    _integer(sc.global_time_origin_ms, f"{s}.global_time_origin_ms", 0)
    _number(sc.time_to_teleport_s, f"{s}.time_to_teleport_s")


def _validate_road(r: Road, w: str) -> None:
    """Lanes, lengths, and the on-ramp and lane drop when enabled."""
    _integer(r.lanes, f"{w}.lanes", 1)
    _number(r.lane_width_m, f"{w}.lane_width_m", 2.0, 6.0)
    _number(r.speed_limit_mps, f"{w}.speed_limit_mps", 0.0, 70.0, strict_low=True)
    _number(r.warmup_length_m, f"{w}.warmup_length_m", 1.0)
    _number(r.study_length_m, f"{w}.study_length_m", 10.0)
    _number(r.runout_length_m, f"{w}.runout_length_m", 10.0)
    if r.onramp.enabled:
        _number(r.onramp.length_m, f"{w}.onramp.length_m", 20.0)
        _number(r.onramp.speed_limit_mps, f"{w}.onramp.speed_limit_mps", 0.0, 70.0, strict_low=True)
        _number(r.onramp.auxiliary_lane_m, f"{w}.onramp.auxiliary_lane_m", 20.0, r.study_length_m)
    if r.lane_drop.enabled:
        _integer(r.lane_drop.lanes_dropped, f"{w}.lane_drop.lanes_dropped", 1)
        if r.lane_drop.lanes_dropped >= r.lanes:
            raise SimulationConfigError(
                f"{w}.lane_drop.lanes_dropped: must leave at least one of {r.lanes} lanes, "
                f"got {r.lane_drop.lanes_dropped}"
            )
        _number(r.lane_drop.distance_after_study_m, f"{w}.lane_drop.distance_after_study_m", 0.0)
        if r.lane_drop.distance_after_study_m >= r.runout_length_m - 10.0:
            raise SimulationConfigError(
                f"{w}.lane_drop.distance_after_study_m: must be < runout_length_m - 10 "
                f"({r.runout_length_m - 10.0})"
            )


def _validate_demand(d: Demand, r: Road, w: str) -> None:
    """Phases (on-ramp flow only with an on-ramp), arrivals and depart lanes of ``r``."""
    for i, p in enumerate(d.phases):
        _number(p.duration_s, f"{w}.phases[{i}].duration_s", 0.0, strict_low=True)
        _number(p.mainline_vph_per_lane, f"{w}.phases[{i}].mainline_vph_per_lane", 0.0, 3600.0)
        _number(p.onramp_vph, f"{w}.phases[{i}].onramp_vph", 0.0, 3600.0)
        if p.onramp_vph > 0 and not r.onramp.enabled:
            raise SimulationConfigError(
                f"{w}.phases[{i}].onramp_vph: {p.onramp_vph} > 0 but road.onramp.enabled is false"
            )
    if d.arrivals not in ("poisson", "uniform"):
        raise SimulationConfigError(f"{w}.arrivals: expected 'poisson' or 'uniform', got {d.arrivals!r}")
    if d.depart_lanes is not None:
        for lane in d.depart_lanes:
            _integer(lane, f"{w}.depart_lanes", 0)
            if lane >= r.lanes:
                raise SimulationConfigError(f"{w}.depart_lanes: SUMO lane index {lane} >= lanes ({r.lanes})")
        if len(set(d.depart_lanes)) != len(d.depart_lanes) or not d.depart_lanes:
            raise SimulationConfigError(
                f"{w}.depart_lanes: expected distinct lane indices, got {list(d.depart_lanes)}"
            )
    if not isinstance(d.depart_speed, str):
        raise SimulationConfigError(f"{w}.depart_speed: expected a SUMO departSpeed value such as 'max'")


def _validate_vehicles(v: Vehicles, w: str) -> None:
    """Shares of the mix and each vehicle type's model, sizes and attributes."""
    _number(v.av_penetration, f"{w}.av_penetration", 0.0, 1.0)
    _number(v.cacc_share, f"{w}.cacc_share", 0.0, 1.0)
    _number(v.truck_share, f"{w}.truck_share", 0.0, 1.0)
    _number(v.motorcycle_share, f"{w}.motorcycle_share", 0.0, 1.0)
    if v.av_penetration + v.truck_share + v.motorcycle_share > 1.0 + 1e-9:
        raise SimulationConfigError(
            f"{w}: av_penetration + truck_share + motorcycle_share must be <= 1, got "
            f"{v.av_penetration + v.truck_share + v.motorcycle_share}"
        )
    for kind, t in v.types.items():
        tw = f"{w}.types.{kind}"
        if kind in REQUIRED_CAR_FOLLOW_MODEL and t.car_follow_model != REQUIRED_CAR_FOLLOW_MODEL[kind]:
            raise SimulationConfigError(
                f"{tw}.car_follow_model: must be {REQUIRED_CAR_FOLLOW_MODEL[kind]!r}, "
                f"got {t.car_follow_model!r}"
            )
        if not t.lengths_m:
            raise SimulationConfigError(f"{tw}.lengths_m: expected at least one length")
        for length in t.lengths_m:
            _number(length, f"{tw}.lengths_m", 0.5, 30.0)
        _number(t.width_m, f"{tw}.width_m", 0.3, 3.5)
        reserved = sorted(set(t.attributes) & set(RESERVED_VTYPE_ATTRIBUTES))
        if reserved:
            raise SimulationConfigError(f"{tw}.attributes: {reserved} are set from typed fields; remove them")


def _validate_lane_change(lc: LaneChange, r: Road, w: str) -> None:
    """Lane-change duration and the sublane resolution (at most ``r``'s lane width)."""
    _number(lc.duration_s, f"{w}.duration_s", 0.0)
    if lc.lateral_resolution_m is not None:
        _number(lc.lateral_resolution_m, f"{w}.lateral_resolution_m", 0.0, r.lane_width_m, strict_low=True)


def scenario_hash(scenario: Scenario, sumo_version: str, length: int = 10) -> str:
    """Short fingerprint of the resolved config, the SUMO version and the generator version.

    The human-driver and measurement sections count only where they differ from their defaults
    (all off), and ``measurement.causal`` only where it is on, so that a scenario written before
    they existed keeps its file name."""
    fingerprint = scenario.to_dict()
    for key, default in (("humans", HumanDrivers()), ("measurement", Measurement())):
        if getattr(scenario, key) == default:
            del fingerprint[key]
    if not scenario.measurement.causal:
        fingerprint.get("measurement", {}).pop("causal", None)
    versions = {"sumo": sumo_version, "generator": GENERATOR_VERSION}
    if scenario.measurement.enabled:
        versions["measurement"] = MEASUREMENT_VERSION
    payload = json.dumps(
        {"scenario": fingerprint, **versions},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(payload.encode()).hexdigest()[:length]
