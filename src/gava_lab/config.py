"""Hydra/OmegaConf helpers shared by the CLI, the sweeps and the tests."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


def register_resolvers() -> None:
    """Resolvers used in ``conf/``: ``${len:${data.features}}``; ``${table_experiments:1}``, the
    experiments of a paper table as a sweep list (``conf/multirun/``)."""
    if not OmegaConf.has_resolver("len"):
        OmegaConf.register_new_resolver("len", lambda seq: len(seq))
    if not OmegaConf.has_resolver("table_experiments"):
        OmegaConf.register_new_resolver("table_experiments", lambda table: ",".join(table_experiments(int(table))))


def declared_tables(config_dir: str | Path | None = None) -> dict[str, dict[int, int]]:
    """``{experiment: {table: place}}``: the ``report.tables`` block of each experiment file of
    ``conf/experiment/``, the one home of table membership. Read from the files, not composed,
    so that it also works inside a running Hydra app (a multirun preset's sweep list)."""
    directory = Path(config_dir).resolve() if config_dir is not None else conf_dir()
    out = {}
    for path in sorted((directory / "experiment").glob("*.yaml")):
        report = (OmegaConf.to_container(OmegaConf.load(path)) or {}).get("report") or {}
        tables = report.get("tables") or {}
        if not isinstance(tables, dict):
            raise ValueError(f"{path}: report.tables must map a paper table to a place, e.g. {{1: 0, 2: 3}}; "
                             f"got {tables!r}")
        out[path.stem] = {int(table): int(place) for table, place in tables.items()}
    return out


def table_experiments(table: int, config_dir: str | Path | None = None) -> list[str]:
    """The experiments of paper table ``table`` in their places (ties by name)."""
    rows = [(places[table], name) for name, places in declared_tables(config_dir).items() if table in places]
    return [name for _, name in sorted(rows)]


def is_terminal(stream=None) -> bool:
    """Whether ``stream`` (default: standard error, where progress bars go) is a terminal."""
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


def conf_dir() -> Path:
    if not (CONF_DIR / "train.yaml").is_file() and not (CONF_DIR / "simulate.yaml").is_file():
        raise FileNotFoundError(
            f"gava-lab configs not found in {CONF_DIR}; install the checkout with `pip install -e .`"
        )
    return CONF_DIR


def compose(config_name: str, overrides: list[str] | None = None, config_dir: str | Path | None = None) -> DictConfig:
    """Compose a config from ``conf/`` (or ``config_dir``) outside a Hydra app (tests,
    notebooks, sweeps)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_resolvers()
    GlobalHydra.instance().clear()
    directory = Path(config_dir).resolve() if config_dir is not None else conf_dir()
    with initialize_config_dir(config_dir=str(directory), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=overrides or [], return_hydra_config=False)


def composition_message(err: Exception) -> str:
    """One line for a Hydra composition error: an unknown group choice lists the available ones."""
    from hydra.errors import MissingConfigException

    if isinstance(err, MissingConfigException) and err.options and err.missing_cfg_file:
        listed = re.search(r"Available options in '([^']+)'", str(err))  # the group (a choice may hold a /)
        group = listed.group(1) if listed else err.missing_cfg_file.rpartition("/")[0]
        choice = err.missing_cfg_file[len(group) + 1:]
        return f"{group}={choice}: no such config in {group}/; available: {', '.join(err.options)}"
    missing = getattr(err.__cause__, "full_key", None)
    if str(err).startswith("Could not override") and missing:
        return f"{missing}: no such setting; check the spelling (--cfg job prints every setting)"
    return " ".join(line.strip() for line in str(err).splitlines() if line.strip())


def composition_error(config_name: str, args: list[str]) -> str | None:
    """The error, in one line, of composing ``config_name`` with a command line's Hydra overrides
    (an unknown key or group choice, a malformed override); None when it composes, or when the
    command line asks Hydra for help or another config folder (Hydra then reports)."""
    from hydra._internal.utils import get_args_parser
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parsed = get_args_parser().parse_args(args)
    if (parsed.help or parsed.hydra_help or parsed.info or parsed.shell_completion or parsed.config_path
            or parsed.config_dir or parsed.experimental_rerun):
        return None
    parser, overrides, choices = OverridesParser.create(), [], []
    for line in parsed.overrides:
        try:
            (override,) = parser.parse_overrides([line])
        except HydraException as err:
            return f"{line}: not a valid override ({str(err).splitlines()[0]})"
        if not (parsed.multirun and override.is_sweep_override()):
            overrides.append(line)
        elif override.is_choice_sweep() and (conf_dir() / override.key_or_group).is_dir():  # -m model=a,b
            choices += [(override.key_or_group, choice, f"{override.get_key_element()}={choice}")
                        for choice in override.sweep_string_iterator()]
    name = parsed.config_name or config_name
    try:
        compose(name, overrides)
        for group, choice, line in choices:  # each in its own job; one that is not in conf/ is composed
            if not (conf_dir() / group / f"{choice}.yaml").is_file():
                compose(name, [*overrides, line])
    except HydraException as err:
        return composition_message(err)
    return None


register_resolvers()
