"""The figures of README.md and docs/results.md, drawn by the notebooks from a results root.

``gava-lab figures [results] [--out docs/figures] [--only NOTEBOOK ...]`` runs each notebook of
:data:`DOC_FIGURES` (or those ``--only`` names, fnmatch patterns such as ``06_*``) headless with
its defaults on the results root (default ``results/``, the committed campaigns), then copies
the PNGs those pages show into ``--out``. A figure the notebook could
not draw (its runs are missing) is named with the command that produces them; its earlier copy,
if any, is left as it was and the command exits with status 1.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import shutil
import tempfile
from pathlib import Path

from gava_lab.files import atomic_path

# notebook -> the figures (PNG stems) of it that README.md or docs/results.md shows (each once)
DOC_FIGURES: dict[str, tuple[str, ...]] = {
    "02_main_results": ("table1_measured", "table1_rmse_vs_horizon"),
    "03_ablations": ("table2_measured", "table2_ablations"),
    "06_mixed_autonomy": ("av_penetration", "automation", "data_efficiency"),
    "01_visual_sector": ("fig1_visual_sector",),
    "04_qualitative": ("fig3_qualitative",),
    "09_realism": ("scenarios_coverage",),
}


def notebooks_dir() -> Path:
    from gava_lab.config import conf_dir

    return conf_dir().parent / "notebooks"


def publish(out_dir: str | Path, docs_dir: str | Path,
            figures: dict[str, tuple[str, ...]] = DOC_FIGURES) -> tuple[list[Path], list[str]]:
    """Copy the ``figures`` PNGs found in a notebooks' ``out_dir`` to ``docs_dir``: (the copies,
    one line per figure not drawn, naming its notebook and the pieces its manifest lacked)."""
    out_dir, docs_dir = Path(out_dir), Path(docs_dir)
    docs_dir.mkdir(parents=True, exist_ok=True)
    copied, absent = [], []
    for notebook, stems in figures.items():
        manifest = out_dir / f"{notebook}_manifest.json"
        lacked = json.loads(manifest.read_text())["missing"] if manifest.is_file() else []
        for stem in stems:
            source = out_dir / f"{stem}.png"
            if not source.is_file():
                why = "; ".join(f"{m['piece']} ({m['command']})" for m in lacked) or "the notebook did not run"
                absent.append(f"{stem}.png from {notebook}: missing {why}")
                continue
            with atomic_path(docs_dir / source.name) as tmp:
                shutil.copyfile(source, tmp)
            copied.append(docs_dir / source.name)
    return copied, absent


def select(patterns: list[str] | None) -> dict[str, tuple[str, ...]]:
    """:data:`DOC_FIGURES` narrowed to the notebooks matching any of ``patterns`` (None: all);
    a pattern matching none is an error that lists the notebooks."""
    if not patterns:
        return dict(DOC_FIGURES)
    unmatched = [p for p in patterns if not fnmatch.filter(DOC_FIGURES, p)]
    if unmatched:
        raise ValueError(f"--only {' '.join(unmatched)}: no such notebook; the figures' notebooks are "
                         f"{', '.join(DOC_FIGURES)}")
    return {name: stems for name, stems in DOC_FIGURES.items() if any(fnmatch.fnmatch(name, p) for p in patterns)}


def draw(results_root: str | Path, out_dir: str | Path, figures: dict[str, tuple[str, ...]] = DOC_FIGURES) -> None:
    """Run the notebooks of ``figures`` on ``results_root``, each with the parameters its own
    cell defines, writing their outputs to ``out_dir``."""
    from gava_lab.reporting.notebooks import parameter_names, read_notebook, run_notebook

    given = {"RESULTS_ROOT": str(Path(results_root).resolve()), "OUT_DIR": str(Path(out_dir).resolve())}
    for name in figures:
        path = notebooks_dir() / f"{name}.py"
        defined = set(parameter_names(read_notebook(path)))
        print(f"running {path.name} on {results_root}", flush=True)
        run_notebook(path, {k: v for k, v in given.items() if k in defined}, Path(out_dir) / f"{name}.ipynb")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab figures", description=__doc__.split("\n\n")[1].strip())
    parser.add_argument("root", nargs="?", default="results", type=Path, help="runs root (default: results)")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"), help="where the PNGs go (default: docs/figures)")
    parser.add_argument("--only", nargs="+", metavar="NOTEBOOK",
                        help=f"only these notebooks' figures (fnmatch patterns; of {', '.join(DOC_FIGURES)})")
    args = parser.parse_args(argv)
    if not args.root.is_dir():
        raise FileNotFoundError(f"{args.root}: no such results root")
    chosen = select(args.only)
    with tempfile.TemporaryDirectory(prefix="gava-figures-") as work:
        draw(args.root, work, chosen)
        copied, absent = publish(work, args.out, chosen)
    for path in copied:
        print(f"wrote {path}")
    for line in absent:
        print(f"not drawn: {line}")
    if absent:
        raise SystemExit(1)
