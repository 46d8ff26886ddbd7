"""Track sources that are not plain files: the SUMO simulation behind the default dataset."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from gava_lab.data.readers.ngsim import NGSIMSource


@dataclass
class SumoSource:
    """Simulates the configured scenario once (cached by its config hash), then reads the
    NGSIM-format file it wrote like any NGSIM recording."""

    simulation: Any
    out_dir: str
    name: str = "sumo"
    _file: Path | None = field(default=None, init=False, repr=False)

    def files(self) -> list[Path]:
        if self._file is None:
            from gava_lab.config import is_terminal
            from gava_lab.data.sumo import simulate

            # a progress bar only in a terminal: in a log file it is carriage-return fragments
            self._file = Path(simulate(self.simulation, self.out_dir, progress=is_terminal()))
        return [self._file]

    def read(self) -> pd.DataFrame:
        return NGSIMSource([str(f) for f in self.files()]).read()
