"""``simulate``: config -> SUMO run -> NGSIM-format text file (cached by config hash)."""

from __future__ import annotations

import json
import logging
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from gava_lab.data.ngsim_format import AUTOMATION_COLUMN, AUTOMATION_NAMES, CLASS_NAMES, FEET_PER_METRE
from gava_lab.data.sumo.convert import OUTPUT_COLUMNS, fcd_to_ngsim, read_fcd, write_ngsim
from gava_lab.data.sumo.network import study_edge_selection, write_plain_network, write_routes
from gava_lab.data.sumo.runner import build_network, read_statistics, run_simulation, sumo_version
from gava_lab.data.sumo.scenario import GENERATOR_VERSION, load_scenario, scenario_hash
from gava_lab.files import write_atomic

log = logging.getLogger(__name__)

HARD_BRAKING_FT_S2 = -3.0 * FEET_PER_METRE  # decelerations beyond 3 m/s^2
CONGESTED_FT_S = 10.0 * FEET_PER_METRE  # below 10 m/s (36 km/h)


def output_path(cfg: DictConfig | Mapping[str, Any], out_dir: str | Path) -> Path:
    """Where :func:`simulate` writes (or finds) the file for this config."""
    sc = load_scenario(cfg)
    return Path(out_dir) / f"sumo_{sc.name}_{scenario_hash(sc, sumo_version())}.txt"


def simulate(
    cfg: DictConfig | Mapping[str, Any], out_dir: str | Path, force: bool = False, progress: bool = True
) -> Path:
    """Simulate the scenario of a ``simulation`` config node and write NGSIM-format trajectories.

    Returns ``out_dir/sumo_<name>_<hash>.txt`` (19 columns: the 18 NGSIM ones plus
    ``Automation_Type``), with a ``.json`` sidecar holding the resolved config, the SUMO
    version, :func:`summarize_table` counts and SUMO's teleport/collision statistics (both
    files are byte-identical for the same config and seed). An existing file for the same
    config hash is reused unless ``force``. SUMO's progress goes to stderr when ``progress``.
    """
    sc = load_scenario(cfg)
    version = sumo_version()
    path = output_path(cfg, out_dir)
    out_dir = path.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    if path.is_file() and not force:
        log.info("reusing %s (same simulation config hash)", path)
        return path

    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f".sumo_{sc.name}_", dir=out_dir) as tmp:
        work = Path(tmp)
        nodes, edges, connections, layout = write_plain_network(sc, work)
        net = build_network(nodes, edges, connections, work / "road.net.xml")
        selection = study_edge_selection(net, layout, work / "study_edges.txt")
        types = write_routes(sc, layout, work / "demand.rou.xml")
        fcd_file, stats_file = run_simulation(
            sc, net, work / "demand.rou.xml", selection, work, progress=progress
        )
        simulated = time.perf_counter()
        table, dropped = fcd_to_ngsim(read_fcd(fcd_file), sc, types)
        summary = summarize_table(table)
        summary.update(rows_dropped_after_gap=dropped, sumo=read_statistics(stats_file))
        sidecar = {
            "file": path.name,
            "sumo_version": version,
            "generator_version": GENERATOR_VERSION,
            "columns": list(OUTPUT_COLUMNS),
            "simulation": sc.to_dict(),
            "summary": summary,
        }
        write_atomic(path.with_suffix(".json"), json.dumps(sidecar, indent=2, sort_keys=True))  # before the .txt, the cache key
        write_ngsim(table, path)
    finished = time.perf_counter()
    log.info(
        "wrote %s: %d rows, %d vehicles (SUMO %.1f s, conversion %.1f s)",
        path, summary["rows"], summary["vehicles"], simulated - started, finished - simulated,
    )
    return path


def read_ngsim_text(path: str | Path) -> pd.DataFrame:
    """Read a file written by :func:`simulate` (19 columns, no header)."""
    frame = pd.read_csv(path, sep=r"\s+", header=None, engine="c")
    if frame.shape[1] != len(OUTPUT_COLUMNS):
        raise ValueError(f"{path}: expected {len(OUTPUT_COLUMNS)} columns, found {frame.shape[1]}")
    frame.columns = list(OUTPUT_COLUMNS)
    return frame


def summarize_table(table: pd.DataFrame) -> dict[str, Any]:
    """Counts of an NGSIM table: rows, vehicles, frames, shares, lane changes, braking."""
    vehicles = table.drop_duplicates("Vehicle_ID")
    automation = vehicles[AUTOMATION_COLUMN].value_counts(normalize=True)
    classes = vehicles["v_Class"].value_counts(normalize=True)
    ordered = table.sort_values(["Vehicle_ID", "Frame_ID"], kind="stable")
    same_vehicle = ordered["Vehicle_ID"].to_numpy()[1:] == ordered["Vehicle_ID"].to_numpy()[:-1]
    lane_changes = int(np.count_nonzero(same_vehicle & (np.diff(ordered["Lane_ID"].to_numpy()) != 0)))
    return {
        "rows": int(len(table)),
        "vehicles": int(len(vehicles)),
        "frames": int(table["Frame_ID"].nunique()),
        "lanes": sorted(int(v) for v in table["Lane_ID"].unique()),
        "automation_share": {AUTOMATION_NAMES[int(k)]: round(float(v), 4) for k, v in automation.items()},
        "class_share": {CLASS_NAMES[int(k)]: round(float(v), 4) for k, v in classes.items()},
        "lane_changes": lane_changes,
        "hard_braking_rows": int(np.count_nonzero(table["v_Acc"].to_numpy() < HARD_BRAKING_FT_S2)),
        "congested_row_share": round(float(np.mean(table["v_Vel"].to_numpy() < CONGESTED_FT_S)), 4),
        "mean_speed_ft_s": round(float(table["v_Vel"].mean()), 3),
    }


def summarize(path: str | Path) -> dict[str, Any]:
    """:func:`summarize_table` of a file written by :func:`simulate`."""
    return summarize_table(read_ngsim_text(path))

