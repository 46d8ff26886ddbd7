"""NGSIM reader: both layouts, unit conversion, and a clear error for each kind of bad input."""

import numpy as np
import pytest

from gava_lab.data.errors import DataFormatError
from gava_lab.data.ngsim_format import AUTOMATION_COLUMN, METRES_PER_FOOT, NGSIM_COLUMNS
from gava_lab.data.readers.ngsim import NGSIMSource, read_ngsim_raw
from gava_lab.data.synthetic import write_ngsim_txt


def lines_of(path):
    return path.read_text().splitlines(keepends=True)


def test_reads_txt_and_converts_to_metres(ngsim_txt, ngsim_frame):
    tracks = NGSIMSource([str(ngsim_txt)]).read()
    assert len(tracks) == len(ngsim_frame)
    first = ngsim_frame.sort_values(["Vehicle_ID", "Frame_ID"]).iloc[0]
    assert tracks["y"].iloc[0] == pytest.approx(first["Local_Y"] * METRES_PER_FOOT, abs=1e-3)
    assert tracks["speed"].iloc[0] == pytest.approx(first["v_Vel"] * METRES_PER_FOOT, abs=1e-3)
    assert set(tracks["automation"].unique()) <= {0, 1, 2}
    assert (tracks["recording"] == 1).all()


def test_reads_18_column_txt_without_automation(tmp_path, ngsim_frame):
    path = tmp_path / "plain.txt"
    write_ngsim_txt(ngsim_frame[list(NGSIM_COLUMNS)], path)
    tracks = NGSIMSource([str(path)]).read()
    assert (tracks["automation"] == 0).all()


def test_reads_unsorted_csv_export_with_extra_columns(tmp_path, ngsim_frame):
    frame = ngsim_frame[list(NGSIM_COLUMNS)].sample(frac=1.0, random_state=0)
    frame = frame.rename(columns={"v_Length": "v_length"}).assign(Location="us-101", O_Zone=np.nan)
    path = tmp_path / "export.csv"
    frame.to_csv(path, index=False)
    raw = read_ngsim_raw(path)
    assert len(raw) == len(ngsim_frame)
    assert (np.diff(raw["Vehicle_ID"].to_numpy()) >= 0).all()


def test_max_lane_caps_lanes(ngsim_txt):
    tracks = NGSIMSource([str(ngsim_txt)], max_lane=3).read()
    assert tracks["lane"].max() == 3


def _corrupt(path, lineno, fn):
    lines = lines_of(path)
    lines[lineno - 1] = fn(lines[lineno - 1])
    path.write_text("".join(lines))


@pytest.mark.parametrize(
    "change, line, field, message",
    [
        (lambda l: " ".join(l.split()[:17]) + "\n", 5, None, "columns, found 17"),
        (lambda l: l.rstrip("\n") + " 7 8\n", 5, None, "found 21"),
        (lambda l: l.replace(l.split()[11], "fast", 1), 7, "v_Vel", "expected a number, found 'fast'"),
        (lambda l: " ".join(l.split()[:4] + ["nan"] + l.split()[5:]) + "\n", 9, "Local_X", "finite"),
        (lambda l: " ".join(l.split()[:5] + ["inf"] + l.split()[6:]) + "\n", 9, "Local_Y", "finite"),
        (lambda l: " ".join(l.split()[:13] + ["0"] + l.split()[14:]) + "\n", 4, "Lane_ID", "positive integer"),
        (lambda l: " ".join(l.split()[:18] + ["5"]) + "\n", 4, AUTOMATION_COLUMN, "0 (human)"),
    ],
)
def test_bad_field_names_file_line_and_field(ngsim_txt, change, line, field, message):
    _corrupt(ngsim_txt, line, change)
    with pytest.raises(DataFormatError) as err:
        read_ngsim_raw(ngsim_txt)
    text = str(err.value)
    assert str(ngsim_txt) in text and f"line {line}" in text and message in text
    if field:
        assert err.value.field == field


def test_duplicate_vehicle_frame(ngsim_txt):
    lines = lines_of(ngsim_txt)
    lines.insert(10, lines[9])
    ngsim_txt.write_text("".join(lines))
    with pytest.raises(DataFormatError, match=r"line 11, field Frame_ID: duplicate row for vehicle \d+ at frame"):
        read_ngsim_raw(ngsim_txt)


def test_frames_out_of_order(ngsim_txt):
    lines = lines_of(ngsim_txt)
    lines[20], lines[21] = lines[21], lines[20]
    ngsim_txt.write_text("".join(lines))
    with pytest.raises(DataFormatError, match=r"line 22, field Frame_ID: frames out of order"):
        read_ngsim_raw(ngsim_txt)


def test_truncated_file(ngsim_txt):
    data = ngsim_txt.read_bytes()
    ngsim_txt.write_bytes(data[: len(data) - 40])
    with pytest.raises(DataFormatError, match=r"columns, found \d+ \(the file looks truncated\)"):
        read_ngsim_raw(ngsim_txt)


def test_empty_file(tmp_path):
    path = tmp_path / "empty.txt"
    path.write_text("")
    with pytest.raises(DataFormatError, match="empty.txt: the file is empty"):
        read_ngsim_raw(path)


def test_metres_read_as_feet(tmp_path, ngsim_frame):
    metres = ngsim_frame.copy()
    for col in ("Local_X", "Local_Y", "v_Length", "v_Width", "v_Vel", "v_Acc"):
        metres[col] = metres[col] * METRES_PER_FOOT
    path = tmp_path / "metres.txt"
    write_ngsim_txt(metres, path)
    with pytest.raises(DataFormatError, match="field v_Length: median vehicle length .* looks like metres"):
        read_ngsim_raw(path)


def test_speeds_in_other_units_than_positions(tmp_path, ngsim_frame):
    mixed = ngsim_frame.assign(v_Vel=ngsim_frame["v_Vel"] * METRES_PER_FOOT)  # m/s with positions in feet
    path = tmp_path / "mixed.txt"
    write_ngsim_txt(mixed, path)
    with pytest.raises(DataFormatError, match="field v_Vel: speeds disagree with positions"):
        read_ngsim_raw(path)


def test_csv_missing_column(tmp_path, ngsim_frame):
    path = tmp_path / "export.csv"
    ngsim_frame.drop(columns=["Lane_ID"]).to_csv(path, index=False)
    with pytest.raises(DataFormatError, match=r"line 1: missing columns \['Lane_ID'\]"):
        read_ngsim_raw(path)


def test_csv_unknown_column(tmp_path, ngsim_frame):
    path = tmp_path / "export.csv"
    ngsim_frame.assign(Colour="red").to_csv(path, index=False)
    with pytest.raises(DataFormatError, match=r"unexpected columns \['Colour'\]"):
        read_ngsim_raw(path)


def test_csv_non_numeric(tmp_path, ngsim_frame):
    frame = ngsim_frame.astype({"Local_Y": object})
    frame.iloc[6, frame.columns.get_loc("Local_Y")] = "n/a"
    path = tmp_path / "export.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(DataFormatError, match=r"line 8, field Local_Y: expected a number, found 'n/a'"):
        read_ngsim_raw(path)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such NGSIM file"):
        NGSIMSource([str(tmp_path / "nope.txt")]).read()
