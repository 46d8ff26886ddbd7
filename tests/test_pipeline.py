"""Cache of the sample store: keyed by inputs and settings, atomic, reused."""

import numpy as np
import pytest
from omegaconf import OmegaConf

from gava_lab.data import store as store_module
from gava_lab.data.errors import DataFormatError
from gava_lab.data.pipeline import prepare_store
from gava_lab.data.store import SampleStore


def config(tmp_path, paths, **preprocessing):
    return OmegaConf.create(
        {
            "paths": {"data_dir": str(tmp_path / "data")},
            "dataset": {"_target_": "gava_lab.data.readers.ngsim.NGSIMSource", "name": "ngsim",
                        "paths": [str(p) for p in paths], "max_lane": None},
            "preprocessing": preprocessing,
        }
    )


def test_cache_reused_and_rebuilt_on_change(tmp_path, ngsim_txt):
    first = prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    assert SampleStore.load(first).meta["inputs"][0]["file"] == ngsim_txt.name
    stamp = (first / "sample_grid.npy").stat().st_mtime_ns
    assert prepare_store(config(tmp_path, [ngsim_txt]), progress=False) == first
    assert (first / "sample_grid.npy").stat().st_mtime_ns == stamp, "a valid cache is not rebuilt"
    other_settings = prepare_store(config(tmp_path, [ngsim_txt], braking_ratio=0.7), progress=False)
    assert other_settings != first
    lines = ngsim_txt.read_text().splitlines(keepends=True)
    ngsim_txt.write_text("".join(lines[:-1]))  # other raw input
    assert prepare_store(config(tmp_path, [ngsim_txt]), progress=False) not in (first, other_settings)
    cfg = config(tmp_path, [ngsim_txt])
    cfg.dataset.max_lane = 3  # other reader settings
    assert prepare_store(cfg, progress=False) not in (first, other_settings)


def test_interrupted_write_leaves_nothing(tmp_path, ngsim_txt, monkeypatch):
    calls = {"n": 0}
    real_save = np.save

    def failing_save(path, arr):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt("killed mid-write")
        real_save(path, arr)

    monkeypatch.setattr(store_module.np, "save", failing_save)
    with pytest.raises(KeyboardInterrupt):
        prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    cache = tmp_path / "data" / "cache"
    assert [p.name for p in cache.iterdir() if not p.name.endswith(".lock")] == []
    monkeypatch.setattr(store_module.np, "save", real_save)
    store_dir = prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    assert SampleStore.load(store_dir).num_samples > 0


def test_bad_input_leaves_no_cache(tmp_path, ngsim_txt):
    lines = ngsim_txt.read_text().splitlines(keepends=True)
    lines.insert(3, lines[2])
    ngsim_txt.write_text("".join(lines))
    with pytest.raises(DataFormatError, match="duplicate row"):
        prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    cache = tmp_path / "data" / "cache"
    assert [p.name for p in cache.iterdir() if not p.name.endswith(".lock")] == []


def cache_entries(tmp_path):
    return sorted(p.name for p in (tmp_path / "data" / "cache").iterdir())


def test_incomplete_store_is_rebuilt_not_used(tmp_path, ngsim_txt):
    store_dir = prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    expected = SampleStore.load(store_dir).num_samples
    (store_dir / "sample_frame.npy").unlink()  # as a kill while the old store was deleted left it
    with pytest.raises(FileNotFoundError, match="not a complete sample store.*sample_frame.npy is missing"):
        SampleStore.load(store_dir)
    assert prepare_store(config(tmp_path, [ngsim_txt]), progress=False) == store_dir
    assert SampleStore.load(store_dir).num_samples == expected
    (store_dir / store_module.COMPLETE_FILE).unlink()  # marker missing: never trusted
    assert store_module.incomplete_reason(store_dir).startswith("no complete.json")
    prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    assert store_module.incomplete_reason(store_dir) is None
    np.save(store_dir / "pos.npy", np.zeros((3, 2)))  # an array that disagrees with the marker
    assert "pos.npy holds" in store_module.incomplete_reason(store_dir)


