"""``gava-lab <command> [hydra overrides...]``: thin entry points over Hydra apps.

Commands and their primary configs in ``conf/``:

- ``simulate``   (simulate.yaml)   run the SUMO scenario, write NGSIM-format trajectories
- ``preprocess`` (preprocess.yaml) read a dataset, build the cached sample store, print a summary
- ``train``      (train.yaml)      train a model, test it beside constant velocity
- ``eval``       (eval.yaml)       evaluate a run directory or checkpoint
- ``calibrate``  (calibrate.yaml)  fit a run's post-hoc calibration on its validation split
- ``demo``       (train.yaml)      the main job (docs/usage.md): preprocess + train + evaluate on the default data
- ``sector-stats`` (train.yaml)    the visual sector on a store: field shares per speed bin, speed sensitivity
- ``sweep``      (sweeps/*.yaml)   run or resume an Optuna study (see :mod:`gava_lab.sweep`)
- ``campaign``   (campaign/*.yaml) many runs over several sittings, resumed by re-running it
- ``curves``     (run directories) learning curves of one run, or several side by side
- ``claims``     (a runs root)     the claims ledger: each claim of the paper, our effect and its verdict
- ``figures``    (a runs root)     the figures of README.md and docs/results.md (tables as images too), drawn by the notebooks
- ``headline``   (a runs root)     the README's headline results block, written and checked from the committed runs
- ``mode-gap``   (a run directory) the evaluated mode's error split by which maneuver head was wrong
- ``probe``      (a run directory) what V, the speed bin and each visual field's neighbours do to a GAVA run's test error
- ``realism``    (options) the simulated scenarios' human drivers beside the real NGSIM minute
- ``export``     (a run directory) the run's model as ONNX + a JSON record, checked under ONNX Runtime
- ``results``    (a runs root)     Table I / Table II style summaries over run directories

Hydra's own flags work after the command, e.g. ``gava-lab train --cfg job`` or ``-m`` for
multiruns.

A user's mistake (malformed input, a bad setting, a missing file) prints one line,
``gava-lab <command>: error: <message>``, to stderr, is written to the run's log file (e.g.
``preprocess.log``) and exits with status 1, without a traceback; ``HYDRA_FULL_ERROR=1`` shows
the full one. So do errors in composing the config (an unknown key, ``experiment=<unknown>``,
which lists the available experiments), overrides whose value does not fit the setting
(``test=maybe``) and a ``+key`` that nothing reads, all before anything runs
(:func:`gava_lab.settings.check_overrides`).
"""

from __future__ import annotations

import sys
from typing import Callable

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from gava_lab.config import composition_error, conf_dir, is_terminal, register_resolvers


FULL_ERROR_ENV = "HYDRA_FULL_ERROR"


def user_error_message(err: BaseException) -> str | None:
    """The message of an error caused by the user's input or settings, None for anything else.

    Readers raise :class:`~gava_lab.data.errors.DataFormatError` (a ``ValueError``) and
    ``FileNotFoundError``; settings are checked with ``ValueError``; omegaconf raises for missing or
    unknown keys; Hydra wraps errors of the constructors it calls (the cause is reported).
    """
    from hydra.errors import InstantiationException
    from omegaconf.errors import OmegaConfBaseException

    if isinstance(err, InstantiationException) and err.__cause__ is not None:
        return user_error_message(err.__cause__)
    if isinstance(err, (ValueError, FileNotFoundError, NotADirectoryError, IsADirectoryError, OmegaConfBaseException)):
        return str(err)
    return None


