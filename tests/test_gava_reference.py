"""GAVA's outputs and gradients equal those saved before the speed work (issue 11), to 1e-5.

``tests/data/gava_reference.pt`` holds, for each detection-area preset, the outputs in train
mode (dropout 0, so batch norm uses batch statistics; no random masks), the gradients of every
parameter under a fixed scalar loss, and the eval-mode outputs, computed by the code before any
optimisation, on a seeded synthetic batch with seeded initial weights. Regenerate only when the
model is meant to compute something else::

    python tests/test_gava_reference.py --write
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch
from hydra.utils import instantiate

from gava_lab.data.grid import DETECTION_AREAS
from gava_lab.models.gava import compose_net_config
from helpers import synthetic_batch

REFERENCE = Path(__file__).parent / "data" / "gava_reference.pt"
PRESETS = ("cslstm", "wide")
BATCH_SIZE = 6


def scalar_loss(out: dict[str, torch.Tensor]) -> torch.Tensor:
    return out["traj"].square().mean() - out["lat_prob"].log().mean() - out["lon_prob"].log().mean()


def compute(preset: str) -> dict[str, dict[str, torch.Tensor]]:
    torch.manual_seed(0)
    net = instantiate(compose_net_config(["dropout=0.0"], detection_area=preset))
    batch = synthetic_batch(BATCH_SIZE, seed=3, area=DETECTION_AREAS[preset])
    net.train()
    out = net(batch)
    scalar_loss(out).backward()
    train = {k: v.detach() for k, v in out.items()}
    grads = {name: p.grad.detach().clone() for name, p in net.named_parameters() if p.grad is not None}
    net.eval()
    with torch.inference_mode():
        evaluated = {k: v.clone() for k, v in net(batch).items()}
    return {"train": train, "grad": grads, "eval": evaluated}


@pytest.mark.parametrize("preset", PRESETS)
def test_outputs_and_gradients_match_the_saved_reference(preset):
    reference = torch.load(REFERENCE, weights_only=True)[preset]
    now = compute(preset)
    for part in ("train", "eval", "grad"):
        assert now[part].keys() == reference[part].keys(), part
        for key, expected in reference[part].items():
            torch.testing.assert_close(now[part][key], expected, rtol=1e-5, atol=1e-5, msg=f"{preset} {part} {key}")


if __name__ == "__main__" and "--write" in sys.argv:
    torch.save({preset: compute(preset) for preset in PRESETS}, REFERENCE)
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size / 1e6:.1f} MB)")
