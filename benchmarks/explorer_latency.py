"""Scene explorer latency: how long one change of scene takes (notebook 07's status line).

    python benchmarks/explorer_latency.py logs [--scenes 20] [--split test] [--threads 1]

Loads the best GAVA and GAVA (-VM) runs under the results root (as notebook 07 does), then for
``--scenes`` scenes of the pool times :meth:`SceneExplorer.show` (both models on the one scene
through ``Predictor``, V, attention, the figure) and the PNG the widget displays, and prints
median and maximum of each with the load average.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch

from gava_lab.reporting import explorer as ex


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", help="a results root holding GAVA and GAVA (-VM) runs with checkpoints")
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--split", default="test")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    candidates = ex.find_runs([args.root])
    run_a, run_b = ex.best_runs(candidates, ["GAVA", "GAVA (-VM)"])
    if run_a is None:
        raise SystemExit(f"no GAVA run with a checkpoint under {args.root}")
    label = dict(zip(candidates["run_dir"], candidates["label"]))
    explorer = ex.SceneExplorer(dict(zip(candidates["label"], candidates["run_dir"])), label[run_a],
                                label.get(run_b), split=args.split)
    explorer.show(0)  # warm-up
    shows, pngs = [], []
    for k in range(min(args.scenes, len(explorer.selection))):
        start = time.perf_counter()
        fig = explorer.show(k)
        middle = time.perf_counter()
        ex.figure_png(fig, explorer.dpi)
        shows.append(middle - start)
        pngs.append(time.perf_counter() - middle)
    total = [a + b for a, b in zip(shows, pngs)]
    print(f"runs: {', '.join(r.label for r in explorer.runs)}; {len(total)} scenes of {args.split}, "
          f"{args.threads} thread(s), load average {os.getloadavg()[0]:.1f}")
    for name, values in (("models + figure", shows), ("PNG", pngs), ("one change of scene", total)):
        print(f"{name:20s} median {statistics.median(values):.3f} s, max {max(values):.3f} s")


if __name__ == "__main__":
    main()
