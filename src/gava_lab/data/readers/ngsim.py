"""Reader for NGSIM trajectory files (US-101, I-80, and files written by the SUMO generator).

Two layouts are accepted:

- the public ``trajectories-*.txt``: whitespace separated, no header, the 18 columns of
  :data:`~gava_lab.data.ngsim_format.NGSIM_COLUMNS` (or 19 with ``Automation_Type``);
- the CSV export of data.transportation.gov: comma separated with a header naming at least the
  18 columns (the export's extra columns are read and ignored). Its rows are not sorted, so
  they are sorted here; the whitespace files must list each vehicle's frames in order.

Values are checked (numeric, finite, no duplicate (vehicle, frame), in order, units plausible
for feet) and converted to the SI track table of :mod:`gava_lab.data.tracks`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from gava_lab.data.checks import (
    MAX_ID,
    MAX_LANE_ID,
    check_text,
    first_frame_jump,
    first_position_outlier,
    frame_span,
    ragged_csv_line,
    raise_outlier,
    undecodable_line,
)
from gava_lab.data.errors import DataFormatError
from gava_lab.data.ngsim_format import (
    AUTOMATION_COLUMN,
    METRES_PER_FOOT,
    NGSIM_COLUMNS,
    NGSIM_CSV_EXTRA_COLUMNS,
)
from gava_lab.data.tracks import as_track_table

# Plausibility bounds in NGSIM units: any real road traffic in feet lies inside them, and the same
# data in metres (or speeds in m/s) falls outside.
MAX_SPEED_FT_S = 150.0  # about 165 km/h
VEHICLE_LENGTH_FT = (7.0, 90.0)  # median over vehicles; metres would give about 4.5
SPEED_POSITION_RATIO = (0.5, 2.0)  # median path speed / median v_Vel
MAX_LATERAL_FT = 1000.0  # |Local_X|: about 90 lanes
# Largest plausible change of a position between two rows of a vehicle: ft per second of frames
# between them, plus a margin for measurement noise (twice the largest speed; lateral: 30 ft/s).
POSITION_STEP_FT = {"Local_Y": (2 * MAX_SPEED_FT_S, 50.0), "Local_X": (30.0, 30.0)}


def _is_csv(path: Path) -> bool:
    with open(path, "rb") as fh:
        first = fh.readline(4096)
    return b"," in first and any(ch.isalpha() for ch in first.decode("latin-1"))


def _diagnose_fields(path: Path, expected: Sequence[int], sep: str | None, skip_header: bool) -> None:
    """Find the first line whose field count is wrong, or differs from the count most lines have
    (so a wrong first line is the one named), or whose field is not a number."""
    names = list(NGSIM_COLUMNS) + [AUTOMATION_COLUMN]
    with open(path, "r", encoding="latin-1") as fh:
        lines = fh.readlines()
    start = 1 if skip_header else 0
    counts = [len(line.split(sep) if sep else line.split()) if line.strip() else 0 for line in lines[start:]]
    usual = [n for n in counts if n in expected]
    if len(expected) > 1 and usual:
        expected = (max(set(usual), key=usual.count),)  # every line as most lines
    for lineno, (line, n_fields) in enumerate(zip(lines[start:], counts), start=start + 1):
        if not line.strip():
            continue
        if n_fields not in expected:
            truncated = lineno == len(lines) and not line.endswith("\n")
            hint = " (the file looks truncated)" if truncated else ""
            raise DataFormatError(
                path,
                f"expected {' or '.join(map(str, expected))} columns, found {n_fields}{hint}",
                row=lineno,
            )
        if sep is None:
            fields = line.split()
            for name, value in zip(names, fields):
                try:
                    float(value)
                except ValueError:
                    raise DataFormatError(
                        path, f"expected a number, found {value.strip()!r}", row=lineno, field=name
                    ) from None


def _undecodable(path: Path) -> None:
    found = undecodable_line(path)
    if found is not None:
        raise DataFormatError(path, f"not ASCII/UTF-8 text: {found[1]}; expected NGSIM trajectory rows",
                              row=found[0]) from None


def _read_whitespace(path: Path) -> tuple[pd.DataFrame, int]:
    try:
        raw = pd.read_csv(path, sep=r"\s+", header=None, dtype=np.float64, engine="c")
    except pd.errors.EmptyDataError:
        raise DataFormatError(path, "the file is empty; expected NGSIM trajectory rows") from None
    except UnicodeDecodeError:
        _undecodable(path)
        raise
    except (ValueError, pd.errors.ParserError) as err:
        _undecodable(path)
        _diagnose_fields(path, (len(NGSIM_COLUMNS), len(NGSIM_COLUMNS) + 1), None, False)
        raise DataFormatError(path, f"unreadable NGSIM text ({err})") from None
    n_cols = raw.shape[1]
    if n_cols not in (len(NGSIM_COLUMNS), len(NGSIM_COLUMNS) + 1):
        raise DataFormatError(
            path, f"expected {len(NGSIM_COLUMNS)} columns (or 19 with {AUTOMATION_COLUMN}), found {n_cols}", row=1
        )
    if raw.isna().to_numpy().any():
        _diagnose_fields(path, (len(NGSIM_COLUMNS), len(NGSIM_COLUMNS) + 1), None, False)  # NaN padding
    names = list(NGSIM_COLUMNS) + ([AUTOMATION_COLUMN] if n_cols > len(NGSIM_COLUMNS) else [])
    raw.columns = names
    return raw, 0


def _read_csv(path: Path) -> tuple[pd.DataFrame, int]:
    try:
        raw = pd.read_csv(path, sep=",", header=0, low_memory=False, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise DataFormatError(path, "the file is empty; expected a header and NGSIM rows") from None
    except UnicodeDecodeError:
        _undecodable(path)
        raise
    except pd.errors.ParserError as err:
        ragged = ragged_csv_line(path)
        if ragged is not None:
            line, found, expected = ragged
            raise DataFormatError(path, f"expected {expected} comma-separated fields as in the header, found {found}",
                                  row=line) from None
        raise DataFormatError(path, f"malformed CSV ({err})") from None
    by_lower = {c.strip().lower(): c for c in raw.columns}
    rename = {}
    for name in list(NGSIM_COLUMNS) + [AUTOMATION_COLUMN]:
        if name.lower() in by_lower:
            rename[by_lower[name.lower()]] = name
    missing = [c for c in NGSIM_COLUMNS if c not in rename.values()]
    if len(missing) == len(NGSIM_COLUMNS):
        first = path.read_text(encoding="latin-1").splitlines()[0].strip()
        raise DataFormatError(path, f"line 1 is not a header: it names none of the NGSIM columns (found "
                              f"{first[:60]!r}); expected the header naming Vehicle_ID, Frame_ID, ... first (no "
                              f"comment lines)", row=1)
    if missing:
        raise DataFormatError(path, f"missing columns {missing} in the header", row=1)
    known = {c.lower() for c in list(NGSIM_COLUMNS) + [AUTOMATION_COLUMN] + list(NGSIM_CSV_EXTRA_COLUMNS)}
    extra = [c for c in raw.columns if c.strip().lower() not in known]
    if extra:
        raise DataFormatError(path, f"unexpected columns {extra} in the header", row=1)
    location = by_lower.get("location")
    if location is not None:
        names = raw[location].astype(str).str.strip()
        counts = names.value_counts(sort=False)
        if len(counts) > 1:
            second = int(np.flatnonzero((names != names.iloc[0]).to_numpy())[0])
            listed = ", ".join(f"{name!r} ({n} rows)" for name, n in counts.items())
            raise DataFormatError(
                path, f"holds {len(counts)} recordings ({listed}); expected one location per file: write each "
                f"location's rows to a file of its own and list the files in dataset.paths",
                row=second + 2, field=location,
            )
    raw = raw.rename(columns=rename)
    keep = [c for c in list(NGSIM_COLUMNS) + [AUTOMATION_COLUMN] if c in raw.columns]
    raw = raw[keep]
    for name in keep:
        if raw[name].dtype.kind not in "fiu":
            values = pd.to_numeric(raw[name], errors="coerce")
            bad = np.flatnonzero(values.isna().to_numpy() & raw[name].notna().to_numpy())
            if bad.size:
                raise DataFormatError(
                    path, f"expected a number, found {raw[name].iloc[bad[0]]!r}", row=int(bad[0]) + 2, field=name
                )
            raw[name] = values
    return raw.astype(np.float64), 1


def _check_values(path: Path, raw: pd.DataFrame, header_lines: int, sorted_input: bool) -> pd.DataFrame:
    values = raw.to_numpy()
    finite = np.isfinite(values)
    if not finite.all():
        r, c = np.argwhere(~finite)[0]
        raise DataFormatError(
            path, f"expected a finite number, found {values[r, c]}", row=int(r) + 1 + header_lines, field=raw.columns[c]
        )
    bounds = {"Vehicle_ID": (1, MAX_ID), "Frame_ID": (1, MAX_ID), "Lane_ID": (1, MAX_LANE_ID), "v_Class": (0, 3)}
    for name, (lo, hi) in bounds.items():
        col = raw[name].to_numpy()
        bad = np.flatnonzero((col != np.round(col)) | (col < lo))
        if bad.size:
            raise DataFormatError(
                path, f"expected a positive integer, found {col[bad[0]]}", row=int(bad[0]) + 1 + header_lines, field=name
            )
        bad = np.flatnonzero(col > hi)
        if bad.size:
            raise DataFormatError(
                path, f"expected an integer {lo}..{hi}, found {col[bad[0]]:.0f}", row=int(bad[0]) + 1 + header_lines,
                field=name,
            )
    wide = np.flatnonzero(np.abs(raw["Local_X"].to_numpy()) > MAX_LATERAL_FT)
    if wide.size:
        raise DataFormatError(
            path, f"Local_X {raw['Local_X'].iloc[wide[0]]:.6g} ft lies outside any road (expected within "
            f"+-{MAX_LATERAL_FT:g} ft of the left edge)", row=int(wide[0]) + 1 + header_lines, field="Local_X",
        )
    if AUTOMATION_COLUMN in raw:
        col = raw[AUTOMATION_COLUMN].to_numpy()
        bad = np.flatnonzero(~np.isin(col, (0, 1, 2)))
        if bad.size:
            raise DataFormatError(
                path, f"expected 0 (human), 1 (ACC) or 2 (CACC), found {col[bad[0]]}",
                row=int(bad[0]) + 1 + header_lines, field=AUTOMATION_COLUMN,
            )
    vid = raw["Vehicle_ID"].to_numpy().astype(np.int64)
    frame = raw["Frame_ID"].to_numpy().astype(np.int64)
    order = np.lexsort((frame, vid))
    sv, sf = vid[order], frame[order]
    dup = np.flatnonzero((sv[1:] == sv[:-1]) & (sf[1:] == sf[:-1]))
    if dup.size:
        first, second = sorted(order[dup[0] : dup[0] + 2])
        raise DataFormatError(
            path,
            f"duplicate row for vehicle {sv[dup[0]]} at frame {sf[dup[0]]} (also on line {first + 1 + header_lines})",
            row=int(second) + 1 + header_lines,
            field="Frame_ID",
        )
    if sorted_input:
        # Each vehicle's frames must increase down the file (rows of one vehicle may be interleaved
        # with others', as long as their own order holds).
        veh_order = np.argsort(vid, kind="stable")
        v2, f2 = vid[veh_order], frame[veh_order]
        back = np.flatnonzero((v2[1:] == v2[:-1]) & (f2[1:] <= f2[:-1]))
        if back.size:
            row = int(veh_order[back[0] + 1])
            raise DataFormatError(
                path,
                f"frames out of order for vehicle {vid[row]}: frame {frame[row]} after frame {f2[back[0]]}",
                row=row + 1 + header_lines,
                field="Frame_ID",
            )
    _check_continuity(path, raw, order, header_lines)
    raw = raw.iloc[order].reset_index(drop=True)
    _check_units(path, raw)
    return raw


def _check_continuity(path: Path, raw: pd.DataFrame, order: np.ndarray, header_lines: int) -> None:
    """Frame jumps beyond the recording's span and single-row position outliers, per vehicle."""
    vid = raw["Vehicle_ID"].to_numpy()[order]
    frame = raw["Frame_ID"].to_numpy()[order]

    def line_of(i: int) -> int:
        return int(order[i]) + 1 + header_lines

    span = frame_span(frame)
    jump = first_frame_jump(vid, frame, span)
    if jump is not None:
        raise DataFormatError(
            path, f"vehicle {vid[jump]:.0f}: frame {frame[jump]:.0f} comes {frame[jump] - frame[jump - 1]:.0f} frames "
            f"after its frame {frame[jump - 1]:.0f} (line {line_of(jump - 1)}), more than the recording spans "
            f"({span} frames); expected a typo-free Frame_ID",
            row=line_of(jump), field="Frame_ID",
        )
    for name, (rate, margin) in POSITION_STEP_FT.items():
        values = raw[name].to_numpy()[order]
        hit = first_position_outlier(vid, frame, values, rate, margin)
        if hit is not None:
            raise_outlier(path, hit, values, frame.astype(np.int64), vid.astype(np.int64), line_of, name, "ft",
                          rate, margin)


