"""A run's model as a file a planner runs: ``gava-lab export run_dir=<run> [format=onnx]
[capacity=N | capacity=N1,N2,...] [out_dir=DIR] [checkpoint=best]``.

What is exported is the run's LightningModule (the network and its output form: means in
metres, the constant-velocity prior of ``kinematic_prior``) on its static-shape path
(:mod:`gava_lab.models.static`, ``capacity`` neighbour slots, default one per cell of the
detection area): ``torch.export`` captures it with a dynamic batch dimension, the operators
torch.onnx cannot translate (hypot, cdist, cumprod) or translates otherwise than torch computes
them (atan2 at signed zeros) are rewritten in operators it translates faithfully
(:data:`ONNX_DECOMPOSITIONS`), and torch.onnx's exporter writes ``model.onnx``. ``model.json``
beside it (:func:`export_record`) names the inputs and outputs with their shapes and dtypes, the
detection area, features and preprocessing, the capacity, and the run it came from (its
directory relative to the export, experiment, seed, checkpoint and weights digest).

Capacity tiers: ``capacity=8,16,24,32`` exports the model once per capacity (each graph's cost
grows with its slots, GAVA's pair tensor with their square) into ``model.onnx`` (the largest,
the most neighbours the export answers) and ``model-<slots>.onnx`` beside it (the smaller
ones), all listed in the record's ``tiers``. :class:`TieredNetwork` runs each scene on the
smallest tier that holds its neighbours: the outputs are those of the largest tier (every tier
equals the training path), at the cost of the scene's own size class, as shape bucketing does.

Before anything is renamed into place (default ``<run>/export/``, both files written into a
temporary directory first), ONNX Runtime runs the file on scenes: the run's test split when its
store is here, else the test split of a synthetic recording preprocessed with the run's settings;
its outputs must equal the run's own model (the training path) within :data:`TOLERANCE_M` on
every scene with at most ``capacity`` neighbours, and the JSON records how many scenes and the
largest difference (``checked``).

:class:`OnnxNetwork` runs an exported file under ONNX Runtime like a network of the batch
contract, without this package's model code (``gava_lab.predict.Predictor.from_onnx``; this
module imports no model: the export imports them when it runs).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from gava_lab.data.batch import neighbours_present
from gava_lab.data.prediction import mode_name
from gava_lab.data.scene_checks import OPTIONAL_KEYS, SCENE_KEYS

EXPORT_DIR = "export"
MODEL_FILE = "model.onnx"
RECORD_FILE = "model.json"
EXPORT_FORMAT = "gava-lab onnx export 1"
FORMATS = ("onnx",)
OUTPUTS = ("traj", "lat_prob", "lon_prob")
TOLERANCE_M = 1e-4  # ONNX Runtime against torch: metres of the means and sigmas, and probabilities
CHECK_SCENES = 64
CHECK_CHUNK = 8  # scenes per ONNX Runtime call of the check (one GAVA scene's pairs over 191 slots: ~40 MB)
MAX_BATCH = 4096  # the dynamic batch dimension's upper bound (torch.export needs one)
OPTIONS = {"run_dir": None, "format": "onnx", "capacity": None, "out_dir": None, "checkpoint": "best"}
TIER_FILE = "model-{slots}.onnx"  # a smaller capacity tier, beside model.onnx (the largest)
TIER_FILE_PATTERN = re.compile(r"model-\d+\.onnx")
_aten = torch.ops.aten


def _hypot(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return (x * x + y * y).sqrt()


def _cdist(x1: torch.Tensor, x2: torch.Tensor, p: float = 2.0, compute_mode: int | None = None) -> torch.Tensor:
    if p != 2.0:
        raise ValueError(f"export: only the Euclidean cdist is rewritten for ONNX, got p={p}")
    return (x1[..., :, None, :] - x2[..., None, :, :]).square().sum(-1).sqrt()


def _cumprod(x: torch.Tensor, dim: int, dtype: torch.dtype | None = None) -> torch.Tensor:
    """Step by step along ``dim`` (a static length): the same products in the same order."""
    dim = dim % x.dim()
    x = x if dtype is None else x.to(dtype)
    out = [x.select(dim, 0)]
    for i in range(1, x.shape[dim]):
        out.append(out[-1] * x.select(dim, i))
    return torch.stack(out, dim)


def _negative(x: torch.Tensor) -> torch.Tensor:
    """The sign bit of ``x``: true for x < 0 and for -0.0 (whose reciprocal is -inf)."""
    return (x < 0) | ((x == 0) & (1.0 / x < 0))


def _atan2(y: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """IEEE atan2 with signed zeros: atan2(+0, x < 0) = +pi, as torch gives it (the bearing of a
    neighbour straight behind, x exactly 0 as lane-centred simulated vehicles have it).
    torch.onnx's own translation gives -pi there, which puts that neighbour in the central
    field."""
    pi = torch.pi
    turn = torch.where(_negative(y), -pi, pi)
    result = torch.where(_negative(x), torch.atan(y / x) + turn, torch.atan(y / x))
    zero = torch.where(_negative(y), -0.0, 0.0)
    return torch.where((x == 0) & (y == 0), torch.where(_negative(x), turn, zero), result)


# operators of the models that torch.onnx cannot translate, or translates otherwise than torch
# computes them -> the same in operators it translates faithfully
ONNX_DECOMPOSITIONS = {_aten.hypot.default: _hypot, _aten.cdist.default: _cdist, _aten.cumprod.default: _cumprod,
                       _aten.atan2.default: _atan2}


def model_inputs(model: nn.Module) -> tuple[str, ...]:
    """The batch keys the exported model takes: the scene keys, and the automation codes when a
    module embeds them (``n_automation_types > 0``)."""
    reads = any(getattr(m, "automation_embed", None) is not None for m in model.modules())
    return (*SCENE_KEYS, *OPTIONAL_KEYS) if reads else SCENE_KEYS


class PositionalModel(nn.Module):
    """``model`` taking the batch keys ``inputs`` as positional tensors and returning the
    outputs :data:`OUTPUTS` as a tuple: the signature an exported graph has."""

    def __init__(self, model: nn.Module, inputs: Sequence[str]) -> None:
        super().__init__()
        self.model = model
        self.inputs = tuple(inputs)

    def forward(self, *tensors: torch.Tensor) -> tuple[torch.Tensor, ...]:
        output = self.model(dict(zip(self.inputs, tensors)))
        return tuple(output[k] for k in OUTPUTS)


def export_program(model: nn.Module, example: Mapping[str, torch.Tensor]) -> torch.export.ExportedProgram:
    """``model`` (on its static-shape path, in eval mode) captured by ``torch.export`` on the
    ``example`` batch (at least 2 rows) with a dynamic batch dimension."""
    inputs = model_inputs(model)
    batch = torch.export.Dim("batch", min=1, max=MAX_BATCH)
    args = tuple(example[k] for k in inputs)
    with torch.no_grad(), warnings.catch_warnings():
        # torch.export's note on the RNNs' flat weight list, which it captures as it should
        warnings.filterwarnings("ignore", message="The tensor attributes .*_flat_weights")
        return torch.export.export(PositionalModel(model, inputs).eval(), args,
                                   dynamic_shapes=(tuple({0: batch} for _ in inputs),))


def write_onnx(program: torch.export.ExportedProgram, inputs: Sequence[str], path: Path,
               outputs: Sequence[str] = OUTPUTS) -> int:
    """The exported program as an ONNX file at ``path`` (graph inputs and outputs named
    ``inputs`` and ``outputs``); returns its opset."""
    import io
    from contextlib import redirect_stdout

    program = program.run_decompositions(ONNX_DECOMPOSITIONS)
    with redirect_stdout(io.StringIO()):  # the exporter prints its steps
        onnx_program = torch.onnx.export(program, dynamo=True, input_names=list(inputs), output_names=list(outputs),
                                         verbose=False)
    onnx_program.save(str(path))
    return int(next(o.version for o in onnx_program.model_proto.opset_import if o.domain in ("", "ai.onnx")))


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def io_record(inputs: Sequence[str], spec, n_modes: int, n_lon: int, fut_steps: int) -> dict[str, list[dict]]:
    """Names, shapes ("batch" for the dynamic axis) and dtypes of the graph's inputs and outputs."""
    t_h, f, g = spec.hist_steps, len(spec.features), spec.grid_cells
    shapes = {"hist": (["batch", t_h, f], "float32"), "hist_mask": (["batch", t_h], "bool"),
              "nbrs": (["batch", g, t_h, f], "float32"), "nbrs_mask": (["batch", g, t_h], "bool"),
              "nbrs_cell_mask": (["batch", g], "bool"), "speed": (["batch"], "float32"),
              "automation": (["batch"], "int64"), "nbrs_automation": (["batch", g], "int64")}
    outputs = {"traj": ["batch", n_modes, fut_steps, 5], "lat_prob": ["batch", 3], "lon_prob": ["batch", n_lon]}
    return {"inputs": [{"name": k, "shape": shapes[k][0], "dtype": shapes[k][1]} for k in inputs],
            "outputs": [{"name": k, "shape": outputs[k], "dtype": "float32"} for k in OUTPUTS]}


