"""Pedestrian tracks as 8-connected cell sequences: discretisation of sampled positions and validation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class Track:
    """One person's walk.

    Attributes:
        cells: (K, 2) int64 (row, col) cells, each an 8-neighbour of the previous one, ending at the goal.
        goal: (2,) int64 (row, col) of the destination.
    """

    cells: np.ndarray
    goal: np.ndarray

    @property
    def steps(self) -> int:
        """K - 1, the number of moves."""
        return int(len(self.cells) - 1)


def connect_cells(cells: np.ndarray) -> np.ndarray:
    """Drop repeated cells and fill gaps with 8-connected steps (diagonal first, then straight)."""
    out = [cells[0]]
    for cell in cells[1:]:
        cur = out[-1]
        while True:
            d = cell - cur
            if not d.any():
                break
            cur = cur + np.sign(d)
            out.append(cur)
    return np.array(out, dtype=np.int64)


def discretize(xy: np.ndarray, free: np.ndarray, cell_size: float) -> Track | None:
    """The 8-connected cell track of positions in metres, or None if it cannot be made valid.

    Positions map to the cell containing them; a position on a blocked cell (a person brushing a wall) moves
    to the nearest free cell; repeated cells are merged and jumps filled with 8-connected steps.

    Args:
        xy: (N, 2) positions (x along columns, y along rows) in metres; the last is the destination.
        free: (H, W) bool walkable cells.
        cell_size: metres per cell.
    """
    H, W = free.shape
    rc = np.stack([np.floor(xy[:, 1] / cell_size), np.floor(xy[:, 0] / cell_size)], axis=1).astype(np.int64)
    rc = np.clip(rc, 0, [H - 1, W - 1])
    _, (ir, ic) = ndimage.distance_transform_edt(~free, return_indices=True)
    for _ in range(3):
        rc = np.stack([ir[rc[:, 0], rc[:, 1]], ic[rc[:, 0], rc[:, 1]]], axis=1)
        rc = connect_cells(rc)
        if free[rc[:, 0], rc[:, 1]].all():
            break
    else:
        return None
    if len(rc) < 2:
        return None
    try:
        check_track(rc, rc[-1], free, "simulated track")
    except ValueError:
        return None
    return Track(rc, rc[-1].copy())


def check_track(cells: np.ndarray, goal: np.ndarray, free: np.ndarray, where: str) -> None:
    """Raise a ValueError naming ``where`` unless the track stays on the map and on free cells, is
    8-connected (each cell an 8-neighbour of the previous, no repeats in a row) and ends at a free goal.

    Args:
        cells: (K, 2) int (row, col) cells.
        goal: (2,) int (row, col).
        free: (H, W) bool walkable cells.
        where: names the track in the message (file and index).
    """
    H, W = free.shape
    cells = np.asarray(cells)
    goal = np.asarray(goal)
    if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) < 2:
        raise ValueError(f"{where}: cells must be a list of at least two [row, col] pairs")
    if goal.shape != (2,):
        raise ValueError(f"{where}: goal must be [row, col]")
    inside = lambda rc: (rc[..., 0] >= 0) & (rc[..., 0] < H) & (rc[..., 1] >= 0) & (rc[..., 1] < W)  # noqa: E731
    if not inside(goal):
        raise ValueError(f"{where}: goal {goal.tolist()} is outside the {H}x{W} map")
    if not free[goal[0], goal[1]]:
        raise ValueError(f"{where}: goal {goal.tolist()} is in an obstacle")
    out = ~inside(cells)
    if out.any():
        k = int(np.argmax(out))
        raise ValueError(f"{where}: cell {k} {cells[k].tolist()} leaves the {H}x{W} map")
    blocked = ~free[cells[:, 0], cells[:, 1]]
    if blocked.any():
        k = int(np.argmax(blocked))
        raise ValueError(f"{where}: cell {k} {cells[k].tolist()} enters an obstacle")
    step = np.abs(np.diff(cells, axis=0)).max(axis=1)
    bad = step != 1
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(
            f"{where}: cells {k} {cells[k].tolist()} and {k + 1} {cells[k + 1].tolist()} are not 8-connected "
            "(each cell must be one of the 8 neighbours of the previous one)"
        )
    if (cells[-1] != goal).any():
        raise ValueError(f"{where}: the track ends at {cells[-1].tolist()}, not at its goal {goal.tolist()}")
