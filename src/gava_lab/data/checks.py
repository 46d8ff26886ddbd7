"""Plausibility checks shared by the readers: text encoding, ragged lines, frame continuity and
single-row position outliers.

Each check returns where the problem is (an index or a line) and leaves the wording of the
:class:`~gava_lab.data.errors.DataFormatError` to the reader, which knows the file's layout.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from gava_lab.data.errors import DataFormatError

SNIFF_BYTES = 1 << 16
# Largest ids and frames any source may hold: they fit int32, so no cast of them can wrap.
MAX_ID = 2**31 - 1
# Lane ids count lanes of one carriageway from the median: no road has more than this.
MAX_LANE_ID = 30
# A frame jump inside a track is refused when larger than the recording's span (or this floor:
# tiny files have tiny spans), measured between the 0.1 % and 99.9 % quantiles of all its
# frames, so that a few typo rows do not widen it.
MIN_FRAME_SPAN = 100


def check_text(path: str | os.PathLike) -> None:
    """Refuse files that are not plain ASCII/UTF-8 text: UTF-16/32 (with or without a byte order
    mark) and binary data are named as such, with the byte where they were recognised."""
    path = Path(path)
    with open(path, "rb") as fh:
        head = fh.read(SNIFF_BYTES)
    for bom, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
                      (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16")):
        if head.startswith(bom):
            raise DataFormatError(path, f"the file is {name} text (byte order mark {bom.hex(' ')}); expected ASCII "
                                  "or UTF-8: convert it, e.g. iconv -f " + name + " -t UTF-8")
    nul = head.find(b"\x00")
    if nul >= 0:
        pairs = head[: len(head) // 2 * 2]
        if pairs and (pairs[1::2].count(0) > 0.4 * len(pairs) // 2 or pairs[0::2].count(0) > 0.4 * len(pairs) // 2):
            raise DataFormatError(path, "the file looks like UTF-16 text without a byte order mark (every other byte "
                                  "is 0); expected ASCII or UTF-8: convert it, e.g. iconv -f UTF-16LE -t UTF-8")
        raise DataFormatError(path, f"binary data (a NUL byte at byte {nul}); expected a text file",
                              row=head[:nul].count(b"\n") + 1)
    control = sum(head.count(bytes([c])) for c in (*range(1, 9), *range(14, 32)))
    if head and control > 0.01 * len(head):
        raise DataFormatError(path, f"binary data ({control} control bytes in the first {len(head)}); "
                              "expected a text file")


def undecodable_line(path: str | os.PathLike) -> tuple[int, str] | None:
    """The first line (1-based) that is not valid UTF-8, with the reason; None if all are."""
    with open(path, "rb") as fh:
        for lineno, line in enumerate(fh, start=1):
            try:
                line.decode("utf-8")
            except UnicodeDecodeError as err:
                return lineno, f"byte {line[err.start:err.start + 1].hex()} at column {err.start + 1} is not UTF-8"
    return None


def ragged_csv_line(path: str | os.PathLike, delimiter: str = ",") -> tuple[int, int, int] | None:
    """The first line whose field count differs from the header's: (line, found, expected)."""
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        rows = csv.reader(fh, delimiter=delimiter)
        header = next(rows, None)
        if header is None:
            return None
        for row in rows:
            if row and len(row) != len(header):
                return rows.line_num, len(row), len(header)
    return None


