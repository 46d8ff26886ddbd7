"""gava-lab mode-gap: the evaluated mode's error split by which maneuver head was wrong, on a
hand-built model whose every error is known."""

import numpy as np
import pytest
import torch

from gava_lab.data.batch import FUT_STEPS
from gava_lab.data.prediction import horizon_index, mode_index
from gava_lab.reporting.modes import head_table, reading_table, squared_errors

STEP = horizon_index(5)


class ModesAt:
    """Mode m of sample i ends ``offsets[i][m]`` metres ahead of the truth at every step; the heads
    predict ``lat_hat`` / ``lon_hat``."""

    def __init__(self, offsets, lat_hat, lon_hat):
        self.offsets, self.lat_hat, self.lon_hat = torch.tensor(offsets), lat_hat, lon_hat

    def __call__(self, batch):
        i = batch["index"]
        traj = torch.zeros(len(i), 6, FUT_STEPS, 5)
        traj[..., 1] = batch["fut"][:, None, :, 1] + self.offsets[i][:, :, None]
        traj[..., 0] = batch["fut"][:, None, :, 0]
        return {"traj": traj, "lat_prob": torch.eye(3)[torch.tensor(self.lat_hat)[i]],
                "lon_prob": torch.eye(2)[torch.tensor(self.lon_hat)[i]]}


class Samples:
    def __init__(self, lat, lon):
        self.lat, self.lon = torch.tensor(lat), torch.tensor(lon)

    def __len__(self):
        return len(self.lat)

    def __getitem__(self, positions):
        i = torch.tensor(positions)
        fut = torch.randn(len(i), FUT_STEPS, 2, generator=torch.Generator().manual_seed(0))
        return {"index": i, "fut": fut, "fut_mask": torch.ones(len(i), FUT_STEPS, dtype=torch.bool),
                "lat_label": self.lat[i], "lon_label": self.lon[i]}


def test_the_gap_is_put_on_the_head_that_was_wrong():
    # sample 0: both heads right; 1: longitudinal wrong; 2: lateral wrong. The true maneuver's
    # mode is 1 m off, every other mode 3 m, so a wrong head costs 3 m instead of 1 m.
    lat, lon = [0, 1, 2], [0, 1, 0]
    lat_hat, lon_hat = [0, 1, 0], [0, 0, 0]
    offsets = np.full((3, 6), 3.0)
    for i in range(3):
        offsets[i, int(mode_index(torch.tensor(lat[i]), torch.tensor(lon[i]), 3))] = 1.0
    errors = squared_errors(ModesAt(offsets.tolist(), lat_hat, lon_hat), Samples(lat, lon), np.arange(3))

    assert errors["true"].tolist() == pytest.approx([1, 1, 1])
    assert errors["predicted"].tolist() == pytest.approx([1, 9, 9])
    assert errors["lateral_true"].tolist() == pytest.approx([1, 9, 1])  # sample 1's lon head still wrong
    assert errors["longitudinal_true"].tolist() == pytest.approx([1, 1, 9])
    assert errors["oracle"].tolist() == pytest.approx([1, 1, 1])

    readings = reading_table(errors).set_index("reading")
    assert readings.loc["predicted mode (the protocol)", "rmse"] == pytest.approx(np.sqrt(19 / 3))
    assert readings.loc["true maneuver's mode", "above_true"] == 0
    heads = head_table(errors)
    assert heads[["lateral head", "longitudinal head"]].values.tolist() == [
        ["right", "right"], ["right", "wrong"], ["wrong", "right"]]
    assert heads["share_of_squared_error"].tolist() == pytest.approx([1 / 19, 9 / 19, 9 / 19])
    assert heads["rmse_true"].tolist() == pytest.approx([1, 1, 1])


class LastFutureCut(Samples):
    def __getitem__(self, positions):
        batch = super().__getitem__(positions)
        batch["fut_mask"][1, STEP:] = False  # the second sample's track ends before 5 s
        return batch


def test_samples_without_a_future_at_the_horizon_are_not_scored():
    errors = squared_errors(ModesAt([[0.0] * 6] * 2, [0, 0], [0, 0]), LastFutureCut([0, 0], [0, 0]), np.arange(2))
    assert len(errors) == 1
