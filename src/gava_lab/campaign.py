"""``gava-lab campaign <name> [--workers 2] [--status] [--dry-run] [--portable] [--only PATTERN ...]
[--seeds K ...] [--reproduce]``: many training runs over several sittings, resumable by re-running
the same command.

A campaign is ``conf/campaign/<name>.yaml``::

    root: results/<name>            # where the runs go (relative to the checkout)
    seeds: [1, 2, 3]
    overrides: [...]                # every run: the budget and what the campaign holds fixed
    searchpath: [...]               # optional: config folders Hydra searches besides conf/ (relative
                                    # to the checkout), e.g. a study's exported best trial
    experiments:                    # name -> its own overrides, in the order they run
      gava: [experiment=table1_gava]

Each run (experiment x seed) is ``gava-lab train`` in its own single-thread process
(``OMP_NUM_THREADS=1``), in the fixed directory ``<root>/<experiment>/seed<k>/`` with
``ckpt_path=auto``: a run whose ``metrics.json`` exists is done and skipped (when its resolved
config differs from what the campaign now composes, in any key that shapes a run, the trainer's
budget included, :mod:`gava_lab.run_settings`, it is reported as ``changed`` and left alone,
never overwritten), one with a ``last.ckpt`` resumes exactly from it (refused when its settings
changed, :mod:`gava_lab.resume`), any other starts afresh (in a directory emptied of an earlier
attempt's records: :func:`clear_abandoned_attempt`). A run a worker holds has a lock
(``.campaign.lock``) so that a second invocation does not start it again. When a run's process
ends, its records are rewritten to name paths relative to the checkout
(:func:`gava_lab.runs.make_portable`), so committed runs hold no path of the machine that
trained them. ``joblib`` runs up to ``--workers`` runs at a time, seeds outermost so that a
cut-off campaign has every experiment at its first seeds; ``--only`` (fnmatch patterns on the
experiment names) narrows the command to some experiments, e.g. to finish every seed of a row
of a campaign run "as the budget allows" before the next row starts. ``--dry-run`` prints every
run's full command (:func:`dry_run`), the command to copy, not one typed elsewhere. ``--seeds``
narrows it to some of the campaign's seeds. ``--reproduce`` trains the selected runs again from
scratch under ``logs/reproduce/<campaign>/`` (never over the committed ones, resumable like any
campaign) and prints each one's test RMSE beside the run it reproduces (:func:`reproduction_table`):
a reproducibility check; with ``--adopt-checkpoints`` too, each reproduced run whose test metrics
and validation history equal the committed run's bit for bit gives it its slim best checkpoint
and a ``checkpoint_provenance.json`` saying so (:func:`adopt_checkpoint`): the way a committed run
whose checkpoint was not kept gets one back. A model's
own recipe at the campaign budget (STDAN's learning-rate decay) is ``conf/budget/model/``, read
by ``+budget=campaign`` in a campaign and in a single run alike.
"""

from __future__ import annotations

import argparse
import fcntl
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from gava_lab.config import CONF_DIR, compose
from gava_lab.run_settings import setting_differences
from gava_lab.runs import CONFIG_FILE, METRICS_FILE, last_checkpoint, make_portable, read_checkpoint

CAMPAIGN_DIR = CONF_DIR / "campaign"
REPO_ROOT = CONF_DIR.parent
LOCK_FILE = ".campaign.lock"
LOG_FILE = "campaign.log"
SINGLE_THREAD = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass(frozen=True)
class CampaignRun:
    experiment: str
    seed: int
    run_dir: Path
    overrides: tuple[str, ...]

    @property
    def label(self) -> str:
        return f"{self.experiment}/seed{self.seed}"

    def command(self) -> list[str]:
        return [sys.executable, "-m", "gava_lab.cli", "train", *self.overrides]

    def config(self):
        """The run's training config as the campaign composes it now (composed once per run)."""
        return _compose_run(tuple(o for o in self.overrides if o.startswith("hydra.searchpath=")
                                  or not o.startswith(("hydra.", "ckpt_path="))))

    def planned_steps(self) -> int | None:
        trainer = self.config().trainer
        epochs, batches = trainer.get("max_epochs"), trainer.get("limit_train_batches")
        return int(epochs) * int(batches) if isinstance(batches, int) and epochs else None


