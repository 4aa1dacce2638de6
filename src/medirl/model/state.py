"""Foveated state dynamics (paper Sec. 3.2).

The state ``O`` is a feature map on the patch grid that is sharp where the driver has
looked and blurred elsewhere:

    O(0, 1)   = L(1)
    O(k+1, t) = E(k, t) * H(t) + (1 - E(k, t)) * O(k, t)
    O(0, t+1) = O(K, t)                      (the next frame starts from the last state)

so the first fixation on frame ``t+1`` gives
``O(1, t+1) = E(0, t+1) * H(t+1) + (1 - E(0, t+1)) * O(K, t)``, the paper's carry-over
equation. ``E`` is a circular mask around the fixated cell, broadcast over channels.
"""

# ruff: noqa: E741  (O is the paper's name for the foveated state)

from __future__ import annotations

import torch


def fovea_mask(grid: tuple[int, int], cell: tuple[int, int], radius: float = 1.0) -> torch.Tensor:
    """Circular fixation mask E ``[n, m]`` float32 on a grid of ``n x m`` patches.

    A cell is inside when the Euclidean distance between its centre and the fixated
    cell's centre, in patches, is ``<= radius`` (inclusive boundary): radius 1 covers the
    cell and its four edge neighbours (a plus), radius sqrt(2) the 3x3 block.
    """
    n, m = grid
    r, c = cell
    if not (0 <= r < n and 0 <= c < m):
        raise ValueError(f"fixated cell {cell} outside the {n}x{m} grid")
    return fovea_masks(grid, torch.tensor([[r, c]]), radius)[0]


def fovea_masks(grid: tuple[int, int], cells: torch.Tensor, radius: float = 1.0) -> torch.Tensor:
    """Batched :func:`fovea_mask`: ``cells [B, 2]`` (row, col) int64 -> ``[B, n, m]`` float32."""
    n, m = grid
    rows = torch.arange(n, dtype=torch.float32, device=cells.device).view(1, n, 1)
    cols = torch.arange(m, dtype=torch.float32, device=cells.device).view(1, 1, m)
    dr = rows - cells[:, 0].to(torch.float32).view(-1, 1, 1)
    dc = cols - cells[:, 1].to(torch.float32).view(-1, 1, 1)
    # A tiny tolerance keeps radius sqrt(2) (and friends) inclusive despite float rounding.
    return (dr * dr + dc * dc <= radius * radius + 1e-6).to(torch.float32)


def initial_state(L: torch.Tensor) -> torch.Tensor:
    """``O(0, 1) = L(1)``: before any fixation the driver sees the blurred frame. ``[B, C, n, m]``."""
    return L.clone()


def update_state(O: torch.Tensor, H: torch.Tensor, E: torch.Tensor) -> torch.Tensor:
    """``O' = E * H + (1 - E) * O`` with ``O, H [B, C, n, m]`` and ``E [B, n, m]`` (or ``[n, m]``)."""
    e = E.unsqueeze(-3).to(O.dtype)
    return e * H + (1.0 - e) * O


def cell_index(cells: torch.Tensor, cols: int) -> torch.Tensor:
    """Row-major state index ``r * cols + c`` of ``cells [..., 2]``."""
    return cells[..., 0] * cols + cells[..., 1]


def index_cell(states: torch.Tensor, cols: int) -> torch.Tensor:
    """Inverse of :func:`cell_index`: ``[...]`` state indices -> ``[..., 2]`` (row, col)."""
    return torch.stack((torch.div(states, cols, rounding_mode="floor"), states % cols), dim=-1)


def foveate_sequence(
    H: torch.Tensor, L: torch.Tensor, cells: torch.Tensor, radius: float = 1.0, O0: torch.Tensor | None = None
) -> torch.Tensor:
    """States along a batch of scanpaths over a sequence of frames (for training).

    ``H, L [B, T, C, n, m]``; ``cells [B, T, K, 2]`` the fixated cells of each frame in
    order. Returns ``O [B, T, K + 1, C, n, m]`` where ``O[:, t, k]`` is the state *before*
    fixation ``k`` of frame ``t`` (``O[:, t, K]`` is the frame's last state). The first
    frame starts from ``L[:, 0]`` unless ``O0 [B, C, n, m]`` carries a state in.
    """
    B, T, K = cells.shape[:3]
    grid = (int(H.shape[-2]), int(H.shape[-1]))
    O = initial_state(L[:, 0]) if O0 is None else O0
    out = []
    for t in range(T):
        frame = [O]
        for k in range(K):
            O = update_state(O, H[:, t], fovea_masks(grid, cells[:, t, k], radius))
            frame.append(O)
        out.append(torch.stack(frame, dim=1))
    return torch.stack(out, dim=1)


class FoveatedState:
    """The state ``O`` of one or a batch of drivers, carried across fixations and frames.

    ``new_frame(H, L)`` makes ``H`` the sharp source of later fixations; on the very
    first frame the state starts from ``L`` (``O(0,1) = L(1)``), on later frames it keeps
    the last state of the previous frame (``O(0,t+1) = O(K,t)``). ``fixate(cells)``
    applies one fixation.
    """

    def __init__(self, radius: float = 1.0) -> None:
        self.radius = radius
        self.O: torch.Tensor | None = None
        self.H: torch.Tensor | None = None
        self.fixations_on_frame = 0

    def new_frame(self, H: torch.Tensor, L: torch.Tensor) -> torch.Tensor:
        """Enter a frame with features ``H, L [B, C, n, m]``; returns the state before its first fixation."""
        if self.O is None:
            self.O = initial_state(L)
        elif self.O.shape != H.shape:
            raise ValueError(f"frame features {tuple(H.shape)} differ from the carried state {tuple(self.O.shape)}")
        self.H = H
        self.fixations_on_frame = 0
        return self.O

    def fixate(self, cells: torch.Tensor) -> torch.Tensor:
        """Fixate ``cells [B, 2]`` (row, col) on the current frame; returns the updated state."""
        if self.O is None or self.H is None:
            raise RuntimeError("FoveatedState.fixate called before new_frame")
        grid = (int(self.H.shape[-2]), int(self.H.shape[-1]))
        self.O = update_state(self.O, self.H, fovea_masks(grid, cells, self.radius))
        self.fixations_on_frame += 1
        return self.O

    def reset(self) -> None:
        """Forget the carried state (a new video)."""
        self.O = None
        self.H = None
        self.fixations_on_frame = 0
