"""Generated office floor plans: outer walls, a corridor, rooms with doors onto it, desks inside the rooms.

A plan is made in metres as a shapely polygon (the walkable area, what the jupedsim simulator walks people in)
and rasterised to square cells (default 15 cm, thesis 9.5.3): a cell is free when its centre lies in the
walkable area, and only the largest 8-connected free component is kept. Coordinates: x along columns, y along
rows, metres from the corner of cell (0, 0); cell (r, c) has its centre at ((c + 0.5) s, (r + 0.5) s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class FloorPlan:
    """An office floor plan.

    Attributes:
        free: (H, W) bool, True on walkable cells.
        cell_size: metres per cell.
        walkable: the walkable area in metres (a shapely Polygon), or None for a plan read from a PNG.
    """

    free: np.ndarray
    cell_size: float
    walkable: object = None

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.free.shape[0]), int(self.free.shape[1]))


def largest_component(free: np.ndarray) -> np.ndarray:
    """(H, W) bool: the largest 8-connected component of ``free``."""
    labels, n = ndimage.label(free, structure=np.ones((3, 3), bool))
    if n <= 1:
        return free.copy()
    sizes = np.bincount(labels.ravel())[1:]
    return labels == 1 + int(np.argmax(sizes))


def generate_floorplan(
    rng: np.random.Generator,
    width: float = 12.0,
    height: float = 9.0,
    cell_size: float = 0.15,
    wall: float = 0.3,
) -> FloorPlan:
    """A random office: a horizontal corridor, 2-4 rooms on each side with a door each, desks in the rooms.

    Args:
        rng: randomness.
        width, height: outer size in metres (x, y).
        cell_size: raster cell in metres.
        wall: wall thickness in metres.

    Returns:
        The :class:`FloorPlan` (walkable polygon and its raster).
    """
    from shapely import box
    from shapely.ops import unary_union

    corridor = rng.uniform(1.6, 2.2)
    y0 = rng.uniform(0.38, 0.52) * height  # corridor's lower edge
    y1 = y0 + corridor
    desks: list = []
    blocks = [  # outer walls
        box(0, 0, width, wall),
        box(0, height - wall, width, height),
        box(0, 0, wall, height),
        box(width - wall, 0, width, height),
    ]
    for lo, hi, door_side in ((wall, y0, y0), (y1, height - wall, y1)):  # rooms below and above the corridor
        n_rooms = int(rng.integers(2, 5))
        cuts = np.sort(rng.uniform(0.15, 0.85, n_rooms - 1)) * width
        edges = np.concatenate([[wall], cuts, [width - wall]])
        for x in cuts:  # room dividers
            blocks.append(box(x - wall / 2, lo, x + wall / 2, hi))
        # the corridor wall with one door per room
        wall_y = (door_side - wall, door_side) if door_side == y0 else (door_side, door_side + wall)
        x = edges[0]
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            door = rng.uniform(0.9, 1.3)
            dx = rng.uniform(a + 0.3, max(a + 0.31, b - door - 0.3))
            blocks.append(box(x, wall_y[0], dx, wall_y[1]))
            x = dx + door
            # desks: axis-aligned 1.2 x 0.7 m tables, kept clear of the door and the walls
            for _ in range(int(rng.integers(2, 6))):
                w, h = (1.2, 0.7) if rng.random() < 0.5 else (0.7, 1.2)
                if b - a < w + 1.4 or hi - lo < h + 1.6:
                    continue
                cx = rng.uniform(a + 0.7, b - w - 0.7)
                cy = (
                    rng.uniform(lo + 0.7, hi - h - 0.7)
                    if door_side == y1
                    else rng.uniform(lo + 0.7, hi - h - 0.9)
                )
                desk = box(cx, cy, cx + w, cy + h)
                if desk.distance(box(dx, wall_y[0] - 1.0, dx + door, wall_y[1] + 1.0)) > 0.6 and all(
                    desk.distance(o) > 0.8 for o in desks
                ):
                    desks.append(desk)
        blocks.append(box(x, wall_y[0], edges[-1] + wall, wall_y[1]))
    walkable = box(0, 0, width, height).difference(unary_union(blocks + desks))
    if walkable.geom_type != "Polygon":  # keep the largest piece
        walkable = max(walkable.geoms, key=lambda g: g.area)
    free = rasterize(walkable, width, height, cell_size)
    return FloorPlan(free, cell_size, walkable)


def rasterize(walkable: object, width: float, height: float, cell_size: float) -> np.ndarray:
    """(H, W) bool raster of a polygon: cell centres inside it, largest 8-connected component."""
    from shapely import contains_xy

    H, W = int(round(height / cell_size)), int(round(width / cell_size))
    ys = (np.arange(H) + 0.5) * cell_size
    xs = (np.arange(W) + 0.5) * cell_size
    X, Y = np.meshgrid(xs, ys)
    free = contains_xy(walkable, X.ravel(), Y.ravel()).reshape(H, W)
    return largest_component(free)
