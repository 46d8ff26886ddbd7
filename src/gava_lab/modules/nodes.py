"""The scene as a set of nodes: node 0 is the target, then the present neighbours in grid order.

Only vehicles present at the present step become nodes, packed first, each with its grid slot
(:mod:`gava_lab.data.grid`): the target holds the ego cell, a neighbour the cell it occupies, a
padding node slot -1. The training path packs to the batch (P = 1 + the most neighbours of any
sample in it, a size read from the data); the static-shape path (``capacity``) packs to a fixed
P = 1 + capacity whatever the data, with the same nodes in the same order followed by padding
(:func:`pack_cells`), so that ``torch.export`` sees no data-dependent size.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gava_lab.data.batch import neighbours_present
from gava_lab.data.grid import DetectionArea


@dataclass
class SceneNodes:
    """Packed per-node tensors of a batch (P nodes, T = T_h steps, F features).

    ``states`` (B, P, T, F) with invalid steps zeroed, ``step_mask`` (B, P, T) bool,
    ``node_mask`` (B, P) bool (the target always present; padding nodes absent), ``positions``
    (B, P, 2) x, y at the present step, ``automation`` (B, P) long (-1 where unknown or absent),
    ``slots`` (B, P) long grid cell of each node (the ego cell for the target, -1 for padding).
    """

    states: torch.Tensor
    step_mask: torch.Tensor
    node_mask: torch.Tensor
    positions: torch.Tensor
    automation: torch.Tensor
    slots: torch.Tensor

    @classmethod
    def from_batch(
        cls, batch: dict[str, torch.Tensor], area: DetectionArea, neighbours: bool = True,
        capacity: int | None = None,
    ) -> SceneNodes:
        """Reads only history keys: hist, hist_mask, nbrs, nbrs_mask, nbrs_cell_mask, and
        automation/nbrs_automation when present. A cell is a node when it holds a neighbour
        with a full history (``nbrs_cell_mask``) that is valid at the present step.
        ``neighbours=False`` keeps the target alone: no neighbour tensor is read at all.
        ``capacity``: the static-shape path, P = 1 + capacity neighbour slots (a scene with more
        present neighbours keeps its first ``capacity`` in grid order); None packs to the batch."""
        hist = batch["hist"]
        b, t, _ = hist.shape
        target_step = batch["hist_mask"].clone()
        target_step[:, -1] = True  # the present is the origin of the frame and always defined
        ego = torch.full((b, 1), area.ego_cell, dtype=torch.long, device=hist.device)
        has_automation = "automation" in batch and "nbrs_automation" in batch
        target_automation = batch["automation"][:, None] if has_automation else torch.full_like(ego, -1)
        if not neighbours:
            states = (hist * target_step[..., None])[:, None]
            step_mask = target_step[:, None]
            node_mask = torch.ones(b, 1, dtype=torch.bool, device=hist.device)
            return cls(states, step_mask, node_mask, states[:, :, -1, :2], target_automation, ego)

        nbrs = batch["nbrs"]
        if nbrs.shape[1] != area.n_cells:
            raise ValueError(
                f"batch['nbrs'] has {nbrs.shape[1]} grid cells; the model's detection area "
                f"{area.name!r} has {area.n_cells} (the store and the model must use the same area)"
            )
        present = neighbours_present(batch)  # (B, G)
        if capacity is None:
            width = int(present.sum(1).max()) if b else 0
            cells = torch.sort((~present).to(torch.int8), dim=1, stable=True).indices[:, :width]  # (B, P - 1)
            valid = torch.gather(present, 1, cells)
        else:
            cells, valid, _ = pack_cells(present, capacity)
        nbr_states = gather_nodes(nbrs, cells)
        nbr_steps = gather_nodes(batch["nbrs_mask"], cells) & valid[..., None]
        states = torch.cat([hist[:, None], nbr_states], dim=1)
        step_mask = torch.cat([target_step[:, None], nbr_steps], dim=1)
        states = states * step_mask[..., None]
        node_mask = torch.cat([torch.ones(b, 1, dtype=torch.bool, device=hist.device), valid], dim=1)
        slots = torch.cat([ego, torch.where(valid, cells, -1)], dim=1)
        if has_automation:
            automation = torch.cat([target_automation, torch.gather(batch["nbrs_automation"], 1, cells)], 1)
            automation = torch.where(node_mask, automation, -1)
        else:
            automation = torch.full_like(slots, -1)
        return cls(states, step_mask, node_mask, states[:, :, -1, :2], automation, slots)


def pack_cells(mask: torch.Tensor, capacity: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The set cells of each row in grid order, packed into ``capacity`` slots without a size read
    from the data: ``mask`` (B, G) bool -> ``cells`` (B, K) long (the k-th set cell; 0 in an unused
    slot), ``valid`` (B, K) bool (the slot holds a cell) and ``slot`` (B, G) long (the slot of each
    set cell; K for a cell that is not set or beyond the capacity)."""
    rank = torch.cumsum(mask.to(torch.int64), dim=1) - 1  # (B, G): slot of a set cell
    chosen = mask & (rank < capacity)
    one_hot = chosen[:, None, :] & (rank[:, None, :] == torch.arange(capacity, device=mask.device)[None, :, None])
    cells = (one_hot.to(torch.int64) * torch.arange(mask.shape[1], device=mask.device)).sum(-1)  # (B, K)
    return cells, one_hot.any(-1), torch.where(chosen, rank, capacity)


def gather_nodes(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``x`` (B, N, *rest), ``index`` (B, P) -> (B, P, *rest)."""
    shape = index.shape + (1,) * (x.dim() - 2)
    return torch.gather(x, 1, index.view(shape).expand(*index.shape, *x.shape[2:]))


def size_groups(sizes: torch.Tensor, groups: int) -> tuple[tuple[torch.Tensor, ...], torch.Tensor]:
    """Rows of similar size together: ``sizes`` (M,) -> up to ``groups`` index tensors, the
    consecutive chunks of the rows sorted by size (each chunk's last row its largest), and the
    inverse permutation (M,) that puts the chunks' concatenated results back in row order."""
    order = torch.argsort(sizes, stable=True)
    inverse = torch.empty_like(order)
    inverse[order] = torch.arange(order.numel(), device=order.device)
    return torch.tensor_split(order, max(int(groups), 1)), inverse
