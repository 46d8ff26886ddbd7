"""SUMO input files for a :class:`~gava_lab.data.sumo.scenario.Scenario`: the straight highway
network (nodes, edges, lane connections -> ``netconvert``) and the demand (vTypes + flows).

Geometry (network coordinates, metres, ``--offset.disable-normalization``): traffic drives
in +x; edges use SUMO's default ``spreadType="right"``, so the edge line y = 0 is the left
(median) border of the carriageway and lanes are stacked towards -y (SUMO lane 0, the
rightmost, is the most negative y). The study area spans x in
``[warmup_length_m, warmup_length_m + study_length_m]``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from gava_lab.data.ngsim_format import AUTOMATION_HUMAN
from gava_lab.data.sumo.scenario import (
    AUTOMATION_OF_KIND,
    NGSIM_CLASS_OF_KIND,
    VEHICLE_KINDS,
    Road,
    Scenario,
)

MAINLINE_ROUTE, ONRAMP_ROUTE, VEHICLE_MIX = "mainline", "onramp", "mix"


@dataclass(frozen=True)
class TypeInfo:
    """What the NGSIM writer needs to know about one SUMO vType."""

    ngsim_class: int
    automation: int
    length_m: float
    width_m: float


@dataclass(frozen=True)
class Layout:
    """Edge ids of the built network; ``study_edges`` hold the study area (internal edges of
    the junctions at its start, inside it and at its end included)."""

    mainline_edges: tuple[str, ...]
    onramp_edges: tuple[str, ...]
    study_edges: tuple[str, ...]
    study_junctions: tuple[str, ...]


def _fmt(value: float) -> str:
    return f"{value:.3f}"


def _write_xml(root: ET.Element, path: Path, schema: str) -> None:
    """Write with the schema declared, so SUMO validates the file (against its local copy)."""
    root.set("xmlns:xsi", "http://www.w3.org/2001/XMLSchema-instance")
    root.set("xsi:noNamespaceSchemaLocation", f"http://sumo.dlr.de/xsd/{schema}")
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def _aux_lane_ends_inside(road: Road) -> bool:
    """Whether the on-ramp's auxiliary lane ends inside the study area (at node ``aux_end``)."""
    return road.onramp.enabled and road.onramp.auxiliary_lane_m < road.study_length_m - 1e-6


def _lane_drop_at_study_end(road: Road) -> bool:
    """Whether the dropped lanes end at the study area's end (no ``lane_drop`` node)."""
    return road.lane_drop.enabled and road.lane_drop.distance_after_study_m <= 1e-6


def _kept_lanes(road: Road) -> int:
    """Lanes left after the lane drop (all of them without one)."""
    return road.lanes - road.lane_drop.lanes_dropped if road.lane_drop.enabled else road.lanes


def _mainline_nodes(sc: Scenario) -> dict[str, float]:
    """Node id -> x of the mainline nodes, upstream first (all at y = 0)."""
    road = sc.road
    drop = road.lane_drop
    nodes = {"start": 0.0, "study_start": sc.x_study_start}
    if _aux_lane_ends_inside(road):
        nodes["aux_end"] = sc.x_study_start + road.onramp.auxiliary_lane_m
    nodes["study_end"] = sc.x_study_end
    if drop.enabled and not _lane_drop_at_study_end(road):
        nodes["lane_drop"] = sc.x_study_end + drop.distance_after_study_m
    nodes["end"] = sc.x_study_end + road.runout_length_m
    return nodes


def _mainline_edges(road: Road) -> list[tuple[str, str, str, int]]:
    """(edge id, from, to, lanes) of the mainline, upstream first; the study edge carries the
    auxiliary lane when there is a ramp."""
    n, kept = road.lanes, _kept_lanes(road)
    edges: list[tuple[str, str, str, int]] = [("warmup", "start", "study_start", n)]
    if _aux_lane_ends_inside(road):
        edges += [
            ("study", "study_start", "aux_end", road.study_lanes),
            ("study_merged", "aux_end", "study_end", n),
        ]
    else:
        edges += [("study", "study_start", "study_end", road.study_lanes)]
    if road.lane_drop.enabled and not _lane_drop_at_study_end(road):
        edges += [("runout", "study_end", "lane_drop", n), ("runout_dropped", "lane_drop", "end", kept)]
    else:
        edges += [("runout", "study_end", "end", kept)]
    return edges


def _connect(con_root: ET.Element, src: str, dst: str, pairs: list[tuple[int, int]]) -> None:
    """Add a ``connection`` from lane ``from_lane`` of ``src`` to lane ``to_lane`` of ``dst`` per pair."""
    for from_lane, to_lane in pairs:
        ET.SubElement(
            con_root, "connection", attrib={"from": src, "to": dst},
            fromLane=str(from_lane), toLane=str(to_lane),
        )


