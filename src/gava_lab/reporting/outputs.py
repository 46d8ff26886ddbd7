"""What a notebook writes: figures (PNG, or HTML for an interactive plotly figure), tables
(CSV + markdown), the pieces it lacked.

Every file is written to a temporary sibling and renamed into place. :class:`NotebookOutputs`
also records what it wrote and which results were missing (with the command that produces
them) in ``<name>_manifest.json`` and ``<name>_missing.md``, so a reader, and the tests, can
tell a complete notebook from one that ran on a partial results root.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from gava_lab.files import atomic_path


def _atomic(path: Path, write) -> Path:
    with atomic_path(path) as tmp:
        write(tmp)
    return path


def _cell(value, floatfmt: str) -> str:
    if value is None or (not isinstance(value, (str, tuple, list, dict)) and pd.isna(value)):
        return "-"
    if isinstance(value, float):
        return format(value, floatfmt)
    return str(value).replace("|", "\\|")


def to_markdown(frame: pd.DataFrame, floatfmt: str = ".3f", index: bool = False) -> str:
    """A GitHub pipe table of ``frame`` (NaN and None as ``-``)."""
    frame = frame.reset_index() if index else frame
    header = [str(c) for c in frame.columns]
    rows = [[_cell(v, floatfmt) for v in row] for row in frame.itertuples(index=False, name=None)]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def save_figure(fig, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Save a matplotlib figure as PNG (tmp + rename)."""
    return _atomic(Path(path), lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png"))


def save_html(fig, path: str | os.PathLike) -> Path:
    """Save a plotly figure as one HTML page with plotly.js inside (opens offline; tmp + rename)."""
    return _atomic(Path(path), lambda tmp: fig.write_html(tmp, include_plotlyjs=True, full_html=True))


def write_table(frame: pd.DataFrame, path_stem: str | os.PathLike, floatfmt: str = ".3f",
                title: str | None = None, display: pd.DataFrame | None = None) -> tuple[Path, Path]:
    """``<stem>.csv`` (``frame`` at full precision) and ``<stem>.md`` (``title`` line, then a
    pipe table of ``display``, default ``frame``)."""
    stem = Path(path_stem)
    csv = _atomic(stem.parent / f"{stem.name}.csv", lambda tmp: frame.to_csv(tmp, index=False))
    text = (f"{title}\n\n" if title else "") + to_markdown(frame if display is None else display, floatfmt)
    md = _atomic(stem.parent / f"{stem.name}.md", lambda tmp: tmp.write_text(text))
    return csv, md


@dataclass
class Missing:
    piece: str
    command: str
    detail: str = ""

    def markdown(self) -> str:
        detail = f" {self.detail}" if self.detail else ""
        return f"- **{self.piece}**: not in the results.{detail} Produce it with:\n\n  ```bash\n  {self.command}\n  ```"


@dataclass
class NotebookOutputs:
    """Writer for one notebook: ``figure``, ``table``, ``missing``, then ``finish``."""

    name: str
    out_dir: Path
    dpi: int = 150
    written: list[str] = field(default_factory=list)
    missing_pieces: list[Missing] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.out_dir = Path(self.out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)

    def figure(self, fig, stem: str) -> Path:
        path = save_figure(fig, self.out_dir / f"{stem}.png", dpi=self.dpi)
        self.written.append(path.name)
        return path

    def html(self, fig, stem: str) -> Path:
        """``<stem>.html``: the plotly figure ``fig`` for a plain browser (:func:`save_html`)."""
        path = save_html(fig, self.out_dir / f"{stem}.html")
        self.written.append(path.name)
        return path

    def table(self, frame: pd.DataFrame, stem: str, floatfmt: str = ".3f", title: str | None = None,
              display: pd.DataFrame | None = None) -> Path:
        """``<stem>.csv`` of ``frame`` and ``<stem>.md`` of ``display`` (default ``frame``)."""
        csv, md = write_table(frame, self.out_dir / stem, floatfmt=floatfmt, title=title, display=display)
        self.written += [csv.name, md.name]
        return csv

    def missing(self, piece: str, command: str, detail: str = "") -> Missing:
        """Record (and show) a piece of results that is not there and the command making it."""
        item = Missing(piece, command, detail)
        self.missing_pieces.append(item)
        _show_markdown(f"**Missing: {piece}.** {detail}\n\nRun:\n```bash\n{command}\n```")
        return item

    def finish(self) -> dict:
        """Write ``<name>_missing.md`` (or remove a stale one) and ``<name>_manifest.json``."""
        missing_path = self.out_dir / f"{self.name}_missing.md"
        if self.missing_pieces:
            text = f"# {self.name}: missing results\n\n" + "\n".join(m.markdown() for m in self.missing_pieces) + "\n"
            _atomic(missing_path, lambda tmp: tmp.write_text(text))
        else:
            missing_path.unlink(missing_ok=True)
        manifest = {
            "notebook": self.name,
            "written": sorted(set(self.written)),
            "missing": [{"piece": m.piece, "command": m.command, "detail": m.detail} for m in self.missing_pieces],
        }
        _atomic(self.out_dir / f"{self.name}_manifest.json",
                lambda tmp: tmp.write_text(json.dumps(manifest, indent=2) + "\n"))
        print(f"{self.name}: wrote {len(manifest['written'])} files to {self.out_dir}; "
              f"{len(self.missing_pieces)} missing piece(s)")
        return manifest


def _show_markdown(text: str) -> None:
    try:
        from IPython import get_ipython
        from IPython.display import Markdown, display

        if get_ipython() is not None:
            display(Markdown(text))
            return
    except ImportError:
        pass
    print(text)
