"""The same models trained on two simulated scenarios (``default``, ``imperfect``; issue 33), each
tested on its own test split, and scored zero-shot on the real NGSIM minute (notebook 09).

Every figure is a mean over training seeds with its 95% t-interval (:func:`gava_lab.results.summarize`);
``n`` says how many seeds a row has, and a row with one seed has no interval."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from gava_lab import results
from gava_lab.data.prediction import HORIZONS_S, RMSE_COLUMNS, horizon_column

COVERAGE_COLUMNS = tuple(horizon_column(h, f"calibration/coverage_{k}sigma") for k in (1, 2) for h in HORIZONS_S)
NOMINAL = {1: 0.393, 2: 0.865}  # a calibrated bivariate Gaussian's share inside its 1- and 2-sigma ellipses


def _collect(roots, include_evals: bool = False) -> pd.DataFrame:
    frames = [results.collect(root, include_baselines=True, include_evals=include_evals)
              for root in map(Path, roots) if root.is_dir()]
    frames = [f for f in frames if len(f)]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def scenario_runs(roots_by_setting: dict[str, list], models: list[str] | None = None) -> pd.DataFrame:
    """One row per training run (and per test split's constant-velocity baseline) of ``models``
    under each setting's roots, with a ``setting`` column."""
    frames = []
    for setting, roots in roots_by_setting.items():
        frame = _collect(roots)
        if frame.empty:
            continue
        frame = frame[frame["run_kind"] != "eval"]
        if models is not None:
            frame = frame[frame["model"].isin([*models, "Constant velocity"])]
        frames.append(frame.assign(setting=setting))
    return results.dedupe_baselines(pd.concat(frames, ignore_index=True)) if frames else pd.DataFrame()


def scenario_summary(roots_by_setting: dict[str, list], models: list[str] | None = None) -> pd.DataFrame:
    """One row per setting x model (the constant-velocity baseline of each test split included):
    RMSE at 1-5 s and 1-/2-sigma coverage at 1-5 s, mean and CI over seeds, ``n`` seeds."""
    runs = scenario_runs(roots_by_setting, models)
    if runs.empty:
        return pd.DataFrame()
    out = results.summarize(runs, metrics=[*RMSE_COLUMNS, *COVERAGE_COLUMNS], by=("setting", "model"))
    return out[["setting", "model", "n", *[c for c in out.columns if c not in ("setting", "model", "n")]]]


def zero_shot_summary(root: str | Path) -> pd.DataFrame:
    """One row per evaluation under ``root`` (``gava-lab eval ... use_run_data=false``) and model:
    the evaluated run, the samples, RMSE and coverage at 1-5 s."""
    frame = _collect([root], include_evals=True)
    if frame.empty:
        return frame
    frame = frame[frame["run_kind"] == "eval"]
    checkout = Path(root).resolve().parent.parent
    frame = frame.assign(evaluated_run=[str(Path(p).relative_to(checkout)) if Path(p).is_relative_to(checkout) else p
                                        for p in frame["evaluated_run"]])
    columns = ["evaluated_run", "model", "test_samples", *RMSE_COLUMNS, *COVERAGE_COLUMNS]
    return frame[[c for c in columns if c in frame.columns]].reset_index(drop=True)


def coverage_gap(summary: pd.DataFrame) -> pd.DataFrame:
    """Per row (a run: :func:`scenario_runs`, :func:`zero_shot_summary`): the largest distance
    (points) of its 1- and 2-sigma coverage from nominal over 1-5 s. Per run, not of a mean over
    seeds, whose miscalibrations of opposite sign would cancel."""
    out = summary[[c for c in ("setting", "model", "seed", "evaluated_run")
                   if c in summary and summary[c].notna().any()]].copy()
    for k, nominal in NOMINAL.items():
        columns = [horizon_column(h, f"calibration/coverage_{k}sigma") for h in HORIZONS_S]
        out[f"max |{k}-sigma - {nominal:.1%}| (points)"] = (summary[columns] - nominal).abs().max(axis=1) * 100
    return out


def coverage_figure(summary: pd.DataFrame):
    """Coverage against horizon of a :func:`scenario_summary`, one line per setting x model (the
    setting in brackets), 95% CI bars over seeds: each scenario as its own setting beside the
    default data's."""
    from gava_lab.reporting import calibration

    trained = summary[summary["model"] != "Constant velocity"]
    return calibration.coverage_figure(
        trained.rename(columns={"setting": "dataset"}),
        title="Ellipse coverage by scenario, before any post-hoc calibration (95% CI over seeds, "
              "t-interval of the logits); above the line: too wide, below: too narrow")
