"""How far the end-to-end learning test is from its thresholds, over seeds and thread counts.

``tests/test_train_e2e.py`` trains GAVA briefly (its ``TINY`` settings) and asserts that it
learned. A short run's numbers move with the seed, the thread count and the CPU, so the
assertions are set from this measurement, with room to spare. For each seed and thread count
this trains the test's configuration once (seed overridden) and prints, per run, the ratios the
test asserts on; the summary gives their worst case::

    python benchmarks/learning_margins.py --seeds 1 2 3 4 5 7 --threads 1 2 [--out margins.json]

Each run is a subprocess (one thread count per process), writing under a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

RUN = """
import json, sys, torch
torch.set_num_threads({threads})
sys.path.insert(0, {tests!r})
from test_train_e2e import TINY, learning_figures
from gava_lab.config import compose
from gava_lab.train import train
overrides = [o for o in TINY if not o.startswith("seed=")] + ["seed={seed}", "paths.output_dir={out}"]
summary = train(compose("train", overrides=overrides))
print("FIGURES " + json.dumps(learning_figures({out!r}, summary)))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 7])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--home", type=Path, default=None, help="GAVA_LAB_HOME (the tiny store is cached there)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    home = args.home or Path(tempfile.mkdtemp(prefix="learning-margins-"))
    rows = []
    for threads in args.threads:
        for seed in args.seeds:
            out = home / f"run-t{threads}-s{seed}"
            code = RUN.format(threads=threads, tests=str(ROOT / "tests"), seed=seed, out=str(out))
            env = {**os.environ, "GAVA_LAB_HOME": str(home), "OMP_NUM_THREADS": str(threads)}
            result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT)
            line = next((x for x in result.stdout.splitlines() if x.startswith("FIGURES ")), None)
            if line is None:
                raise SystemExit(f"seed {seed}, {threads} threads failed:\n{result.stderr[-3000:]}")
            rows.append({"seed": seed, "threads": threads, **json.loads(line[len("FIGURES "):])})
            print(json.dumps(rows[-1]), flush=True)
    keys = [k for k in rows[0] if k not in ("seed", "threads")]
    print("\nworst case over", len(rows), "runs:")
    for key in keys:
        values = [r[key] for r in rows]
        print(f"  {key:<32} min {min(values):.4f}  max {max(values):.4f}")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
