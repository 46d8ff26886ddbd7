"""Execute a jupytext ``py:percent`` notebook headless with injected parameters.

``run_notebook(py_path, parameters, out_ipynb)`` reads the ``.py`` with jupytext, rewrites the
assignments of the cell tagged ``parameters`` (an unknown name is an error), executes every
cell with nbclient in a ``python3`` kernel running THIS interpreter (so a virtual environment's
kernel needs no registered kernelspec), with the notebook's folder as the working directory,
and writes the executed ``.ipynb`` (tmp + rename). A failing cell raises
:class:`NotebookError` naming the cell; the partly executed notebook is then kept as
``<out>.failed.ipynb`` for inspection.

CLI::

    python -m gava_lab.reporting.notebooks notebooks/02_main_results.py --quick \\
        -p RESULTS_ROOT=logs -p OUT_DIR=outputs/notebooks [--out outputs/notebooks/02_main_results.ipynb]

``-p NAME=VALUE`` (each notebook gets those its parameters cell defines; a name none defines
is an error) values are read as YAML (``1``, ``true``, ``[20, 50]``, ``null``, text); on the
command line, relative paths of parameters named ``*_ROOT``, ``*_DIR`` or ``*_PATH`` are taken
from the current directory (in :func:`run_notebook` and in JupyterLab they are relative to the
notebook's folder).
"""

from __future__ import annotations

import argparse
import ast
import copy
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gava_lab.files import atomic_path

PARAMETERS_TAG = "parameters"
KERNEL_NAME = "python3"


class NotebookError(RuntimeError):
    """A notebook cell raised; the message names the notebook, the cell and the error."""


def read_notebook(py_path: str | Path):
    import jupytext

    path = Path(py_path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such notebook")
    return jupytext.read(path, fmt="py:percent")


def parameters_cell_index(nb) -> int:
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and PARAMETERS_TAG in cell.get("metadata", {}).get("tags", []):
            return i
    raise ValueError(f"the notebook has no code cell tagged {PARAMETERS_TAG!r} "
                     "(in py:percent: '# %% tags=[\"parameters\"]')")


def _literal(name: str, value: Any) -> str:
    text = repr(value)
    try:
        same = ast.literal_eval(text) == value
    except (ValueError, SyntaxError):
        same = False
    if not same:
        raise TypeError(f"parameter {name}: {value!r} is not a Python literal (str, number, bool, None, list, dict)")
    return text


def parameter_names(nb) -> list[str]:
    """Names assigned at the top level of the parameters cell, in order."""
    tree = ast.parse(nb.cells[parameters_cell_index(nb)].source)
    return [node.targets[0].id for node in tree.body
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)]


def inject_parameters(nb, parameters: Mapping[str, Any]):
    """A copy of ``nb`` whose parameters cell assigns ``parameters`` instead of its defaults
    (each ``NAME = ...`` statement replaced in place; comments and other lines kept)."""
    nb = copy.deepcopy(nb)
    index = parameters_cell_index(nb)
    source = nb.cells[index].source
    lines = source.splitlines()
    spans = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            spans[node.targets[0].id] = (node.lineno - 1, node.end_lineno, node.col_offset)
    unknown = sorted(set(parameters) - set(spans))
    if unknown:
        raise KeyError(f"unknown notebook parameters {unknown}; the parameters cell defines {sorted(spans)}")
    for name in sorted(parameters, key=lambda n: spans[n][0], reverse=True):
        start, end, col = spans[name]
        comment = ""
        if end - start == 1 and "#" in lines[start]:
            code, _, tail = lines[start].partition("  #")
            comment = f"  #{tail}" if tail else ""
        lines[start:end] = [" " * col + f"{name} = {_literal(name, parameters[name])}{comment}"]
    nb.cells[index].source = "\n".join(lines)
    nb.cells[index].metadata.setdefault("tags", [])
    if "injected-parameters" not in nb.cells[index].metadata["tags"]:
        nb.cells[index].metadata["tags"].append("injected-parameters")
    return nb


def this_python_kernel_manager():
    """A kernel manager whose ``python3`` kernel is ``sys.executable -m ipykernel_launcher``,
    whatever kernelspecs are installed (a fresh venv needs none)."""
    from ipykernel.kernelspec import RESOURCES, get_kernel_dict
    from jupyter_client import KernelManager
    from jupyter_client.kernelspec import KernelSpec, KernelSpecManager

    class ThisPythonSpecs(KernelSpecManager):
        def get_kernel_spec(self, kernel_name: str) -> KernelSpec:
            if kernel_name == KERNEL_NAME:
                return KernelSpec(resource_dir=RESOURCES, **get_kernel_dict())
            return super().get_kernel_spec(kernel_name)

    return KernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=ThisPythonSpecs())


