"""The scene explorer (gava_lab.reporting.explorer, notebook 07): scene selection and ranking,
per-scene errors, one-scene views (V, the target's GAT attention), and the widget callbacks
driven programmatically on tiny trained runs."""

import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from hydra.utils import instantiate

from gava_lab.data.batch import FUT_STEPS, HIST_STEPS
from gava_lab.data.grid import DETECTION_AREAS
from gava_lab.data.prediction import STEPS_PER_SECOND
from gava_lab.data.speed import KMH_PER_MS
from gava_lab.models.gava import compose_net_config
from gava_lab.predict import Predictor
from gava_lab.reporting import explorer as ex
from gava_lab.reporting import palette
from gava_lab.reporting.sector import visual_weights
from helpers import synthetic_batch


def facts_frame():
    return pd.DataFrame({
        "sample_index": range(8), "speed_kmh": [20, 40, 70, 100, 20, 40, 70, 100],
        "speed_bin": ["<30 km/h", "30-60 km/h", "60-90 km/h", ">=90 km/h"] * 2,
        "lat": ["keep", "left", "keep", "right", "keep", "keep", "left", "keep"],
        "lon": ["normal"] * 6 + ["braking"] * 2, "automation": ["human", "ACC", "CACC", "human"] * 2,
        "neighbours": [0, 1, 2, 3, 4, 5, 6, 7], "future_s": [5.0] * 8, "position": range(8),
    })


def errors_frame(ade):
    return pd.DataFrame({**{c: np.nan for c in ex.ERROR_COLUMNS}, "ade": ade})


def test_select_scenes_filters_then_ranks_then_keeps_the_top_share():
    facts = facts_frame()
    a = errors_frame([0.5, 3.0, 1.0, np.nan, 2.0, 0.1, 4.0, 0.2])
    b = errors_frame([0.5, 0.0, 1.0, 1.0, 2.5, 3.1, 4.0, 0.2])
    assert ex.select_scenes(facts, ex.SceneFilter()).tolist() == list(range(8))
    assert ex.select_scenes(facts, ex.SceneFilter(lat="keep", min_neighbours=2)).tolist() == [2, 4, 5, 7]
    assert ex.select_scenes(facts, ex.SceneFilter(automation="human", lon="braking")).tolist() == [7]
    worst = ex.select_scenes(facts, ex.SceneFilter(rank="worst first"), a)
    assert worst.tolist() == [6, 1, 4, 2, 0, 7, 5]  # the scene without an error is left out
    # 5% of 7 scenes, rounded up: the single worst
    assert ex.select_scenes(facts, ex.SceneFilter(rank="worst first", top_percent=5), a).tolist() == [6]
    assert ex.select_scenes(facts, ex.SceneFilter(rank="worst first", top_percent=30), a).tolist() == [6, 1, 4]
    gap = ex.select_scenes(facts, ex.SceneFilter(rank="largest difference", top_percent=30), a, b)
    assert gap.tolist() == [1, 5, 4]  # |3 - 0|, |0.1 - 3.1|, |2 - 2.5|
    assert ex.select_scenes(facts, ex.SceneFilter(speed_bin=">=90 km/h", max_neighbours=3)).tolist() == [3]
    with pytest.raises(ValueError, match="two runs"):
        ex.select_scenes(facts, ex.SceneFilter(rank="largest difference"), a)
    with pytest.raises(ValueError, match="top_percent"):
        ex.select_scenes(facts, ex.SceneFilter(top_percent=0))


