import os

import pytest

os.environ.setdefault("GAVA_LAB_HOME", os.path.join(os.path.dirname(__file__), "..", ".pytest_home"))
# The suite runs at one thread whatever the machine: this process and every process it starts
# (CLI runs, DDP workers, notebooks). Floating-point results of training depend on the thread
# count, and the exact-equality tests of resume and determinism compare two processes.
TEST_THREADS = 1
for _variable in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = str(TEST_THREADS)

from helpers import TINY, TINY_GAVA, run_cli  # noqa: E402 (after the thread settings)


@pytest.fixture()
def cfg_train(tmp_path):
    """``cfg_train(*overrides)``: ``gava-lab train``'s config on the tiny run (conf/debug/tiny.yaml)
    writing into ``tmp_path`` (lightning-hydra-template's fixture, as a factory)."""
    from gava_lab.config import compose

    return lambda *overrides: compose("train", [*TINY, f"paths.root_dir={tmp_path}",
                                                f"paths.output_dir={tmp_path / 'run'}", *overrides])


@pytest.fixture()
def cfg_eval(tmp_path):
    """``cfg_eval(*overrides)``: ``gava-lab eval``'s config on the tiny run, writing into ``tmp_path``."""
    from gava_lab.config import compose

    return lambda *overrides: compose("eval", [f"paths.root_dir={tmp_path}", f"paths.output_dir={tmp_path / 'eval'}",
                                               *overrides])


@pytest.fixture()
def ngsim_frame():
    from gava_lab.data.synthetic import synthetic_ngsim

    return synthetic_ngsim(n_vehicles=60, track_frames=200, seed=3)


@pytest.fixture()
def ngsim_txt(tmp_path, ngsim_frame):
    from gava_lab.data.synthetic import write_ngsim_txt

    path = tmp_path / "trajectories-synthetic.txt"
    write_ngsim_txt(ngsim_frame, path)
    return path


@pytest.fixture(autouse=True, scope="session")
def _single_torch_thread():
    """Tiny test tensors run fastest, and reproducibly, on one thread (2-core CI machines)."""
    import torch

    torch.set_num_threads(TEST_THREADS)


@pytest.fixture(scope="session")
def tiny_gava_pair(tmp_path_factory):
    """``logs/`` of a tiny multirun of GAVA (table1_gava) and GAVA (-VM) (table2_no_vm), seed 1,
    on the tiny simulation (the scene explorer's tests)."""
    home = tmp_path_factory.mktemp("gava_pair")
    run_cli("train", "-m", "experiment=table1_gava,table2_no_vm", "seed=1", f"paths.root_dir={home}", *TINY_GAVA,
            check=True)
    return home / "logs"
