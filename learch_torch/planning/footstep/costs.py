"""Terrain under a foot: per-placement cost, feasibility and height, computed once per board (vectorised).

A placement is a lattice cell and a heading. For the biped the footprint rectangle is sampled on the height map
(bilinear, about 1 cm apart), a plane is fitted to the samples inside it by least squares, and the placement is
scored by the plane's slope, the RMS residual (roughness) and the largest deviation from the plane within a band
around the footprint (edge proximity: a drop or a wall beside the foot); it is infeasible when any sample lies
off the board, the plane is too steep, or the terrain under the foot departs from the plane by more than the
foot can rest on. For the quadruped's point feet the same quantities come from a plane fitted over a small
square around each height-map cell (linear filters), and a body pose is scored by its four footholds.

Reason codes (``REASONS``) say why a placement is infeasible; the planner's errors quote them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from learch_torch.planning.footstep.robots import Biped, Quadruped

REASONS = ("feasible", "off the board", "too steep", "too uneven", "beyond the legs' reach")
OK, OFF_BOARD, TOO_STEEP, TOO_UNEVEN, NO_REACH = range(5)


@dataclass(frozen=True)
class PlacementCosts:
    """Terrain terms of every placement of one board.

    Attributes:
        cost: (T, ny, nx) float64 terrain cost of standing at cell (r, c) with heading t (inf where infeasible).
        height: (T, ny, nx) float64 height (m) of the foot (biped) or the mean foot height (quadruped).
        reason: (T, ny, nx) int8 index into ``REASONS`` (0 where feasible).
    """

    cost: np.ndarray
    height: np.ndarray
    reason: np.ndarray


def _rotations(headings: int) -> tuple[np.ndarray, np.ndarray]:
    theta = 2 * np.pi * np.arange(headings) / headings
    return np.cos(theta), np.sin(theta)


def _sample(
    heights: np.ndarray, cell_size: float, x: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear heights at map points x, y (any equal shapes) and whether each lies on the board."""
    h, w = heights.shape
    col, row = x / cell_size, y / cell_size
    on = (col >= 0) & (col <= w - 1) & (row >= 0) & (row <= h - 1)
    z = ndimage.map_coordinates(heights, [row.ravel(), col.ravel()], order=1, mode="nearest").reshape(x.shape)
    return z, on