def check_scenes(cfg: Mapping[str, Any], store_dir: Path | None, n: int = CHECK_SCENES) -> tuple[dict, str]:
    """Up to ``n`` scenes to check an export on, and where they come from: test samples of the
    run's store when it is here (``n`` drawn with a fixed seed over the whole split: scenes of
    every speed, density and layout), else of a synthetic recording preprocessed with the run's
    preprocessing (:func:`gava_lab.data.synthetic.synthetic_ngsim`, half its vehicles centred in
    their lanes)."""
    from gava_lab.data.datamodule import StoreBatches
    from gava_lab.data.grid import LANE_WIDTH_M
    from gava_lab.data.pipeline import settings_from_config
    from gava_lab.data.preprocess import build_store
    from gava_lab.data.readers.ngsim import ngsim_to_tracks
    from gava_lab.data.store import SampleStore
    from gava_lab.data.synthetic import synthetic_ngsim

    features = list(cfg["data"]["features"])
    if store_dir is not None:
        dataset = StoreBatches(SampleStore.load(store_dir), "test", features)
        source = "test samples of the run's store"
    else:
        settings = settings_from_config({**cfg["preprocessing"], "split": "test_only"})
        tracks = ngsim_to_tracks(synthetic_ngsim(n_vehicles=80, track_frames=200, seed=0), recording=1)
        # every second vehicle at its lane's centre, as simulated vehicles drive: neighbours at
        # exactly 0 lateral offset (bearings of exactly 0 and 180 degrees)
        centred = tracks["vehicle_id"].to_numpy() % 2 == 0
        tracks.loc[centred, "x"] = (tracks.loc[centred, "lane"].to_numpy() - 0.5) * LANE_WIDTH_M
        dataset = StoreBatches(build_store(tracks, settings, progress=False), "test", features)
        source = "test samples of a synthetic recording preprocessed with the run's settings"
    chosen = np.sort(np.random.default_rng(0).choice(len(dataset), min(n, len(dataset)), replace=False))
    return dataset[chosen.tolist()], source