@lru_cache(maxsize=256)
def _compose_run(overrides: tuple[str, ...]):
    return compose("train", list(overrides))


def load_campaign(name: str) -> dict[str, Any]:
    path = Path(name) if name.endswith(".yaml") else CAMPAIGN_DIR / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in CAMPAIGN_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"campaign {name!r}: no {path}; known campaigns: {', '.join(known) or 'none'}")
    spec = yaml.safe_load(path.read_text()) or {}
    for key, kind in (("root", str), ("seeds", list), ("experiments", dict)):
        if not isinstance(spec.get(key), kind) or not spec[key]:
            raise ValueError(f"{path}: '{key}' must be a non-empty {kind.__name__}")
    for exp, overrides in spec["experiments"].items():
        if not isinstance(overrides, list):
            raise ValueError(f"{path}: experiments.{exp} must be a list of overrides, got {overrides!r}")
    spec["name"], spec["path"] = path.stem, path
    return spec


def searchpath_override(spec: dict[str, Any]) -> list[str]:
    """``hydra.searchpath=[file://<folder>,...]`` of the campaign's ``searchpath`` folders (none:
    no override); a folder that does not exist is refused, naming it."""
    folders = [Path(f) if Path(f).is_absolute() else REPO_ROOT / f for f in spec.get("searchpath") or []]
    for folder in folders:
        if not folder.is_dir():
            raise FileNotFoundError(f"{spec.get('path', 'campaign')}: searchpath {folder} does not exist (yet); "
                                    f"the campaign file's comment says what makes it")
    return [f"hydra.searchpath=[{','.join(f'file://{f}' for f in folders)}]"] if folders else []


def campaign_runs(spec: dict[str, Any], only: list[str] | None = None, seeds: list[int] | None = None,
                  root: Path | None = None) -> list[CampaignRun]:
    """The campaign's runs, seeds outermost; with ``only``, those of the experiments that match one
    of its fnmatch patterns (a pattern that matches none is an error naming the experiments); with
    ``seeds``, those of these seeds (each one of the campaign's); under ``root`` instead of the
    campaign's own root when given."""
    experiments = spec["experiments"]
    for seed in seeds or []:
        if seed not in spec["seeds"]:
            raise ValueError(f"{spec.get('path', 'campaign')}: --seeds {seed} is not a seed of the campaign; "
                             f"seeds: {', '.join(map(str, spec['seeds']))}")
    if only:
        for pattern in only:
            if not any(fnmatch.fnmatchcase(e, pattern) for e in experiments):
                raise ValueError(f"{spec.get('path', 'campaign')}: --only {pattern!r} matches no experiment; "
                                 f"experiments: {', '.join(experiments)}")
        experiments = {e: o for e, o in experiments.items() if any(fnmatch.fnmatchcase(e, p) for p in only)}
    root = Path(spec["root"]) if root is None else Path(root)
    root = root if root.is_absolute() else REPO_ROOT / root
    searchpath = searchpath_override(spec)
    runs = []
    for seed in (s for s in spec["seeds"] if not seeds or s in seeds):
        for exp, own in experiments.items():
            run_dir = root / exp / f"seed{seed}"
            overrides = (*spec.get("overrides", []), *searchpath, *own, f"seed={seed}", f"hydra.run.dir={run_dir}",
                         "ckpt_path=auto")
            runs.append(CampaignRun(exp, int(seed), run_dir, tuple(str(o) for o in overrides)))
    return runs


