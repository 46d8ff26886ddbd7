"""Hydra/OmegaConf helpers shared by the CLI, the sweeps and the tests."""

from __future__ import annotations

import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


def register_resolvers() -> None:
    """Resolvers used in ``conf/``: ``${len:${data.features}}``."""
    if not OmegaConf.has_resolver("len"):
        OmegaConf.register_new_resolver("len", lambda seq: len(seq))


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


register_resolvers()
