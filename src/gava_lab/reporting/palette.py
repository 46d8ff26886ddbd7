"""One colour per model, variant and group, the same in every figure.

Our models and variants, the paper's other rows, the horizons and the automation types have
fixed colours; any other name gets a colour from its text (a CRC of the name, not the order in
which a figure meets it), so a name keeps its colour across figures and sessions.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable

import matplotlib.pyplot as plt

from gava_lab.data.ngsim_format import AUTOMATION_NAMES
from gava_lab.data.prediction import LAT_NAMES, LON_NAMES, RMSE_COLUMNS, horizon_label

_TAB10 = plt.get_cmap("tab10").colors
_TAB20 = plt.get_cmap("tab20").colors

FIXED: dict[str, tuple] = {
    "GAVA": _TAB10[3],             # red
    "GAVA (-IaM)": _TAB10[1],      # orange
    "GAVA (-VM)": _TAB10[0],       # blue
    "GAVA (+NVM)": _TAB10[2],      # green
    "STDAN": _TAB10[4],            # purple
    "CS-LSTM": _TAB10[5],          # brown
    "CS-LSTM(M)": _TAB10[6],       # pink
    "S-LSTM": _TAB10[8],           # olive
    "Constant velocity": _TAB10[7],  # grey
}
_VIRIDIS = plt.get_cmap("viridis")
FIXED.update({horizon_label(c): _VIRIDIS(min(i / (len(RMSE_COLUMNS) - 1), 0.95)) for i, c in enumerate(RMSE_COLUMNS)})
# target automation types
FIXED.update(zip(AUTOMATION_NAMES, (_TAB10[7], _TAB10[9], _TAB10[6])))
# maneuver modes (Fig. 3): lateral by hue family, longitudinal by shade; none is red (the
# ground truth) or grey (the neighbours)
_MODE_SHADES = ((_TAB20[0], _TAB20[1], _TAB20[18]), (_TAB20[4], _TAB20[5], _TAB20[16]), (_TAB20[8], _TAB20[9], _TAB20[2]))
for _lat, _shades in zip(LAT_NAMES, _MODE_SHADES):
    for _lon, _shade in zip(LON_NAMES, _shades):
        FIXED[f"{_lat}/{_lon}"] = _shade
FIXED["single"] = _TAB10[0]
# data sources of the realism comparison (notebook 09)
FIXED.update({"SUMO default": _TAB10[0], "SUMO imperfect": _TAB10[1], "NGSIM I-80 (real minute)": (0.0, 0.0, 0.0, 1.0)})


def colour(name) -> tuple:
    """The colour of ``name`` (a model, variant, horizon label or group)."""
    key = str(name)
    if key in FIXED:
        return FIXED[key]
    return _TAB20[zlib.crc32(key.encode()) % len(_TAB20)]


def colours(names: Iterable) -> dict:
    """``{name: colour}`` for every distinct name."""
    return {name: colour(name) for name in dict.fromkeys(names)}


def distinct_colours(names: Iterable) -> list[tuple]:
    """One colour per entry of ``names`` (in order), each different: an entry keeps
    :func:`colour` of its name unless an earlier entry took that colour (two runs of one model),
    then it gets the first tab10 colour not yet taken."""
    taken: list[tuple] = []
    for name in names:
        own = tuple(colour(name))
        taken.append(own if own not in taken else next(c for c in (*_TAB10, *_TAB20) if tuple(c) not in taken))
    return taken