def test_wrong_call_filters_compare_run_a_s_predicted_class_with_the_label():
    facts = facts_frame()
    a = errors_frame(np.arange(8.0)).assign(lat_call=["keep", "keep", "left", "right", "keep", "left", "left", "keep"],
                                            lon_call=["normal"] * 7 + ["braking"])
    # labels: lat keep left keep right keep keep left keep; lon normal x6, braking x2
    assert ex.select_scenes(facts, ex.SceneFilter(lat_call="wrong"), a).tolist() == [1, 2, 5]
    assert ex.select_scenes(facts, ex.SceneFilter(lat_call="correct"), a).tolist() == [0, 3, 4, 6, 7]
    assert ex.select_scenes(facts, ex.SceneFilter(lon_call="wrong"), a).tolist() == [6]
    assert ex.select_scenes(facts, ex.SceneFilter(lat_call="wrong", rank="worst first"), a).tolist() == [5, 2, 1]
    with pytest.raises(ValueError, match="needs a run"):
        ex.select_scenes(facts, ex.SceneFilter(lon_call="wrong"))
    with pytest.raises(ValueError, match="lat_call"):
        ex.select_scenes(facts, ex.SceneFilter(lat_call="bad"), a)


def test_the_default_scene_is_run_a_s_worst_at_5_s_among_scenes_with_neighbours():
    facts = facts_frame()  # scene 0 has no neighbour
    errors = errors_frame([9.0, 1.0, 5.0, 2.0, 3.0, 0.5, 0.1, 4.0])
    errors["error_5s"] = [50.0, 1.0, np.nan, 7.0, 2.0, 6.0, np.nan, 3.0]
    assert ex.worst_scene(facts, errors) == 3  # not scene 0 (no neighbour), not scene 2 (largest ADE)
    errors["error_5s"] = np.nan  # no 5 s future (the tiny simulation's test split): by ADE
    assert ex.worst_scene(facts, errors) == 2
    errors["ade"] = [1.0] + [np.nan] * 7
    assert ex.worst_scene(facts, errors) is None


def test_ordinal():
    numbers = [0, 1, 2, 3, 4, 11, 12, 13, 21, 22, 23, 42, 91, 100, 101, 111, 112, 113]
    assert [ex.ordinal(n) for n in numbers] == ["0th", "1st", "2nd", "3rd", "4th", "11th", "12th", "13th", "21st",
                                                "22nd", "23rd", "42nd", "91st", "100th", "101st", "111th", "112th",
                                                "113th"]


def test_distinct_colours_keep_a_models_colour_and_separate_two_runs_of_it():
    colours = palette.distinct_colours(["GAVA", "GAVA", "STDAN", "GAVA"])
    assert colours[0] == tuple(palette.colour("GAVA")) and colours[2] == tuple(palette.colour("STDAN"))
    assert len(set(colours)) == 4


class FixedOffset(torch.nn.Module):
    """Every mode predicts the truth plus (1, 0) m per second ahead; mode 4 is the most probable."""

    def forward(self, batch):
        b = batch["hist"].shape[0]
        traj = torch.zeros(b, 6, FUT_STEPS, 5)
        traj[..., :2] = torch.nan_to_num(batch["fut"])[:, None]
        traj[..., 0] += torch.arange(1, FUT_STEPS + 1) / 5.0
        traj[..., 2:4] = 1.0
        traj[:, :4, :, 0] += 100.0  # the other modes are far off: the evaluated one must be used
        return {"traj": traj, "lat_prob": torch.tensor([[0.2, 0.7, 0.1]]).expand(b, 3),
                "lon_prob": torch.tensor([[0.3, 0.7]]).expand(b, 2)}


def test_scene_errors_are_the_evaluated_modes_at_1_to_5_s():
    batch = synthetic_batch(4)
    batch["fut_mask"][1, 12:] = False
    batch["fut"][1, 12:] = float("nan")
    frame = ex.scene_errors(FixedOffset(), batch)  # mode lon 1 x 3 + lat 1 = 4
    errors = frame[[*ex.ERROR_COLUMNS, "ade"]].to_numpy()
    np.testing.assert_allclose(errors[0, :5], [1, 2, 3, 4, 5], atol=1e-5)
    np.testing.assert_allclose(errors[1, :2], [1, 2], atol=1e-5)
    assert np.isnan(errors[1, 2:5]).all()
    assert errors[0, 5] == pytest.approx(np.mean(np.arange(1, 26) / 5), abs=1e-5)
    assert errors[1, 5] == pytest.approx(np.mean(np.arange(1, 13) / 5), abs=1e-5)
    assert frame["lat_call"].tolist() == ["left"] * 4 and frame["lon_call"].tolist() == ["braking"] * 4


