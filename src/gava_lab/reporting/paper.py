"""Numbers REPORTED in the GAVA paper, as data, for side-by-side comparison with our runs.

Source: Liao et al., "Human Observation-Inspired Trajectory Prediction for Autonomous Driving in
Mixed-Autonomy Traffic Environments" (GAVA), ICRA 2024: Table I (RMSE in metres at 1-5 s of the
GAVA model and published baselines on NGSIM, HighD and MoCAD), Table II (ablations on NGSIM)
and the 5 s improvements claimed in the text (Sec. I and Sec. V-A). Nothing here is measured by
us; every frame carries ``source = "reported"`` and the citation. ``None`` is the paper's ``-``.

Model names are the paper's (reference numbers dropped), except that "GaVa" is written "GAVA"
and the ablations as our experiments name them (``GAVA (-IaM)``, ``GAVA (-VM)`` for the paper's
"GaVa (-VaM)", ``GAVA (+NVM)``), so that rows match our ``model`` column.
"""

from __future__ import annotations

import pandas as pd

from gava_lab.data.prediction import RMSE_COLUMNS

CITATION_TABLE1 = "Liao et al., ICRA 2024, Table I"
CITATION_TABLE2 = "Liao et al., ICRA 2024, Table II"
CITATION_CLAIMS = "Liao et al., ICRA 2024, Sec. I and Sec. V-A"
REPORTED = "reported"
PAPER_DATASETS = ("NGSIM", "HighD", "MoCAD")

# Which of our datasets is which of the paper's: ``report.paper_datasets`` in conf/train.yaml
# (gava_lab.reporting.experiments.paper_dataset).

_TABLE1: dict[str, list[tuple[str, tuple[float | None, ...]]]] = {
    "NGSIM": [
        ("S-LSTM", (0.65, 1.31, 2.16, 3.25, 4.55)),
        ("S-GAN", (0.57, 1.32, 2.22, 3.26, 4.40)),
        ("CS-LSTM", (0.61, 1.27, 2.09, 3.10, 4.37)),
        ("MATF-GAN", (0.66, 1.34, 2.08, 2.97, 4.13)),
        ("NLS-LSTM", (0.56, 1.22, 2.02, 3.03, 4.30)),
        ("M-LSTM", (0.58, 1.26, 2.12, 3.24, 4.66)),
        ("IMM-KF", (0.58, 1.36, 2.28, 3.37, 4.55)),
        ("GAIL-GRU", (0.69, 1.51, 2.55, 3.65, 4.71)),
        ("MFP", (0.54, 1.16, 1.89, 2.75, 3.78)),
        ("DRBP", (1.18, 2.83, 4.22, 5.82, None)),
        ("DN-IRL", (0.54, 1.02, 1.91, 2.43, 3.76)),
        ("WSiP", (0.56, 1.23, 2.05, 3.08, 4.34)),
        ("CF-LSTM", (0.55, 1.10, 1.78, 2.73, 3.82)),
        ("MHA-LSTM", (0.41, 1.01, 1.74, 2.67, 3.83)),
        ("HMNet", (0.50, 1.13, 1.89, 2.85, 4.04)),
        ("TS-GAN", (0.60, 1.24, 1.95, 2.78, 3.72)),
        ("STDAN", (0.39, 0.96, 1.61, 2.56, 3.67)),
        ("GAVA", (0.40, 0.94, 1.52, 2.24, 3.13)),
    ],
    "HighD": [
        ("S-LSTM", (0.22, 0.62, 1.27, 2.15, 3.41)),
        ("S-GAN", (0.30, 0.78, 1.46, 2.34, 3.41)),
        ("WSiP", (0.20, 0.60, 1.21, 2.07, 3.14)),
        ("CS-LSTM(M)", (0.23, 0.65, 1.29, 2.18, 3.37)),
        ("CS-LSTM", (0.22, 0.61, 1.24, 2.10, 3.27)),
        ("MHA-LSTM", (0.19, 0.55, 1.10, 1.84, 2.78)),
        ("MHA-LSTM(+f)", (0.06, 0.09, 0.24, 0.59, 1.18)),
        ("NLS-LSTM", (0.20, 0.57, 1.14, 1.90, 2.91)),
        ("DRBP", (0.41, 0.79, 1.11, 1.40, None)),
        ("EA-Net", (0.15, 0.26, 0.43, 0.78, 1.32)),
        ("CF-LSTM", (0.18, 0.42, 1.07, 1.72, 2.44)),
        ("STDAN", (0.19, 0.27, 0.48, 0.91, 1.66)),
        ("GAVA", (0.17, 0.24, 0.42, 0.86, 1.31)),
    ],
    "MoCAD": [
        ("S-LSTM", (1.73, 2.46, 3.39, 4.01, 4.93)),
        ("S-GAN", (1.69, 2.25, 3.30, 3.89, 4.69)),
        ("CS-LSTM(M)", (1.49, 2.07, 3.02, 3.62, 4.53)),
        ("CS-LSTM", (1.45, 1.98, 2.94, 3.56, 4.49)),
        ("MHA-LSTM", (1.25, 1.48, 2.57, 3.22, 4.20)),
        ("MHA-LSTM(+f)", (1.05, 1.39, 2.48, 3.11, 4.12)),
        ("NLS-LSTM", (0.96, 1.27, 2.08, 2.86, 3.93)),
        ("WSiP", (0.70, 0.87, 1.70, 2.56, 3.47)),
        ("CF-LSTM", (0.72, 0.91, 1.73, 2.59, 3.44)),
        ("STDAN", (0.62, 0.85, 1.62, 2.51, 3.32)),
        ("GAVA", (0.51, 0.75, 1.34, 2.13, 2.91)),
    ],
}

