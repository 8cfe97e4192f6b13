"""The explicit footstep lattice of one board: every state, every feasible step and its cost, as arrays.

States are discretised poses: a lattice cell (r, c) with centre ``(x, y) = (c, r) * cell`` in the map frame, a
heading ``t`` (``2 pi t / T``) and, for the biped, which foot is the stance foot. State index
``s = (layer * ny + r) * nx + c`` with ``layer = foot * T + t`` (biped; foot 0 left, 1 right) or ``layer = t``
(quadruped). A displacement of the robot's set, turned by the heading and rounded to whole cells, gives the same
cell shift from every cell of a layer, so the lattice is built with one broadcast over (layer, cell, action):
no Python code runs per state or per edge, and the search over it is the compiled ``graph_astar``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from learch_torch.planning.footstep.costs import PlacementCosts, biped_placements, quadruped_placements
from learch_torch.planning.footstep.robots import Biped, Quadruped, check_robot

MAX_STATES = 4_000_000


@dataclass(frozen=True, eq=False)
class FootstepLattice:
    """A board's footstep lattice.

    Attributes:
        robot: the walker.
        cell: metres per lattice cell.
        shape: (ny, nx) lattice cells; the same grid serves 2-D heuristics (cost maps of this shape).
        headings: T.
        targets: (S, A) int64 successor of state s under action a, -1 where the step is infeasible.
        weights: (S, A) float64 step cost (inf where infeasible).
        body: (S, 2) float64 map-frame body position of every state.
        placement: the per-placement terrain terms the costs came from.
    """

    robot: Biped | Quadruped
    cell: float
    shape: tuple[int, int]
    headings: int
    targets: np.ndarray
    weights: np.ndarray
    body: np.ndarray
    placement: PlacementCosts

    @property
    def num_states(self) -> int:
        return int(self.targets.shape[0])

    @property
    def num_layers(self) -> int:
        return self.headings * self.robot.layers_per_heading

    @property
    def num_edges(self) -> int:
        return int((self.targets >= 0).sum())

    def decompose(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(foot, t, r, c) int64 arrays of state indices (foot is 0 for the quadruped)."""
        ny, nx = self.shape
        s = np.asarray(states, dtype=np.int64)
        c, rest = s % nx, s // nx
        r, layer = rest % ny, rest // ny
        return layer // self.headings, layer % self.headings, r, c

    def index(self, foot: int, t: int, r: int, c: int) -> int:
        """The state index of (foot, heading t, row r, column c)."""
        ny, nx = self.shape
        return int(((foot * self.headings + t) * ny + r) * nx + c)

    def without_edges(self) -> FootstepLattice:
        """A copy that keeps the states (body positions, placements) but no steps: (S, 0) targets and weights.

        Enough for everything that reads states only (body cells, 2-D grids, heuristics over states) at a
        fraction of the memory (about 16 bytes per state instead of 16 per state and action plus the CSR)."""
        empty = np.zeros((self.num_states, 0), dtype=np.int64)
        return FootstepLattice(
            self.robot,
            self.cell,
            self.shape,
            self.headings,
            empty,
            empty.astype(np.float64),
            self.body,
            self.placement,
        )

    @cached_property
    def feasible(self) -> np.ndarray:
        """(S,) bool: the state's placement is feasible (terrain and reach)."""
        _, t, r, c = self.decompose(np.arange(self.num_states))
        return self.placement.reason[t, r, c] == 0

    @cached_property
    def euclidean_rate(self) -> float:
        """The largest k with ``weight >= k * |body displacement|`` on every edge: the cost per metre that makes
        ``k * distance`` an admissible, consistent heuristic."""
        src, act = np.nonzero(self.targets >= 0)
        d = np.linalg.norm(self.body[self.targets[src, act]] - self.body[src], axis=1)
        moving = d > 1e-12
        if not moving.any():
            return 0.0
        return float((self.weights[src, act][moving] / d[moving]).min())

    def foot_positions(self, states: np.ndarray) -> np.ndarray:
        """Map-frame footholds of states: (K, 2) the stance foot (biped) or (K, 4, 2) the four feet (quadruped)."""
        foot, t, r, c = self.decompose(states)
        centre = np.column_stack([c * self.cell, r * self.cell]).astype(np.float64)
        if isinstance(self.robot, Biped):
            return centre
        theta = 2 * np.pi * t / self.headings
        cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
        feet = np.asarray(self.robot.feet)
        return np.stack(
            [
                centre[:, 0:1] + cos * feet[:, 0] - sin * feet[:, 1],
                centre[:, 1:2] + sin * feet[:, 0] + cos * feet[:, 1],
            ],
            -1,
        )

    @cached_property
    def _base_csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """CSR over S + 1 nodes with one reserved goal slot per state (a zero-cost self-loop until a query points
        it at the virtual goal node S), so a query only rewrites the slots of its goal region."""
        s = self.num_states
        targets = np.concatenate([self.targets, np.arange(s, dtype=np.int64)[:, None]], axis=1)
        weights = np.concatenate([self.weights, np.zeros((s, 1))], axis=1)
        valid = targets >= 0
        counts = valid.sum(1)
        indptr = np.zeros(s + 2, dtype=np.int64)
        np.cumsum(counts, out=indptr[1 : s + 1])
        indptr[s + 1] = indptr[s]
        return (
            indptr,
            targets[valid],
            weights[valid],
            indptr[1 : s + 1] - 1,
        )  # the slot is each row's last edge

    @cached_property
    def zero_weights(self) -> np.ndarray:
        """(E,) zeros shaped like :meth:`csr`'s weights: the edge weights of greedy best-first search."""
        return np.zeros_like(self._base_csr[2])

    def csr(self, goal_states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CSR adjacency over S + 1 nodes: the lattice's steps and a zero-cost edge from every goal state to the
        virtual goal node S (other states keep a zero-cost self-loop, which no search ever follows).

        Args:
            goal_states: (S,) bool mask of the goal region.

        Returns:
            (indptr (S + 2,), indices (E,), weights (E,)); ``indices`` is a fresh array, the others are shared
            with the lattice (read-only use).
        """
        indptr, indices, weights, slot = self._base_csr
        out = indices.copy()
        out[slot[np.asarray(goal_states, dtype=bool)]] = self.num_states
        return indptr, out, weights


def _action_table(
    robot: Biped | Quadruped, headings: int, cell: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per (layer, action): row shift, column shift, target layer and action cost, each (L, A)."""
    disp = np.asarray(robot.displacements, dtype=np.float64)  # (A, 3)
    dx, dy, dk = disp[:, 0], disp[:, 1], disp[:, 2].astype(np.int64)
    w = robot.costs
    t = np.arange(headings)
    theta = 2 * np.pi * t / headings
    cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]  # (T, 1)
    if isinstance(robot, Biped):
        act = (
            w.constant
            + w.backward * (dx < 0)
            + w.sideways * np.maximum(dy - robot.separation, 0)
            + w.turn * np.abs(dk)
        )
        shifts, layers = [], []
        for foot in (0, 1):  # stance left: the right foot swings to the right (-y), turning clockwise
            side = 1.0 if foot == 1 else -1.0
            mx, my = cos * dx - sin * (side * dy), sin * dx + cos * (side * dy)  # (T, A)
            shifts.append((np.rint(my / cell), np.rint(mx / cell)))
            layers.append((1 - foot) * headings + (t[:, None] + int(side) * dk) % headings)
        dr = np.concatenate([s[0] for s in shifts]).astype(np.int64)
        dc = np.concatenate([s[1] for s in shifts]).astype(np.int64)
        tl = np.concatenate(layers).astype(np.int64)
        acost = np.broadcast_to(act, dr.shape)
    else:
        act = w.constant + w.backward * (dx < 0) + w.sideways * np.abs(dy) + w.turn * np.abs(dk)
        mx, my = cos * dx - sin * dy, sin * dx + cos * dy
        dr, dc = np.rint(my / cell).astype(np.int64), np.rint(mx / cell).astype(np.int64)
        tl = (t[:, None] + dk) % headings
        acost = np.broadcast_to(act, dr.shape)
    return dr, dc, tl, np.ascontiguousarray(acost)