def test_gat_attention_is_the_weights_forward_uses():
    from gava_lab.layers import DenseGATLayer

    torch.manual_seed(0)
    layer = DenseGATLayer(8, 12, n_heads=3).eval()
    x = torch.randn(2, 5, 8)
    adjacency = torch.ones(2, 5, 5, dtype=torch.bool)
    adjacency[1, :, 3:] = False
    bias = torch.randn(2, 5, 5)
    alpha = layer.attention(x, adjacency, bias)
    assert torch.allclose(alpha.sum(-1), torch.ones(2, 3, 5)) and (alpha[1, :, :, 3:] == 0).all()
    h = layer.linear(x).view(2, 5, 3, 4).transpose(1, 2)
    rebuilt = (alpha @ h).transpose(1, 2).reshape(2, 5, 12) + layer.bias
    assert torch.allclose(layer(x, adjacency, bias), rebuilt, atol=1e-6)


@pytest.fixture(scope="module")
def gava_run():
    torch.manual_seed(0)
    net = instantiate(compose_net_config(["d_model=16"], detection_area="wide")).eval()
    return ex.ExplorerRun("GAVA (test)", Path("."), Predictor(net), "GAVA", ("x", "y", "speed", "accel"), 2, None,
                          (30.0, 60.0, 90.0))


def test_view_scene_reads_v_and_the_targets_attention_without_changing_the_prediction(gava_run):
    batch = synthetic_batch(3, area=DETECTION_AREAS["wide"], seed=2)
    batch["hist"][:, -1, :2] = 0.0  # relative to the present, as Predictor checks
    scene = {k: v[1:2] for k, v in batch.items()}
    view = ex.view_scene(gava_run, scene)
    plain = gava_run.predictor.predict(scene)  # no hooks
    assert torch.equal(view.prediction.traj, plain.traj)
    present = torch.nonzero(scene["nbrs_cell_mask"][0]).flatten().numpy()
    assert view.cells.tolist() == present.tolist() and len(present) > 3
    np.testing.assert_allclose(view.positions, scene["nbrs"][0, present, -1, :2].numpy())
    vm = gava_run.net.vision.visual_matrix
    np.testing.assert_allclose(view.visual_weight, visual_weights(vm, view.positions, float(scene["speed"][0])))
    assert view.attention.shape == (2, len(present) + 1)
    np.testing.assert_allclose(view.attention.sum(1), 1.0, atol=1e-5)
    radius, angle = (float(v[0]) for v in vm.sector(scene["speed"]))
    assert view.sector == pytest.approx((radius, angle, 1.5 * radius, min(angle + 30, 180)))
    fig = ex.scene_figure(scene, [view, view], DETECTION_AREAS["wide"], "two")
    assert len(fig.axes) == 5  # two road panels, two attention panels, the errors


@pytest.fixture(scope="module")
def two_views(gava_run):
    """One wide-area scene (with many neighbours) and two runs of the same model on it."""
    batch = synthetic_batch(3, area=DETECTION_AREAS["wide"], seed=2)
    batch["hist"][:, -1, :2] = 0.0
    scene = {k: v[1:2] for k, v in batch.items()}
    twin = ex.ExplorerRun("GAVA (again)", Path("."), gava_run.predictor, "GAVA", gava_run.features, 2, None,
                          gava_run.thresholds_kmh)
    return scene, [ex.view_scene(gava_run, scene), ex.view_scene(twin, scene)]


def parts(fig, part, run=None):
    return [t for t in fig.data if (t.meta or {}).get("part") == part and (run is None or t.meta.get("run") == run)]