# Table II (NGSIM). Its GAVA column differs from Table I's NGSIM row at 1 s and 2 s
# (0.39 / 0.93 here, 0.40 / 0.94 there); both are kept as printed.
_TABLE2: list[tuple[str, tuple[float, ...]]] = [
    ("GAVA (-IaM)", (0.62, 1.43, 2.45, 3.89, 5.14)),
    ("GAVA (-VM)", (0.45, 1.16, 2.13, 3.35, 4.26)),
    ("GAVA (+NVM)", (0.43, 0.96, 1.59, 2.37, 3.36)),
    ("GAVA", (0.39, 0.93, 1.52, 2.24, 3.13)),
]

# "outperforms the SOTA baselines by at least 15.2%, 19.4% and 12.0%" at 5 s.
_CLAIMED_5S_IMPROVEMENT = {"NGSIM": 0.152, "HighD": 0.194, "MoCAD": 0.120}


def _frame(rows: list[tuple[str, str, tuple]], citation: str) -> pd.DataFrame:
    records = [
        {"dataset": dataset, "model": model, **dict(zip(RMSE_COLUMNS, values)), "source": REPORTED, "citation": citation}
        for dataset, model, values in rows
    ]
    frame = pd.DataFrame.from_records(records)
    frame[list(RMSE_COLUMNS)] = frame[list(RMSE_COLUMNS)].astype(float)
    return frame


def table1() -> pd.DataFrame:
    """Table I as a tidy frame: dataset (paper name), model, rmse_1s..rmse_5s (NaN for '-'),
    source, citation. 42 rows (18 NGSIM, 13 HighD, 11 MoCAD)."""
    return _frame([(d, m, v) for d, rows in _TABLE1.items() for m, v in rows], CITATION_TABLE1)


def table2() -> pd.DataFrame:
    """Table II (NGSIM ablations): 4 rows, same columns as :func:`table1`."""
    return _frame([("NGSIM", m, v) for m, v in _TABLE2], CITATION_TABLE2)


def claimed_improvements() -> pd.DataFrame:
    """The 5 s improvements over the best baseline stated in the text (fractions)."""
    return pd.DataFrame(
        [{"dataset": d, "claimed_improvement": v, "source": REPORTED, "citation": CITATION_CLAIMS}
         for d, v in _CLAIMED_5S_IMPROVEMENT.items()]
    )