def _connect_mainline(con_root: ET.Element, road: Road) -> None:
    """Lane connections along the mainline edges of :func:`_mainline_edges`."""
    n, kept, drop = road.lanes, _kept_lanes(road), road.lane_drop
    aux_inside, drop_at_end = _aux_lane_ends_inside(road), _lane_drop_at_study_end(road)
    shift = 1 if road.onramp.enabled else 0  # with a ramp, mainline lane i continues as study lane i + 1
    _connect(con_root, "warmup", "study", [(i, i + shift) for i in range(n)])
    last_study = "study"
    if aux_inside:
        _connect(con_root, "study", "study_merged", [(i + 1, i) for i in range(n)])
        last_study = "study_merged"
    last_lanes = n if aux_inside or not road.onramp.enabled else road.study_lanes
    first_runout_lanes = kept if drop_at_end else n
    offset = last_lanes - first_runout_lanes  # rightmost lanes of the study edge end there
    _connect(con_root, last_study, "runout", [(i + offset, i) for i in range(first_runout_lanes)])
    if drop.enabled and not drop_at_end:
        _connect(con_root, "runout", "runout_dropped", [(i + drop.lanes_dropped, i) for i in range(kept)])


def _add_onramp(sc: Scenario, node_root: ET.Element, edge_root: ET.Element, con_root: ET.Element) -> None:
    """The ramp's start node, its edge (joining at ``study_start``) and its connection."""
    road = sc.road
    ramp, x_study = road.onramp, sc.x_study_start
    y_right = -road.lanes * road.lane_width_m  # right border of the mainline = left border of the ramp at the gore
    length = ramp.length_m
    lateral = min(40.0, 0.2 * length)
    start = (x_study - length, y_right - lateral)
    ET.SubElement(node_root, "node", id="ramp_start", x=_fmt(start[0]), y=_fmt(start[1]), type="priority")
    # a diagonal approach, then parallel to the mainline for the last 30 % before the gore
    points = (start, (x_study - 0.3 * length, y_right), (x_study, y_right))
    shape = " ".join(f"{_fmt(px)},{_fmt(py)}" for px, py in points)
    ET.SubElement(
        edge_root, "edge", id="ramp", attrib={"from": "ramp_start", "to": "study_start"},
        numLanes="1", speed=_fmt(ramp.speed_limit_mps), width=_fmt(road.lane_width_m), priority="1", shape=shape,
    )
    _connect(con_root, "ramp", "study", [(0, 0)])


def write_plain_network(sc: Scenario, directory: Path) -> tuple[Path, Path, Path, Layout]:
    """Write ``*.nod.xml``, ``*.edg.xml``, ``*.con.xml`` for netconvert."""
    road = sc.road
    edges = _mainline_edges(road)
    mainline = tuple(e[0] for e in edges)
    node_root = ET.Element("nodes")
    for node_id, x in _mainline_nodes(sc).items():
        ET.SubElement(node_root, "node", id=node_id, x=_fmt(x), y="0.000", type="priority")
    edge_root = ET.Element("edges")
    for edge_id, src, dst, lanes in edges:
        ET.SubElement(
            edge_root, "edge", id=edge_id, attrib={"from": src, "to": dst},
            numLanes=str(lanes), speed=_fmt(road.speed_limit_mps), width=_fmt(road.lane_width_m), priority="2",
        )
    con_root = ET.Element("connections")
    _connect_mainline(con_root, road)
    onramp: tuple[str, ...] = ()
    if road.onramp.enabled:
        _add_onramp(sc, node_root, edge_root, con_root)
        onramp = ("ramp",) + mainline[1:]

    aux_inside = _aux_lane_ends_inside(road)
    study = ("study", "study_merged") if aux_inside else ("study",)
    junctions = ("study_start", "aux_end", "study_end") if aux_inside else ("study_start", "study_end")
    layout = Layout(
        mainline_edges=mainline, onramp_edges=onramp, study_edges=study, study_junctions=junctions
    )
    paths = (directory / "road.nod.xml", directory / "road.edg.xml", directory / "road.con.xml")
    for root, path, schema in zip(
        (node_root, edge_root, con_root), paths, ("nodes_file.xsd", "edges_file.xsd", "connections_file.xsd")
    ):
        _write_xml(root, path, schema)
    return paths[0], paths[1], paths[2], layout


def study_edge_selection(net_file: Path, layout: Layout, path: Path) -> Path:
    """Write a SUMO selection file of the study edges plus the internal edges of the
    junctions bounding the study area (for ``--fcd-output.filter-edges.input-file``)."""
    internal_prefixes = tuple(f":{j}_" for j in layout.study_junctions)
    ids = list(layout.study_edges)
    for edge in ET.parse(net_file).getroot().iter("edge"):
        edge_id = edge.get("id", "")
        if edge.get("function") == "internal" and edge_id.startswith(internal_prefixes):
            ids.append(edge_id)
    path.write_text("".join(f"edge:{i}\n" for i in ids))
    return path


