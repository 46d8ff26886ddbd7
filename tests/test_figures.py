"""The README's figures (gava_lab.reporting.figures): each is drawn by the notebook it is listed
under, and each one published in docs/figures/ is shown once, on the front page (README.md) or
in docs/results.md."""

import re
from pathlib import Path

import pytest

from gava_lab.reporting import figures
from helpers import run_cli

ROOT = Path(__file__).resolve().parents[1]


def test_every_listed_figure_is_drawn_by_its_notebook():
    for notebook, stems in figures.DOC_FIGURES.items():
        source = (figures.notebooks_dir() / f"{notebook}.py").read_text()
        drawn = set(re.findall(r'out\.figure\([^\n]*"(\w+)"\)', source))
        assert set(stems) <= drawn, f"{notebook} draws {sorted(drawn)}, not {sorted(set(stems) - drawn)}"


def test_every_published_figure_is_shown_once_on_the_front_page_or_in_the_results_page():
    readme = (ROOT / "README.md").read_text()
    results_page = (ROOT / "docs" / "results.md").read_text()
    published = [s for stems in figures.DOC_FIGURES.values() for s in stems if (ROOT / "docs" / "figures" / f"{s}.png").is_file()]
    assert published, "no figure of gava_lab.reporting.figures.DOC_FIGURES in docs/figures"
    for stem in published:
        shown = [f"(docs/figures/{stem}.png)" in readme, f"(figures/{stem}.png)" in results_page]
        assert sum(shown) == 1, f"docs/figures/{stem}.png is shown {sum(shown)} times in README.md and docs/results.md"


def test_publish_copies_what_was_drawn_and_names_what_was_not(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "table1_measured.png").write_bytes(b"\x89PNG drawn")
    (out / "02_main_results_manifest.json").write_text('{"missing": [{"piece": "Table I models", "command": "gava-lab campaign table1_core"}]}')
    copied, absent = figures.publish(out, tmp_path / "docs", {"02_main_results": ("table1_measured", "table1_rmse_vs_horizon"),
                                                               "04_qualitative": ("fig3_qualitative",)})
    assert copied == [tmp_path / "docs" / "table1_measured.png"] and copied[0].read_bytes() == b"\x89PNG drawn"
    assert absent == ["table1_rmse_vs_horizon.png from 02_main_results: missing Table I models (gava-lab campaign table1_core)",
                      "fig3_qualitative.png from 04_qualitative: missing the notebook did not run"]
    assert sorted(p.name for p in (tmp_path / "docs").iterdir()) == ["table1_measured.png"]  # no temporary left


@pytest.mark.slow  # a command-line subprocess
def test_figures_of_a_missing_root_is_one_line(tmp_path):
    result = run_cli("figures", str(tmp_path / "nowhere"), "--out", str(tmp_path / "figs"), timeout=120)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == f"gava-lab figures: error: {tmp_path / 'nowhere'}: no such results root"


def test_only_narrows_the_figures_to_the_notebooks_named():
    assert figures.select(None) == figures.DOC_FIGURES
    assert figures.select(["06_*"]) == {"06_mixed_autonomy": figures.DOC_FIGURES["06_mixed_autonomy"]}
    assert list(figures.select(["01_visual_sector", "02_*"])) == ["02_main_results", "01_visual_sector"]
    with pytest.raises(ValueError, match="--only 99_nothing: no such notebook; the figures' notebooks are 02_main_results"):
        figures.select(["06_*", "99_nothing"])