def _log_to_files(message: str) -> None:
    """Write ``message`` to the log files of the root logger only (the console gets one line)."""
    import logging

    record = logging.LogRecord("gava_lab.cli", logging.ERROR, __file__, 0, message, None, None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


def report_user_errors(command: str, task: Callable[..., object]) -> Callable[..., object]:
    """``task`` with a user's mistake turned into one message and exit status 1."""
    import functools
    import os

    @functools.wraps(task)
    def wrapper(*args, **kwargs):
        try:
            return task(*args, **kwargs)
        except BrokenPipeError:  # the reader of stdout went away (``gava-lab campaign --status | head``)
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (nothing more to print; avoids a second error at exit)
            raise SystemExit(0) from None
        except Exception as err:
            message = user_error_message(err)
            if message is None or os.environ.get(FULL_ERROR_ENV) == "1":
                raise
            _log_to_files(f"{type(err).__name__}: {message}")
            print(f"gava-lab {command}: error: {message}", file=sys.stderr, flush=True)
            raise SystemExit(1) from None

    return wrapper


RESUMING_COMMANDS = ("train", "demo")  # their tasks call gava_lab.train.train, which resumes


class CheckResume(Callback):
    """Hydra callback of ``conf/train.yaml``: a resume of ``train`` or ``demo`` that is not valid
    (:func:`gava_lab.resume.check_run_resume`) is refused in one line before the run starts, so
    before Hydra writes ``.hydra/`` or the log into the run directory."""

    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        import os

        from gava_lab.resume import check_run_resume

        command = os.environ.get(COMMAND_ENV)
        if command in RESUMING_COMMANDS and config.get("ckpt_path") is not None:
            # a user's mistake leaves as SystemExit: Hydra turns other exceptions of a callback into
            # warnings (gava_lab.train.train then checks again)
            report_user_errors(command, check_run_resume)(config)


def _simulate(cfg: DictConfig) -> None:
    from gava_lab.data.sumo import simulate

    path = simulate(cfg.simulation, cfg.out_dir, force=cfg.force, progress=is_terminal())
    print(f"NGSIM-format trajectories: {path}")


def _preprocess(cfg: DictConfig) -> None:
    from gava_lab.data.pipeline import load_summary, prepare_store

    store_dir = prepare_store(cfg, force=cfg.get("force", COMMAND_OPTIONS["demo"]["force"]), progress=is_terminal())
    print(f"sample store: {store_dir}")
    print(load_summary(store_dir))


def _train(cfg: DictConfig):
    from gava_lab.train import train

    return train(cfg)


def _evaluate(cfg: DictConfig):
    from gava_lab.evaluate import evaluate

    return evaluate(cfg)


def _calibrate(cfg: DictConfig):
    from gava_lab.calibrate import calibrate

    return calibrate(cfg)


def _sector_stats(cfg: DictConfig) -> None:
    from hydra.utils import instantiate

    from gava_lab.data.datamodule import TrajectoryDataModule
    from gava_lab.data.pipeline import prepare_store
    from gava_lab.data.speed import DEFAULT_SPEED_THRESHOLDS_KMH
    from gava_lab.reporting.sector_stats import check_sample_options, sector_statistics

    options = {key: cfg.get(key, default) for key, default in COMMAND_OPTIONS["sector-stats"].items()}
    check_sample_options(**options)

    vm_cfg = cfg.model.get("net", {}).get("visual_matrix")
    if vm_cfg is None:
        raise SystemExit(f"gava-lab sector-stats: model {cfg.model.get('name')!r} has no visual matrix")
    vm = instantiate(vm_cfg)
    if not hasattr(vm, "fields"):
        raise SystemExit(f"gava-lab sector-stats: {type(vm).__name__} has no visual sector (e.g. -VM)")
    store_dir = prepare_store(cfg)
    split = options["split"]
    dataset = TrajectoryDataModule(store_dir, features=list(cfg.data.features)).dataset(split)
    thresholds = cfg.metrics.speed_thresholds_kmh or list(DEFAULT_SPEED_THRESHOLDS_KMH)
    stats = sector_statistics(dataset, vm, thresholds, max_samples=options["samples"], seed=options["sample_seed"])
    area = dataset.detection_area
    print(stats.format(
        f"store {store_dir.name}, {split} split; detection area {area.name}: {area.n_lanes} lanes x "
        f"{area.n_rows} cells, {area.reach_ahead_m:.0f} m ahead, {area.reach_behind_m:.0f} m behind; "
        f"visual matrix {type(vm).__name__}"
    ))


def _demo(cfg: DictConfig):
    _preprocess(cfg)
    return _train(cfg)


# The +key=value settings a command reads beyond its config, with their defaults.
COMMAND_OPTIONS: dict[str, dict[str, object]] = {
    "demo": {"force": False},
    "sector-stats": {"split": "test", "samples": 20000, "sample_seed": 0},
}


COMMANDS: dict[str, tuple[str, Callable[[DictConfig], object], str]] = {
    "simulate": ("simulate", _simulate, "run the SUMO scenario and write NGSIM-format trajectories"),
    "preprocess": ("preprocess", _preprocess, "build (or reuse) the cached sample store and print a summary"),
    "train": ("train", _train, "train a model and test it beside constant velocity"),
    "eval": ("eval", _evaluate, "evaluate a run directory or checkpoint"),
    "calibrate": ("calibrate", _calibrate, "fit a run's calibration on its validation split: run_dir=<run>"),
    "demo": ("train", _demo, "the main job: simulate, preprocess, train and evaluate on the default data"),
    "sector-stats": ("train", _sector_stats,
                     "how the visual sector acts on a store's neighbours: fields per speed bin, speed sensitivity "
                     f"[{' '.join(f'+{key}={value}' for key, value in COMMAND_OPTIONS['sector-stats'].items())}]"),
}


# Commands with their own argument parsers (they compose Hydra configs themselves).
PLAIN_COMMANDS: dict[str, tuple[str, str]] = {
    "sweep": ("gava_lab.sweep", "run or resume an Optuna study: gava-lab sweep sweeps/<name>.yaml [--workers N]"),
    "campaign": ("gava_lab.campaign", "many resumable runs: gava-lab campaign <name> [--workers 2] [--status] [--dry-run]"),
    "curves": ("gava_lab.reporting.curves", "learning curves of runs: gava-lab curves <run> [<run> ...] [--out PNG] [--table]"),
    "claims": ("gava_lab.reporting.claims", "the paper's claims against the committed results: gava-lab claims [results] [--write results/README.md]"),
    "figures": ("gava_lab.reporting.figures", "the docs' figures from the notebooks: gava-lab figures [results] [--out docs/figures]"),
    "headline": ("gava_lab.reporting.headline", "the README's headline results: gava-lab headline [results] [--write README.md | --check README.md]"),
    "mode-gap": ("gava_lab.reporting.modes", "where the predicted mode's error comes from: gava-lab mode-gap <run> [--split val]"),
    "probe": ("gava_lab.reporting.probes", "V, the speed bin and the visual fields probed on a GAVA run: gava-lab probe <run> [--samples N] [--out DIR]"),
    "realism": ("gava_lab.reporting.realism", "simulated drivers beside real NGSIM rows: gava-lab realism [--out results/realism]"),
    "export": ("gava_lab.export", "a run's model as ONNX for a planner: gava-lab export run_dir=<run> [format=onnx] [capacity=N] [out_dir=DIR]"),
    "results": ("gava_lab.results", "summarise run directories: gava-lab results <root> [--table 1|2] [--calibration]"),
}


def _with_checked_overrides(command: str, task: Callable[[DictConfig], object]) -> Callable[[DictConfig], object]:
    """``task`` after :func:`gava_lab.settings.check_overrides` on this job's overrides."""
    import functools

    @functools.wraps(task)
    def checked(cfg: DictConfig):
        from hydra import compose
        from hydra.core.hydra_config import HydraConfig

        from gava_lab.settings import check_overrides

        hydra_cfg = HydraConfig.get()
        # the config folders the job was given (an Optuna study's exported best trial)
        searchpath = [o for o in hydra_cfg.overrides.hydra if o.startswith("hydra.searchpath=")]

        def defaults(structural: list[str]) -> DictConfig:  # inside the app: Hydra's own compose
            return compose(hydra_cfg.job.config_name, [*searchpath, *structural])

        check_overrides(cfg, list(hydra_cfg.overrides.task), defaults, COMMAND_OPTIONS.get(command))
        return task(cfg)

    return checked


def usage() -> str:
    lines = ["usage: gava-lab <command> [hydra overrides ...]", "", "commands:"]
    lines += [f"  {name:<12} {help_}" for name, (_, _, help_) in COMMANDS.items()]
    lines += [f"  {name:<11} {help_}" for name, (_, help_) in PLAIN_COMMANDS.items()]
    lines += ["", "e.g. gava-lab train experiment=table2_no_vm seed=2   |   gava-lab train --cfg job"]
    return "\n".join(lines)


# Set for the processes a command starts: Lightning's DDP launcher re-runs the script with the
# Hydra overrides only (no command word), and the child finds its command here.
COMMAND_ENV = "GAVA_LAB_COMMAND"


def main(argv: list[str] | None = None) -> None:
    import os

    import hydra

    argv = sys.argv[1:] if argv is None else list(argv)
    inherited = os.environ.get(COMMAND_ENV)
    ddp_child = os.environ.get("LOCAL_RANK", "0") != "0"
    if ddp_child and inherited in COMMANDS and (not argv or argv[0] not in COMMANDS):
        argv = [inherited, *argv]
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return
    command = argv[0]
    if command in PLAIN_COMMANDS:
        import importlib

        report_user_errors(command, importlib.import_module(PLAIN_COMMANDS[command][0]).main)(argv[1:])
        return
    if command not in COMMANDS:
        print(f"gava-lab: unknown command {command!r}\n\n{usage()}", file=sys.stderr)
        raise SystemExit(2)
    config_name, task, _ = COMMANDS[command]
    register_resolvers()
    problem = None if os.environ.get(FULL_ERROR_ENV) == "1" else composition_error(config_name, argv[1:])
    if problem is not None:
        print(f"gava-lab {command}: error: {problem}", file=sys.stderr, flush=True)
        raise SystemExit(1)
    os.environ[COMMAND_ENV] = command
    sys.argv = [sys.argv[0], *argv[1:]]
    app = hydra.main(config_path=str(conf_dir()), config_name=config_name, version_base="1.3")(
        report_user_errors(command, _with_checked_overrides(command, task))
    )
    app()


if __name__ == "__main__":
    main()