def test_force_rebuild_swaps_and_a_failed_swap_keeps_the_old_store(tmp_path, ngsim_txt, monkeypatch):
    cfg = config(tmp_path, [ngsim_txt])
    store_dir = prepare_store(cfg, progress=False)
    before = (store_dir / "pos.npy").stat().st_ino
    assert prepare_store(cfg, force=True, progress=False) == store_dir
    assert (store_dir / "pos.npy").stat().st_ino != before
    assert cache_entries(tmp_path) == sorted([store_dir.name, f".{store_dir.name}.lock"])

    real_replace = store_module.os.replace

    def failing_replace(src, dst):
        if ".tmp-" in str(src) and "old-" not in str(src):
            raise KeyboardInterrupt("killed between the renames")
        real_replace(src, dst)

    monkeypatch.setattr(store_module.os, "replace", failing_replace)
    with pytest.raises(KeyboardInterrupt):
        prepare_store(cfg, force=True, progress=False)
    assert store_module.incomplete_reason(store_dir) is None
    assert cache_entries(tmp_path) == sorted([store_dir.name, f".{store_dir.name}.lock"])


def test_leftovers_of_killed_runs_are_cleaned(tmp_path, ngsim_txt):
    cache = tmp_path / "data" / "cache"
    cache.mkdir(parents=True)
    (cache / ".ngsim-0123456789abcdef.tmp-deadbeef").mkdir()
    (cache / ".ngsim-0123456789abcdef.tmp-deadbeef" / "pos.npy").write_bytes(b"half")
    (cache / ".ngsim-fedcba9876543210.lock").touch()  # a failed run's lock, no store
    busy = cache / ".ngsim-busy.tmp-cafecafe"
    busy.mkdir()
    from filelock import FileLock

    with FileLock(str(cache / ".ngsim-busy.lock")):  # another process building: left alone
        store_dir = prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    assert cache_entries(tmp_path) == sorted([store_dir.name, f".{store_dir.name}.lock", busy.name,
                                               ".ngsim-busy.lock"])
    prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    assert cache_entries(tmp_path) == sorted([store_dir.name, f".{store_dir.name}.lock"])


def test_kill_during_write_leaves_no_trusted_store(tmp_path, ngsim_txt):
    """SIGKILL (not an exception) while the arrays are written: the next run cleans and rebuilds."""
    import os
    import signal
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(f"""
        import sys, time
        import numpy as np
        from omegaconf import OmegaConf
        from gava_lab.data import store as store_module
        from gava_lab.data.pipeline import prepare_store
        real_save, calls = np.save, []
        def slow_save(path, arr):
            calls.append(path)
            real_save(path, arr)
            if len(calls) == 5:
                print("writing", flush=True)
                time.sleep(60)
        store_module.np.save = slow_save
        cfg = OmegaConf.create({OmegaConf.to_container(config(tmp_path, [ngsim_txt]))!r})
        prepare_store(cfg, force=True, progress=False)
    """)
    first = prepare_store(config(tmp_path, [ngsim_txt]), progress=False)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    try:
        assert proc.stdout.readline().strip() == "writing"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert any(".tmp-" in name for name in cache_entries(tmp_path))
    assert store_module.incomplete_reason(first) is None  # force builds beside: the old store stands
    assert prepare_store(config(tmp_path, [ngsim_txt]), progress=False) == first
    assert cache_entries(tmp_path) == sorted([first.name, f".{first.name}.lock"])


def test_store_without_train_val_or_test_samples_is_refused(tmp_path, ngsim_frame):
    from gava_lab.data.synthetic import write_ngsim_txt

    short = ngsim_frame[ngsim_frame.groupby("Vehicle_ID").cumcount() < 25]  # 2.5 s tracks: no sample
    path = tmp_path / "short.txt"
    write_ngsim_txt(short, path)
    with pytest.raises(DataFormatError, match=r"short.txt: no train / val / test samples \(0 train, 0 val, 0 test"):
        prepare_store(config(tmp_path, [path]), progress=False)
    assert cache_entries(tmp_path) == []
