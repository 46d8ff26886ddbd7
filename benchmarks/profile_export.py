"""Where the time of the static-shape path goes: torch per module and ONNX Runtime per operator,
on real test scenes of a run (default: the committed GAVA), for each capacity and batch size.

    python benchmarks/profile_export.py --capacities 48 190 --batches 1 76 [--repeats 20]

For each capacity the run's model is put on its static path (``gava_lab.models.static``) and
exported to ONNX into a temporary directory (``gava_lab.export``, without the export's check);
each batch size takes that many real test scenes with at most ``capacity`` neighbours. Printed:
torch's median time per call and its share per top-level module (forward hooks), ONNX Runtime's
median time per call at graph optimisation ORT_ENABLE_ALL, one intra- and one inter-op thread,
and its top operator types and top modules (the ``name_scopes`` the exporter records on every
node) from ONNX Runtime's own session profile, with the largest output difference from torch.
Timings are relative: report the load average printed beside them.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from gava_lab.data.batch import neighbours_present
from gava_lab.data.datamodule import StoreBatches
from gava_lab.data.store import SampleStore
from gava_lab.export import OUTPUTS, export_program, model_inputs, write_onnx
from gava_lab.models.static import static_networks, static_shapes
from gava_lab.runs import RunDir, load_run

REPO = Path(__file__).resolve().parents[1]
DEFAULT_RUN = REPO / "results" / "table1_core" / "gava" / "seed1"
POOL = 256  # test scenes drawn, of which each capacity takes those it holds


def median_ms(call, repeats: int) -> float:
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def module_shares(model: torch.nn.Module, batch: dict, repeats: int) -> dict[str, float]:
    """Median ms per call of each child module of each static network (forward hooks)."""
    spent, start, handles = collections.defaultdict(list), {}, []
    for net in static_networks(model):
        for name, child in net.named_children():
            if any(True for _ in child.parameters()) or name == "visual_matrix":
                handles.append(child.register_forward_pre_hook(
                    lambda m, a, n=name: start.__setitem__(n, time.perf_counter())))
                handles.append(child.register_forward_hook(
                    lambda m, a, o, n=name: spent[n].append(time.perf_counter() - start[n])))
    with torch.inference_mode():
        for _ in range(repeats + 1):
            model(batch)
    for h in handles:
        h.remove()
    return {n: 1e3 * statistics.median(v[1:]) for n, v in spent.items()}


def ort_session(path: Path, profile_prefix: str | None = None):
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.graph_optimization_level = onnxruntime.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    if profile_prefix:
        options.enable_profiling = True
        options.profile_file_prefix = profile_prefix
    return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def node_scopes(path: Path) -> dict[str, str]:
    """ONNX node name -> the module scope the exporter recorded (``name_scopes``, first two levels)."""
    import onnx

    scopes = {}
    for node in onnx.load(str(path), load_external_data=False).graph.node:
        meta = {p.key: p.value for p in node.metadata_props}
        names = meta.get("pkg.torch.onnx.name_scopes", "")
        parts = [p.strip(" '\"") for p in names.strip("[]").split(",") if p.strip(" '\"")]
        scopes[node.name] = "/".join(parts[2:4]) if len(parts) > 2 else "(top)"
    return scopes


class RecurrentLayers(torch.nn.Module):
    """The GAVA network's GRUs and decoder LSTM alone, each on its own input: (B N, T_h, e),
    (B N, T', 2C), (B M, T_f, d) -> their outputs."""

    def __init__(self, net: torch.nn.Module) -> None:
        super().__init__()
        self.context, self.interaction = net.context.gru, net.interaction.gru
        self.decoder = net.priority.generator.lstm

    def forward(self, context: torch.Tensor, interaction: torch.Tensor, decoder: torch.Tensor):
        return self.context(context)[0], self.interaction(interaction)[1], self.decoder(decoder)[0]


def recurrent_floor_ms(model: torch.nn.Module, nodes: int, batch: int, steps: int, repeats: int) -> float:
    """Median ms per ONNX Runtime call of :class:`RecurrentLayers` of ``model``'s network for
    ``batch`` scenes of ``nodes`` nodes over ``steps`` history steps (random inputs)."""
    import contextlib
    import io

    net = static_networks(model)[0]
    layers = RecurrentLayers(net).eval()
    generator = net.priority.generator
    inputs = (torch.randn(batch * nodes, steps, layers.context.input_size),
              torch.randn(batch * nodes, steps, layers.interaction.input_size),
              torch.randn(batch * generator.n_modes, generator.fut_steps, layers.decoder.input_size))
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
        path = Path(tmp) / "recurrent.onnx"
        torch.onnx.export(layers, inputs, str(path), dynamo=True)
        session = ort_session(path)
    feeds = {i.name: x.numpy() for i, x in zip(session.get_inputs(), inputs)}
    return median_ms(lambda: session.run(None, feeds), repeats)


def ort_profile(path: Path, feeds: dict, runs: int, top: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        session = ort_session(path, str(Path(tmp) / "ort"))
        for _ in range(runs):
            session.run(None, feeds)
        events = json.loads(Path(session.end_profiling()).read_text())
    scopes = node_scopes(path)
    by_op, by_scope, nodes = collections.Counter(), collections.Counter(), set()
    for e in events:
        if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
            node = e["name"][: -len("_kernel_time")]
            nodes.add(node)
            by_op[e["args"]["op_name"]] += e["dur"] / runs / 1e3
            by_scope[scopes.get(node, "(fused)")] += e["dur"] / runs / 1e3
    total = sum(by_op.values())
    print(f"    ORT profile: {total:.2f} ms of kernels per call over {len(nodes)} nodes")
    print("      by operator: " + ", ".join(f"{k} {v:.2f}" for k, v in by_op.most_common(top)))
    print("      by module:   " + ", ".join(f"{k} {v:.2f}" for k, v in by_scope.most_common(top)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=DEFAULT_RUN)
    parser.add_argument("--capacities", type=int, nargs="+", default=[48, 190])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 76])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--top", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--torch-slots", type=int, default=4000,
                        help="time torch's static path only where batch x capacity is at most this")
    parser.add_argument("--recurrent-floor", action="store_true",
                        help="also time the run's recurrent layers alone at each capacity and batch")
    parser.add_argument("--keep", type=Path, default=None,
                        help="write the exports here (default: a temporary directory)")
    args = parser.parse_args()
    torch.set_num_threads(1)

    model, cfg = load_run(args.run)
    store = SampleStore.load(RunDir(args.run).store_dir)
    test = StoreBatches(store, "test", list(cfg.data.features))
    pick = np.random.default_rng(args.seed).choice(len(test), max(POOL, 4 * max(args.batches)), replace=False)
    pool = test[[int(i) for i in pick]]
    counts = neighbours_present(pool).sum(1)
    print(f"run {args.run.name}; load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    for capacity in args.capacities:
        fits = torch.nonzero(counts <= capacity).flatten()
        if fits.numel() < 2:
            raise SystemExit(f"capacity {capacity}: {fits.numel()} of the {len(pick)} drawn test scenes have at most "
                             "that many neighbours; expected at least 2 (the export needs them)")
        static_shapes(model, capacity)
        inputs = model_inputs(model)
        with tempfile.TemporaryDirectory() as tmp:
            path = (args.keep or Path(tmp)) / f"capacity-{capacity}.onnx"
            path.parent.mkdir(parents=True, exist_ok=True)
            write_onnx(export_program(model, {k: v[fits[:2]] for k, v in pool.items()}), inputs, path)
            session = ort_session(path)
            for b in args.batches:
                batch = {k: v[fits[:b]] for k, v in pool.items()}
                feeds = {k: batch[k].numpy() for k in inputs}
                static_shapes(model, enabled=False)
                with torch.inference_mode():
                    expected = model(batch)  # the training path
                static_shapes(model, capacity)
                torch_line = "torch static path not timed"
                if len(fits[:b]) * capacity <= args.torch_slots:
                    with torch.inference_mode():
                        torch_ms = median_ms(lambda: model(batch), args.repeats)
                    shares = module_shares(model, batch, args.repeats)
                    torch_line = f"torch {torch_ms:.2f} ms [{', '.join(f'{k} {v:.2f}' for k, v in shares.items())}]"
                ort_ms = median_ms(lambda: session.run(None, feeds), args.repeats)
                got = dict(zip(OUTPUTS, session.run(list(OUTPUTS), feeds)))
                diff = max(float(np.abs(got[k] - expected[k].numpy()).max()) for k in OUTPUTS)
                print(f"  capacity {capacity} batch {len(fits[:b])} (neighbours median "
                      f"{float(counts[fits[:b]].float().median()):.0f}): {torch_line}, ONNX Runtime {ort_ms:.2f} ms, "
                      f"max |diff| from the training path {diff:.1e}; load {os.getloadavg()[0]:.2f}", flush=True)
                if args.recurrent_floor:
                    floor = recurrent_floor_ms(model, capacity + 1, len(fits[:b]), pool["hist"].shape[1], args.repeats)
                    print(f"    the recurrent layers alone (ONNX Runtime): {floor:.2f} ms per call, "
                          f"{floor / len(fits[:b]):.2f} ms per scene; load {os.getloadavg()[0]:.2f}", flush=True)
                ort_profile(path, feeds, max(args.repeats // 2, 2), args.top)
    static_shapes(model, enabled=False)


if __name__ == "__main__":
    main()
