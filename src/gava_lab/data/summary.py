"""Counts of a sample store (``meta['summary']``: vehicles, samples per split, maneuver classes,
AV share) and their display."""

from __future__ import annotations

import numpy as np

from gava_lab.data.batch import LAT_NAMES, LON_NAMES
from gava_lab.data.ngsim_format import AUTOMATION_NAMES
from gava_lab.data.store import SPLITS, SampleStore


def summarize(store: SampleStore) -> dict:
    """Counts a newcomer wants to see: vehicles, samples per split, maneuver classes, AV share."""
    split = store.sample_split()
    out: dict = {"vehicles": store.num_vehicles, "recordings": int(np.unique(store.veh_recording).size)}
    out["samples"] = {name: int((split == k).sum()) for k, name in enumerate(SPLITS)}
    out["lateral"] = {n: int((store.sample_lat == k).sum()) for k, n in enumerate(LAT_NAMES)}
    out["longitudinal"] = {n: int((store.sample_lon == k).sum()) for k, n in enumerate(LON_NAMES[:2])}
    out["longitudinal_3class_accelerating"] = int((store.sample_lon3 == 2).sum())
    auto = np.asarray(store.veh_automation)
    out["vehicles_by_automation"] = {n: int((auto == k).sum()) for k, n in enumerate(AUTOMATION_NAMES)}
    out["av_share_vehicles"] = float((auto > 0).mean()) if auto.size else 0.0
    out["av_share_samples"] = float((auto[store.sample_vehicle] > 0).mean()) if store.num_samples else 0.0
    return out


def format_summary(summary: dict) -> str:
    s = summary

    def counts(group: dict, order: tuple[str, ...]) -> str:
        return "   ".join(f"{k} {group.get(k, 0):,}" for k in order)

    return "\n".join(
        [
            f"recordings: {s['recordings']}   vehicles: {s['vehicles']:,}",
            "samples:    " + counts(s["samples"], SPLITS),
            "lateral:    " + counts(s["lateral"], LAT_NAMES),
            "longitud.:  " + counts(s["longitudinal"], LON_NAMES[:2])
            + f"   (3-class accelerating {s['longitudinal_3class_accelerating']:,})",
            "automation: " + counts(s["vehicles_by_automation"], AUTOMATION_NAMES)
            + f"   AV share {100 * s['av_share_vehicles']:.1f}% of vehicles, {100 * s['av_share_samples']:.1f}% of samples",
        ]
    )
