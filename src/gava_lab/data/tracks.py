"""The reader-independent track table that every raw reader produces.

Every reader (NGSIM text/CSV, highD, the peers' ``.mat`` files) returns a
:class:`pandas.DataFrame` with exactly :data:`TRACK_COLUMNS`, in SI units, at 10 Hz, sorted by
``(recording, vehicle_id, frame)``, one row per (recording, vehicle, frame):

- ``x``: lateral position in metres, increasing to the right (away from the median), as NGSIM's
  ``Local_X``; ``y``: longitudinal position in metres in the direction of travel (``Local_Y``);
  the reference point is the front centre of the vehicle, as NGSIM's.
- ``speed`` (m/s) and ``accel`` (m/s^2) along the path, as reported at that frame (never
  computed from later frames).
- ``lane``: 1 = leftmost lane; ``vehicle_class``: 1 motorcycle, 2 car, 3 truck;
  ``automation``: 0 human, 1 ACC, 2 CACC (0 when the source does not say).
"""

import numpy as np
import pandas as pd

TRACK_COLUMNS = {
    "recording": np.int16,
    "vehicle_id": np.int64,
    "frame": np.int64,
    "x": np.float64,
    "y": np.float64,
    "speed": np.float32,
    "accel": np.float32,
    "lane": np.int16,
    "vehicle_class": np.int8,
    "automation": np.int8,
    "length": np.float32,
    "width": np.float32,
}


def as_track_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Cast to :data:`TRACK_COLUMNS` dtypes, order the columns and sort the rows."""
    missing = [c for c in TRACK_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"track table lacks columns {missing}")
    out = frame[list(TRACK_COLUMNS)].astype(TRACK_COLUMNS)
    return out.sort_values(["recording", "vehicle_id", "frame"], kind="stable").reset_index(drop=True)
