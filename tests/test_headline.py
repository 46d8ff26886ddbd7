"""The README's headline results (gava_lab.reporting.headline): the committed block is what
`gava-lab headline` computes from the committed runs, and `--check` fails when a number moves."""

import json
import shutil
from pathlib import Path

import pytest

from gava_lab.reporting import headline

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_block_is_what_the_command_writes():
    computed = headline.headline_markdown(ROOT / "results")
    assert headline.read_block(ROOT / "README.md") == computed, (
        "README.md's headline block is stale (a run was committed or a number changed): "
        "run gava-lab headline --write README.md")


def test_the_block_labels_its_numbers_with_their_data_budget_and_seeds():
    block = headline.read_block(ROOT / "README.md")
    for section in ("**Table I", "**Table II", "**Mixed autonomy", "**Other simulated scenarios", "**Claims ledger**"):
        assert section in block
    assert block.count("Data: SUMO scenario") >= 4 and block.count("Budget: ") >= 4 and "seeds (n)" in block
    assert "`results/table1_core`" in block and "`results/imperfect`" in block
    # at 0% AVs every target is human-driven: the block says so from the test split, not from a text
    rates = {line.split(" | ")[0].strip("| "): line.split(" | ")[2] for line in block.splitlines()
             if line.startswith("| ") and "%" in line.split(" | ")[0]}
    assert rates["0%"] == "human" and "ACC" in rates["30%"]


@pytest.fixture
def small_results(tmp_path) -> Path:
    """A copy of the committed Table I campaign's records (no checkpoints, curves or logs)."""
    root = tmp_path / "results"
    shutil.copytree(ROOT / "results" / "table1_core", root / "table1_core",
                    ignore=shutil.ignore_patterns("checkpoints", "csv", "*.log"))
    return root


def test_check_fails_when_a_committed_number_changes(small_results, tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text(f"# front page\n\n{headline.BEGIN}\nold\n{headline.END}\n\nthe rest\n")
    with pytest.raises(SystemExit, match="stale"):
        headline.main([str(small_results), "--check", str(readme)])
    headline.main([str(small_results), "--write", str(readme)])
    text = readme.read_text()
    assert text.startswith("# front page\n\n") and text.endswith("\n\nthe rest\n")
    headline.main([str(small_results), "--check", str(readme)])
    assert "up to date" in capsys.readouterr().out
    block = headline.read_block(readme)
    assert "| STDAN | " in block and "| CS-LSTM(M) | not run | 0 |" in block
    assert "**Mixed autonomy" in block and "**Other simulated scenarios: imperfect human drivers (notebook 09)**: no finished run" in block

    metrics_path = small_results / "table1_core" / "stdan" / "seed1" / "metrics.json"
    metrics = json.loads(metrics_path.read_text())
    metrics["models"]["STDAN"]["rmse_5s"] += 0.9  # one seed's 5 s RMSE moves: the mean moves by 0.30 m
    metrics_path.write_text(json.dumps(metrics))
    with pytest.raises(SystemExit) as stale:
        headline.main([str(small_results), "--check", str(readme)])
    lines = str(stale.value).splitlines()
    assert "gava-lab headline --write" in lines[0]
    assert any(line.startswith("-| STDAN | ") for line in lines) and any(line.startswith("+| STDAN | ") for line in lines)


def test_a_new_seed_changes_its_row_count(small_results, tmp_path):
    before = headline.headline_markdown(small_results)
    shutil.rmtree(small_results / "table1_core" / "slstm" / "seed3")
    after = headline.headline_markdown(small_results)
    row = [line for line in after.splitlines() if line.startswith("| S-LSTM | ")][0]
    assert row.split(" | ")[2] == "2" and row not in before


def test_the_command_line_dispatches_to_the_headline_module():
    from gava_lab.cli import PLAIN_COMMANDS

    assert PLAIN_COMMANDS["headline"][0] == headline.__name__


def test_the_front_page_is_short_sets_up_in_two_commands_and_maps_every_docs_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    setup = readme.split("## Set-up", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    commands = [line.split("#")[0].strip() for line in setup.splitlines() if line.split("#")[0].strip()]
    assert commands == ["make demo", "make test"]
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f"(docs/{page.name})" in readme, f"docs/{page.name} has no line in the README's map of docs/"