def build_lattice(
    robot: Biped | Quadruped,
    heights: np.ndarray,
    cell_size: float,
    *,
    cell: float = 0.05,
    headings: int = 16,
    max_states: int = MAX_STATES,
) -> FootstepLattice:
    """Build the footstep lattice of a height map.

    Args:
        robot: a :class:`Biped` or :class:`Quadruped`.
        heights: (H, W) float heights (m), x along columns and y along rows.
        cell_size: metres per height-map cell.
        cell: metres per lattice cell (positions are multiples of it).
        headings: T discrete headings.
        max_states: refuse lattices larger than this (memory: about 16 bytes per state and action).

    Returns:
        The :class:`FootstepLattice`.

    Raises:
        ValueError: a bad height map or sizes, or a lattice of more than ``max_states`` states.
    """
    robot = check_robot(robot)
    z = np.asarray(heights)
    if z.ndim != 2 or z.dtype.kind not in "iuf" or z.dtype == np.bool_:
        raise ValueError(
            f"heights must be a 2-D real array (rows, cols), got dtype {z.dtype} and shape {z.shape}"
        )
    if not np.all(np.isfinite(z)):
        idx = np.unravel_index(int(np.argmax(~np.isfinite(z))), z.shape)
        raise ValueError(f"heights[{idx[0]}, {idx[1]}] is {float(z[idx])!r}; heights must be finite")
    if not (np.isfinite(cell_size) and cell_size > 0 and np.isfinite(cell) and cell > 0):
        raise ValueError(f"cell_size and cell must be > 0, got {cell_size!r} and {cell!r}")
    if not isinstance(headings, int) or headings < 1:
        raise ValueError(f"headings must be a positive integer, got {headings!r}")
    z = z.astype(np.float64)
    ny = int(np.floor((z.shape[0] - 1) * cell_size / cell + 1e-9)) + 1
    nx = int(np.floor((z.shape[1] - 1) * cell_size / cell + 1e-9)) + 1
    layers = headings * robot.layers_per_heading
    num = layers * ny * nx
    if num > max_states:
        raise ValueError(
            f"the lattice would have {num} states ({layers} layers of {ny} x {nx} cells), more than max_states="
            f"{max_states}: use a coarser cell or fewer headings"
        )
    if isinstance(robot, Biped):
        place = biped_placements(robot, z, cell_size, cell, (ny, nx), headings)
    else:
        place = quadruped_placements(robot, z, cell_size, cell, (ny, nx), headings)
    dr, dc, tl, acost = _action_table(robot, headings, cell)  # (L, A)
    tof = np.arange(layers) % headings  # heading of each layer
    pcost = place.cost[tof]  # (L, ny, nx)
    pheight = place.height[tof]
    rows = np.arange(ny)[None, :, None, None]
    cols = np.arange(nx)[None, None, :, None]
    rr = rows + dr[:, None, None, :]  # (L, ny, nx, A)
    cc = cols + dc[:, None, None, :]
    inside = (rr >= 0) & (rr < ny) & (cc >= 0) & (cc < nx)
    rr, cc = np.clip(rr, 0, ny - 1), np.clip(cc, 0, nx - 1)
    tla = np.broadcast_to(tl[:, None, None, :], rr.shape)
    target = (tla * ny + rr) * nx + cc
    tcost = pcost.reshape(-1)[target]
    dz = np.abs(pheight.reshape(-1)[target] - pheight[..., None])
    src_ok = np.isfinite(pcost)[..., None]
    valid = inside & src_ok & np.isfinite(tcost) & (dz <= robot.max_height_change)
    weight = acost[:, None, None, :] + tcost + robot.costs.height_change * dz
    a = dr.shape[1]
    targets = np.where(valid, target, -1).reshape(num, a)
    weights = np.where(valid, weight, np.inf).reshape(num, a)
    # body positions
    layer = np.arange(layers)[:, None, None]
    t = layer % headings
    xs = np.broadcast_to(np.arange(nx)[None, None, :] * cell, (layers, ny, nx)).astype(np.float64)
    ys = np.broadcast_to(np.arange(ny)[None, :, None] * cell, (layers, ny, nx)).astype(np.float64)
    if isinstance(robot, Biped):  # the body stands half the separation from the stance foot toward the other
        side = np.where(layer // headings == 0, -1.0, 1.0) * robot.separation / 2
        theta = 2 * np.pi * t / headings
        xs = xs - np.sin(theta) * side
        ys = ys + np.cos(theta) * side
    body = np.stack([xs.reshape(-1), ys.reshape(-1)], -1)
    return FootstepLattice(robot, float(cell), (ny, nx), headings, targets, weights, body, place)
