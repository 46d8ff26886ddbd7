"""The detection area: which neighbours a sample holds, as a lane x longitudinal-cell grid.

A :class:`DetectionArea` is ``2 * lanes_each_side + 1`` lanes (leftmost first) of
``cells_behind + 1 + cells_ahead`` longitudinal cells of ``cell_m`` metres (each lane from
behind to ahead). Cell ``c`` has lane block ``c // n_rows`` and row ``c % n_rows``; the target
sits in the ego cell (own lane, row ``cells_behind``), which never holds a neighbour. A vehicle
at longitudinal offset ``dy`` in lane offset ``k`` occupies row
``cells_behind + round(dy / cell_m)`` (MATLAB rounding) when ``-cells_behind * cell_m < dy <
cells_ahead * cell_m``.

Presets (:data:`DETECTION_AREAS`, read from ``conf/preprocessing/detection_area/``, the one home
of their numbers; :data:`DEFAULT_AREA` is the one ``conf/preprocessing/default.yaml`` selects):

- ``cslstm``: CS-LSTM's 13 x 3 grid of 15 ft cells over +-90 ft and one lane either side
  (Deo & Trivedi 2018), the layout of the peers' ``.mat`` files;
- ``wide``: two lanes either side, 30 cells (137 m) ahead and 7 (32 m) behind: it reaches the
  fringe of GAVA's largest visual sector (1.5 x 90 m = 135 m ahead).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from gava_lab.config import conf_dir

LANE_WIDTH_M = 3.7  # drawing and synthetic scenes only; lanes come from the data


@dataclass(frozen=True)
class DetectionArea:
    """Grid geometry of the neighbours of a sample (see the module docstring)."""

    lanes_each_side: int
    cells_behind: int
    cells_ahead: int
    cell_m: float
    name: str = "custom"

    def __post_init__(self) -> None:
        if self.lanes_each_side < 0 or self.cells_behind < 0 or self.cells_ahead < 0:
            raise ValueError(f"detection_area: lane and cell counts must be >= 0, got {self}")
        if not self.cell_m > 0:
            raise ValueError(f"detection_area.cell_m must be > 0, got {self.cell_m}")

    @classmethod
    def from_config(cls, node: Mapping[str, Any] | "DetectionArea" | None) -> "DetectionArea":
        """A preset's or a config's area; None: :data:`DEFAULT_AREA`."""
        if node is None:
            return DEFAULT_AREA
        if isinstance(node, DetectionArea):
            return node
        return cls(**{k: v for k, v in dict(node).items() if not str(k).startswith("_")})

    @property
    def n_lanes(self) -> int:
        return 2 * self.lanes_each_side + 1

    @property
    def n_rows(self) -> int:
        return self.cells_behind + 1 + self.cells_ahead

    @property
    def n_cells(self) -> int:
        return self.n_lanes * self.n_rows

    @property
    def ego_cell(self) -> int:
        return self.lanes_each_side * self.n_rows + self.cells_behind

    @property
    def reach_behind_m(self) -> float:
        return self.cells_behind * self.cell_m

    @property
    def reach_ahead_m(self) -> float:
        return self.cells_ahead * self.cell_m

    def cell_centres(self, lane_width_m: float = LANE_WIDTH_M) -> np.ndarray:
        """(n_cells, 2) x (lateral, right positive), y (ahead) of each cell's centre, metres."""
        cell = np.arange(self.n_cells)
        lane, row = cell // self.n_rows, cell % self.n_rows
        x = (lane - self.lanes_each_side) * lane_width_m
        y = (row - self.cells_behind) * self.cell_m
        return np.stack([x, y], axis=1).astype(float)

    def to_dict(self) -> dict:
        return asdict(self)


def _presets() -> tuple[dict[str, DetectionArea], str]:
    conf = conf_dir() / "preprocessing"
    areas = {path.stem: DetectionArea.from_config(OmegaConf.to_container(OmegaConf.load(path)))
             for path in sorted((conf / "detection_area").glob("*.yaml"))}
    defaults = OmegaConf.to_container(OmegaConf.load(conf / "default.yaml")).get("defaults", [])
    chosen = next(entry["detection_area"] for entry in defaults if isinstance(entry, dict) and "detection_area" in entry)
    return areas, chosen


DETECTION_AREAS, _DEFAULT_NAME = _presets()
DEFAULT_AREA = DETECTION_AREAS[_DEFAULT_NAME]  # the configs' default (wide)
CSLSTM_AREA = DETECTION_AREAS["cslstm"]  # the layout of the peers' .mat files and of CS-LSTM's social pooling
