"""What the configs say about the paper's tables, read by composing ``conf/``: which
experiments make Table I and Table II (their ``report`` block), the paper's name of each of our
datasets, and the commands that produce missing runs (from ``conf/multirun/`` presets).

Nothing here lists an experiment: table membership is the ``report.tables`` block of each
experiment file (:func:`gava_lab.config.declared_tables`). Adding a baseline is its network, its
net config, its experiment file (``report.tables: {1: <place>}``) and its test; it then appears
in the notebooks, in the multirun presets and in the commands they print.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml
from omegaconf import OmegaConf

from gava_lab.config import compose, conf_dir, declared_tables
from gava_lab.config import table_experiments as config_table_experiments

MAIN_JOB = "gava-lab train"
SAMPLE_STORE = "gava-lab preprocess"


@dataclass(frozen=True)
class Experiment:
    name: str                 # conf/experiment/<name>.yaml, also the run's task_name
    tables: dict[int, int]    # {paper table: its place there} (Table I rows, Table II columns)
    row: str                  # its name there: the model name of its runs


def _conf(config_dir: str | Path | None) -> Path:
    return Path(config_dir).resolve() if config_dir is not None else conf_dir()


@lru_cache(maxsize=8)
def _experiments(config_dir: Path) -> tuple[Experiment, ...]:
    return tuple(Experiment(name, tables, str(compose("train", [f"experiment={name}"], config_dir).report.row))
                 for name, tables in declared_tables(config_dir).items())


def experiments(config_dir: str | Path | None = None) -> list[Experiment]:
    """Every experiment of ``conf/experiment/``, by name."""
    return list(_experiments(_conf(config_dir)))


def table_experiments(table: int, config_dir: str | Path | None = None) -> dict[str, str]:
    """``{row name: experiment}`` of the experiments in paper table ``table``, in table order."""
    rows = {e.name: e.row for e in experiments(config_dir)}
    return {rows[name]: name for name in config_table_experiments(table, _conf(config_dir))}


@lru_cache(maxsize=8)
def _report(config_dir: Path) -> dict:
    return OmegaConf.to_container(compose("train", [], config_dir).report, resolve=True)


def paper_datasets(config_dir: str | Path | None = None) -> dict[str, str]:
    """Our dataset names -> the paper's (``report.paper_datasets`` of ``conf/train.yaml``)."""
    return dict(_report(_conf(config_dir))["paper_datasets"])


def paper_dataset(name: str | None, config_dir: str | Path | None = None) -> str | None:
    """The paper's dataset for one of our dataset names (None when the paper has none, e.g.
    the simulated ``sumo``)."""
    return None if name is None else paper_datasets(config_dir).get(str(name))


def dataset_overrides(paper_name: str | None, config_dir: str | Path | None = None) -> str:
    """The command-line overrides that select one of the paper's datasets ('' for ours)."""
    return dict(_report(_conf(config_dir))["dataset_overrides"]).get(paper_name or "", "")


def preset_params(name: str, config_dir: str | Path | None = None) -> dict[str, str]:
    """The swept parameters of ``conf/multirun/<name>.yaml``."""
    path = _conf(config_dir) / "multirun" / f"{name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such multirun preset")
    params = (((yaml.safe_load(path.read_text()) or {}).get("hydra") or {}).get("sweeper") or {}).get("params") or {}
    return {str(k): str(v) for k, v in params.items()}


@lru_cache(maxsize=8)
def _campaigns(config_dir: Path) -> tuple[tuple[str, frozenset[str], frozenset[str]], ...]:
    """(name, what it serves, the experiments whose table rows it trains) of each
    ``conf/campaign/*.yaml``. An entry that sets a parameter some multirun preset sweeps
    (besides the experiment and the seed: the output form, the AV penetration, the speed
    thresholds) trains a variant of its experiment, not the experiment's table row."""
    variant_keys = {key for preset in sorted((config_dir / "multirun").glob("*.yaml"))
                    for key in preset_params(preset.stem, config_dir)} - {"experiment", "seed"}
    found = []
    for path in sorted((config_dir / "campaign").glob("*.yaml")):
        spec = yaml.safe_load(path.read_text()) or {}
        trained = set()
        for own in (spec.get("experiments") or {}).values():
            keys = {str(o).split("=", 1)[0].lstrip("+~") for o in own}
            named = [str(o).split("=", 1)[1] for o in own if str(o).startswith("experiment=")]
            if named and not keys & variant_keys:
                trained.add(named[0])
        found.append((path.stem, frozenset(map(str, spec.get("serves") or ())), frozenset(trained)))
    return tuple(found)


