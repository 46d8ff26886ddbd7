"""The corpus of malformed inputs (tests/data/bad/, written by make_corpus.py): every case is
refused with an error that names the file and, where the defect has them, its line and field,
and leaves the cache as it was (no new store, no temporary directory, no lock file)."""

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from gava_lab.data.pipeline import prepare_store
from gava_lab.data.synthetic import synthetic_ngsim, write_ngsim_txt
from helpers import run_cli

BAD = Path(__file__).parent / "data" / "bad"
CASES = json.loads((BAD / "cases.json").read_text())
TARGETS = {
    "ngsim": "gava_lab.data.readers.ngsim.NGSIMSource",
    "ngsim_csv": "gava_lab.data.readers.ngsim.NGSIMSource",
    "highd": "gava_lab.data.readers.highd.HighDSource",
    "mat": "gava_lab.data.readers.mat.MatSource",
}


def cases_of(source):
    return [pytest.param(c, id=c["name"]) for c in CASES if c["source"] == source]


def resolved(paths):
    if isinstance(paths, dict):
        return {k: str(BAD / v) for k, v in paths.items()}
    return [str(BAD / p) for p in paths]


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    """A data folder whose cache already holds one valid store."""
    root = tmp_path_factory.mktemp("bad_inputs")
    good = root / "good.txt"
    write_ngsim_txt(synthetic_ngsim(n_vehicles=30, track_frames=120, seed=5), good)
    prepare_store(config(root / "data", {"_target_": TARGETS["ngsim"], "name": "ngsim", "paths": [str(good)]}),
                  progress=False)
    return root / "data"


def config(data_dir, dataset):
    return OmegaConf.create({"paths": {"data_dir": str(data_dir)}, "dataset": dataset, "preprocessing": {}})


def check_case(case, data_dir):
    before = sorted(p.name for p in (data_dir / "cache").iterdir())
    assert len(before) == 2  # the valid store and its lock
    dataset = {"_target_": TARGETS[case["source"]], **case["dataset"], "paths": resolved(case["dataset"]["paths"])}
    from gava_lab.data.errors import DataFormatError

    with pytest.raises(DataFormatError) as err:
        prepare_store(config(data_dir, dataset), progress=False)
    message = str(err.value)
    named = resolved(case["dataset"]["paths"])
    named = list(named.values()) if isinstance(named, dict) else named
    assert any(message.startswith(p) for p in named), f"the message does not start with the file: {message}"
    if case["line"] is not None:
        assert f", line {case['line']}" in message, message
        assert err.value.row == case["line"]
    if case["field"] is not None:
        assert f", field {case['field']}" in message, message
    assert err.value.path in message
    if case.get("path") is not None:
        assert err.value.path == str(BAD / case["path"]), f"names {err.value.path}, not {case['path']}"
    import re

    assert re.search(case["message"], message), f"{case['message']!r} not in {message!r}"
    assert sorted(p.name for p in (data_dir / "cache").iterdir()) == before, "the cache changed"


def test_corpus_is_large_enough():
    assert len(CASES) >= 56
    assert {c["source"] for c in CASES} == set(TARGETS)


@pytest.mark.parametrize("case", cases_of("ngsim"))
def test_ngsim_text(case, data_dir):
    check_case(case, data_dir)


@pytest.mark.parametrize("case", cases_of("ngsim_csv"))
def test_ngsim_csv(case, data_dir):
    check_case(case, data_dir)


@pytest.mark.parametrize("case", cases_of("highd"))
def test_highd(case, data_dir):
    check_case(case, data_dir)


@pytest.mark.parametrize("case", cases_of("mat"))
def test_mat(case, data_dir):
    check_case(case, data_dir)


@pytest.mark.parametrize("name", ["lane_99999", "two_locations", "x_1e6", "truncated_v73", "missing_valset"])
def test_command_line_exits_with_one_message(name, tmp_path):
    case = next(c for c in CASES if c["name"] == name)
    paths = resolved(case["dataset"]["paths"])
    value = "{" + ",".join(f"{k}:{v}" for k, v in paths.items()) + "}" if isinstance(paths, dict) else \
        "[" + ",".join(paths) + "]"
    dataset = {"ngsim_csv": "ngsim"}.get(case["source"], case["source"])
    result = run_cli("preprocess", f"dataset={dataset}", f"dataset.paths={value}", f"paths.root_dir={tmp_path}",
                     f"hydra.run.dir={tmp_path / 'run'}", timeout=300)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr + result.stdout
    assert result.stderr.startswith("gava-lab preprocess: error: ")
    assert (tmp_path / "run" / "preprocess.log").read_text().count("DataFormatError") == 1
    assert sorted(p.name for p in (tmp_path / "data" / "cache").iterdir()) == []
