"""Cost per training step and per validation pass of finished or running runs, read from the
timestamps of their progress lines (``<run>/<task>.log``: ``epoch E: batch N/M`` every 25
batches, ``epoch E: validation ...`` after each pass). It measures the runs as they trained, so
the figure includes whatever else shared the machine then (say so beside it).

    python benchmarks/step_cost.py results/recipe_confirm/*/seed1 [--markdown]

Per run: the median seconds per step over the logged 25-batch intervals, and the median seconds
from an epoch's last batch line to its validation line (one validation pass).
"""

from __future__ import annotations

import argparse
import re
import statistics
from datetime import datetime
from pathlib import Path

LINE = re.compile(r"^\[(?P<time>[\d-]+ [\d:,]+)\]\[gava_lab\.progress\]\[INFO\] - epoch (?P<epoch>\d+): "
                  r"(?:batch (?P<batch>\d+)/(?P<total>\d+)|(?P<validation>validation))")


def progress(log: Path) -> list[tuple[datetime, int, int | None]]:
    """(time, epoch, batch or None for a validation line) of each progress line."""
    out = []
    for line in log.read_text(errors="replace").splitlines():
        match = LINE.match(line)
        if match:
            time = datetime.strptime(match["time"], "%Y-%m-%d %H:%M:%S,%f")
            out.append((time, int(match["epoch"]), None if match["validation"] else int(match["batch"])))
    return out


def costs(run_dir: Path) -> dict:
    """Median seconds per step and per validation pass of one run (over all its logs)."""
    per_step, per_validation = [], []
    for log in sorted(p for p in run_dir.glob("*.log") if p.name != "campaign.log"):
        lines = progress(log)
        for (t0, e0, b0), (t1, e1, b1) in zip(lines, lines[1:]):
            if b0 is not None and b1 is not None and e0 == e1 and b1 > b0:
                per_step.append((t1 - t0).total_seconds() / (b1 - b0))
            elif b0 is not None and b1 is None and e0 == e1:
                per_validation.append((t1 - t0).total_seconds())
    return {"run": str(run_dir), "intervals": len(per_step),
            "s_per_step": statistics.median(per_step) if per_step else None,
            "validations": len(per_validation),
            "s_per_validation": statistics.median(per_validation) if per_validation else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    args = parser.parse_args()
    print("| run | 25-batch intervals | s/step (median) | validation passes | s/validation (median) |")
    print("| --- | --- | --- | --- | --- |")
    for run in args.runs:
        c = costs(run)
        step = f"{c['s_per_step']:.3f}" if c["s_per_step"] is not None else "-"
        val = f"{c['s_per_validation']:.0f}" if c["s_per_validation"] is not None else "-"
        print(f"| {c['run']} | {c['intervals']} | {step} | {c['validations']} | {val} |")


if __name__ == "__main__":
    main()