def test_interactive_figure_has_each_run_in_its_own_colour_and_the_neighbours_hover(two_views):
    scene, views = two_views
    ids = np.arange(scene["nbrs"].shape[1]) + 7000
    fig = ex.interactive_scene_figure(scene, views, DETECTION_AREAS["wide"], "t", neighbour_ids=ids)
    colours = []
    for view in views:
        modes = parts(fig, "mode", view.label)
        assert len(modes) == view.prediction.traj.shape[0]
        run_colours = {t.line.color for t in fig.data if (t.meta or {}).get("run") == view.label and t.line.color}
        assert len(run_colours) == 1
        colours += run_colours
    assert len(set(colours)) == 2  # two runs of one model: two colours
    (neighbours,) = parts(fig, "neighbours")
    present = torch.nonzero(scene["nbrs_cell_mask"][0] & scene["nbrs_mask"][0, :, -1]).flatten().numpy()
    assert len(neighbours.text) == len(present) == len(views[0].cells)
    k = 3
    cell = int(present[k])
    track = scene["nbrs"][0, cell, -2:, :2].numpy()
    kmh = np.linalg.norm(track[1] - track[0]) * STEPS_PER_SECOND * KMH_PER_MS
    weights = views[0].attention[-1, 1:]
    text = neighbours.text[k]
    assert f"vehicle {7000 + cell}" in text and f"speed {kmh:.0f} km/h" in text
    assert f"{views[0].label}: V {views[0].visual_weight[k]:.2f}, attention {weights[k]:.3f}" in text
    assert f"of {len(weights)})" in text and text.count("attention") == 2  # one line per run


def test_interactive_figure_modes_hover_their_probability_and_errors(two_views):
    scene, views = two_views
    fig = ex.interactive_scene_figure(scene, views[:1], DETECTION_AREAS["wide"])
    view = views[0]
    m = view.evaluated_mode
    (mode,) = [t for t in parts(fig, "mode") if t.line.width == 4]  # the evaluated mode is the thick one
    traj, fut = view.prediction.traj[m, :, :2].numpy(), scene["fut"][0].numpy()
    dist = np.linalg.norm(traj - fut, axis=-1)
    assert f"p = {float(view.prediction.mode_prob[m]):.2f} (evaluated)" in mode.text[0]
    assert f"RMSE {np.sqrt((dist ** 2).mean()):.2f} m, FDE {dist[-1]:.2f} m" in mode.text[0]
    np.testing.assert_allclose(mode.x, traj[:, 0])


def test_interactive_figure_frames_move_the_markers_over_history_and_future(two_views):
    scene, views = two_views
    fig = ex.interactive_scene_figure(scene, views, DETECTION_AREAS["wide"])
    assert len(fig.frames) == HIST_STEPS + FUT_STEPS == len(fig.layout.sliders[0].steps)
    assert fig.layout.sliders[0].active == HIST_STEPS - 1 and fig.frames[HIST_STEPS - 1].name == "+0.0 s"
    moving = [i for i, t in enumerate(fig.data) if (t.meta or {}).get("part") in ("neighbours", "target", "modes now")]
    assert list(fig.frames[0].traces) == moving
    cells = torch.nonzero(scene["nbrs_cell_mask"][0] & scene["nbrs_mask"][0, :, -1]).flatten()
    oldest, later = fig.frames[0], fig.frames[HIST_STEPS + 4]  # -3.0 s and +1.0 s
    np.testing.assert_allclose(oldest.data[0].x, scene["nbrs"][0, cells, 0, 0].numpy(), rtol=1e-6)
    assert later.name == "+1.0 s" and all(x is None for x in later.data[0].x)  # no neighbour future
    assert later.data[1].y[0] == pytest.approx(float(scene["fut"][0, 4, 1]))
    np.testing.assert_allclose(later.data[3].y, views[1].prediction.traj[:, 4, 1].numpy(), rtol=1e-6)
    assert all(y is None for y in oldest.data[2].y)  # no prediction in the past


