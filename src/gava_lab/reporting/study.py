"""Optuna studies as ``gava-lab sweep`` leaves them (``<sweep_dir>/study.journal``, or an RDB
URL): finding them, their progress against the trials they are to finish, a trials table and
the ``optuna.visualization.matplotlib`` figures."""

from __future__ import annotations

import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import optuna
import pandas as pd
from optuna.trial import TrialState

JOURNAL_FILE = "study.journal"
TARGET_ATTR = "n_trials"  # the study's user attribute (set by gava-lab sweep): the trials it is to finish


def find_journals(roots) -> list[Path]:
    """Every ``study.journal`` under ``roots`` (one folder or a list), root by root, each sorted;
    a journal reached from two roots is listed once."""
    found: dict[Path, Path] = {}
    for root in map(Path, [roots] if isinstance(roots, (str, Path)) else roots):
        for path in sorted(root.rglob(JOURNAL_FILE)) if root.exists() else []:
            found.setdefault(path.resolve(), path)
    return list(found.values())


@dataclass(frozen=True)
class Progress:
    """A study's trials by state against its target (None where the study recorded none)."""

    complete: int
    pruned: int
    failed: int
    running: int
    target: int | None

    @property
    def finished(self) -> int:
        return self.complete + self.pruned

    @property
    def partial(self) -> bool:
        """Fewer trials finished than the target, or no target recorded."""
        return self.target is None or self.finished < self.target

    @property
    def text(self) -> str:
        """``'10 of 24 trials finished (8 complete, 2 pruned; 1 failed), partial'``."""
        others = [f"{n} {name}" for n, name in ((self.failed, "failed"), (self.running, "running")) if n]
        detail = f"{self.complete} complete, {self.pruned} pruned" + (f"; {', '.join(others)}" if others else "")
        if self.target is None:
            return f"{self.finished} trials finished ({detail}), target unknown"
        return f"{self.finished} of {self.target} trials finished ({detail})" + (", partial" if self.partial else "")


def progress(study: optuna.Study, target: int | None = None) -> Progress:
    """The study's :class:`Progress` against ``target`` (default: the one it recorded)."""
    counts = Counter(t.state for t in study.get_trials(deepcopy=False))
    target = target if target is not None else study.user_attrs.get(TARGET_ATTR)
    return Progress(counts[TrialState.COMPLETE], counts[TrialState.PRUNED], counts[TrialState.FAIL],
                    counts[TrialState.RUNNING], target)


def open_storage(location: str | Path):
    """A journal file path or an RDB URL (``sqlite:///...``, ``postgresql://...``)."""
    text = str(location)
    if "://" in text:
        return optuna.storages.RDBStorage(text)
    from optuna.storages.journal import JournalFileBackend

    if not Path(text).is_file():
        raise FileNotFoundError(f"{text}: no such Optuna journal file")
    return optuna.storages.JournalStorage(JournalFileBackend(text))


def load_studies(location: str | Path, names: list[str] | None = None) -> list[optuna.Study]:
    """The studies of a storage (all of them, or those named)."""
    storage = open_storage(location)
    available = optuna.study.get_all_study_names(storage=storage)
    unknown = sorted(set(names or []) - set(available))
    if unknown:
        raise ValueError(f"{location}: no studies {unknown}; it holds {available}")
    return [optuna.load_study(study_name=n, storage=storage) for n in (names or available)]


def trials_frame(study: optuna.Study) -> pd.DataFrame:
    """One row per trial: number, state, value, duration (s), the parameters, its run dir."""
    frame = study.trials_dataframe(attrs=("number", "state", "value", "duration", "params", "user_attrs"))
    if "duration" in frame:
        frame["duration"] = frame["duration"].dt.total_seconds()
        frame = frame.rename(columns={"duration": "duration_s"})
    keep = [c for c in frame.columns if not c.startswith("user_attrs_") or c == "user_attrs_run_dir"]
    return frame[keep].rename(columns={"user_attrs_run_dir": "run_dir"})


@dataclass
class StudyFigures:
    """Figures drawn for a study and the ones that could not be drawn, with the reason."""

    figures: dict[str, object] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)


def importance_evaluator(n_trees: int = 64, seed: int = 0):
    """fANOVA (Optuna's default; needs scikit-learn) when scikit-learn is installed, else
    PED-ANOVA (no extra dependency). Returns (evaluator, name)."""
    from optuna.importance import FanovaImportanceEvaluator, PedAnovaImportanceEvaluator

    try:
        import sklearn  # noqa: F401
    except ImportError:
        return PedAnovaImportanceEvaluator(), "PED-ANOVA"
    return FanovaImportanceEvaluator(n_trees=n_trees, seed=seed), "fANOVA"


def study_figures(study: optuna.Study, importance_trees: int = 64, seed: int = 0) -> StudyFigures:
    """Optimisation history, parameter importances (see :func:`importance_evaluator`) and
    parallel coordinates.

    Importances need at least two complete trials and a parameter shared by them; a figure
    that cannot be drawn is listed in ``skipped`` with the reason instead of raising.
    """
    from optuna.visualization import matplotlib as ovm

    out = StudyFigures()
    done = progress(study)
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not complete:
        states = pd.Series([t.state.name for t in study.trials]).value_counts().to_dict()
        reason = f"no complete trial (trials by state: {states or 'none'})"
        return StudyFigures(skipped={"history": reason, "importances": reason, "parallel_coordinate": reason})
    evaluator, evaluator_name = importance_evaluator(importance_trees, seed)
    drawers = {
        "history": lambda: ovm.plot_optimization_history(study),
        "importances": lambda: ovm.plot_param_importances(study, evaluator=evaluator),
        "parallel_coordinate": lambda: ovm.plot_parallel_coordinate(study),
    }
    if len(complete) < 2:
        drawers.pop("importances")
        out.skipped["importances"] = f"needs at least 2 complete trials, the study has {len(complete)}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.filterwarnings("ignore", message="Some regimes for parameter")  # PED-ANOVA on few trials
        for name, draw in drawers.items():
            try:
                ax = draw()
            except (ValueError, RuntimeError, ZeroDivisionError, ImportError) as err:
                out.skipped[name] = f"{type(err).__name__}: {err}"
                continue
            ax = ax.flat[0] if hasattr(ax, "flat") else ax
            ax.figure.set_size_inches(7, 4.2)
            suffix = f" ({evaluator_name})" if name == "importances" else ""
            # Optuna titles some plots at the left (importances): one centred title takes them all
            own = " ".join(filter(None, (ax.get_title(loc) for loc in ("left", "center", "right")))) or name
            for loc in ("left", "right"):
                ax.set_title("", loc=loc)
            ax.set_title(f"{study.study_name}, {done.text}\n{own}{suffix}", fontsize=9)
            ax.figure.tight_layout()
            out.figures[name] = ax.figure
    return out
