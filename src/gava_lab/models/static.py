"""The static-shape inference path of the networks of the batch contract.

Every learned network here (GAVA and its variants, STDAN, CS-LSTM, CS-LSTM(M), S-LSTM) trains
on the vehicles a batch holds, packed to the batch's largest scene: sizes read from the data,
which ``torch.export`` refuses. Each has a second, inference-only path selected by its
``node_capacity`` attribute: the neighbours packed into a fixed number of slots (by default one
per cell of the detection area, so that no scene loses a neighbour), dense with masks, no size
or index read from the data. It gives the training path's outputs (to float rounding,
``tests/test_static_shapes.py``). Constant velocity has no neighbours and no such size.
"""

from __future__ import annotations

from torch import nn


def static_networks(model: nn.Module) -> list[nn.Module]:
    """The networks inside ``model`` (itself included) that have a static-shape path."""
    return [m for m in model.modules() if hasattr(m, "node_capacity") and hasattr(m, "area")]


def static_shapes(model: nn.Module, capacity: int | None = None, enabled: bool = True) -> nn.Module:
    """``model`` (a network or the run's LightningModule) in eval mode, each of its networks on
    the static-shape path with ``capacity`` neighbour slots per scene (None: one per cell of its
    detection area), or back on the training path (``enabled=False``). A scene with more present
    neighbours than ``capacity`` keeps the first ``capacity`` in grid order: callers check
    (:func:`neighbour_capacity`). Returns ``model``."""
    for net in static_networks(model):
        cells = net.area.n_cells
        slots = cells if capacity is None else capacity
        if isinstance(slots, bool) or not isinstance(slots, int) or not 0 <= slots <= cells:
            raise ValueError(f"capacity: expected 0 .. {cells} neighbour slots (the cells of detection area "
                             f"{net.area.name!r}) or null for every cell, got {capacity!r}")
        net.node_capacity = slots if enabled else None
    return model.eval()


def neighbour_capacity(model: nn.Module) -> int | None:
    """The fewest neighbour slots of ``model``'s networks on the static path; None when none is
    on it or none reads neighbours (no scene can lose a neighbour)."""
    slots = [net.node_capacity for net in static_networks(model) if net.node_capacity is not None]
    return min(slots) if slots else None