def footprint_offsets(robot: Biped, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Foot-frame sample offsets: (P, 2) inside the footprint and (Q, 2) in the band of width ``margin`` around it.

    Samples are about ``spacing`` apart and include the footprint's border.
    """

    def grid(half_l: float, half_w: float) -> np.ndarray:
        nl = max(2, int(np.ceil(2 * half_l / spacing)) + 1)
        nw = max(2, int(np.ceil(2 * half_w / spacing)) + 1)
        u, v = np.meshgrid(np.linspace(-half_l, half_l, nl), np.linspace(-half_w, half_w, nw), indexing="ij")
        return np.column_stack([u.ravel(), v.ravel()])

    inside = grid(robot.foot_length / 2, robot.foot_width / 2)
    outer = grid(robot.foot_length / 2 + robot.margin, robot.foot_width / 2 + robot.margin)
    ring = outer[
        (np.abs(outer[:, 0]) > robot.foot_length / 2 + 1e-9)
        | (np.abs(outer[:, 1]) > robot.foot_width / 2 + 1e-9)
    ]
    return inside, ring


def biped_placements(
    robot: Biped,
    heights: np.ndarray,
    cell_size: float,
    lattice_cell: float,
    shape: tuple[int, int],
    headings: int,
) -> PlacementCosts:
    """Terrain terms of the biped's foot at every lattice cell (centres ``(c, r) * lattice_cell``) and heading.

    Args:
        robot: the biped (footprint, limits, weights).
        heights: (H, W) float heights (m).
        cell_size: metres per height-map cell.
        lattice_cell: metres per lattice cell.
        shape: (ny, nx) lattice cells.
        headings: T, the number of discrete headings (heading t is 2 pi t / T).

    Returns:
        :class:`PlacementCosts` of shape (T, ny, nx).
    """
    ny, nx = shape
    inside, ring = footprint_offsets(robot, min(0.015, robot.foot_width / 4))
    offs = np.concatenate([inside, ring])  # (P + Q, 2) foot frame
    p = len(inside)
    ys, xs = np.meshgrid(np.arange(ny) * lattice_cell, np.arange(nx) * lattice_cell, indexing="ij")
    cos, sin = _rotations(headings)
    cost = np.empty((headings, ny, nx))
    height = np.empty((headings, ny, nx))
    reason = np.zeros((headings, ny, nx), dtype=np.int8)
    w = robot.costs
    # the sampled rectangle maps to itself under a half turn, so heading t + T/2 repeats heading t
    distinct = headings // 2 if headings % 2 == 0 else headings
    for t in range(distinct):  # one vectorised pass per heading
        mx = cos[t] * offs[:, 0] - sin[t] * offs[:, 1]  # (P + Q,) map-frame offsets
        my = sin[t] * offs[:, 0] + cos[t] * offs[:, 1]
        z, on = _sample(heights, cell_size, xs[..., None] + mx, ys[..., None] + my)  # (ny, nx, P + Q)
        design = np.column_stack([np.ones(p), mx[:p], my[:p]])  # (P, 3) plane a + b dx + c dy
        plane = z[..., :p] @ np.linalg.pinv(design).T  # (ny, nx, 3)
        full = np.column_stack([np.ones(len(offs)), mx, my])
        resid = z - plane @ full.T  # (ny, nx, P + Q)
        slope = np.hypot(plane[..., 1], plane[..., 2])
        rough = np.sqrt(np.mean(resid[..., :p] ** 2, axis=-1))
        uneven = np.abs(resid[..., :p]).max(-1)
        edge = np.abs(resid).max(-1)
        r = np.zeros((ny, nx), dtype=np.int8)
        r[uneven > robot.max_unevenness] = TOO_UNEVEN
        r[slope > robot.max_slope] = TOO_STEEP
        r[~on[..., :p].all(-1)] = OFF_BOARD
        c = w.slope * slope + w.roughness * 100 * rough + w.edge * 100 * edge
        cost[t] = np.where(r == OK, c, np.inf)
        height[t] = plane[..., 0]
        reason[t] = r
    if distinct < headings:
        cost[distinct:], height[distinct:], reason[distinct:] = (
            cost[:distinct],
            height[:distinct],
            reason[:distinct],
        )
    return PlacementCosts(cost, height, reason)


def point_foot_maps(robot: Quadruped, heights: np.ndarray, cell_size: float) -> dict[str, np.ndarray]:
    """(H, W) maps of a point foot standing on each height-map cell: ``height``, ``slope``, ``rough``,
    ``uneven`` and ``edge`` (see :func:`quadruped_placements`).

    A plane ``a + b dx + c dy`` is fitted over the (2k+1)^2 window of side ``foot_window`` by least squares (one
    correlation kernel per parameter). ``uneven`` is the window's height range beyond what the plane explains
    (a plane spans ``(|b| + |c|) * side`` over a square), ``edge`` the same over a window three times as wide.
    """
    z = heights.astype(np.float64)
    k = max(1, int(round(robot.foot_window / cell_size / 2)))
    off = np.arange(-k, k + 1) * cell_size
    dy, dx = np.meshgrid(off, off, indexing="ij")
    design = np.column_stack([np.ones(dx.size), dx.ravel(), dy.ravel()])
    kernels = np.linalg.pinv(design).reshape(3, 2 * k + 1, 2 * k + 1)
    a, b, c = (ndimage.correlate(z, kern, mode="nearest") for kern in kernels)
    mean_sq = ndimage.uniform_filter(z * z, 2 * k + 1, mode="nearest")
    # mean residual^2 = mean z^2 - beta . (X^T z) / K for the least-squares beta
    xtz = [
        ndimage.correlate(z, (design[:, j] / dx.size).reshape(2 * k + 1, 2 * k + 1), mode="nearest")
        for j in range(3)
    ]
    rough = np.sqrt(np.maximum(mean_sq - (a * xtz[0] + b * xtz[1] + c * xtz[2]), 0.0))
    grad = np.abs(b) + np.abs(c)

    def excess(side_cells: int) -> np.ndarray:
        rng = ndimage.maximum_filter(z, side_cells, mode="nearest") - ndimage.minimum_filter(
            z, side_cells, mode="nearest"
        )
        return np.maximum(rng - grad * (side_cells - 1) * cell_size, 0.0)

    return {
        "height": a,
        "slope": np.hypot(b, c),
        "rough": rough,
        "uneven": excess(2 * k + 1),
        "edge": excess(3 * (2 * k) + 1),
    }


def quadruped_placements(
    robot: Quadruped,
    heights: np.ndarray,
    cell_size: float,
    lattice_cell: float,
    shape: tuple[int, int],
    headings: int,
) -> PlacementCosts:
    """Terrain terms of the quadruped's nominal stance for every body pose of the lattice.

    A pose's cost is the sum over its four footholds of ``slope * slope + roughness * rough_cm + edge * edge_cm``
    (:func:`point_foot_maps` read at the foothold's cell); it is infeasible when a foot is off the board, too
    steep, too uneven, or more than ``max_leg_offset`` above or below the mean of the four foot heights.

    Returns:
        :class:`PlacementCosts` of shape (T, ny, nx); ``height`` is the mean foot height.
    """
    ny, nx = shape
    maps = point_foot_maps(robot, heights, cell_size)
    w = robot.costs
    foot_cost = w.slope * maps["slope"] + w.roughness * 100 * maps["rough"] + w.edge * 100 * maps["edge"]
    foot_reason = np.where(maps["uneven"] > robot.max_unevenness, TOO_UNEVEN, OK).astype(np.int8)
    foot_reason[maps["slope"] > robot.max_slope] = TOO_STEEP
    feet = np.asarray(robot.feet, dtype=np.float64)  # (4, 2)
    ys, xs = np.meshgrid(np.arange(ny) * lattice_cell, np.arange(nx) * lattice_cell, indexing="ij")
    cos, sin = _rotations(headings)
    h, wd = heights.shape
    cost = np.empty((headings, ny, nx))
    height = np.empty((headings, ny, nx))
    reason = np.zeros((headings, ny, nx), dtype=np.int8)
    for t in range(headings):
        fx = xs[..., None] + cos[t] * feet[:, 0] - sin[t] * feet[:, 1]  # (ny, nx, 4)
        fy = ys[..., None] + sin[t] * feet[:, 0] + cos[t] * feet[:, 1]
        col, row = np.rint(fx / cell_size).astype(np.int64), np.rint(fy / cell_size).astype(np.int64)
        on = (col >= 0) & (col < wd) & (row >= 0) & (row < h)
        col, row = np.clip(col, 0, wd - 1), np.clip(row, 0, h - 1)
        zf = maps["height"][row, col]  # (ny, nx, 4)
        mean = zf.mean(-1)
        r = np.where((np.abs(zf - mean[..., None]) > robot.max_leg_offset).any(-1), NO_REACH, OK).astype(
            np.int8
        )
        fr = foot_reason[row, col].max(-1)  # the worst foot's reason (TOO_UNEVEN < TOO_STEEP)
        r = np.where(fr > 0, fr, r)
        r[~on.all(-1)] = OFF_BOARD
        cost[t] = np.where(r == OK, foot_cost[row, col].sum(-1), np.inf)
        height[t] = mean
        reason[t] = r
    return PlacementCosts(cost, height, reason)