def test_top_k_limits_the_attention_drawn(two_views):
    scene, views = two_views
    weights = views[0].attention[-1, 1:]
    assert len(weights) > 8
    for k in (3, 8):
        fig = ex.interactive_scene_figure(scene, views, DETECTION_AREAS["wide"], top_k=k)
        drawn = parts(fig, "attention", views[0].label)
        assert len(drawn) == k and len(parts(fig, "attention")) == 2 * k
        expected = set(views[0].cells[np.argsort(-weights)[:k]].tolist())
        assert {t.meta["cell"] for t in drawn} == expected
    png = ex.scene_figure(scene, views[:1], DETECTION_AREAS["wide"], top_k=3)
    assert len(png.axes[1].patches) == 4  # the target's bar and the 3 most attended neighbours'


@pytest.mark.slow
def test_runs_sharing_experiment_and_seed_get_distinct_labels(tiny_gava_pair, tmp_path):
    copy = shutil.copytree(tiny_gava_pair, tmp_path / "again")  # the same runs in a second root
    candidates = ex.find_runs([tiny_gava_pair, copy])
    assert len(candidates) == 4 and candidates["label"].is_unique
    assert sorted(candidates["source"].unique()) == ["again/multiruns", "logs/multiruns"]  # where each comes from
    alone = ex.find_runs([tiny_gava_pair])
    assert not any(" · " in label for label in alone["label"])  # a label is plain while no other run shares it
    assert len(ex.find_runs([tiny_gava_pair, tiny_gava_pair.parent / "." / "logs"])) == 2  # one run reached twice
    extra = next(d for d in candidates["run_dir"] if str(d).startswith(str(copy)))
    runs = ex.labelled_runs(alone, extra=[extra, None])
    assert len(runs) == 3 and len(set(runs.values())) == 3 and extra in runs.values()
    assert runs[ex.label_of(extra)] == extra


@pytest.fixture()
def explorer(tiny_gava_pair):
    candidates = ex.find_runs([tiny_gava_pair])
    a, b = ex.best_runs(candidates, ["GAVA", "GAVA (-VM)"])
    label = dict(zip(candidates["run_dir"], candidates["label"]))
    runs = dict(zip(candidates["label"], candidates["run_dir"]))
    explorer = ex.SceneExplorer(runs, label[a], label[b], split="train", max_scenes=200)
    explorer.widget()
    return explorer


def drawn_sample(explorer):
    """The sample of the drawn scene, after checking that the one-scene answer of run A is the
    pool's batched error of the selected row."""
    row = explorer.selection[explorer.position]
    drawn, pooled = explorer.last_views[0].errors[5], explorer.pool.errors(explorer.runs[0])["ade"].iloc[row]
    assert drawn == pytest.approx(pooled, abs=1e-4, nan_ok=True)
    return int(explorer.scene_facts()["sample_index"])


