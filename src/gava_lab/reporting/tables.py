"""RMSE tables (rows: models, columns: prediction horizons 1-5 s) from metric dicts."""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd

from gava_lab.data.prediction import RMSE_COLUMNS, horizon_label


def rmse_dataframe(results: Mapping[str, Mapping]) -> pd.DataFrame:
    """``{model: {'rmse_1s': .., ..}}`` -> DataFrame indexed by model, columns ``'1 s'``..``'5 s'``.

    Missing or null entries become NaN.
    """
    rows = {
        name: [metrics.get(c) for c in RMSE_COLUMNS] for name, metrics in results.items()
    }
    frame = pd.DataFrame.from_dict(rows, orient="index", columns=[horizon_label(c) for c in RMSE_COLUMNS], dtype=float)
    frame.index.name = "model"
    return frame


def rmse_table(results: Mapping[str, Mapping], decimals: int = 2) -> str:
    """Plain-text RMSE table in metres, one row per model, ``-`` where a value is missing."""
    frame = rmse_dataframe(results)
    header = ["RMSE (m)"] + list(frame.columns)
    body = [
        [str(name)] + ["-" if pd.isna(v) else f"{v:.{decimals}f}" for v in row]
        for name, row in zip(frame.index, frame.to_numpy())
    ]
    widths = [max(len(r[i]) for r in [header, *body]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    rule = "-" * len(line(header))
    return "\n".join([line(header), rule, *(line(r) for r in body)])