def field_count_line(path: str | os.PathLike, delimiter: bytes = b",", chunk: int = 1 << 26) -> tuple[int, int, int] | None:
    """The first line whose number of ``delimiter`` bytes differs from the header's, as (line,
    fields found, fields expected); for files without quoted fields (highD). Vectorised: reads
    ``chunk`` bytes at a time, so it costs about a second per GB."""
    expected = None
    lineno = 0
    tail = b""
    with open(path, "rb") as fh:
        while True:
            block = fh.read(chunk)
            data = tail + block
            if not block:
                if data.strip():
                    data += b"\n"
                else:
                    break
            cut = data.rfind(b"\n") + 1
            if cut == 0:
                tail = data
                continue
            body, tail = data[:cut], data[cut:]
            buf = np.frombuffer(body, dtype=np.uint8)
            ends = np.flatnonzero(buf == 10)
            starts = np.r_[0, ends[:-1] + 1]
            counts = np.add.reduceat((buf == delimiter[0]).astype(np.uint8), starts, dtype=np.int64)
            blank = (ends - starts) <= 1  # empty lines (or a lone carriage return)
            counts[(ends == starts)] = 0
            if expected is None:
                expected = int(counts[0])
            bad = np.flatnonzero((counts != expected) & ~blank)
            if bad.size:
                i = int(bad[0])
                return lineno + i + 1, int(counts[i]) + 1, expected + 1
            lineno += ends.size
            if not block:
                break
    return None


def frame_span(frames: np.ndarray) -> int:
    """A recording's duration in frames, robust to a few typo rows: the range of the frames once
    the ``0.1 % + 1`` smallest and largest are left out (at least :data:`MIN_FRAME_SPAN`)."""
    n = frames.size
    k = int(0.001 * n) + 1
    if n <= 2 * k:
        return MIN_FRAME_SPAN
    ordered = np.partition(frames, (k, n - 1 - k))
    return max(int(ordered[n - 1 - k] - ordered[k]), MIN_FRAME_SPAN)


def first_frame_jump(vehicle: np.ndarray, frame: np.ndarray, span: int) -> int | None:
    """Index ``i`` of the first row, in arrays sorted by (vehicle, frame), whose frame lies more
    than ``span`` after the previous frame of the same vehicle."""
    jump = (vehicle[1:] == vehicle[:-1]) & (np.diff(frame) > span)
    hits = np.flatnonzero(jump)
    return int(hits[0]) + 1 if hits.size else None


def first_position_outlier(
    vehicle: np.ndarray, frame: np.ndarray, values: np.ndarray, max_rate: float, margin: float, rate_hz: float = 10.0
) -> tuple[int, int] | None:
    """A row whose value moves implausibly far from its track's neighbouring row.

    Arrays are sorted by (vehicle, frame); a step between rows ``i-1`` and ``i`` of one vehicle may
    change ``values`` by at most ``max_rate`` per second of frames plus ``margin``. Returns
    ``(outlier, neighbour)`` indices: the row that is off (the later row of the first bad step,
    or the earlier when that is the track's first row and the step after is plausible), and the
    row it was compared with.
    """
    same = vehicle[1:] == vehicle[:-1]
    with np.errstate(invalid="ignore", over="ignore"):
        allowed = max_rate * np.diff(frame) / rate_hz + margin
        bad = same & ~(np.abs(np.diff(values)) <= allowed)
    hits = np.flatnonzero(bad)
    if not hits.size:
        return None
    i = int(hits[0]) + 1  # the later row of the step
    first_of_track = i - 1 == 0 or vehicle[i - 2] != vehicle[i - 1]
    next_ok = i + 1 < values.size and vehicle[i + 1] == vehicle[i] and not bad[i]
    if first_of_track and next_ok:
        return i - 1, i
    return i, i - 1


def raise_outlier(path, hit: tuple[int, int], values: np.ndarray, frame: np.ndarray, vehicle: np.ndarray,
                  line_of, field: str, unit: str, max_rate: float, margin: float) -> None:
    """Raise the error for a :func:`first_position_outlier` hit (``line_of`` maps index to line)."""
    bad, other = hit
    raise DataFormatError(
        path,
        f"vehicle {vehicle[bad]}: {field} {values[bad]:.6g} {unit} at frame {frame[bad]} is implausibly far from "
        f"{values[other]:.6g} {unit} at frame {frame[other]} (line {line_of(other)}); expected a change of at most "
        f"{max_rate:g} {unit}/s plus {margin:g} {unit}",
        row=line_of(bad), field=field,
    )