def compare(reference: Mapping[str, torch.Tensor], other: Mapping[str, torch.Tensor]) -> float:
    """The largest absolute difference over the outputs :data:`OUTPUTS`."""
    return max(float((reference[k].double() - other[k].double()).abs().max()) for k in OUTPUTS)


class OnnxNetwork:
    """An exported model under ONNX Runtime (CPU), called like a network of the batch contract:
    ``batch`` (tensors or arrays, keys of :func:`model_inputs`) -> ``{"traj", "lat_prob",
    "lon_prob"}`` torch tensors. Automation codes the graph takes but the batch lacks are read as
    human (0), as the torch models read a batch without them. ``threads``: ONNX Runtime's
    intra-op threads (default: torch's)."""

    def __init__(self, path: str | os.PathLike, threads: int | None = None) -> None:
        try:
            import onnxruntime
        except ImportError:
            raise ImportError("onnxruntime is not installed; expected the deploy extra "
                              "(pip install -e '.[deploy]')") from None
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = int(threads or torch.get_num_threads())
        options.inter_op_num_threads = 1
        self.path = Path(path)
        self.session = onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        self.inputs = tuple(i.name for i in self.session.get_inputs())

    def eval(self) -> "OnnxNetwork":
        return self

    def __call__(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        b = int(np.shape(batch["hist"])[0])
        feeds = {}
        for key in self.inputs:
            if key in batch:
                value = batch[key]
                feeds[key] = np.ascontiguousarray(value.numpy() if isinstance(value, torch.Tensor) else value)
            elif key in OPTIONAL_KEYS:
                shape = (b,) if key == "automation" else (b, np.shape(batch["nbrs_cell_mask"])[1])
                feeds[key] = np.zeros(shape, dtype=np.int64)
            else:
                raise KeyError(f"{self.path}: the batch lacks {key!r}; expected the keys {list(self.inputs)}")
        return dict(zip(OUTPUTS, (torch.from_numpy(o) for o in self.session.run(list(OUTPUTS), feeds))))


class TieredNetwork:
    """Networks of one model at several neighbour capacities (``tiers``: (slots, network) pairs),
    called like one network: each scene of ``batch`` runs on the smallest tier whose slots hold
    its present neighbours, and the outputs come back in the batch's row order. A scene with
    more neighbours than the largest tier is refused (ValueError naming the count)."""

    def __init__(self, tiers: Sequence[tuple[int, Any]]) -> None:
        if not tiers:
            raise ValueError("TieredNetwork: expected at least one (capacity, network) tier")
        tiers = sorted(tiers, key=lambda t: t[0])
        self.capacities = torch.tensor([int(c) for c, _ in tiers])
        self.networks = [net for _, net in tiers]

    def eval(self) -> "TieredNetwork":
        return self

    def __call__(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        counts = torch.as_tensor(neighbours_present(batch)).sum(1)  # (B,)
        tier = torch.searchsorted(self.capacities, counts)  # (B,): the first capacity >= the count
        if bool((tier == len(self.networks)).any()):
            raise ValueError(f"TieredNetwork: a scene with {int(counts.max())} neighbours present; expected at most "
                             f"{int(self.capacities[-1])}, the largest tier's slots")
        used = torch.unique(tier)
        if used.numel() == 1:
            return self.networks[int(used)](batch)
        out: dict[str, torch.Tensor] = {}
        for t in used.tolist():
            rows = torch.nonzero(tier == t).flatten()
            index = rows if isinstance(batch["hist"], torch.Tensor) else rows.numpy()
            part = self.networks[t]({k: v[index] for k, v in batch.items()})
            for key, value in part.items():
                if key not in out:
                    out[key] = value.new_empty((counts.numel(), *value.shape[1:]))
                out[key][rows] = value
        return out


def read_record(path: str | os.PathLike) -> dict[str, Any]:
    """The JSON of an export (``model.json``, or the one beside a ``model.onnx``), checked: its
    format, and the ONNX file's SHA-256 against the one it records (a file exported later or
    half-copied is refused)."""
    path = Path(path)
    record_path = path.with_name(RECORD_FILE) if path.suffix == ".onnx" else path
    if not record_path.is_file():
        raise FileNotFoundError(f"{record_path}: no export record; expected the {RECORD_FILE} that gava-lab export "
                                f"writes beside {MODEL_FILE}")
    try:
        record = json.loads(record_path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{record_path}: not JSON ({err.msg} at line {err.lineno}); expected gava-lab export's "
                         f"record") from None
    if not isinstance(record, dict) or record.get("format") != EXPORT_FORMAT:
        raise ValueError(f"{record_path}: format {record.get('format') if isinstance(record, dict) else None!r}; "
                         f"expected {EXPORT_FORMAT!r}")
    for tier in export_tiers(record):
        model = record_path.with_name(tier["file"])
        if not model.is_file():
            raise FileNotFoundError(f"{model}: missing; expected the ONNX file {record_path.name} describes")
        if file_sha256(model) != tier["sha256"]:
            raise ValueError(f"{model}: its SHA-256 is not the one {record_path.name} records; expected the file of "
                             f"that export (export again: gava-lab export run_dir=<run>)")
    return record


def export_tiers(record: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The capacity tiers of an export record, smallest first (an export of one capacity: one)."""
    return list(record.get("tiers") or [{"capacity": record["capacity"], "file": record["file"],
                                         "sha256": record["sha256"]}])


def is_export_file(name: str) -> bool:
    """Whether ``name`` is a file an export writes: the record, ``model.onnx`` or a tier's file."""
    return name in (MODEL_FILE, RECORD_FILE) or TIER_FILE_PATTERN.fullmatch(name) is not None


def check_out_dir(out_dir: Path) -> None:
    """``out_dir`` may be new or hold an earlier export, nothing else: the export replaces it
    whole."""
    if not out_dir.exists():
        return
    others = sorted(p.name for p in out_dir.iterdir() if not is_export_file(p.name)) \
        if out_dir.is_dir() else [out_dir.name]
    if others:
        raise ValueError(f"out_dir: {out_dir} holds {others[:3]}; expected a new directory or an earlier export "
                         f"(only {MODEL_FILE}, {TIER_FILE.format(slots='<slots>')} and {RECORD_FILE}), which the "
                         "export replaces whole")


def run_reference(run_dir: Path, out_dir: Path) -> dict[str, str]:
    """Where the run is, without a path of this machine: relative to the export when the export
    lies inside the run (the default ``<run>/export``), else relative to the working directory
    when the run lies under it, else the run directory's name alone."""
    run, out, here = run_dir.resolve(), out_dir.resolve(), Path.cwd().resolve()
    if out.is_relative_to(run):
        return {"dir": os.path.relpath(run, out), "dir_from": "the export directory"}
    if run.is_relative_to(here):
        return {"dir": str(run.relative_to(here)), "dir_from": "the working directory of the export"}
    return {"dir": run.name, "dir_from": "the run directory's name only"}


def checkpoint_digest(run_dir: str | os.PathLike, checkpoint: str = "best") -> str:
    """:func:`gava_lab.runs.weights_digest` of a run's checkpoint, read without building its
    model (a model without one, constant velocity: of no weights)."""
    from gava_lab.runs import find_checkpoint, read_checkpoint, weights_digest

    path = find_checkpoint(Path(run_dir), checkpoint)
    return weights_digest(read_checkpoint(path)["state_dict"] if path is not None else {})


def export_onnx(run_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
                capacity: int | Sequence[int] | None = None, checkpoint: str = "best",
                scenes: int = CHECK_SCENES) -> Path:
    """Export the run's model (see the module docstring) into ``out_dir`` (default
    ``<run_dir>/export``) at ``capacity`` neighbour slots (None: one per cell), or at each of
    several capacities (tiers); returns the path of ``model.onnx`` (the largest)."""
    from omegaconf import OmegaConf

    from gava_lab.data.scene_checks import SceneSpec
    from gava_lab.files import atomic_dir
    from gava_lab.models.static import neighbour_capacity, static_shapes
    from gava_lab.runs import RunDir, find_checkpoint, load_run

    capacities = requested_capacities(capacity)
    run_dir = Path(run_dir)
    out_dir = Path(out_dir) if out_dir is not None else run_dir / EXPORT_DIR
    check_out_dir(out_dir)
    model, cfg = load_run(run_dir, checkpoint)
    used = find_checkpoint(run_dir, checkpoint)
    spec = SceneSpec.from_config(cfg)
    plain = OmegaConf.to_container(cfg, resolve=True)
    run = RunDir(run_dir) if RunDir.is_run_dir(run_dir) else None
    batch, source = check_scenes(plain, run.store_dir if run is not None else None, scenes)
    with torch.inference_mode():
        reference = model(batch)  # the training path, as the run was tested
    inputs = model_inputs(model)
    n_modes, n_lon = reference["traj"].shape[1], reference["lon_prob"].shape[1]
    with atomic_dir(out_dir) as tmp:
        tiers = []
        for i, requested in enumerate(capacities):
            static_shapes(model, requested)
            slots = neighbour_capacity(model)
            if slots is None and len(capacities) > 1:
                raise ValueError(f"capacity={list(capacities)}: this model reads no neighbours; expected one capacity "
                                 "or none")
            name = MODEL_FILE if i == len(capacities) - 1 else TIER_FILE.format(slots=slots)
            opset, network, checked = export_tier(model, batch, reference, slots, tmp / name, source, run_dir)
            tiers.append({"capacity": slots, "file": name, "sha256": file_sha256(tmp / name), "checked": checked})
        record = {
            "format": EXPORT_FORMAT,
            "file": MODEL_FILE,
            "sha256": tiers[-1]["sha256"],
            "opset": opset,
            **io_record(network.inputs, spec, n_modes, n_lon, int(reference["traj"].shape[2])),
            "batch_axis": {"name": "batch", "min": 1, "max": MAX_BATCH},
            "modes": [mode_name(m, n_modes) for m in range(n_modes)],
            "units": "metres relative to each target's present position (x to the right, y ahead), m/s, seconds",
            "features": list(spec.features),
            "hist_steps": spec.hist_steps,
            "detection_area": plain["preprocessing"]["detection_area"],
            "preprocessing": plain["preprocessing"],
            "capacity": tiers[-1]["capacity"],
            "tiers": tiers,
            "model": {"name": plain["model"].get("name"), "experiment": run.experiment if run is not None else None},
            "run": {**run_reference(run_dir, out_dir), "seed": plain.get("seed"),
                    "checkpoint": os.path.relpath(used.resolve(), run_dir.resolve()) if used else None,
                    "weights_sha256": checkpoint_digest(run_dir, checkpoint)},
            "torch": torch.__version__,
            "checked": tiers[-1]["checked"],
        }
        (tmp / RECORD_FILE).write_text(json.dumps(record, indent=2) + "\n")
    return out_dir / MODEL_FILE


def requested_capacities(capacity: int | Sequence[int] | None) -> list[int | None]:
    """``capacity`` as the export's tiers, smallest first: [None] (one slot per cell), one
    capacity, or several distinct ones."""
    if capacity is None or isinstance(capacity, int):
        return [capacity]
    capacities = sorted({int(c) for c in capacity})
    if not capacities:
        raise ValueError("capacity: an empty list; expected neighbour slots, a list of them, or null (one per cell)")
    return capacities


def export_tier(model: nn.Module, batch: dict[str, torch.Tensor], reference: dict[str, torch.Tensor],
                slots: int | None, path: Path, source: str, run_dir: Path) -> tuple[int, "OnnxNetwork", dict]:
    """``model`` (on its static path at ``slots``) written to ``path`` and checked under ONNX
    Runtime against the training path's ``reference`` on the check scenes with at most
    ``slots`` neighbours; returns the opset, the network and the check's record."""
    fits = torch.ones(batch["hist"].shape[0], dtype=torch.bool) if slots is None else \
        neighbours_present(batch).sum(1) <= slots
    if int(fits.sum()) < 2:
        raise ValueError(f"capacity={slots}: fewer than 2 of the {fits.numel()} check scenes ({source}) have at "
                         f"most that many neighbours; expected a capacity that holds the scenes the model will see")
    example = {k: v[fits] for k, v in batch.items()}
    opset = write_onnx(export_program(model, example), model_inputs(model), path)
    network, n = OnnxNetwork(path), int(fits.sum())
    parts = [network({k: v[i:i + CHECK_CHUNK] for k, v in example.items()}) for i in range(0, n, CHECK_CHUNK)]
    error = compare({k: v[fits] for k, v in reference.items()},
                    {k: torch.cat([part[k] for part in parts]) for k in OUTPUTS})
    if error > TOLERANCE_M:
        raise ValueError(f"{run_dir}: ONNX Runtime differs from the torch model by {error:.2e} on {source} (capacity "
                         f"{slots}); expected at most {TOLERANCE_M:g} (m and probabilities)")
    return opset, network, {"scenes": n, "source": source, "max_abs_difference": error, "tolerance": TOLERANCE_M,
                            "against": "the run's model in torch (its training path)"}


def parse_options(argv: Sequence[str]) -> dict[str, Any]:
    """``key=value`` arguments of ``gava-lab export`` (:data:`OPTIONS`), checked."""
    options = dict(OPTIONS)
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in OPTIONS:
            raise ValueError(f"{arg}: expected one of {', '.join(f'{k}=...' for k in OPTIONS)}")
        options[key] = None if value in ("null", "") else value
    if options["run_dir"] is None:
        raise ValueError("run_dir: missing; expected gava-lab export run_dir=<run directory> [format=onnx]")
    if options["format"] not in FORMATS:
        raise ValueError(f"format: {options['format']!r}; expected one of {list(FORMATS)}")
    if options["capacity"] is not None:
        values = options["capacity"].strip("[]").split(",")
        try:
            slots = [int(v) for v in values]
        except ValueError:
            raise ValueError(f"capacity: {options['capacity']!r}; expected a number of neighbour slots, a list of "
                             "them (capacity=8,16,32: one export per tier), or null (one per cell)") from None
        options["capacity"] = slots[0] if len(slots) == 1 else slots
    return options


def main(argv: Sequence[str] | None = None) -> None:
    options = parse_options(sys.argv[1:] if argv is None else argv)
    path = export_onnx(options["run_dir"], options["out_dir"], options["capacity"], options["checkpoint"] or "best")
    record = read_record(path)
    checked = record["checked"]
    tiers = export_tiers(record)
    print(f"{path} ({path.stat().st_size / 1e6:.1f} MB, opset {record['opset']}, {record['capacity']} neighbour "
          f"slots) and {path.with_name(RECORD_FILE).name}: ONNX Runtime within {checked['max_abs_difference']:.1e} "
          f"of torch on {checked['scenes']} scenes ({checked['source']})")
    for tier in tiers[:-1]:
        print(f"  tier {tier['file']} ({tier['capacity']} slots): within {tier['checked']['max_abs_difference']:.1e} "
              f"on the {tier['checked']['scenes']} scenes it holds")