def campaign_command(serves: str, experiment_names=None,
                     config_dir: str | Path | None = None) -> tuple[str | None, list[str]]:
    """``gava-lab campaign <name>`` (joined by ``&&`` where it takes several) of the campaigns
    whose ``serves`` list holds ``serves`` (a table, ``table1``, or a multirun preset's name),
    limited to those training any of ``experiment_names``, and those of the names that none of
    them trains; (None, names) when no campaign serves them."""
    serving = [(name, trained) for name, served, trained in _campaigns(_conf(config_dir)) if serves in served]
    rest = []
    if experiment_names is not None:
        needed = list(experiment_names)
        serving = [(name, trained) for name, trained in serving if trained & set(needed)]
        covered = set().union(*(trained for _, trained in serving))
        rest = [n for n in needed if n not in covered]
    return " && ".join(f"gava-lab campaign {name}" for name, _ in serving) or None, rest


def preset_command(name: str, dataset: str | None = None, config_dir: str | Path | None = None) -> str:
    """On our simulated data (``dataset`` None) the campaign that serves the preset
    (:func:`campaign_command`), else ``gava-lab train -m +multirun=<name> [dataset overrides]``."""
    preset_params(name, config_dir)  # the preset exists
    campaign = campaign_command(name, config_dir=config_dir)[0] if dataset is None else None
    return campaign or " ".join(p for p in (f"gava-lab train -m +multirun={name}",
                                            dataset_overrides(dataset, config_dir)) if p)


def train_command(experiment_names, dataset: str | None = None, seeds: str | None = None,
                  config_dir: str | Path | None = None) -> str:
    """``gava-lab train -m experiment=a,b <dataset overrides> seed=<the presets' seeds>``."""
    seeds = seeds or preset_params("table1_models", config_dir).get("seed", "1,2,3")
    parts = ["gava-lab train -m", "experiment=" + ",".join(experiment_names), dataset_overrides(dataset, config_dir),
             f"seed={seeds}"]
    return " ".join(p for p in parts if p)


def table_command(table: int, rows=None, dataset: str | None = None, config_dir: str | Path | None = None) -> str:
    """The command for the runs of a table, or of its named rows only. On our simulated data
    (``dataset`` None), the named rows come from the campaigns that serve the table, and those
    no campaign trains from a multirun at the campaign budget; a whole table, or rows on other
    data, from the table's multirun preset or a multirun of the rows' experiments."""
    names = table_experiments(table, config_dir)
    unknown = [r for r in rows or () if r not in names]
    if unknown:
        raise KeyError(f"{unknown} are not rows of Table {table}; its experiments name {list(names)}")
    chosen = list(names.values()) if rows is None else [names[r] for r in rows]
    campaign, rest = campaign_command(f"table{table}", chosen, config_dir) if dataset is None else (None, chosen)
    if campaign and not rest:
        return campaign
    if rows is None:
        return preset_command("table1_models" if table == 1 else "table2_ablation", dataset, config_dir)
    if campaign:
        return f"{campaign} && {train_command(rest, config_dir=config_dir)} +budget=campaign"
    return train_command(chosen, dataset, config_dir=config_dir)


def sweep_command(root: str | Path | None = None) -> str:
    """``gava-lab sweep sweeps/<name>.yaml`` for the committed sweep files."""
    sweeps = sorted(p.name for p in (Path(root) if root else conf_dir().parent / "sweeps").glob("*.yaml"))
    return "gava-lab sweep sweeps/<name>.yaml" + (f"   # one of {', '.join(sweeps)}" if sweeps else "")