def vehicle_types(sc: Scenario) -> tuple[dict[str, TypeInfo], dict[str, float]]:
    """SUMO vType id -> :class:`TypeInfo` and vType id -> probability in the mix (only kinds
    with a positive share are emitted)."""
    probabilities = sc.vehicles.kind_probabilities()
    infos: dict[str, TypeInfo] = {}
    mix: dict[str, float] = {}
    for kind in VEHICLE_KINDS:
        share = probabilities[kind]
        if share <= 0.0:
            continue
        t = sc.vehicles.types[kind]
        for j, length in enumerate(t.lengths_m):
            type_id = f"{kind}_{j}"
            infos[type_id] = TypeInfo(
                NGSIM_CLASS_OF_KIND[kind], AUTOMATION_OF_KIND[kind], float(length), float(t.width_m)
            )
            mix[type_id] = share / len(t.lengths_m)
    return infos, mix


def _demand_windows(sc: Scenario) -> list[tuple[float, float, float, float]]:
    """(begin, end, mainline vph per lane, on-ramp vph), the phases cycled over the run."""
    windows = []
    t = 0.0
    while t < sc.duration_s - 1e-9:
        for phase in sc.demand.phases:
            end = min(t + phase.duration_s, sc.duration_s)
            if end > t:
                windows.append((t, end, phase.mainline_vph_per_lane, phase.onramp_vph))
            t = end
            if t >= sc.duration_s - 1e-9:
                break
    return windows


def write_routes(sc: Scenario, layout: Layout, path: Path) -> dict[str, TypeInfo]:
    """Write the vTypes, the vType distribution, the routes and the flows."""
    infos, mix = vehicle_types(sc)
    root = ET.Element("routes")
    for type_id, info in infos.items():
        kind = type_id.rsplit("_", 1)[0]
        t = sc.vehicles.types[kind]
        attrib = {
            "id": type_id,
            "vClass": t.sumo_vclass,
            "length": _fmt(info.length_m),
            "width": _fmt(info.width_m),
            "carFollowModel": t.car_follow_model,
        }
        attrib.update({k: str(v).lower() if isinstance(v, bool) else str(v) for k, v in t.attributes.items()})
        human = AUTOMATION_OF_KIND[kind] == AUTOMATION_HUMAN
        if human and sc.humans.lateral_wander.enabled:
            attrib["lcSigma"] = _fmt(sc.humans.lateral_wander.lc_sigma)
        vtype = ET.SubElement(root, "vType", attrib=attrib)
        if human and sc.humans.perception.enabled:
            ET.SubElement(vtype, "param", key="has.driverstate.device", value="true")
            for name, value in sc.humans.perception.driverstate.items():
                ET.SubElement(vtype, "param", key=f"device.driverstate.{name}", value=_fmt(float(value)))
    ET.SubElement(
        root, "vTypeDistribution", id=VEHICLE_MIX,
        vTypes=" ".join(mix), probabilities=" ".join(f"{p:.9f}" for p in mix.values()),
    )
    ET.SubElement(root, "route", id=MAINLINE_ROUTE, edges=" ".join(layout.mainline_edges))
    if layout.onramp_edges:
        ET.SubElement(root, "route", id=ONRAMP_ROUTE, edges=" ".join(layout.onramp_edges))

    lanes = sc.demand.depart_lanes if sc.demand.depart_lanes is not None else tuple(range(sc.road.lanes))

    def flow(flow_id: str, route: str, lane: str, begin: float, end: float, vph: float) -> None:
        if vph <= 0.0:
            return
        if sc.demand.arrivals == "poisson":
            rate = {"period": f"exp({vph / 3600.0:.9f})"}  # exponential headways, mean 3600 / vph s
        else:
            rate = {"vehsPerHour": f"{vph:.6f}"}
        ET.SubElement(
            root, "flow", id=flow_id, type=VEHICLE_MIX, route=route, begin=f"{begin:.3f}", end=f"{end:.3f}",
            departLane=lane, departSpeed=sc.demand.depart_speed, departPos="base", attrib=rate,
        )

    for k, (begin, end, vph_lane, vph_ramp) in enumerate(_demand_windows(sc)):
        for lane in lanes:
            flow(f"m{k}l{lane}", MAINLINE_ROUTE, str(lane), begin, end, vph_lane)
        if layout.onramp_edges:
            flow(f"r{k}", ONRAMP_ROUTE, "0", begin, end, vph_ramp)
    _write_xml(root, path, "routes_file.xsd")
    return infos
