"""Write the corpus of malformed inputs in this folder and its manifest ``cases.json``.

    python tests/data/bad/make_corpus.py

Each case is a small valid file of one source (NGSIM text, NGSIM CSV export, highD, peer
``.mat``), made from generated traffic, with one defect of the kind a hostile tester tried
(issue 14). ``cases.json`` holds, per case: the source, the dataset config to read it with
(paths relative to this folder), and what the error must say (a regex, the line and field it
must name where the defect has them, and ``path``, the file it must name where several are
read). ``tests/test_bad_inputs.py`` runs every case. The output is deterministic but for the
``.mat`` headers' timestamps; rerun this script after changing it and commit what it writes.
``sweeps/`` is not written here: hand-written sweep files, each refused before its first trial
with the error its first line gives (``# refused: <regex>``; ``tests/test_sweep.py``).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import scipy.io

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2] / "src"))

from gava_lab.data.mat_export import export_mat  # noqa: E402
from gava_lab.data.ngsim_format import NGSIM_COLUMNS, NGSIM_CSV_EXTRA_COLUMNS  # noqa: E402
from gava_lab.data.preprocess import build_store  # noqa: E402
from gava_lab.data.readers.mat import SPLIT_FILE_NAMES  # noqa: E402
from gava_lab.data.readers.ngsim import ngsim_to_tracks  # noqa: E402
from gava_lab.data.synthetic import synthetic_ngsim, write_highd_recording, write_ngsim_txt  # noqa: E402

CASES: list[dict] = []


def case(name, source, dataset, message, line=None, field=None):
    CASES.append({"name": name, "source": source, "dataset": dataset, "message": message, "line": line,
                  "field": field})


def ngsim_base() -> pd.DataFrame:
    return synthetic_ngsim(n_vehicles=4, track_frames=40, seed=1, lane_change_share=0.0)


def text_lines(frame: pd.DataFrame) -> list[str]:
    tmp = HERE / ".tmp.txt"
    write_ngsim_txt(frame, tmp)
    lines = tmp.read_text().splitlines(keepends=True)
    tmp.unlink()
    return lines


def set_field(line: str, column: str, value: str, columns=tuple(NGSIM_COLUMNS) + ("Automation_Type",)) -> str:
    fields = line.split()
    fields[columns.index(column)] = value
    return " ".join(fields) + "\n"


def ngsim_text_cases(out: Path) -> None:
    base = ngsim_base()
    lines = text_lines(base)

    def write(name, content, message, line=None, field=None, binary=False):
        path = out / f"{name}.txt"
        path.write_bytes(content) if binary else path.write_text("".join(content))
        case(name, "ngsim", {"name": "ngsim", "paths": [f"ngsim/{path.name}"]}, message, line, field)

    def edit(name, row, column, value, message, field=None):
        changed = list(lines)
        changed[row - 1] = set_field(changed[row - 1], column, value)
        write(name, changed, message, row, field or column)

    edit("lane_99999", 5, "Lane_ID", "99999", r"expected an integer 1\.\.30, found 99999")
    edit("lane_40000", 6, "Lane_ID", "40000", r"expected an integer 1\.\.30, found 40000")
    edit("lane_1e12", 7, "Lane_ID", "1e12", r"expected an integer 1\.\.30, found 1000000000000")
    edit("vehicle_id_1e19", 9, "Vehicle_ID", "1e19", r"expected an integer 1\.\.2147483647")
    edit("class_300", 11, "v_Class", "300", r"expected an integer 0\.\.3, found 300")
    edit("automation_5", 12, "Automation_Type", "5", r"expected 0 \(human\), 1 \(ACC\) or 2 \(CACC\)")
    edit("negative_vehicle", 13, "Vehicle_ID", "-3", r"expected a positive integer, found -3")
    last_of_vehicle_1 = int(np.flatnonzero(base["Vehicle_ID"].to_numpy() == 1)[-1]) + 1
    frame = int(base["Frame_ID"].iloc[last_of_vehicle_1 - 1])
    edit("frame_typo_last_row", last_of_vehicle_1, "Frame_ID", str(frame + 10_000_000),
         r"comes 10000001 frames after .* more than the recording spans")
    edit("frame_typo_mid_track", 20, "Frame_ID", str(int(base["Frame_ID"].iloc[19]) + 10_000_000),
         r"frames out of order for vehicle 1")
    # the mid-track typo is reported at the next row, which now goes back in time
    CASES[-1]["line"] = 21
    edit("local_y_1e30", 30, "Local_Y", "1e30", r"Local_Y 1e\+30 ft at frame .* implausibly far")
    edit("local_x_1e6", 31, "Local_X", "1000000", r"Local_X 1e\+06 ft lies outside any road")
    first_of_vehicle_2 = int(np.flatnonzero(base["Vehicle_ID"].to_numpy() == 2)[0]) + 1
    y = float(base["Local_Y"].iloc[first_of_vehicle_2 - 1])
    edit("local_y_first_row_off", first_of_vehicle_2, "Local_Y", f"{y + 5000:.3f}", r"implausibly far")
    edit("not_a_number", 4, "v_Vel", "fast", r"expected a number, found 'fast'")
    edit("nan_position", 8, "Local_X", "nan", r"expected a finite number, found nan")

    dup = list(lines)
    dup.insert(3, dup[2])
    write("duplicate_row", dup, r"duplicate row for vehicle 1 at frame", 4, "Frame_ID")
    ragged = [" ".join(l.split()[:18]) + "\n" for l in lines]  # the 18-column public layout
    ragged[5] = lines[5]  # ...with 19 columns on one later line
    write("19_columns_on_line_6", ragged, r"expected 18 columns, found 19", 6)
    first_wide = list(ragged)
    first_wide[0] = lines[0]  # 19 columns on the first line of an 18-column file: line 1 is the odd one
    first_wide[5] = " ".join(lines[5].split()[:18]) + "\n"
    write("19_columns_on_line_1", first_wide, r"expected 18 columns, found 19", 1)
    short = list(lines)
    short[7] = " ".join(short[7].split()[:10]) + "\n"
    write("short_line", short, r"expected 19 columns, found 10", 8)
    truncated = "".join(lines)[: len("".join(lines[:15])) + 40]
    write("truncated_last_line", [truncated], r"found \d+ \(the file looks truncated\)", 16)
    write("empty", [], r"the file is empty")
    text = "".join(lines)
    write("utf16_with_bom", text.encode("utf-16"), r"the file is UTF-16 text", binary=True)
    write("utf16_without_bom", text.encode("utf-16-le"), r"looks like UTF-16 text", binary=True)
    rng = np.random.default_rng(0)
    write("binary_garbage", rng.integers(0, 256, 4000, dtype=np.uint8).tobytes(), r"binary data", binary=True)
    latin = "".join(lines[:9]) + set_field(lines[9], "Local_X", "\xff\xfe") + "".join(lines[10:])
    write("invalid_utf8_line_10", latin.encode("latin-1"), r"not ASCII/UTF-8 text: byte ff at column \d+ is not UTF-8",
          binary=True)
    CASES[-1]["line"] = 10
    short_tracks = ngsim_base().groupby("Vehicle_ID").head(25)
    write("tracks_too_short_for_samples", text_lines(short_tracks),
          r"no train / val / test samples \(0 train, 0 val, 0 test from 4 vehicles; a sample needs a track of at "
          r"least 32 frames")


CSV_EXTRA = {"O_Zone": "", "D_Zone": "", "Int_ID": 0, "Section_ID": 0, "Direction": 2, "Movement": 1,
             "Location": "us-101"}


def ngsim_csv_cases(out: Path) -> None:
    base = ngsim_base()[list(NGSIM_COLUMNS)]
    table = base.assign(**CSV_EXTRA).sample(frac=1.0, random_state=0).reset_index(drop=True)  # export: unsorted
    assert list(CSV_EXTRA) == list(NGSIM_CSV_EXTRA_COLUMNS)

    def write(name, frame_or_text, message, line=None, field=None, binary=False):
        path = out / f"{name}.csv"
        if isinstance(frame_or_text, pd.DataFrame):
            frame_or_text.to_csv(path, index=False)
        elif binary:
            path.write_bytes(frame_or_text)
        else:
            path.write_text(frame_or_text)
        case(name, "ngsim_csv", {"name": "ngsim", "paths": [f"ngsim_csv/{path.name}"]}, message, line, field)

    two = table.copy()
    two.loc[len(two) // 2:, "Location"] = "i-80"
    two.loc[len(two) // 2:, "Vehicle_ID"] += 1000  # distinct ids: nothing else would notice
    write("two_locations", two, r"holds 2 recordings \('us-101' \(\d+ rows\), 'i-80' \(\d+ rows\)\); expected one "
          r"location per file", len(two) // 2 + 2, "Location")
    typo = table.copy()
    typo.loc[17, "Frame_ID"] += 10_000_000
    write("frame_typo", typo, r"comes \d+ frames after its frame \d+ \(line \d+\), more than the recording spans", 19,
          "Frame_ID")
    lane = table.copy()
    lane.loc[5, "Lane_ID"] = 40000
    write("lane_40000", lane, r"expected an integer 1\.\.30, found 40000", 7, "Lane_ID")
    y = table.copy()
    y["Local_Y"] = y["Local_Y"].astype(object)
    y.loc[9, "Local_Y"] = "12o.5"
    write("not_a_number", y, r"expected a number, found '12o.5'", 11, "Local_Y")
    far = table.copy()
    far.loc[3, "Local_Y"] = 1e30
    write("local_y_1e30", far, r"Local_Y 1e\+30 ft .* implausibly far", 5, "Local_Y")
    text = table.to_csv(index=False).splitlines(keepends=True)
    text[4] = text[4].rstrip("\n") + ",7\n"
    write("extra_field_on_line_5", "".join(text), r"expected 25 comma-separated fields as in the header, found 26", 5)
    missing = table.drop(columns=["v_Vel"])
    write("missing_column", missing, r"missing columns \['v_Vel'\] in the header", 1)
    write("utf16", table.to_csv(index=False).encode("utf-16"), r"the file is UTF-16 text", binary=True)
    write("comment_line_first", "# NGSIM US-101 export, 2005-06-15\n" + table.to_csv(index=False),
          r"line 1 is not a header: it names none of the NGSIM columns \(found '# NGSIM US-101 export", 1)


def highd_tracks(n: int = 3, frames: int = 100) -> pd.DataFrame:
    rows = []
    for vid in range(1, n + 1):
        f = np.arange(1, frames + 1)
        speed = 25.0 + vid
        x = 10.0 * vid + speed * f / 25.0
        rows.append(pd.DataFrame({
            "frame": f, "id": vid, "x": x, "y": 16.0 + 3.75 * (vid % 3) + 1.0, "width": 4.5, "height": 1.8,
            "xVelocity": speed, "yVelocity": 0.0, "xAcceleration": 0.0, "yAcceleration": 0.0,
            "laneId": 6 + vid % 3,
        }))
    return pd.concat(rows, ignore_index=True)


def highd_cases(out: Path) -> None:
    upper, lower = [2.0, 5.75, 9.5, 13.25], [16.0, 19.75, 23.5, 27.25]
    tracks = highd_tracks()

    def recording(name, edit_tracks=None, edit_file=None, message="", line=None, field=None, which="tracks"):
        folder = out / name
        shutil.rmtree(folder, ignore_errors=True)
        t = tracks.copy()
        if edit_tracks is not None:
            edit_tracks(t)
        files = write_highd_recording(folder, 1, t, {i: "Car" for i in t["id"].unique()}, upper, lower)
        path = {"tracks": files.tracks, "meta": files.recording_meta, "tracksMeta": files.tracks_meta}[which]
        if edit_file is not None:
            edit_file(path)
        case(name, "highd", {"name": "highd", "paths": [f"highd/{name}"]}, message, line, field)

    def at(row, column, value):
        def edit(t):
            t[column] = t[column].astype(object if isinstance(value, str) else t[column].dtype)
            t.loc[row - 2, column] = value
        return edit

    recording("x_1e6", at(20, "x", 1e6), message=r"x 1e\+06 m at frame .* implausibly far", line=20, field="x")
    recording("y_1e30", at(30, "y", 1e30), message=r"y 1e\+30 m lies off the road", line=30, field="y")
    recording("lane_99999", at(12, "laneId", 99999), message=r"expected an integer 0\.\.60, found 99999", line=12,
              field="laneId")
    recording("frame_typo", at(40, "frame", 10_000_040), message=r"frames must be consecutive", line=40,
              field="frame")

    def ragged(path):
        lines = path.read_text().splitlines(keepends=True)
        lines[8] = lines[8].rstrip("\n") + ",0\n"
        path.write_text("".join(lines))

    recording("extra_field_on_line_9", edit_file=ragged, message=r"expected 25 comma-separated fields", line=9)
    recording("tracks_binary", edit_file=lambda p: p.write_bytes(bytes(range(256)) * 8), message=r"binary data")
    recording("meta_utf16", edit_file=lambda p: p.write_bytes(p.read_text().encode("utf-16")),
              message=r"the file is UTF-16 text", which="meta")

    def word(path):
        lines = path.read_text().splitlines(keepends=True)
        fields = lines[5].split(",")
        fields[2] = "far"
        lines[5] = ",".join(fields)
        path.write_text("".join(lines))

    recording("not_a_number", edit_file=word, message=r"expected a number, found 'far'", line=6, field="x")


def mat_cases(out: Path) -> None:
    raw = synthetic_ngsim(n_vehicles=8, track_frames=45, seed=4)
    store = build_store(ngsim_to_tracks(raw, recording=1), progress=False)
    clean = out / ".clean"
    export_mat(store, clean, "cslstm")
    train = scipy.io.loadmat(str(clean / "TrainSet.mat"))

    def write(name, traj, tracks, message, line=None, field=None, raw_bytes=None):
        path = out / f"{name}.mat"
        if raw_bytes is not None:
            path.write_bytes(raw_bytes)
        else:
            scipy.io.savemat(str(path), {"traj": traj, "tracks": tracks}, format="5", oned_as="column")
        case(name, "mat", {"name": "mat", "paths": {"train": f"mat/{path.name}"}}, message, line, field)

    traj, tracks = train["traj"], train["tracks"]
    write("duplicate_traj_row", np.insert(traj, 4, traj[2], axis=0), tracks,
          r"duplicate sample of vehicle .* \(also row 3\)", 5, "traj")
    big = traj.copy()
    big[1, 8 + 12] = 1e19
    write("grid_id_1e19", big, tracks, r"expected a vehicle id up to 2147483647, found 1e\+19", 2,
          "traj column 21 (grid vehicle id)")
    lane = traj.copy()
    lane[3, 5] = 40000
    write("lane_40000", lane, tracks, r"expected a lane id 0\.\.30, found 40000", 4, "traj column 6 (lane)")
    nan = traj.copy()
    nan[2, 4] = np.nan
    write("nan_in_traj", nan, tracks, r"expected finite numbers, found nan", 3, "traj column 5")
    vid = int(traj[0, 1])
    typo = tracks.copy()
    cell = typo[0, vid - 1].copy()
    cell[0, -1] += 10_000_000
    typo[0, vid - 1] = cell
    write("track_frame_typo", traj, typo, r"more than the file's tracks span", None, f"tracks{{1,{vid}}}")
    far = tracks.copy()
    cell = far[0, vid - 1].copy()
    cell[2, 5] = 1e30
    far[0, vid - 1] = cell
    write("track_y_1e30", traj, far, r"y 1e\+30 at frame .* implausibly far", None, f"tracks{{1,{vid}}}")
    write("wrong_width", traj[:, :45], tracks, r"unknown layout: traj has 45 columns", None, "traj")
    path = out / "no_tracks.mat"
    scipy.io.savemat(str(path), {"traj": traj}, format="5")
    case("no_tracks", "mat", {"name": "mat", "paths": {"train": "mat/no_tracks.mat"}},
         r"missing variable 'tracks'", None, "tracks")
    write("garbage", None, None, r"not a MATLAB \.mat file", raw_bytes=bytes(np.random.default_rng(1).integers(
        0, 256, 3000, dtype=np.uint8)))
    v73 = out / ".v73.mat"
    with h5py.File(v73, "w", userblock_size=512) as f:
        f.create_dataset("traj", data=traj.T)
        f.create_dataset("pad", data=np.zeros((60, 60)))
    data = v73.read_bytes()
    v73.unlink()
    write("truncated_v73", None, None, r"truncated or corrupt MATLAB v7.3 \(HDF5\) file", raw_bytes=data[: len(data) // 3])
    # a set with samples in every split (the store above has no val samples), and its STDAN twin
    shutil.rmtree(clean)
    store = build_store(ngsim_to_tracks(synthetic_ngsim(n_vehicles=20, track_frames=45, seed=4), recording=1),
                        progress=False)
    assert all(n > 0 for n in store.meta["summary"]["samples"].values())
    export_mat(store, clean, "cslstm")
    odd = out / ".stdan"
    export_mat(store, odd, "stdan")

    def split_set(name, files, message, path_of=None):
        folder = out / name
        folder.mkdir()
        for split, source in files.items():
            shutil.copy(source, folder / f"{SPLIT_FILE_NAMES[split]}.mat")
        paths = {split: f"mat/{name}/{SPLIT_FILE_NAMES[split]}.mat" for split in files}
        case(name, "mat", {"name": "mat", "paths": paths}, message)
        if path_of is not None:
            CASES[-1]["path"] = paths[path_of]

    set_of = {split: clean / f"{SPLIT_FILE_NAMES[split]}.mat" for split in SPLIT_FILE_NAMES}
    split_set("missing_valset", {"train": set_of["train"], "test": set_of["test"]},
              r"no val samples \(\d+ train, 0 val, \d+ test\): no ValSet\.mat given; expected a file for each")
    split_set("missing_testset", {"train": set_of["train"], "val": set_of["val"]},
              r"no test samples \(\d+ train, \d+ val, 0 test\): no TestSet\.mat given")
    split_set("only_trainset", {"train": set_of["train"]},
              r"no val / test samples \(\d+ train, 0 val, 0 test\): no ValSet\.mat or TestSet\.mat given")
    split_set("valset_odd_layout", {"train": set_of["train"], "val": odd / "ValSet.mat", "test": set_of["test"]},
              r"is in the stdan layout, unlike the other split files", path_of="val")
    shutil.rmtree(clean)
    shutil.rmtree(odd)


def main() -> None:
    for source, make in (("ngsim", ngsim_text_cases), ("ngsim_csv", ngsim_csv_cases), ("highd", highd_cases),
                         ("mat", mat_cases)):
        folder = HERE / source
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        make(folder)
    (HERE / "cases.json").write_text(json.dumps(CASES, indent=1) + "\n")
    print(f"{len(CASES)} cases written to {HERE}")


if __name__ == "__main__":
    main()
