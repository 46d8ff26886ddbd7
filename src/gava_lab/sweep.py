"""Optuna studies over Hydra configs: ``gava-lab sweep sweeps/<name>.yaml [--workers N]``.

A sweep file names the base experiment (Hydra overrides), the overrides of each trial's
budget that the exported best leaves out (``trial_overrides``, e.g. ``test=false``), the search
space, the objective (a validation metric logged by the LightningModule, ``val/rmse_5s`` by
default), its direction, the sampler, the pruner, the number of trials, the trials to run first
(``enqueue``: parameter values, e.g. the default settings) and the sweep directory
(``sweep_dir``, relative to the checkout; default ``logs/sweeps/<study>``). Each trial composes
the training config with its overrides, trains with Optuna's Lightning pruning callback reporting
the objective after every validation epoch, and records its run directory under the sweep
directory (paths inside the checkout as relative ones, in the journal and in the run's records).
Storage is an Optuna journal file in the sweep directory by default (safe for many
local processes) or any RDB URL (``sqlite:///...``, ``postgresql://...``) shared by machines,
with heartbeats so that trials of a killed worker are failed and redone. Rerunning the same
command resumes the study until ``n_trials`` trials are complete or pruned (the study records
that target, so a partial study says "n of N"): a trial killed after
its run wrote ``metrics.json`` is recorded from it, one killed earlier is marked FAIL and its
parameters are tried once more (journal storage); a trial that another live ``gava-lab sweep``
of the same study is running (each trial records its worker process) is left to it, so a second
command joins a running study. A sweep in which no trial completed exits
with status 1. The best trial is exported as an experiment config under the study's own directory,
``<sweep_dir>/conf/experiment/best/<study>.yaml`` (never into the source tree), that Hydra finds
through its search path: ``gava-lab train 'hydra.searchpath=[file://<sweep_dir>/conf]'
experiment=best/<study>`` (the command is printed at the end of the sweep).

Search space entries, keyed by a config key (``model.optimizer.lr``) or a config group
(``model/net/visual_matrix``)::

    {type: float, low: 1.0e-4, high: 3.0e-3, log: true}
    {type: int, low: 1, high: 3, step: 1}
    {type: categorical, choices: [adaptive, uniform]}   # list values as strings: "[20,50,80]"
    {type: float, low: 0.2, high: 1.0, when: {model/net/visual_matrix: adaptive}}

The whole file is checked before the first trial (:func:`check_sweep`): every entry's bounds,
types and conditions, ``n_trials >= 1``, a space in which some entry takes two values, and the
training config of every bound and choice (composed and checked as ``gava-lab train`` would),
each refused in one line naming the entry.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import logging
import math
import multiprocessing as mp
import os
import shutil
import socket
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import optuna
import yaml
from hydra.errors import HydraException
from hydra.utils import instantiate
from optuna.trial import TrialState

from gava_lab.config import CONF_DIR, compose, composition_message
from gava_lab.files import write_atomic
from gava_lab.reporting.study import TARGET_ATTR, progress
from gava_lab.runs import METRICS_FILE, make_portable

log = logging.getLogger(__name__)
FINISHED = (TrialState.COMPLETE, TrialState.PRUNED)
CHECKOUT = CONF_DIR.parent


def recorded_path(path: str | os.PathLike) -> str:
    """A path as the study records it: relative to the checkout when inside it."""
    path = Path(path).absolute()
    return str(path.relative_to(CHECKOUT)) if path.is_relative_to(CHECKOUT) else str(path)


def recorded_location(text: str) -> Path:
    """The path :func:`recorded_path` recorded."""
    path = Path(text)
    return path if path.is_absolute() else CHECKOUT / path


_ENTRY_KEYS = {
    "float": ("type", "low", "high", "log", "step", "when"),
    "int": ("type", "low", "high", "log", "step", "when"),
    "categorical": ("type", "choices", "when"),
}
_TYPES = tuple(_ENTRY_KEYS)


def _number(value: Any, integer: bool = False) -> bool:
    kinds = int if integer else (int, float)
    return isinstance(value, kinds) and not isinstance(value, bool) and math.isfinite(value)


def _check_entry(name: str, dist: Any, earlier: dict[str, dict[str, Any]]) -> None:
    """Refuse a search-space entry Optuna could not sample, or whose ``when`` names no earlier
    categorical entry and one of its choices (``earlier``: the entries before it)."""
    where = f"search_space.{name}"
    if not isinstance(dist, dict) or dist.get("type") not in _TYPES:
        raise ValueError(f"{where}: expected a mapping with type one of {_TYPES}")
    kind = dist["type"]
    unknown = sorted(set(dist) - set(_ENTRY_KEYS[kind]))
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}; a {kind} entry takes {list(_ENTRY_KEYS[kind])}")
    if kind == "categorical":
        choices = dist.get("choices")
        if not isinstance(choices, list) or not choices:
            raise ValueError(f"{where}: categorical needs a non-empty 'choices' list")
        if not all(c is None or isinstance(c, (bool, int, float, str)) for c in choices):
            raise ValueError(f"{where}: choices must be strings, numbers, booleans or null (a list as a string: "
                             f"\"[20,50,80]\"), got {choices}")
    else:
        if not {"low", "high"} <= set(dist):
            raise ValueError(f"{where}: {kind} needs 'low' and 'high'")
        low, high, log_scale, step = dist["low"], dist["high"], dist.get("log", False), dist.get("step")
        what = "an integer" if kind == "int" else "a finite number"
        for key, value in (("low", low), ("high", high)):
            if not _number(value, integer=kind == "int"):
                raise ValueError(f"{where}: {key} must be {what}, got {value!r}")
        if low > high:
            raise ValueError(f"{where}: low={low} is above high={high}")
        if not isinstance(log_scale, bool):
            raise ValueError(f"{where}: log must be true or false, got {log_scale!r}")
        if log_scale and low <= 0:
            raise ValueError(f"{where}: log: true needs low > 0, got low={low}")
        if step is not None and (not _number(step, integer=kind == "int") or step <= 0):
            raise ValueError(f"{where}: step must be {what} > 0, got {step!r}")
        if log_scale and step is not None and (kind == "float" or step != 1):
            raise ValueError(f"{where}: Optuna samples a log scale without a step; drop one of log and step")
    when = dist.get("when") or {}
    if not isinstance(when, dict):
        raise ValueError(f"{where}: when must map earlier entries to a value, got {when!r}")
    for key, value in when.items():
        if key not in earlier or earlier[key]["type"] != "categorical":
            raise ValueError(f"{where}: when: {key} is no earlier categorical entry of the search space")
        if value not in earlier[key]["choices"]:
            raise ValueError(f"{where}: when: {key}={value!r} is none of its choices {earlier[key]['choices']}")


def _values(dist: dict[str, Any]) -> list[Any]:
    """The values of an entry that bound what its trials can take: its bounds or its choices."""
    return list(dist["choices"]) if dist["type"] == "categorical" else [dist["low"], dist["high"]]


def _check_enqueued(index: int, params: Any, space: dict[str, dict[str, Any]]) -> None:
    """Refuse an ``enqueue`` entry that names no search-space entry or lies outside one."""
    where = f"enqueue[{index}]"
    if not isinstance(params, dict) or not params:
        raise ValueError(f"{where}: expected a mapping of search-space entries to values, got {params!r}")
    for name, value in params.items():
        if name not in space:
            raise ValueError(f"{where}: {name} is no entry of the search space")
        dist = space[name]
        if dist["type"] == "categorical":
            if value not in dist["choices"]:
                raise ValueError(f"{where}: {name}={value!r} is none of its choices {dist['choices']}")
        elif not _number(value, integer=dist["type"] == "int") or not dist["low"] <= value <= dist["high"]:
            raise ValueError(f"{where}: {name}={value!r} lies outside [{dist['low']}, {dist['high']}]")


@dataclass
class SweepSpec:
    study_name: str
    search_space: dict[str, dict[str, Any]]
    n_trials: int = 20
    config_name: str = "train"
    base_overrides: list[str] = field(default_factory=list)
    trial_overrides: list[str] = field(default_factory=list)
    objective: str = "val/rmse_5s"
    direction: str = "minimize"
    sampler: dict[str, Any] = field(default_factory=lambda: {"_target_": "optuna.samplers.TPESampler", "seed": 0})
    pruner: dict[str, Any] = field(default_factory=lambda: {"_target_": "optuna.pruners.MedianPruner"})
    storage: str | None = None
    sweep_dir: str | None = None
    enqueue: list[dict[str, Any]] = field(default_factory=list)
    source: str = ""

    @classmethod
    def load(cls, path: str | Path, extra_overrides: list[str] | None = None) -> "SweepSpec":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such sweep file")
        try:
            raw = yaml.safe_load(path.read_text()) or {}
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not a YAML sweep file (not UTF-8 text)") from None
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
            problem = getattr(err, "problem", None) or str(err).splitlines()[0]
            raise ValueError(f"{path}: not a YAML sweep file ({where}{problem})") from None
        if not isinstance(raw, dict):
            raise ValueError(f"{path}: expected a mapping of sweep settings (study_name, search_space, ...), "
                             f"got {type(raw).__name__}")
        known = set(cls.__dataclass_fields__) - {"source"}
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ValueError(f"{path}: unknown keys {unknown}; expected some of {sorted(known)}")
        for key in ("study_name", "search_space"):
            if key not in raw:
                raise ValueError(f"{path}: missing key {key!r}")
        space = raw["search_space"]
        if not isinstance(space, dict):
            raise ValueError(f"{path}: search_space must map config keys to entries, got {space!r}")
        earlier: dict[str, dict[str, Any]] = {}
        for name, dist in space.items():
            try:
                _check_entry(name, dist, earlier)
            except ValueError as err:
                raise ValueError(f"{path}: {err}") from None
            earlier[name] = dist
        if not any(len({repr(v) for v in _values(dist)}) > 1 for dist in space.values()):
            raise ValueError(f"{path}: search_space: no entry takes two values (empty, one choice or low = high); "
                             f"every trial would train the same settings")
        if raw.get("direction", "minimize") not in ("minimize", "maximize"):
            raise ValueError(f"{path}: direction must be 'minimize' or 'maximize'")
        for key in ("base_overrides", "trial_overrides"):
            if not isinstance(raw.get(key, []), list):
                raise ValueError(f"{path}: {key} must be a list of Hydra overrides")
        if not isinstance(raw.get("enqueue", []), list):
            raise ValueError(f"{path}: enqueue must be a list of parameter mappings")
        for index, params in enumerate(raw.get("enqueue", [])):
            try:
                _check_enqueued(index, params, space)
            except ValueError as err:
                raise ValueError(f"{path}: {err}") from None
        spec = cls(**raw, source=str(path))
        spec.base_overrides = list(spec.base_overrides) + list(extra_overrides or [])
        return spec

    @property
    def recorded_source(self) -> str:
        """The sweep file, relative to the checkout when inside it."""
        return recorded_path(self.source) if self.source else ""

    @property
    def directory(self) -> Path:
        if self.sweep_dir:
            return recorded_location(self.sweep_dir)
        cfg = compose(self.config_name, self.base_overrides + ["paths.output_dir=."])
        return Path(cfg.paths.log_dir) / "sweeps" / self.study_name

    def storage_object(self, directory: Path):
        if self.storage:
            return optuna.storages.RDBStorage(self.storage, heartbeat_interval=30, grace_period=120)
        from optuna.storages.journal import JournalFileBackend

        directory.mkdir(parents=True, exist_ok=True)
        return optuna.storages.JournalStorage(JournalFileBackend(str(directory / "study.journal")))


def check_sweep(spec: SweepSpec) -> None:
    """Refuse, before the first trial, a study that cannot run: ``n_trials < 1``, or overrides
    (the base ones, or any bound or choice of an entry with the choices its ``when`` needs) that
    do not compose or that ``gava-lab train`` would refuse."""
    from gava_lab.settings import check_overrides, check_train_settings

    if not isinstance(spec.n_trials, int) or isinstance(spec.n_trials, bool) or spec.n_trials < 1:
        raise ValueError(f"{spec.source}: n_trials: expected an integer >= 1, got {spec.n_trials!r}")

    @functools.cache
    def defaults(structural: tuple[str, ...]):
        return compose(spec.config_name, list(structural))

    def check(overrides: list[str], where: str) -> None:
        try:
            cfg = compose(spec.config_name, overrides + ["paths.output_dir=."])
            check_overrides(cfg, overrides, lambda structural: defaults(tuple(structural)))
            check_train_settings(cfg)
        except HydraException as err:
            raise ValueError(f"{spec.source}: {where}: {composition_message(err)}") from None
        except ValueError as err:
            raise ValueError(f"{spec.source}: {where}: {err}") from None

    base = list(spec.base_overrides) + list(spec.trial_overrides)
    check(base, "overrides")
    for name, dist in spec.search_space.items():
        conditions = [f"{key}={value}" for key, value in (dist.get("when") or {}).items()]
        for value in _values(dist):
            check(base + conditions + [f"{name}={value}"], f"search_space.{name}={value}")


def suggest_overrides(trial: optuna.Trial, space: dict[str, dict[str, Any]]) -> list[str]:
    """One Hydra override per search-space entry, e.g. ``model.optimizer.lr=0.0012``.

    An entry with ``when: {earlier_entry: value}`` is only sampled when the earlier entries took
    those values (a conditional space, as Optuna's define-by-run API allows).
    """
    overrides, chosen = [], {}
    for name, dist in space.items():
        if any(chosen.get(key) != value for key, value in (dist.get("when") or {}).items()):
            continue
        kind = dist["type"]
        if kind == "float":
            value = trial.suggest_float(name, dist["low"], dist["high"], log=dist.get("log", False), step=dist.get("step"))
        elif kind == "int":
            value = trial.suggest_int(name, dist["low"], dist["high"], log=dist.get("log", False), step=dist.get("step", 1))
        else:
            value = trial.suggest_categorical(name, dist["choices"])
        chosen[name] = value
        overrides.append(f"{name}={value}")
    return overrides


WORKER_ATTR = "worker"  # a trial's user attribute: the process running it (process_identity)
# A RUNNING trial with no worker record younger than this is taken as one whose objective has not
# started yet (Optuna creates the trial, then calls the objective), not as a killed one.
SETUP_GRACE_S = 60.0


def process_identity(pid: int | None = None) -> dict[str, Any]:
    """This machine (:func:`machine_id`), a process id (default: this process) and the process's
    start time in clock ticks after boot (from /proc; None without /proc or without that
    process): what tells a trial's live worker from a killed one whose id a later process took."""
    pid = os.getpid() if pid is None else int(pid)
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        started = int(stat.rsplit(")", 1)[1].split()[19])  # field 22; the fields after ")" start at 3
    except (OSError, IndexError, ValueError):
        started = None
    return {"machine": machine_id(), "pid": pid, "started": started}


def machine_id() -> str:
    """A short hash of this machine's host name: which machine's process ids a record holds,
    without writing the name into a committed journal."""
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:12]