def _write_atomic(nb, path: Path) -> None:
    import nbformat

    with atomic_path(path) as tmp:
        nbformat.write(nb, str(tmp))


def run_notebook(py_path: str | Path, parameters: Mapping[str, Any] | None = None,
                 out_ipynb: str | Path | None = None, timeout: int = 900, cwd: str | Path | None = None) -> Path:
    """Execute ``py_path`` with ``parameters`` and write the executed notebook to ``out_ipynb``
    (default ``outputs/notebooks/<stem>.ipynb`` under the current directory). The kernel runs in
    ``cwd`` (default: the notebook's folder, so its relative paths work as in JupyterLab)."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    py_path = Path(py_path)
    nb = inject_parameters(read_notebook(py_path), parameters or {})
    nb.metadata["kernelspec"] = {"name": KERNEL_NAME, "display_name": "Python 3 (ipykernel)", "language": "python"}
    out = Path(out_ipynb) if out_ipynb is not None else Path("outputs") / "notebooks" / f"{py_path.stem}.ipynb"
    workdir = Path(cwd) if cwd is not None else py_path.resolve().parent
    client = NotebookClient(nb, km=this_python_kernel_manager(), timeout=timeout, kernel_name=KERNEL_NAME,
                            resources={"metadata": {"path": str(workdir)}})
    try:
        client.execute()
    except CellExecutionError as err:
        failed = out.with_name(out.stem + ".failed.ipynb")
        _write_atomic(nb, failed)
        raise NotebookError(f"{py_path}: a cell failed (executed notebook kept in {failed}):\n{err}") from err
    _write_atomic(nb, out)
    return out


def _parse_parameter(text: str) -> tuple[str, Any]:
    import yaml

    name, sep, value = text.partition("=")
    if not sep or not name.isidentifier():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name, yaml.safe_load(value) if value.strip() else ""


PATH_SUFFIXES = ("_ROOT", "_DIR", "_PATH")


def _from_cwd(name: str, value: Any) -> Any:
    """On the command line a relative path parameter (``*_ROOT``, ``*_DIR``, ``*_PATH``; one path
    or a list of them) means a path from the current directory; the kernel runs in the
    notebook's folder, so make it absolute."""
    if isinstance(value, list) and name.endswith(PATH_SUFFIXES):
        return [_from_cwd(name, item) for item in value]
    if isinstance(value, str) and value and name.endswith(PATH_SUFFIXES) and "://" not in value:
        return str(Path(value).resolve())
    return value


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m gava_lab.reporting.notebooks",
                                     description="Execute jupytext py:percent notebooks headless.")
    parser.add_argument("notebooks", nargs="+", type=Path, help="notebooks/*.py")
    parser.add_argument("-p", "--parameter", action="append", default=[], type=_parse_parameter,
                        metavar="NAME=VALUE", help="set a parameter of the parameters cell (YAML value); repeatable")
    parser.add_argument("--quick", action="store_true", help="set QUICK=True")
    parser.add_argument("--out", type=Path, default=None,
                        help="executed notebook (one notebook) or folder (several); default outputs/notebooks/")
    parser.add_argument("--timeout", type=int, default=900, help="seconds per cell")
    args = parser.parse_args(argv)
    parameters = {name: _from_cwd(name, value) for name, value in args.parameter}
    if args.quick:
        parameters["QUICK"] = True
    # with several notebooks, each gets the parameters its own cell defines; a name that no
    # notebook defines is an error before anything runs
    defined = {path: set(parameter_names(read_notebook(path))) for path in args.notebooks}
    unknown = sorted(set(parameters) - set().union(*defined.values()))
    if unknown:
        parser.error(f"no notebook defines the parameters {unknown}")
    failures = 0
    for py_path in args.notebooks:
        if args.out is None:
            out = None
        elif len(args.notebooks) == 1 and args.out.suffix == ".ipynb":
            out = args.out
        else:
            out = args.out / f"{py_path.stem}.ipynb"
        try:
            own = {k: v for k, v in parameters.items() if k in defined[py_path]}
            written = run_notebook(py_path, own, out, timeout=args.timeout)
        except (NotebookError, KeyError, TypeError, ValueError, FileNotFoundError) as err:
            failures += 1
            print(f"FAILED {py_path}: {err}", file=sys.stderr)
            continue
        print(f"executed {py_path} -> {written}")
    if failures:
        raise SystemExit(f"{failures} of {len(args.notebooks)} notebook(s) failed")


if __name__ == "__main__":
    main()