@pytest.mark.slow
def test_widget_callbacks_redraw_the_expected_scene(explorer):
    c = explorer.controls
    facts = explorer.pool.facts
    assert [v.model_name for v in explorer.last_views] == ["GAVA", "GAVA (-VM)"]
    pooled = explorer.pool.errors(explorer.runs[0])
    score = pooled["error_5s"] if pooled.loc[facts["neighbours"] > 0, "error_5s"].notna().any() else pooled["ade"]
    worst = score[facts["neighbours"] > 0].idxmax()  # opens at run A's worst scene with neighbours
    assert c["scene"].max == len(facts) - 1 and drawn_sample(explorer) == int(facts["sample_index"].iloc[worst])
    assert {t.meta["run"] for t in explorer.last_figure.data if "run" in (t.meta or {})} == set(explorer.candidates)

    c["scene"].value = 7
    assert explorer.position == 7 and drawn_sample(explorer) == int(facts["sample_index"].iloc[7])
    assert f"scene 8 of {len(facts)}" in c["status"].value
    c["next"].click()
    assert c["scene"].value == 8 and drawn_sample(explorer) == int(facts["sample_index"].iloc[8])
    c["previous"].click()
    c["previous"].click()
    assert drawn_sample(explorer) == int(facts["sample_index"].iloc[6])

    c["worst"].click()  # the 5% worst of run A
    errors = explorer.pool.errors(explorer.runs[0])["ade"]
    expected = math.ceil(errors.notna().sum() * 0.05)
    assert len(explorer.selection) == expected and c["scene"].max == expected - 1 and c["scene"].value == 0
    assert explorer.scene_facts()[f"{explorer.run_a}: ade"] == pytest.approx(errors.max())
    c["scene"].value = c["scene"].max
    assert explorer.scene_facts()[f"{explorer.run_a}: ade"] >= errors.quantile(0.9)

    c["difference"].click()
    gap = (errors - explorer.pool.errors(explorer.runs[1])["ade"]).abs()
    assert abs(explorer.scene_facts()[f"{explorer.run_a}: ade"]
               - explorer.scene_facts()[f"{explorer.run_b}: ade"]) == pytest.approx(gap.max())

    c["all"].click()
    c["neighbours"].value = (3, c["neighbours"].max)
    c["lat"].value = "keep"
    keep = facts.index[(facts["neighbours"] >= 3) & (facts["lat"] == "keep")].tolist()
    assert explorer.selection.tolist() == keep and drawn_sample(explorer) == int(facts["sample_index"].iloc[keep[0]])

    outside = int(facts["sample_index"].iloc[next(i for i in range(len(facts)) if i not in keep)])
    c["sample"].value = outside
    c["go"].click()  # filtered out: the filters clear, the slider goes to it
    assert drawn_sample(explorer) == outside and c["lat"].value == "any" and c["neighbours"].value[0] == 0
    c["sample"].value = int(facts["sample_index"].max()) + 1000
    c["go"].click()
    assert "not in the pool" in c["status"].value and drawn_sample(explorer) == outside

    c["lon_call"].value = "wrong"
    wrong = facts.index[pooled["lon_call"] != facts["lon"]].tolist()
    assert explorer.selection.tolist() == wrong


@pytest.mark.slow
def test_switching_runs_and_split(explorer, tmp_path):
    c = explorer.controls
    c["run_b"].value = explorer.NONE
    assert explorer.run_b is None and c["difference"].disabled
    assert [v.model_name for v in explorer.last_views] == ["GAVA"]
    assert {t.meta["run"] for t in explorer.last_figure.data if "run" in (t.meta or {})} == {explorer.run_a}
    other = next(label for label in explorer.candidates if label.startswith("GAVA (-VM)"))
    c["run_a"].value = other
    assert [v.label for v in explorer.last_views] == [other]
    assert explorer.last_views[0].visual_weight.tolist() == [1.0] * len(explorer.last_views[0].cells)  # -VM
    assert explorer.last_views[0].sector is None
    c["neighbours"].value = (1, 2)
    c["split"].value = "test"
    most = int(explorer.pool.facts["neighbours"].max())
    assert explorer.pool.split == "test" and len(explorer.selection) == len(explorer.pool.facts)
    assert c["neighbours"].value == (0, most) and drawn_sample(explorer) == int(explorer.pool.facts["sample_index"].iloc[0])
    explorer.filter(ex.SceneFilter(rank="worst first", top_percent=10))
    paths = explorer.save_scenes(tmp_path, 2)
    assert len(paths) == 2 and all(p.stat().st_size > 0 for p in paths)
    assert len(explorer.last_figure.axes) == 3  # the PNG: the road, the attention bars, the errors
    assert f"sample{int(explorer.pool.facts['sample_index'].iloc[explorer.selection[0]])}" in paths[0].name