def held_by_a_live_process(trial: optuna.trial.FrozenTrial) -> bool:
    """Whether a RUNNING trial is being run now: its worker (:data:`WORKER_ATTR`) is a live process
    of this machine with the recorded start time. A journal file is for the processes of one
    machine (an RDB storage, with heartbeats, is for several), so a worker of another machine is
    one whose journal was carried here (a clone of a committed study): not live. A trial without
    a worker record (a journal from before it) is live only within :data:`SETUP_GRACE_S` of its
    start."""
    worker = trial.user_attrs.get(WORKER_ATTR)
    if not worker:
        started = trial.datetime_start
        return started is not None and (datetime.now() - started).total_seconds() < SETUP_GRACE_S
    if worker.get("machine") != machine_id():
        return False
    try:
        os.kill(int(worker["pid"]), 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        pass
    return process_identity(worker["pid"])["started"] == worker.get("started")


def _objective(spec: SweepSpec, directory: Path):
    from optuna_integration import PyTorchLightningPruningCallback

    from gava_lab.cli import user_error_message
    from gava_lab.train import train

    def objective(trial: optuna.Trial) -> float:
        trial.set_user_attr(WORKER_ATTR, process_identity())
        overrides = spec.base_overrides + suggest_overrides(trial, spec.search_space)
        run_dir = directory / "trials" / f"{trial.number:04d}"
        cfg = compose(spec.config_name, overrides + spec.trial_overrides + [f"paths.output_dir={run_dir}"])
        trial.set_user_attr("overrides", overrides)
        trial.set_user_attr("run_dir", recorded_path(run_dir))
        pruning = PyTorchLightningPruningCallback(trial, monitor=spec.objective)
        try:
            summary = train(cfg, extra_callbacks=[pruning], kind="trial")
        except Exception as err:
            if not isinstance(err, optuna.TrialPruned):
                trial.set_user_attr("error", user_error_message(err) or f"{type(err).__name__}: {err}")
            raise
        finally:
            if run_dir.absolute().is_relative_to(CHECKOUT):
                make_portable(run_dir, CHECKOUT)
        value = summary.get("validation", {}).get(spec.objective)
        if value is None:
            raise RuntimeError(f"trial {trial.number}: the run logged no {spec.objective!r}")
        return float(value)

    return objective


def _worker(spec: SweepSpec, directory: str, n_trials: int, index: int, seed_offset: int) -> None:
    logging.basicConfig(level=logging.INFO)
    directory = Path(directory)
    sampler_cfg = dict(spec.sampler)
    if "seed" in sampler_cfg and sampler_cfg["seed"] is not None:
        sampler_cfg["seed"] = int(sampler_cfg["seed"]) + seed_offset + index
    study = optuna.load_study(
        study_name=spec.study_name,
        storage=spec.storage_object(directory),
        sampler=instantiate(sampler_cfg),
        pruner=instantiate(spec.pruner),
    )
    study.optimize(
        _objective(spec, directory),
        n_trials=n_trials,
        catch=(Exception,),
        callbacks=[optuna.study.MaxTrialsCallback(spec.n_trials, states=FINISHED)],
        gc_after_trial=True,
    )


INTERRUPTED_SUFFIX = ".interrupted"
INTERRUPTED_FILE = "INTERRUPTED.json"


def mark_interrupted_run(run_dir: Path, trial_number: int) -> Path | None:
    """Rename an interrupted trial's run directory to ``<name>.interrupted`` with a note inside,
    so that a folder of checkpoints without ``metrics.json`` is never taken for a run."""
    if not run_dir.is_dir() or (run_dir / METRICS_FILE).is_file():
        return None
    target = run_dir.with_name(run_dir.name + INTERRUPTED_SUFFIX)
    if target.exists():
        shutil.rmtree(target)
    os.replace(run_dir, target)
    note = {"trial": trial_number, "state": "FAIL",
            "reason": "the process running this trial was killed; its parameters are retried once as a new trial"}
    write_atomic(target / INTERRUPTED_FILE, json.dumps(note, indent=2) + "\n")
    return target


def finished_value(run_dir: Path, objective: str) -> float | None:
    """The objective a trial's run recorded in its ``metrics.json`` (None without one)."""
    path = run_dir / METRICS_FILE
    if not path.is_file():
        return None
    value = (json.loads(path.read_text()).get("validation") or {}).get(objective)
    return None if value is None else float(value)


def recover_interrupted_trials(study: optuna.Study, objective: str) -> tuple[int, int]:
    """Settle the trials left RUNNING by a killed process (local journal storage). A trial that a
    live process is running (:func:`held_by_a_live_process`: another ``gava-lab sweep`` of the
    same study) is left alone. Of the others, one whose run finished (``metrics.json`` holds the
    objective) is recorded COMPLETE with that value, not redone; any other is marked FAIL, its
    run directory marked interrupted, and its parameters enqueued once more (a retry that is
    interrupted too is not retried again). Returns (recorded, failed)."""
    recorded = failed = 0
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if held_by_a_live_process(trial):
            continue
        run_dir = recorded_location(trial.user_attrs["run_dir"]) if trial.user_attrs.get("run_dir") else None
        value = finished_value(run_dir, objective) if run_dir is not None else None
        if value is not None:
            study._storage.set_trial_user_attr(trial._trial_id, "recovered", True)
            study._storage.set_trial_state_values(trial._trial_id, TrialState.COMPLETE, values=[value])
            recorded += 1
            continue
        study._storage.set_trial_state_values(trial._trial_id, TrialState.FAIL)
        if run_dir is not None:
            mark_interrupted_run(run_dir, trial.number)
        if trial.params and "retry_of" not in trial.user_attrs:
            study.enqueue_trial(trial.params, user_attrs={"retry_of": trial.number})
        failed += 1
    return recorded, failed


def run_sweep(spec: SweepSpec, workers: int = 1) -> optuna.Study:
    check_sweep(spec)
    directory = spec.directory
    directory.mkdir(parents=True, exist_ok=True)
    storage = spec.storage_object(directory)
    study = optuna.create_study(
        study_name=spec.study_name, storage=storage, direction=spec.direction, load_if_exists=True
    )
    study.set_user_attr("sweep_file", spec.recorded_source)
    study.set_user_attr(TARGET_ATTR, spec.n_trials)
    if not study.trials:
        for params in spec.enqueue:
            study.enqueue_trial(params)
    if not spec.storage:
        recorded, failed = recover_interrupted_trials(study, spec.objective)
        if recorded:
            log.warning("%d trial(s) killed after their run finished were recorded from metrics.json", recorded)
        if failed:
            log.warning("%d trial(s) interrupted earlier were marked FAIL; their parameters are retried once", failed)
    done = len(study.get_trials(deepcopy=False, states=FINISHED))
    remaining = max(0, spec.n_trials - done)
    print(f"study {spec.study_name}: {done} of {spec.n_trials} trials finished; running {remaining} "
          f"with {workers} worker(s); storage {spec.storage or recorded_path(directory / 'study.journal')}", flush=True)
    shares = [remaining // workers + (i < remaining % workers) for i in range(workers)]
    if workers == 1:
        _worker(spec, str(directory), shares[0], 0, done)
    else:
        ctx = mp.get_context("spawn")
        procs = [ctx.Process(target=_worker, args=(spec, str(directory), n, i, done)) for i, n in enumerate(shares) if n]
        for p in procs:
            p.start()
        for p in procs:
            p.join()
        failed = [p.exitcode for p in procs if p.exitcode]
        if failed:
            raise RuntimeError(f"{len(failed)} sweep worker(s) exited with codes {failed}; rerun to resume")
    study = optuna.load_study(study_name=spec.study_name, storage=spec.storage_object(directory))
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not complete and spec.n_trials > 0:
        failed = study.get_trials(deepcopy=False, states=(TrialState.FAIL,))
        reason = next((t.user_attrs["error"] for t in failed if t.user_attrs.get("error")), None)
        first = f"; the first failure: {reason.strip().splitlines()[0]}" if reason else ""
        raise SystemExit(f"gava-lab sweep: error: no trial of study {spec.study_name} completed ({len(failed)} "
                         f"failed){first}")
    if complete:
        path = export_best(study, spec, directory)
        print(f"best trial {study.best_trial.number}; {progress(study, spec.n_trials).text}: {spec.objective} = "
              f"{study.best_value:.4f}; experiment config {recorded_path(path)}; run it with\n  "
              f"{best_command(spec, directory)}")
    return study


def best_search_path(directory: Path) -> Path:
    """The config folder of a study's exported best trial (a Hydra search-path entry)."""
    return Path(directory).resolve() / "conf"


def best_command(spec: SweepSpec, directory: Path) -> str:
    """The command that trains the exported best trial (from the checkout, when the study is in it)."""
    return (f"gava-lab {spec.config_name} 'hydra.searchpath=[file://{recorded_path(best_search_path(directory))}]' "
            f"experiment=best/{spec.study_name}")


def export_best(study: optuna.Study, spec: SweepSpec, directory: Path, conf_dir: Path = CONF_DIR) -> Path:
    """Write the best trial as an experiment config of the study's directory:
    ``<directory>/conf/experiment/best/<study>.yaml``: its experiment and parameters, without
    the ``trial_overrides`` of its budget."""
    overrides = study.best_trial.user_attrs.get("overrides") or (
        spec.base_overrides + [f"{k}={v}" for k, v in study.best_trial.params.items()]
    )
    groups, values = [], {}
    for item in overrides:
        key, _, value = item.partition("=")
        key = key.lstrip("+")
        if key == "experiment":
            groups.append(f"/experiment/{value}")
        elif (conf_dir / key).is_dir():
            groups.append({f"override /{key}": value})
        else:
            node = values
            parts = key.split(".")
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = yaml.safe_load(value)
    body = {"defaults": [*groups, "_self_"], **values}
    header = (
        "# @package _global_\n"
        f"# Best trial {study.best_trial.number} of Optuna study '{spec.study_name}' ({spec.recorded_source}), "
        f"{progress(study, spec.n_trials).text}:\n"
        f"# {spec.objective} = {study.best_value:.6g}. Generated by gava-lab sweep; run it with\n"
        f"#   {best_command(spec, directory)}\n"
    )
    path = best_search_path(directory) / "experiment" / "best" / f"{spec.study_name}.yaml"
    return write_atomic(path, header + yaml.safe_dump(body, sort_keys=False))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab sweep", description="Run or resume an Optuna study.")
    parser.add_argument("sweep_file", help="e.g. sweeps/gava_lr_dropout.yaml")
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for every trial")
    parser.add_argument("--workers", type=int, default=1, help="processes sharing the study's storage")
    parser.add_argument("--storage", default=None, help="RDB URL shared by many machines (default: journal file)")
    parser.add_argument("--n-trials", type=int, default=None, help="total trials (default: the sweep file's)")
    parser.add_argument("--sweep-dir", default=None, help="directory of the study and its trial runs")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    spec = SweepSpec.load(args.sweep_file, args.overrides)
    if args.storage:
        spec.storage = args.storage
    if args.n_trials is not None:
        spec.n_trials = args.n_trials
    if args.sweep_dir:
        spec.sweep_dir = str(Path(args.sweep_dir).absolute())
    run_sweep(spec, workers=args.workers)
