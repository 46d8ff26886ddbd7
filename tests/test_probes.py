"""gava-lab probe: each probe on tiny runs of GAVA and GAVA (-VM), the field groups and the V
permutation on synthetic scenes, and the paired vehicle bootstrap on known errors."""

import numpy as np
import pytest
import torch

from gava_lab.data.batch import neighbours_present
from gava_lab.data.grid import DETECTION_AREAS
from gava_lab.data.prediction import HORIZONS_S, horizon_column
from gava_lab.modules.vision import AdaptiveVisualMatrix
from gava_lab.reporting import probes
from gava_lab.runs import RunDir
from helpers import run_cli, synthetic_batch

WIDE = DETECTION_AREAS["wide"]


def test_the_field_groups_split_the_present_neighbours_and_the_leader_is_the_nearest_ahead_in_lane():
    batch = synthetic_batch(64, area=WIDE, seed=1)
    vm = AdaptiveVisualMatrix()
    groups = probes.neighbour_groups(batch, vm, WIDE)
    present = neighbours_present(batch)
    assert torch.equal(torch.stack(list(groups.values())).sum(0), present.long())  # disjoint, all of them
    fields = vm.fields(probes.scene_positions(batch), batch["speed"])[:, 1:]
    for i in range(len(present)):
        cells = present[i].nonzero().flatten().tolist()
        ahead = [c for c in cells if c // WIDE.n_rows == WIDE.lanes_each_side and c % WIDE.n_rows > WIDE.cells_behind]
        leader = [min(ahead)] if ahead else []  # in one lane the cell index grows with the row
        assert groups["no_leader"][i].nonzero().flatten().tolist() == leader
        for name, field in (("no_central", 0), ("no_fringe", 1), ("no_peripheral", 2)):
            expected = [c for c in cells if fields[i, c] == field and c not in leader]
            assert groups[name][i].nonzero().flatten().tolist() == expected
    assert all(g.any() for g in groups.values())


def test_the_permutation_shuffles_v_among_each_scenes_neighbours_only():
    g = torch.Generator().manual_seed(0)
    v = torch.rand(50, 9, generator=g)
    present = torch.rand(50, 9, generator=g) < 0.6  # not packed: any node may be absent
    present[:, 0] = True
    out = probes.permute_among(v, present, torch.Generator().manual_seed(1))
    for i in range(50):
        eligible = present[i].clone()
        eligible[0] = False
        assert torch.equal(out[i][eligible].sort().values, v[i][eligible].sort().values)
        assert torch.equal(out[i][~eligible], v[i][~eligible])
    assert not torch.equal(out, v)


def _errors(base, probed, vehicle, touched=None):
    touched = np.ones(len(vehicle), dtype=bool) if touched is None else touched
    return probes.ProbeErrors(vehicle, np.ones(base.shape, dtype=bool), base, {"v_one": probed}, {"v_one": touched})


def test_the_bootstrap_reads_a_known_change_and_resamples_whole_vehicles():
    rng = np.random.default_rng(0)
    vehicle = np.repeat(np.arange(40), 25)
    base = rng.gamma(2.0, 1.0, (1000, len(HORIZONS_S))) * (1 + rng.random(40))[vehicle, None]
    same = probes.bootstrap_changes(_errors(base, base, vehicle), resamples=200)
    assert (same[["change", "change_low", "change_high"]] == 0).all().all()
    scaled = probes.bootstrap_changes(_errors(base, 1.21 * base, vehicle), resamples=200)  # RMSE x 1.1
    np.testing.assert_allclose(scaled["change"], 0.1 * scaled["rmse"])
    assert ((scaled["change_low"] <= scaled["change"]) & (scaled["change"] <= scaled["change_high"])).all()
    # a change confined to one vehicle's 25 samples: about a third of the resamples do not draw
    # that vehicle, so the interval reaches 0 (resampling samples, nearly every resample would see it)
    one = base.copy()
    one[vehicle == 0] *= 4
    local = probes.bootstrap_changes(_errors(base, one, vehicle, touched=vehicle == 0), resamples=400)
    assert (local["change"] > 0).all() and (local["change_low"] == 0).all()
    assert (local["touched_share"] == 25 / 1000).all() and (local["touched_change"] > local["change"]).all()


@pytest.fixture(scope="module")
def tiny_runs(tiny_gava_pair):
    runs = {run.experiment: run.path for run in RunDir.find(tiny_gava_pair)}
    return runs["table1_gava"], runs["table2_no_vm"]


@pytest.mark.slow
def test_v_probes_change_nothing_without_a_visual_matrix_and_what_they_touch_with_one(tiny_runs):
    gava, no_vm = tiny_runs
    model, _, dataset, _ = probes.load_split(no_vm)
    positions = np.arange(len(dataset))
    errors = probes.probe_errors(model, dataset, positions, 64, probes=probes.V_PROBES)
    for probe in probes.V_PROBES:
        assert np.array_equal(errors.probed[probe], errors.base) and not errors.touched[probe].any(), probe

    model, _, dataset, _ = probes.load_split(gava)
    errors = probes.probe_errors(model, dataset, positions, 64)
    for probe in probes.PROBES:  # samples a probe does not touch keep their errors
        untouched = ~errors.touched[probe]
        np.testing.assert_allclose(errors.probed[probe][untouched], errors.base[untouched], rtol=1e-4, atol=1e-6)
    assert errors.touched["v_one"].any() and not np.allclose(errors.probed["v_one"], errors.base)
    recomputed = probes.probe_errors(model, dataset, positions, 64, probes=probes.V_PROBES, reuse=False)
    for probe in probes.V_PROBES:  # reusing the unprobed context and interaction outputs is exact
        np.testing.assert_array_equal(recomputed.probed[probe], errors.probed[probe])
    # every hook is gone afterwards, and the unprobed error is the run's own test error
    again = probes.probe_errors(model, dataset, positions, 64, probes=())
    np.testing.assert_array_equal(again.base, errors.base)
    tested = RunDir(gava).metrics["models"]["GAVA"]
    n = int(tested["num_samples"])
    for k, h in enumerate(HORIZONS_S):
        valid = errors.valid[:n, k]
        if valid.any():
            rmse = np.sqrt(errors.base[:n, k][valid].mean())
            assert rmse == pytest.approx(tested[horizon_column(h)], rel=1e-4)


@pytest.mark.slow
def test_removing_no_neighbours_changes_nothing_and_removing_all_leaves_the_target_alone(tiny_runs):
    model, _, dataset, _ = probes.load_split(tiny_runs[0])
    batch = dataset[list(range(min(64, len(dataset))))]
    present = neighbours_present(batch)
    with torch.inference_mode():
        base = probes.horizon_errors(model, batch)
        assert torch.equal(probes.horizon_errors(model, probes.without(batch, torch.zeros_like(present))), base)
        alone = probes.horizon_errors(model, probes.without(batch, present))
        model.net.use_neighbours = False  # GAVA (-IaM)'s scene: the target alone, no neighbour read
        try:
            target_only = probes.horizon_errors(model, batch)
        finally:
            model.net.use_neighbours = True
    torch.testing.assert_close(alone, target_only)
    assert present.any() and not torch.allclose(alone, base)


@pytest.mark.slow
def test_the_command_prints_the_table_and_writes_every_number(tiny_runs, tmp_path):
    result = run_cli("probe", tiny_runs[0], "--resamples", "50", "--out", tmp_path / "probe", check=True, timeout=900)
    assert "| V = 1 for every node |" in result.stdout and "50 resamples" in result.stdout
    changes, facts = probes.read(tmp_path / "probe")
    assert list(changes["probe"].unique()) == list(probes.PROBES)
    assert facts["samples"] == facts["split_samples"] and facts["resamples"] == 50 and facts["model"] == "GAVA"
    assert (tmp_path / "probe" / probes.MARKDOWN_FILE).read_text().startswith("Probes of ")


def test_a_run_that_is_not_gava_or_not_there_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="expected a GAVA run"):
        probes.vision_module(torch.nn.Linear(2, 2))
    result = run_cli("probe", tmp_path / "nothing", timeout=300)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [f"gava-lab probe: error: run directory {tmp_path / 'nothing'} "
                                                  "does not exist"]
