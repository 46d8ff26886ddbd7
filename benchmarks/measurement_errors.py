"""How far a measurement's written positions, speeds and accelerations are from the truth.

Simulates a scenario with its measurement switched off (the true trajectories: the same traffic,
SUMO's own speeds and accelerations), applies the scenario's measurement and, with ``--grid``,
every causal smoothing of a grid of widths to it, and prints the RMS errors over the human-driven
rows from each track's 31st row on (a full 3 s history behind them). This chose the widths of
``simulation=imperfect_causal`` (docs/simulation.md, "Causal measurement").

    python benchmarks/measurement_errors.py [--scenario imperfect] [--grid] [--data-dir data/sumo]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json

import numpy as np

from gava_lab.config import compose
from gava_lab.data.ngsim_format import FEET_PER_METRE
from gava_lab.data.sumo import load_scenario, read_ngsim_text, simulate
from gava_lab.data.sumo.measurement import measure, track_bounds
from gava_lab.data.sumo.scenario import Measurement, Smoothing

GRID_S = {"position_s": (0.3, 0.5, 0.7, 1.0, 1.5), "speed_s": (0.2, 0.5, 1.0), "acceleration_s": (0.2, 0.5, 1.0, 2.0)}
HISTORY_ROWS = 30


def rms_errors(truth, m: Measurement) -> dict[str, float]:
    """RMS error (m, m, m/s, m/s^2) of ``m`` applied to the true table, human rows with a history."""
    vehicle = truth["Vehicle_ID"].to_numpy()
    lon, lat = truth["Local_Y"].to_numpy() / FEET_PER_METRE, truth["Local_X"].to_numpy() / FEET_PER_METRE
    first, _ = track_bounds(vehicle)
    keep = (truth["Automation_Type"].to_numpy() == 0) & (np.arange(len(vehicle)) - first >= HISTORY_ROWS)
    measured = measure(vehicle, lon, lat, m)
    true = (lon, lat, truth["v_Vel"].to_numpy() / FEET_PER_METRE, truth["v_Acc"].to_numpy() / FEET_PER_METRE)
    names = ("longitudinal_m", "lateral_m", "speed_m_s", "acceleration_m_s2")
    return {n: round(float(np.sqrt(np.mean((a - b)[keep] ** 2))), 3) for n, a, b in zip(names, measured, true)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="imperfect", help="a config of conf/simulation/ with a measurement")
    parser.add_argument("--grid", action="store_true", help="also every causal smoothing of the width grid")
    parser.add_argument("--data-dir", default="data/sumo", help="where the true trajectories are written or reused")
    args = parser.parse_args()
    cfg = compose("simulate", [f"simulation={args.scenario}", "simulation.measurement.enabled=false"]).simulation
    truth = read_ngsim_text(simulate(cfg, args.data_dir, progress=False)).sort_values(["Vehicle_ID", "Frame_ID"])
    measurement = load_scenario(compose("simulate", [f"simulation={args.scenario}"]).simulation).measurement
    rows = [{"measurement": args.scenario, "causal": measurement.causal, **dataclasses.asdict(measurement.smoothing),
             **rms_errors(truth, measurement)}]
    if args.grid:
        for widths in itertools.product(*GRID_S.values()):
            m = dataclasses.replace(measurement, causal=True, smoothing=Smoothing(*widths))
            rows.append({"measurement": "grid", "causal": True, **dict(zip(GRID_S, widths)), **rms_errors(truth, m)})
    print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