def is_locked(run_dir: Path) -> bool:
    path = run_dir / LOCK_FILE
    if not path.is_file():
        return False
    with path.open("a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
    return False


def changed_keys(run: CampaignRun) -> list[str]:
    """The config keys of a finished run that differ from what the campaign composes now,
    resolved with the run's own paths (:func:`gava_lab.run_settings.setting_differences`)."""
    path = run.run_dir / CONFIG_FILE
    saved = (yaml.safe_load(path.read_text()) or {}) if path.is_file() else {}
    return [d.key for d in setting_differences(saved, run.config(), run_dir=run.run_dir)]


def run_state(run: CampaignRun) -> tuple[str, int | None]:
    """(state, global step): ``done``, ``changed`` (done with another config: see
    :func:`changed_keys`), ``running``, ``partial`` (a checkpoint to resume) or ``pending``."""
    metrics = run.run_dir / METRICS_FILE
    if metrics.is_file():
        step = json.loads(metrics.read_text()).get("global_step")
        return ("changed" if changed_keys(run) else "done"), step
    if is_locked(run.run_dir):
        return "running", _checkpoint_step(run.run_dir)
    step = _checkpoint_step(run.run_dir)
    return ("partial", step) if step is not None else ("pending", None)


def _checkpoint_step(run_dir: Path) -> int | None:
    path = last_checkpoint(run_dir)
    if not path.is_file():
        return None
    try:
        return int(read_checkpoint(path)["global_step"])
    except (ValueError, KeyError):
        return None


def _never_resumed(run: CampaignRun) -> bool:
    log = run.run_dir / LOG_FILE
    return not (log.is_file() and "Restored all states from the checkpoint" in log.read_text())


def seconds_per_step(runs: list[CampaignRun]) -> dict[str, float]:
    """Measured wall seconds per training step (validation included) of each experiment's done
    runs, from their ``metrics.json``: the last invocation's time over the steps it trained (a
    run recorded before ``trained_steps`` counts only when it was never resumed)."""
    rates: dict[str, list[float]] = {}
    for run in runs:
        path = run.run_dir / METRICS_FILE
        if path.is_file():
            m = json.loads(path.read_text())
            steps = m.get("trained_steps", m.get("global_step") if _never_resumed(run) else None)
            if steps and m.get("train_time_s"):
                rates.setdefault(run.experiment, []).append(m["train_time_s"] / steps)
    return {exp: sum(v) / len(v) for exp, v in rates.items()}


def status_table(spec: dict[str, Any], runs: list[CampaignRun], workers: int) -> str:
    rates = seconds_per_step(runs)
    fallback = max(rates.values()) if rates else None
    lines = [f"campaign {spec['name']} ({spec['path'].relative_to(REPO_ROOT) if spec['path'].is_relative_to(REPO_ROOT) else spec['path']}): "
             f"{len(runs)} runs under {spec['root']}"]
    counts: dict[str, int] = {}
    remaining_s, unknown = 0.0, 0
    for run in runs:
        state, step = run_state(run)
        counts[state] = counts.get(state, 0) + 1
        planned = run.planned_steps()
        progress = f"step {step}" + (f" of {planned}" if planned else "") if step is not None else ""
        if state == "changed":
            keys = changed_keys(run)
            progress += f"; differs in {', '.join(keys[:3])}" + (f" and {len(keys) - 3} more" if len(keys) > 3 else "")
        lines.append(f"  {run.label:<32} {state:<8} {progress}")
        if state in ("pending", "partial", "running"):
            rate = rates.get(run.experiment, fallback)
            if rate is None or planned is None:
                unknown += 1
            else:
                remaining_s += rate * (planned - (step or 0))
    summary = ", ".join(f"{n} {state}" for state, n in counts.items())
    if unknown and not remaining_s:
        lines.append(f"{summary}; hours left unknown until a run of this campaign finishes (its seconds per step)")
        return "\n".join(lines)
    hours = f"about {remaining_s / 3600 / max(workers, 1):.1f} h left with {workers} workers"
    if unknown:
        hours += f" (+ {unknown} runs of unmeasured cost)"
    lines.append(f"{summary}; {hours} at the measured seconds per step of finished runs")
    return "\n".join(lines)


def reproduction_root(spec: dict[str, Any]) -> Path:
    """Where ``--reproduce`` trains a campaign's runs again: ``logs/reproduce/<campaign>``."""
    return REPO_ROOT / "logs" / "reproduce" / spec["name"]


def _test_rmse(run_dir: Path) -> tuple[dict[str, float], int | None] | None:
    """(the trained model's test RMSE per horizon, the tested checkpoint's step) of a finished
    run, None for an unfinished one."""
    path = run_dir / METRICS_FILE
    if not path.is_file():
        return None
    metrics = json.loads(path.read_text())
    model = metrics.get("model")
    scores = (metrics.get("models") or {}).get(model, {})
    rmse = {k: float(v) for k, v in scores.items() if k.startswith("rmse_") and k.endswith("s") and k[5:-1].isdigit()}
    return rmse, (metrics.get("tested") or {}).get("global_step")


def reproduction_table(spec: dict[str, Any], runs: list[CampaignRun]) -> str:
    """Each reproduced run's test RMSE per horizon beside the campaign's own run of the same
    experiment and seed, the steps of their tested checkpoints and the largest difference (m):
    ``identical`` where every RMSE agrees to 1e-6 m and both tested the same step."""
    lines = [f"campaign {spec['name']}: {len(runs)} runs reproduced under {reproduction_root(spec).relative_to(REPO_ROOT)}, "
             f"beside {spec['root']}"]
    originals = {(r.experiment, r.seed): r.run_dir for r in campaign_runs(spec)}
    for run in runs:
        again, before = _test_rmse(run.run_dir), _test_rmse(originals[(run.experiment, run.seed)])
        if again is None or before is None:
            lines.append(f"  {run.label:<32} {'not finished' if again is None else 'no run to compare with'}")
            continue
        (new, new_step), (old, old_step) = again, before
        keys = sorted(set(new) & set(old), key=lambda k: int(k[5:-1]))
        diff = max((abs(new[k] - old[k]) for k in keys), default=float("nan"))
        verdict = "identical" if diff <= 1e-6 and new_step == old_step else f"largest difference {diff:.4f} m"
        cells = "  ".join(f"{k[5:]} {old[k]:.3f} -> {new[k]:.3f}" for k in keys)
        lines.append(f"  {run.label:<32} {cells}  tested step {old_step} -> {new_step}: {verdict}")
    return "\n".join(lines)


PROVENANCE_FILE = "checkpoint_provenance.json"
COMPARED = ("models", "validation_history")  # what must be equal for a reproduced run's checkpoint to stand in


def _cut_at_tested_step(old: dict[str, Any], new: dict[str, Any]) -> bool:
    """Whether ``old``'s validation history is ``new``'s cut after ``old``'s tested step: how
    runs recorded before the fix of 2026-12-24 kept it (testing the best checkpoint restored the
    history saved with it)."""
    before, after = old.get("validation_history") or [], new.get("validation_history") or []
    tested = (old.get("tested") or {}).get("global_step")
    return bool(before) and before == after[:len(before)] and before[-1].get("step") == tested


def adopt_checkpoint(reproduced: CampaignRun, original_dir: Path) -> tuple[bool, list[str]]:
    """Give the finished run ``original_dir`` the slim best checkpoint of its finished
    reproduction when their :data:`COMPARED` records are equal; returns (adopted, the top-level
    keys of ``metrics.json`` that differ). The checkpoint is written atomically beside a
    ``checkpoint_provenance.json`` naming the command, both commits and the differing keys;
    nothing is written when they differ or when the original already holds a checkpoint."""
    from gava_lab.files import atomic_path, write_atomic
    from gava_lab.runs import slim_checkpoint

    new = json.loads((reproduced.run_dir / METRICS_FILE).read_text())
    old = json.loads((original_dir / METRICS_FILE).read_text())
    differing = sorted(k for k in set(new) | set(old) if new.get(k) != old.get(k))
    history = "equal"
    if "validation_history" in differing and _cut_at_tested_step(old, new):
        differing.remove("validation_history")
        history = "the committed history is the reproduction's up to the committed run's tested step"
    target = original_dir / "checkpoints" / "best.ckpt"
    if any(k in differing for k in COMPARED) or target.is_file():
        return False, differing
    source = reproduced.run_dir / (new.get("best_checkpoint") or "checkpoints/best.ckpt")
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(target) as tmp:
        tmp.write_bytes(source.read_bytes())
    slim_checkpoint(target)
    make_portable(original_dir, REPO_ROOT)
    command = shell_command(reproduced, REPO_ROOT).replace(
        f"hydra.run.dir={reproduced.run_dir.relative_to(REPO_ROOT) if reproduced.run_dir.is_relative_to(REPO_ROOT) else reproduced.run_dir}",
        "hydra.run.dir=<another run dir>")
    record = {"checkpoint": "checkpoints/best.ckpt",
              "why": "the run's own best.ckpt was not kept; retrained with the same command to commit one "
                     "(gava-lab campaign --reproduce --adopt-checkpoints, issue 37)",
              "command": command, "retrained_at": new.get("git"), "run_trained_at": old.get("git"),
              "metrics_equal": "models" not in differing, "validation_history_equal": True, "validation_history": history,
              "differing_keys": differing}
    write_atomic(original_dir / PROVENANCE_FILE, json.dumps(record, indent=2) + "\n")
    return True, differing


def adopt_checkpoints(spec: dict[str, Any], runs: list[CampaignRun]) -> str:
    """:func:`adopt_checkpoint` for every finished reproduction of ``runs``: one line each."""
    originals = {(r.experiment, r.seed): r.run_dir for r in campaign_runs(spec)}
    lines = []
    for run in runs:
        original = originals[(run.experiment, run.seed)]
        if not (run.run_dir / METRICS_FILE).is_file() or not (original / METRICS_FILE).is_file():
            lines.append(f"  {run.label:<32} not adopted: {'not reproduced yet' if original.is_dir() else 'no run to give it to'}")
            continue
        adopted, differing = adopt_checkpoint(run, original)
        held = (original / "checkpoints" / "best.ckpt").is_file()
        lines.append(f"  {run.label:<32} " + ("checkpoint adopted" if adopted else
                     "already holds a checkpoint" if held and not any(k in differing for k in COMPARED) else
                     f"not adopted: {', '.join(k for k in COMPARED if k in differing)} differ"))
    return "\n".join(lines)


def shell_command(run: CampaignRun, cwd: Path | None = None) -> str:
    """The run's full command as a shell line, its run directory relative to ``cwd`` (default: the
    current directory) when inside it: the campaign's shared overrides, then its experiment's own
    (a model's recipe at the campaign budget is not among them: ``+budget=campaign`` reads it from
    ``conf/budget/model/``)."""
    cwd = Path.cwd() if cwd is None else cwd
    shown = []
    for override in run.overrides:
        if override.startswith("hydra.run.dir="):
            path = Path(override.split("=", 1)[1])
            if path.is_relative_to(cwd):
                override = f"hydra.run.dir={path.relative_to(cwd)}"
        elif override.startswith("hydra.searchpath="):
            override = f"'{override.replace(f'file://{cwd}/', 'file://')}'"
        shown.append(override)
    return f"OMP_NUM_THREADS=1 gava-lab train {' '.join(shown)}"


def dry_run(runs: list[CampaignRun], cwd: Path | None = None) -> str:
    """Every run's full command, one per line, and the count still to do. Runs to do (pending,
    partial) are plain lines, so the output runs as a shell script; the others (done, changed,
    running) are commented out with their state: rerunning one in its own directory would start
    it afresh there, so change ``hydra.run.dir`` to reproduce it elsewhere."""
    lines, todo = [], 0
    for run in runs:
        state = run_state(run)[0]
        command = shell_command(run, cwd)
        if state in ("pending", "partial"):
            todo += 1
            lines.append(command)
        else:
            lines.append(f"# {run.label} {state}: {command}")
    lines.append(f"# {todo} of {len(runs)} runs to do"
                 + ("; the commented lines are the finished or running runs (to reproduce one, give it "
                    "another hydra.run.dir)" if todo < len(runs) else ""))
    return "\n".join(lines)


def clear_abandoned_attempt(run_dir: Path) -> list[str]:
    """Remove what an earlier attempt at a run left in its directory when it left nothing to
    resume (no ``last.ckpt``) and did not finish (no ``metrics.json``): its logs, config and any
    other checkpoint, so that the run starting afresh there holds only its own records (the
    learning curves would otherwise join the two attempts' logs, and a commit would carry a
    stopped run's log beside a finished one). The lock file stays. Returns the names removed."""
    if (run_dir / METRICS_FILE).is_file() or last_checkpoint(run_dir).is_file():
        return []
    removed = []
    for path in sorted(run_dir.iterdir()):
        if path.name == LOCK_FILE:
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
        removed.append(path.name)
    return removed


def execute(run: CampaignRun) -> int:
    """Train one run in a single-thread child process, holding its lock; the exit status. A run
    without a checkpoint to resume starts afresh in an emptied directory
    (:func:`clear_abandoned_attempt`)."""
    run.run_dir.mkdir(parents=True, exist_ok=True)
    with (run.run_dir / LOCK_FILE).open("a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return 0  # another invocation holds it
        if (run.run_dir / METRICS_FILE).is_file():
            return 0
        cleared = clear_abandoned_attempt(run.run_dir)
        env = {**os.environ, **SINGLE_THREAD}
        start = time.time()
        with (run.run_dir / LOG_FILE).open("a") as log:
            if cleared:
                log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} an earlier attempt left no checkpoint to resume; "
                          f"cleared its {', '.join(cleared)}\n")
            log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} {' '.join(run.command()[3:])}\n")
            log.flush()
            code = subprocess.run(run.command(), cwd=REPO_ROOT, env=env, stdout=log, stderr=subprocess.STDOUT).returncode
            ended = f"exit {code} after {(time.time() - start) / 60:.1f} min"  # training and test, wall time
            log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} {ended}\n")
        make_portable(run.run_dir, REPO_ROOT)
        print(f"{run.label}: {ended}", flush=True)
        return code


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gava-lab campaign", description=__doc__.split("\n\n")[0])
    parser.add_argument("name", help="conf/campaign/<name>.yaml (or a path to a campaign file)")
    parser.add_argument("--workers", type=int, default=2, help="runs at a time, one thread each (default 2)")
    parser.add_argument("--status", action="store_true", help="list done / running / remaining runs and the hours left")
    parser.add_argument("--dry-run", action="store_true", help="print every run's full command (the runs not to do commented out, with their state)")
    parser.add_argument("--portable", action="store_true",
                        help="rewrite the records of every run not running now so that they name no path of this "
                             "machine (done after each run anyway; for the logs of runs stopped by hand, before a commit)")
    parser.add_argument("--only", nargs="+", metavar="PATTERN",
                        help="only the experiments whose name matches one of these fnmatch patterns (e.g. no_pairwise)")
    parser.add_argument("--seeds", nargs="+", type=int, metavar="K", help="only these of the campaign's seeds")
    parser.add_argument("--reproduce", action="store_true",
                        help="train the selected runs again under logs/reproduce/<campaign>/ and compare their test "
                             "RMSE with the campaign's own runs (with --status: the comparison so far)")
    parser.add_argument("--adopt-checkpoints", action="store_true",
                        help="with --reproduce: give each committed run the slim checkpoint of its reproduction where "
                             "their test metrics and validation history are identical")
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.adopt_checkpoints and not args.reproduce:
        raise ValueError("--adopt-checkpoints needs --reproduce (the runs whose checkpoints it adopts)")
    spec = load_campaign(args.name)
    runs = campaign_runs(spec, args.only, args.seeds, reproduction_root(spec) if args.reproduce else None)
    if args.status:
        shown = {**spec, "root": str(reproduction_root(spec).relative_to(REPO_ROOT))} if args.reproduce else spec
        print(status_table(shown, runs, args.workers))
        if args.reproduce:
            print(reproduction_table(spec, runs))
        return
    if args.portable:
        idle = [run for run in runs if run.run_dir.is_dir() and not is_locked(run.run_dir)]
        changed = sum(len(make_portable(run.run_dir, REPO_ROOT)) for run in idle)
        print(f"campaign {spec['name']}: {changed} files rewritten in {len(idle)} run directories")
        return
    if args.dry_run:
        print(dry_run(runs))
        return
    todo = [run for run in runs if run_state(run)[0] in ("pending", "partial")]
    from joblib import Parallel, delayed

    print(f"campaign {spec['name']}: {len(todo)} of {len(runs)} runs to do, {args.workers} at a time", flush=True)
    codes = Parallel(n_jobs=args.workers, backend="threading")(delayed(execute)(run) for run in todo)
    failed = [run.label for run, code in zip(todo, codes) if code != 0]
    print(status_table(spec, runs, args.workers))
    if args.reproduce:
        print(reproduction_table(spec, runs))
    if args.adopt_checkpoints:
        print(adopt_checkpoints(spec, runs))
    if failed:
        raise SystemExit(f"gava-lab campaign: {len(failed)} runs failed ({', '.join(failed)}); see their {LOG_FILE}")
