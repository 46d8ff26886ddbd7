"""The package's shape: no import cycle, no function over 80 lines, and each shared fact (speed
bins, horizons, automation names, detection-area geometry) written down in one module only."""

import ast
import re
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "gava_lab"
MAX_FUNCTION_LINES = 80


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(SRC).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The gava_lab modules ``name`` imports anywhere (top level or inside functions)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            candidates = [base, *(f"{base}.{alias.name}" for alias in node.names)]
        elif isinstance(node, ast.Import):
            candidates = [alias.name for alias in node.names]
        else:
            continue
        found |= {c for c in candidates if c in modules and c != name}
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def _graph(depth: int | None) -> dict[str, set[str]]:
    """Import edges between modules, or between the package's parts cut at ``depth`` dotted
    names (2: ``gava_lab.data``, ``gava_lab.results``, ...)."""
    modules = _modules()
    cut = (lambda m: ".".join(m.split(".")[:depth])) if depth else (lambda m: m)
    graph = defaultdict(set)
    for name, path in modules.items():
        for target in _imports(name, path, modules):
            if cut(name) != cut(target) and cut(target) != "gava_lab":  # the package root is a namespace
                graph[cut(name)].add(cut(target))
    return graph


def test_the_import_graph_finds_a_cycle_when_there_is_one():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("depth", [None, 2], ids=["modules", "parts"])
def test_no_import_cycle(depth):
    assert _cycles(_graph(depth)) == []


def test_no_function_over_80_lines():
    long = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({lines} lines)")
    assert long == []


# (pattern, the one module allowed to hold it, what it is)
FACTS = [
    (r"\b30(\.0)?, 60(\.0)?, 90(\.0)?\b", "data/speed.py", "the default speed thresholds (km/h)"),
    (r"\* ?3\.6\b|\b3\.6 ?\*|/ ?3\.6\b|= 3\.6\b", "data/speed.py", "km/h per m/s"),
    (r"\"human\", \"ACC\", \"CACC\"", "data/ngsim_format.py", "the automation names"),
    (r"\"keep\", \"left\", \"right\"", "data/batch.py", "the lateral maneuver names"),
    (r"\"normal\", \"braking\"", "data/batch.py", "the longitudinal maneuver names"),
    (r"f\"rmse_\{|_\{[a-z_]+\}s\"", "data/prediction.py", "the per-horizon metric names"),
    (r"\bn = 1, no CI\b", "results.py", "the one-seed wording"),
    (r"4\.572|15 \* METRES_PER_FOOT", None, "the grid cell length (conf/preprocessing/detection_area/)"),
    (r"= 39\b|\b39 \*|\(13, 3\)|\b13 \* 3\b", None, "CS-LSTM's grid size (gava_lab.data.grid.CSLSTM_AREA)"),
    (r"\b3\.66\b|\b3\.7\b", "data/grid.py", "the lane width of drawings"),
    (r"nbrs_mask\"\]\[:, :, -1\]", "data/batch.py", "the neighbours present at the present step"),
]


@pytest.mark.parametrize("pattern, home, what", FACTS, ids=[f[2] for f in FACTS])
def test_each_fact_has_one_home(pattern, home, what):
    holders = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                     if re.search(pattern, "\n".join(line.split("#")[0] for line in p.read_text().splitlines())))
    assert holders == ([home] if home else []), f"{what} written in {holders}, expected only in {home or 'conf/'}"


def test_the_config_defaults_that_mirror_code_defaults_agree():
    """The visual sector's thresholds are the YAML's (what a sweep overrides) and the metrics'
    fallback in code: one value."""
    from gava_lab.config import compose
    from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH

    cfg = compose("train")
    assert tuple(cfg.model.net.visual_matrix.speed_thresholds_kmh) == DEFAULT_SPEED_THRESHOLDS_KMH