def _check_units(path: Path, raw: pd.DataFrame) -> None:
    speed = raw["v_Vel"].to_numpy()
    too_fast = np.flatnonzero(np.abs(speed) > MAX_SPEED_FT_S)
    if too_fast.size > max(10, 0.001 * speed.size):
        raise DataFormatError(
            path,
            f"{too_fast.size} speeds above {MAX_SPEED_FT_S} ft/s (max {np.abs(speed).max():.1f}); "
            "expected ft/s: is the file in other units?",
            field="v_Vel",
        )
    lengths = raw.groupby("Vehicle_ID", sort=False)["v_Length"].first().to_numpy()
    median_length = float(np.median(lengths))
    lo, hi = VEHICLE_LENGTH_FT
    if not lo <= median_length <= hi:
        unit = "metres" if median_length < lo else "an unknown unit"
        raise DataFormatError(
            path,
            f"median vehicle length {median_length:.2f} looks like {unit}; expected feet ({lo}-{hi} ft)",
            field="v_Length",
        )
    vid = raw["Vehicle_ID"].to_numpy()
    same = vid[1:] == vid[:-1]
    moving = same & (np.diff(raw["Frame_ID"].to_numpy()) == 1)
    path_speed = np.abs(np.diff(raw["Local_Y"].to_numpy()))[moving] * 10.0
    reported = np.abs(speed[1:][moving])
    if path_speed.size > 100 and np.median(reported) > 1.0:
        ratio = float(np.median(path_speed) / np.median(reported))
        lo, hi = SPEED_POSITION_RATIO
        if not lo <= ratio <= hi:
            raise DataFormatError(
                path,
                f"speeds disagree with positions: median Local_Y change gives {np.median(path_speed):.2f}/s but median "
                f"v_Vel is {np.median(reported):.2f} (ratio {ratio:.2f}); expected both in feet per second",
                field="v_Vel",
            )


def read_ngsim_raw(path: str | os.PathLike) -> pd.DataFrame:
    """Read and check one NGSIM file; returns NGSIM columns in NGSIM units sorted by vehicle, frame."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such NGSIM file")
    if path.stat().st_size == 0:
        raise DataFormatError(path, "the file is empty; expected NGSIM trajectory rows")
    check_text(path)
    csv = _is_csv(path)
    raw, header_lines = _read_csv(path) if csv else _read_whitespace(path)
    if len(raw) == 0:
        raise DataFormatError(path, "no data rows; expected NGSIM trajectory rows")
    return _check_values(path, raw, header_lines, sorted_input=not csv)


def ngsim_to_tracks(raw: pd.DataFrame, recording: int, max_lane: int | None = None) -> pd.DataFrame:
    """Convert checked NGSIM columns (feet) to the SI track table."""
    lane = raw["Lane_ID"].to_numpy().astype(np.int16)
    if max_lane is not None:
        lane = np.minimum(lane, max_lane)
    automation = raw[AUTOMATION_COLUMN].to_numpy() if AUTOMATION_COLUMN in raw else np.zeros(len(raw))
    frame = pd.DataFrame(
        {
            "recording": np.full(len(raw), recording),
            "vehicle_id": raw["Vehicle_ID"].to_numpy(),
            "frame": raw["Frame_ID"].to_numpy(),
            "x": raw["Local_X"].to_numpy() * METRES_PER_FOOT,
            "y": raw["Local_Y"].to_numpy() * METRES_PER_FOOT,
            "speed": raw["v_Vel"].to_numpy() * METRES_PER_FOOT,
            "accel": raw["v_Acc"].to_numpy() * METRES_PER_FOOT,
            "lane": lane,
            "vehicle_class": raw["v_Class"].to_numpy(),
            "automation": automation,
            "length": raw["v_Length"].to_numpy() * METRES_PER_FOOT,
            "width": raw["v_Width"].to_numpy() * METRES_PER_FOOT,
        }
    )
    return as_track_table(frame)


@dataclass
class NGSIMSource:
    """NGSIM files as a track source; recording ids are 1, 2, ... in the order of ``paths``.

    ``max_lane`` caps lane ids (CS-LSTM merges US-101's lanes >= 6 into lane 6).
    """

    paths: Sequence[str] | str
    max_lane: int | None = None
    name: str = "ngsim"

    def files(self) -> list[Path]:
        """``paths`` as files; one path given as a string (``dataset.paths=a.txt``) is one file."""
        paths = [self.paths] if isinstance(self.paths, (str, os.PathLike)) else self.paths
        if isinstance(paths, Mapping) or not all(isinstance(p, (str, os.PathLike)) for p in paths):
            raise ValueError(f"dataset.paths: expected a file or a list of files, got {self.paths!r}")
        files = [Path(p) for p in paths]
        if not files:
            raise ValueError("dataset.paths is empty: name at least one NGSIM trajectory file")
        for f in files:
            if not f.is_file():
                raise FileNotFoundError(f"{f}: no such NGSIM file (dataset.paths)")
        return files

    def read(self) -> pd.DataFrame:
        tables = [
            ngsim_to_tracks(read_ngsim_raw(f), recording=i, max_lane=self.max_lane)
            for i, f in enumerate(self.files(), start=1)
        ]
        return as_track_table(pd.concat(tables, ignore_index=True))
