"""Learning a footstep planner's heuristic from its own body trajectories (thesis 6.6.2).

1. The footstep planner plans optimally on training boards; the body trajectory of each plan, rasterised into
   an 8-connected path on the lattice's xy grid, is a demonstration for a 2-D grid planner.
2. MmpBoost (thesis 6.6, Algorithm 12) with 10-leaf regression trees learns, through the ordinary
   :class:`~learch_torch.core.Trainer`, a cost map of height-map features under which the 2-D planner
   (:class:`~learch_torch.planning.GridPathPlanner`) reproduces those paths.
3. The heuristic of a footstep state is the 2-D cost-to-go (:func:`~learch_torch.planning.cost_to_go`) to the
   goal's cell at the state's body cell, times a scale in footstep-cost units per 2-D cost unit. The scale is
   the least-squares fit ``sum(R g) / sum(g^2)`` of the footstep planner's true remaining cost R to the 2-D
   cost-to-go g over every state of the training plans, so that the uninflated heuristic is the 2-D planner's
   best estimate of the footstep cost-to-go (not a bound). The engineered map gets its scale the same way.
   :func:`fit_scale` also has a quantile rule (the largest scale at which the heuristic is at most the true
   remaining cost on a given fraction of the training-plan states), and :func:`select_scale` picks among
   candidate scales on validation boards: the fastest whose mean cost excess over the optimum is within a bound.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy import ndimage

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.learners.linear_mmp import SubgradientStep
from learch_torch.core.learners.mmpboost import MmpBoost
from learch_torch.core.regressors import TreeRegressor
from learch_torch.core.trainer import Trainer
from learch_torch.planning import GridPathPlanner, cost_to_go, visitation_from_path
from learch_torch.planning.footstep import (
    FootstepLattice,
    FootstepPlan,
    body_cells,
    euclidean_heuristic,
    grid_heuristic,
    grid_shape,
    nearest_cells,
    plan_footsteps,
)
from learch_torch.tasks.footstep_heuristic.features import engineered_costs, map_features


@dataclass(frozen=True)
class Query:
    """A planning query: start body pose (x, y, heading), goal point (x, y), goal radius (m)."""

    start: tuple[float, float, float]
    goal: tuple[float, float]
    radius: float = 0.15


def sample_query(extent: tuple[float, float], rng: np.random.Generator, margin: float = 0.3) -> Query:
    """Start on the board's left flat end, goal on its right one (boards have 0.45 m of flat ground at each end).

    Args:
        extent: (length along x, width along y) of the board (m).
        rng: the random generator.
        margin: distance kept from the long sides (m).
    """
    length, width = extent
    start = (
        float(rng.uniform(0.15, 0.3)),
        float(rng.uniform(margin, width - margin)),
        float(rng.uniform(-0.4, 0.4)),
    )
    goal = (float(rng.uniform(length - 0.3, length - 0.15)), float(rng.uniform(margin, width - margin)))
    return Query(start, goal)


def body_path(lattice: FootstepLattice, plan: FootstepPlan, cell: float | None = None) -> np.ndarray:
    """(K, 2) int64 8-connected path through the plan's body cells (no repeats) on the 2-D grid of ``cell`` m
    (default the lattice's xy grid)."""
    cells = body_cells(lattice, plan.states, cell)
    pieces = [cells[:1]]
    for a, b in zip(cells[:-1], cells[1:], strict=True):  # one segment per footstep
        n = int(np.abs(b - a).max())
        if n:
            t = np.arange(1, n + 1)[:, None] / n
            pieces.append(np.rint(a + t * (b - a)).astype(np.int64))
    path = np.concatenate(pieces)
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    return path[keep]


def loss_field(shape: tuple[int, int], path: np.ndarray, radius: float = 2.0) -> np.ndarray:
    """(ny * nx,) float64 ``1 - exp(-d^2 / (2 radius^2))``, d the distance (cells) to the path (thesis 2.2)."""
    mask = np.ones(shape, dtype=bool)
    mask[path[:, 0], path[:, 1]] = False
    d = ndimage.distance_transform_edt(mask)
    return (1.0 - np.exp(-(d**2) / (2.0 * radius**2))).reshape(-1)


def make_examples(
    features: torch.Tensor, shape: tuple[int, int], paths: Sequence[np.ndarray], loss_scale: float, name: str
) -> list[Example]:
    """One grid example per demonstrated path; the paths of a board share its (ny * nx, d) feature block."""
    return [
        Example(
            features=features,
            demo=visitation_from_path(p, shape[1]),
            loss=loss_scale * loss_field(shape, p),
            planner=GridPathPlanner(shape, tuple(map(int, p[0])), tuple(map(int, p[-1]))),
            name=f"{name}/{j}",
            info={"path": p, "shape": shape},
        )
        for j, p in enumerate(paths)
    ]


def goal_cell(lattice: FootstepLattice, goal: Sequence[float], cell: float | None = None) -> tuple[int, int]:
    """(row, col) of the 2-D grid of ``cell`` m (default the lattice's xy grid) nearest the goal point."""
    r, c = nearest_cells(lattice, np.array([[goal[0], goal[1]]], dtype=np.float64), cell)[0]
    return int(r), int(c)


OPEN_BY = ("stance", "body")
BLOCK_BY = (*OPEN_BY, "lattice")


def open_cells(lattice: FootstepLattice, cell: float | None = None, by: str = "stance") -> np.ndarray:
    """(ny, nx) bool over the 2-D grid of ``cell`` m (default the lattice's): cells that some feasible lattice
    state (any heading, any stance foot) occupies.

    Args:
        lattice: the board's lattice.
        cell: metres per cell of the 2-D grid.
        by: ``"stance"``: the cell nearest the state's own lattice cell (the biped's stance foot, the quadruped's
            body centre); ``"body"``: the cell nearest its body position (the biped's body stands 5 cm beside
            the stance foot, so body cells reach 5 cm further over an obstacle than footholds; the quadruped's
            body is its lattice cell, so both give the same cells).

    Raises:
        ValueError: an unknown ``by``.
    """
    if by not in OPEN_BY:
        raise ValueError(f"open cells by {by!r}: choose one of {', '.join(OPEN_BY)}")
    ny, nx = grid_shape(lattice, cell)
    states = np.flatnonzero(lattice.feasible)
    if by == "body":
        rc = body_cells(lattice, states, cell)
    else:
        _, _, r, c = lattice.decompose(states)
        rc = nearest_cells(lattice, np.column_stack([c, r]) * lattice.cell, cell)
    out = np.zeros((ny, nx), dtype=bool)
    out[rc[:, 0], rc[:, 1]] = True
    return out


def blocked_cells(
    lattice: FootstepLattice, cell: float | None = None, by: str = "stance", core: int = 0
) -> np.ndarray:
    """(ny, nx) bool: the cells a blocking 2-D planner treats as impassable.

    Every cell no feasible state occupies (:func:`open_cells`) with ``core = 0``; with ``core = k > 0`` only the
    closed regions (8-connected) that hold a fully closed square of ``2 k + 1`` cells somewhere, the map's
    outside counting as closed (thinner regions, such as cracks a step can cross, stay open).

    Raises:
        ValueError: an unknown ``by`` or a negative ``core``.
    """
    if core < 0:
        raise ValueError(f"block core must be >= 0 cells, got {core!r}")
    blocked = ~open_cells(lattice, cell, by)
    if core > 0:
        labels, _ = ndimage.label(blocked, structure=np.ones((3, 3)))
        k = 2 * core + 1
        inner = ndimage.binary_erosion(blocked, np.ones((k, k)), border_value=1)
        blocked = np.isin(labels, np.unique(labels[inner & (labels > 0)]))
    return blocked


@dataclass(frozen=True)
class BodyMoves:
    """The graph of a 2-D planner that moves as the footstep robot's body can: every distinct cell-to-cell body
    move of a lattice's feasible steps on a 2-D grid.

    Attributes:
        shape: (ny, nx) of the 2-D grid.
        cell: metres per cell of the grid (None: the lattice's own cell).
        src, dst: (M,) int64 flat cell indices ``r * nx + c`` of each move, ``src != dst``, no move twice.
    """

    shape: tuple[int, int]
    cell: float | None
    src: np.ndarray
    dst: np.ndarray


_MOVE_BLOCK = 1 << 17  # states per block of body_moves' passes
_MOVES: dict[tuple[int, float | None], BodyMoves] = {}  # body_moves per live lattice (its targets array)


def body_moves(lattice: FootstepLattice, cell: float | None = None) -> BodyMoves:
    """The distinct body moves of the lattice's feasible steps on the 2-D grid of ``cell`` m (:class:`BodyMoves`).

    Two passes over the steps in blocks of states, no sort of the S * A steps: the first finds how many cells a
    step can move the body, the second marks each step's move in an (ny * nx, K) table of the K cell offsets.
    Computed once per lattice and grid cell and kept while the lattice lives (the moves do not depend on the
    goal), so the learned and the engineered map on one board share it.

    Raises:
        ValueError: a lattice without steps (:meth:`FootstepLattice.without_edges`).
    """
    key = (id(lattice.targets), None if cell is None else float(cell))
    hit = _MOVES.get(key)
    if hit is not None:
        return hit
    if lattice.targets.shape[1] == 0:
        raise ValueError("the lattice has no steps (without_edges): the lattice-graph 2-D planner needs them")
    ny, nx = grid_shape(lattice, cell)
    rc = body_cells(lattice, None, cell).astype(np.int32)
    r, c = rc[:, 0], rc[:, 1]

    def steps() -> Iterator[tuple[np.ndarray, np.ndarray]]:  # (source, target) states, in row blocks
        for i in range(0, lattice.num_states, _MOVE_BLOCK):
            block = lattice.targets[i : i + _MOVE_BLOCK]
            s, a = np.nonzero(block >= 0)
            yield s + i, block[s, a]

    reach = 0
    for s, t in steps():
        if len(s):
            reach = max(reach, int(np.abs(r[t] - r[s]).max()), int(np.abs(c[t] - c[s]).max()))
    width = 2 * reach + 1
    seen = np.zeros((ny * nx, width * width), dtype=bool)
    for s, t in steps():
        seen[r[s] * nx + c[s], (r[t] - r[s] + reach) * width + (c[t] - c[s] + reach)] = True
    seen[:, reach * width + reach] = False  # a step that keeps the body in its cell is no 2-D move
    src, k = np.nonzero(seen)
    dr, dc = k // width - reach, k % width - reach
    dst = (src // nx + dr) * nx + (src % nx + dc)
    moves = BodyMoves((ny, nx), key[1], src.astype(np.int64), dst.astype(np.int64))
    _MOVES[key] = moves
    weakref.finalize(lattice.targets, _MOVES.pop, key, None)
    return moves


def lattice_cost_to_go(
    lattice: FootstepLattice,
    costs: np.ndarray,
    goal: Sequence[int],
    cell: float | None = None,
    moves: BodyMoves | None = None,
) -> np.ndarray:
    """(ny, nx) cost-to-go to the ``goal`` cell of a 2-D planner that moves only as the footstep robot's body can.

    The graph's nodes are the cells of the 2-D grid of ``cell`` m; it has an edge a -> b wherever a feasible step
    of the lattice moves the body from cell a to cell b (a != b, :func:`body_moves`), of cost
    ``|b - a| (costs[a] + costs[b]) / 2`` (cells; the 8-connected grid's geometric model for neighbours). Steps
    over a crack stay possible and walls are impassable, whatever the costs say. Cells that cannot reach the goal
    are ``inf``.

    Args:
        lattice: the board's lattice (with its steps unless ``moves`` is given).
        costs: (ny, nx) positive 2-D costs.
        goal: (row, col) of the goal cell.
        cell: metres per cell of the 2-D grid (None: the lattice's).
        moves: the lattice's :func:`body_moves` on that grid, e.g. kept from before
            :meth:`FootstepLattice.without_edges` (None: computed from the lattice's steps).

    Raises:
        ValueError: a lattice without steps and no ``moves``, moves of another grid, or a cost map of another
            shape.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    ny, nx = grid_shape(lattice, cell)
    c = np.asarray(costs, dtype=np.float64)
    if c.shape != (ny, nx):
        raise ValueError(f"costs must have the 2-D grid's shape {(ny, nx)}, got {c.shape}")
    if moves is None:
        moves = body_moves(lattice, cell)
    elif moves.shape != (ny, nx):
        raise ValueError(
            f"body moves are of a {moves.shape} grid, the 2-D planner's is {(ny, nx)}: pass the "
            "moves of this lattice and grid cell"
        )
    n = ny * nx
    a, b = moves.src, moves.dst
    flat = c.reshape(-1)
    w = np.hypot(a // nx - b // nx, a % nx - b % nx) * 0.5 * (flat[a] + flat[b])
    reverse = csr_matrix((w, (b, a)), shape=(n, n))  # Dijkstra from the goal along reversed moves
    g = int(goal[0]) * nx + int(goal[1])
    return dijkstra(reverse, directed=True, indices=g).reshape(ny, nx)


@dataclass
class NavigationHeuristic:
    """A 2-D navigation planner used as the footstep planner's heuristic.

    Args:
        model: the learned cost function over :func:`map_features` (None: the engineered cost map).
        scale: footstep-cost units per unit of 2-D cost-to-go.
        grid_cell: metres per cell of the 2-D planner's grid (None: the footstep lattice's cell).
        clearance: the model reads the clearance features too (:data:`CLEARANCE_NAMES`).
        block_infeasible: the 2-D planner treats as blocked every grid cell that no feasible lattice state
            occupies (:func:`open_cells`, at any heading or stance foot); blocked cells read the field of their
            nearest reachable cell.
        block_by: which cell of a state counts for ``block_infeasible`` (``by`` of :func:`open_cells`), or
            ``"lattice"``: the 2-D planner moves along the body moves of the lattice's feasible steps
            (:func:`lattice_cost_to_go`; needs a lattice with its steps).
        block_core: with ``block_infeasible``, block only the closed regions (8-connected) that hold a fully
            closed square of ``2 block_core + 1`` cells somewhere (the map's outside counts as closed): thinner
            ones, such as cracks a step can cross, stay open. 0 blocks every closed cell.
        value_weights: weights u of the value features (:data:`VALUE_FEATURES`, :func:`value_fields`) of
            maximum margin structured regression with value features (thesis 8.5): the heuristic is
            ``max(scale * field + sum_j u_j phi_j, 0)``; empty (the default): ``scale * field``.
    """

    model: CostFunction | None = None
    scale: float = 1.0
    grid_cell: float | None = None
    clearance: bool = False
    block_infeasible: bool = False
    block_by: str = "stance"
    block_core: int = 0
    value_weights: tuple[float, ...] = ()

    def shape(self, lattice: FootstepLattice) -> tuple[int, int]:
        """(ny, nx) of the 2-D planner's grid over the lattice's extent."""
        return grid_shape(lattice, self.grid_cell)

    def cost_map(self, heights: np.ndarray, cell_size: float, lattice: FootstepLattice) -> np.ndarray:
        """(ny, nx) float64 positive costs of the 2-D planner on its grid."""
        cell, shape = self.grid_cell or lattice.cell, self.shape(lattice)
        if self.model is None:
            return engineered_costs(heights, cell_size, cell, shape)
        feats = torch.from_numpy(map_features(heights, cell_size, cell, shape, clearance=self.clearance))
        with torch.no_grad():
            return self.model.costs(feats).cpu().numpy().astype(np.float64).reshape(shape)

    def field(
        self,
        heights: np.ndarray,
        cell_size: float,
        lattice: FootstepLattice,
        goal: Sequence[float],
        moves: BodyMoves | None = None,
    ) -> np.ndarray:
        """(ny, nx) unscaled 2-D cost-to-go to the goal's cell; ``moves``: the lattice's :func:`body_moves` for
        ``block_by="lattice"`` on a lattice kept without its steps (None: from the lattice's steps)."""
        costs = self.cost_map(heights, cell_size, lattice)
        goal_rc = goal_cell(lattice, goal, self.grid_cell)
        if not self.block_infeasible:
            return cost_to_go(costs, goal_rc)
        if self.block_by == "lattice":
            field = lattice_cost_to_go(lattice, costs, goal_rc, self.grid_cell, moves)
        else:
            blocked = blocked_cells(lattice, self.grid_cell, self.block_by, self.block_core)
            blocked[goal_rc] = False
            field = cost_to_go(np.where(blocked, np.inf, costs), goal_rc)
        bad = ~np.isfinite(field)
        # blocked or cut-off cells read their nearest reachable cell (bilinear reads stay finite)
        if bad.any():
            _, (ri, ci) = ndimage.distance_transform_edt(bad, return_indices=True)
            field = field[ri, ci]
        return field

    def __call__(
        self, heights: np.ndarray, cell_size: float, lattice: FootstepLattice, goal: Sequence[float]
    ) -> np.ndarray:
        """(S,) heuristic over the lattice's states, in footstep-cost units."""
        field = self.field(heights, cell_size, lattice, goal)
        if not self.value_weights:
            return grid_heuristic(lattice, field, self.scale, cell=self.grid_cell)
        values = self.with_values(field, heights, cell_size, lattice, goal)
        return grid_heuristic(lattice, values, 1.0, cell=self.grid_cell)

    def with_values(
        self,
        field: np.ndarray,
        heights: np.ndarray,
        cell_size: float,
        lattice: FootstepLattice,
        goal: Sequence[float],
    ) -> np.ndarray:
        """(ny, nx) ``max(scale * field + sum_j u_j phi_j, 0)``: the value approximator of thesis 8.5 (the
        planned cost-to-go plus a linear combination of value features) on the 2-D grid."""
        phi = value_fields(heights, cell_size, lattice, goal, self.grid_cell)[: len(self.value_weights)]
        u = np.asarray(self.value_weights, dtype=np.float64)
        return np.maximum(self.scale * field + np.tensordot(u, phi, axes=1), 0.0)

    def state_dict(self) -> dict[str, Any]:
        """The heuristic as plain containers and tensors (``torch.load(..., weights_only=True)`` reads it back):
        the cost function's state (None: the engineered map), the scale and the 2-D planner's settings."""
        return {
            "model": None if self.model is None else self.model.state_dict(),
            "scale": self.scale,
            "grid_cell": self.grid_cell,
            "clearance": self.clearance,
            "block_infeasible": self.block_infeasible,
            "block_by": self.block_by,
            "block_core": self.block_core,
        } | ({"value_weights": [float(u) for u in self.value_weights]} if self.value_weights else {})

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any]) -> NavigationHeuristic:
        """The heuristic of :meth:`state_dict` (files written before ``block_*`` existed read their defaults).

        Raises:
            KeyError, TypeError, ValueError: a state of something else.
        """
        model = None if state["model"] is None else CostFunction.from_state_dict(state["model"])
        cell = state.get("grid_cell")
        return cls(
            model,
            float(state["scale"]),
            None if cell is None else float(cell),
            bool(state.get("clearance")),
            bool(state.get("block_infeasible", False)),
            str(state.get("block_by", "stance")),
            int(state.get("block_core", 0)),
            tuple(float(u) for u in state.get("value_weights", ())),
        )

    def save(self, path: str | Path) -> None:
        """Write :meth:`state_dict` to ``path`` (``torch.save``)."""
        torch.save(self.state_dict(), path)

    @classmethod
    def load(cls, path: str | Path) -> NavigationHeuristic:
        """A heuristic file: the ``learned.pt`` of ``bench_footstep_heuristic.py`` or a checkpoint of
        ``learch-train task=footstep_heuristic`` (``best.pt``, ``last.pt``), read with ``weights_only=True``.

        Raises:
            ValueError: one line naming the file: missing, unreadable, refused (it holds Python objects other
                than tensors and plain containers, which could run code when unpickled), or not a heuristic.
        """
        return cls.from_state_dict(read_heuristic_state(path))


VALUE_FEATURES = ("euclidean", "engineered")
"""The value features of thesis 8.5 (footnote 3) on the 2-D grid: the Euclidean distance to the goal point (m)
and the cost-to-go of the hand-engineered cost map (an expert planner's estimate, 2-D cost units)."""


def value_fields(
    heights: np.ndarray,
    cell_size: float,
    lattice: FootstepLattice,
    goal: Sequence[float],
    grid_cell: float | None = None,
) -> np.ndarray:
    """(2, ny, nx) float64 value features of every 2-D grid cell (:data:`VALUE_FEATURES`): the Euclidean
    distance from the cell's centre to the goal point, and the engineered map's 8-connected cost-to-go to the
    goal's cell."""
    cell, shape = grid_cell or lattice.cell, grid_shape(lattice, grid_cell)
    rows, cols = np.indices(shape, dtype=np.float64)
    euclid = np.hypot(cols * cell - goal[0], rows * cell - goal[1])
    engineered = cost_to_go(
        engineered_costs(heights, cell_size, cell, shape), goal_cell(lattice, goal, grid_cell)
    )
    return np.stack([euclid, engineered])


def read_heuristic_state(path: str | Path) -> dict[str, Any]:
    """The :meth:`NavigationHeuristic.state_dict` a heuristic file holds (see :meth:`NavigationHeuristic.load`).

    Raises:
        ValueError: one line naming the file and what to do.
    """
    import pickle

    from learch_torch.io.checkpoint import FORMAT, upgrade

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"heuristic file {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for bad zip/pickle data
        if isinstance(exc, pickle.UnpicklingError) and "global" in str(exc).lower():  # a class or function
            raise ValueError(
                f"heuristic file {path} refused: it holds Python objects other than tensors and plain "
                "containers, and unpickling them could run code; use a heuristic written by learch-train or "
                "bench_footstep_heuristic.py"
            ) from None
        raise ValueError(
            f"heuristic file {path} is corrupt or not a torch file ({type(exc).__name__})"
        ) from None
    if isinstance(data, dict) and data.get("format") == FORMAT:  # a learch-train checkpoint
        data = upgrade(data)
        target = str((data.get("config", {}).get("task") or {}).get("_target_", ""))
        if data.get("family") != "task" or not target.endswith("FootstepHeuristicTask"):
            raise ValueError(
                f"checkpoint {path} is not of task=footstep_heuristic (task {target or '?'}): it holds no "
                "footstep heuristic"
            )
        data = data["model"]
    if not isinstance(data, dict) or "scale" not in data or "model" not in data:
        raise ValueError(f"{path} is not a footstep heuristic file (no model and scale)")
    return data


@dataclass
class Demonstration:
    """An optimal footstep plan on a board, with what learning needs from it."""

    heights: np.ndarray
    cell_size: float
    lattice: FootstepLattice
    query: Query
    plan: FootstepPlan
    moves: BodyMoves | None = None  # the lattice's body_moves, kept when the lattice drops its steps

    @property
    def remaining(self) -> np.ndarray:
        """(K,) the plan's true cost-to-go at each of its states."""
        return np.concatenate([np.cumsum(self.plan.step_costs[::-1])[::-1], [0.0]])


def demonstrate(
    heights: np.ndarray, cell_size: float, lattice: FootstepLattice, query: Query
) -> Demonstration:
    """The optimal footstep plan of a query (A* with the admissible Euclidean heuristic)."""
    h = euclidean_heuristic(lattice, query.goal, query.radius)
    plan = plan_footsteps(lattice, query.start, query.goal, radius=query.radius, heuristic=h)
    return Demonstration(heights, cell_size, lattice, query, plan)


def scale_samples(
    heuristic: NavigationHeuristic, demos: Sequence[Demonstration]
) -> tuple[np.ndarray, np.ndarray]:
    """(R, g): the true remaining cost R and the unscaled 2-D cost-to-go g at every state of the demonstrations'
    plans whose g is finite (1-D float64 arrays of equal length)."""
    rs, gs = [], []
    for d in demos:
        extra = {} if d.moves is None else {"moves": d.moves}  # duck-typed fields may not take moves
        f = heuristic.field(d.heights, d.cell_size, d.lattice, d.query.goal, **extra)
        rc = body_cells(d.lattice, d.plan.states, heuristic.grid_cell)
        g = f[rc[:, 0], rc[:, 1]]
        ok = np.isfinite(g)
        rs.append(d.remaining[ok])
        gs.append(g[ok])
    if not rs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(rs).astype(np.float64), np.concatenate(gs).astype(np.float64)


def quantile_scale(remaining: np.ndarray, field: np.ndarray, quantile: float) -> float:
    """The largest scale s with ``s * g <= R`` on at least ``quantile`` of the samples whose g is > 0.

    Those are the samples with ``R / g >= s``: s is the ``floor(n (1 - quantile))``-th smallest ratio (0-based).

    Raises:
        ValueError: ``quantile`` outside (0, 1], or no sample with g > 0.
    """
    if not (0.0 < quantile <= 1.0):
        raise ValueError(f"scale quantile must be in (0, 1], got {quantile!r}")
    R, g = np.asarray(remaining, dtype=np.float64), np.asarray(field, dtype=np.float64)
    pos = g > 0
    if not pos.any():
        raise ValueError("quantile scale needs states with a positive 2-D cost-to-go: got none")
    ratios = np.sort(R[pos] / g[pos])
    k = int(np.floor(len(ratios) * (1.0 - quantile) + 1e-9))
    return float(ratios[k])


def fit_scale(
    heuristic: NavigationHeuristic, demos: Sequence[Demonstration], quantile: float | None = None
) -> float:
    """Footstep-cost units per 2-D cost unit, fitted on every state of the demonstrations' plans.

    Args:
        heuristic: the 2-D navigation heuristic (its own scale is ignored).
        demos: demonstrations (optimal plans).
        quantile: None: the least-squares ratio ``sum(R g) / sum(g^2)``; a fraction q in (0, 1]: the largest
            scale at which the heuristic is at most the true remaining cost on a fraction q of the states with
            g > 0 (:func:`quantile_scale`; q = 1 is the largest scale admissible on every training state).
    """
    R, g = scale_samples(heuristic, demos)
    return quantile_scale(R, g, quantile) if quantile is not None else lsq_scale(R, g)


def lsq_scale(remaining: np.ndarray, field: np.ndarray) -> float:
    """The least-squares scale ``sum(R g) / sum(g^2)`` of the remaining cost R to the 2-D cost-to-go g (1 when
    every g is 0)."""
    R, g = np.asarray(remaining, dtype=np.float64), np.asarray(field, dtype=np.float64)
    den = float((g**2).sum())
    return float((R * g).sum()) / den if den > 0 else 1.0


@dataclass(frozen=True)
class ScaleCandidate:
    """A candidate heuristic scale measured on validation boards.

    Attributes:
        name: how the scale was made (e.g. ``"lsq x0.7"``, ``"quantile 0.9"``).
        scale: footstep-cost units per 2-D cost unit.
        speedup: mean over the validation boards of expansions(Euclidean) / expansions(this scale), uninflated.
        excess_pct: mean over the validation boards of 100 (cost - optimal cost) / optimal cost, uninflated.
    """

    name: str
    scale: float
    speedup: float
    excess_pct: float


def select_scale(candidates: Sequence[ScaleCandidate], max_excess_pct: float = 3.0) -> ScaleCandidate:
    """The candidate with the largest validation speed-up among those whose mean cost excess is at most
    ``max_excess_pct``; if none is, the one with the smallest excess (ties: the smaller scale).

    Raises:
        ValueError: no candidates, or a negative or non-finite ``max_excess_pct``.
    """
    if not candidates:
        raise ValueError("select_scale needs at least one candidate scale")
    if not (np.isfinite(max_excess_pct) and max_excess_pct >= 0):
        raise ValueError(f"max_excess_pct must be finite and >= 0, got {max_excess_pct!r}")
    within = [c for c in candidates if c.excess_pct <= max_excess_pct]
    if within:
        return max(within, key=lambda c: (c.speedup, -c.scale))
    return min(candidates, key=lambda c: (c.excess_pct, c.scale))


def demo_examples(
    demos: Sequence[Demonstration],
    tag: str,
    loss_scale: float = 1.0,
    grid_cell: float | None = None,
    clearance: bool = False,
) -> ExampleSet:
    """One :class:`GridPathPlanner` example per demonstration: its body path on the 2-D grid of ``grid_cell`` m
    over the (ny * nx, d) :func:`map_features` block of its board, Hamming loss margin ``loss_scale``."""
    out: list[Example] = []
    for i, d in enumerate(demos):
        shape = grid_shape(d.lattice, grid_cell)
        feats = map_features(d.heights, d.cell_size, grid_cell or d.lattice.cell, shape, clearance=clearance)
        path = body_path(d.lattice, d.plan, grid_cell)
        out += make_examples(torch.from_numpy(feats), shape, [path], loss_scale, f"{tag}{i}")
    return ExampleSet.of(out)


def regressed_mmp_learner(inner_iterations: int = 10, leaves: int = 10, alpha0: float = 0.3) -> MmpBoost:
    """The first stage of regressed MMP (thesis 6.6.2, 8.1): MmpBoost (Algorithm 12) with ``leaves``-leaf trees
    and ``inner_iterations`` linear-MMP subgradient steps of ``alpha0 / sqrt(t)`` per stage."""
    return MmpBoost(
        regressor=TreeRegressor(max_leaf_nodes=leaves),
        inner_iterations=inner_iterations,
        step_size=SubgradientStep("sqrt", alpha0),
    )


def train_heuristic(
    train: Sequence[Demonstration],
    val: Sequence[Demonstration] = (),
    *,
    stages: int = 20,
    inner_iterations: int = 10,
    loss_scale: float = 1.0,
    seed: int = 0,
    threads: int | None = None,
    grid_cell: float | None = None,
    clearance: bool = False,
) -> tuple[NavigationHeuristic, dict[str, Any]]:
    """MmpBoost with 10-leaf trees on the demonstrations' body paths; returns the scaled heuristic and a summary.

    Args:
        train, val: demonstrations (one optimal footstep plan each).
        stages: MmpBoost stages (trainer iterations), one tree each.
        inner_iterations: linear-MMP subgradient steps per stage.
        loss_scale: margin of the Hamming loss field, in cost units.
        seed: seeds the tree fits.
        threads: planner threads.
        grid_cell: metres per cell of the 2-D planner's grid (None: the lattice's cell).
        clearance: add the clearance features (distance to height jumps) to the base features.
    """
    learner = regressed_mmp_learner(inner_iterations)
    trainer = Trainer(
        iterations=stages, checkpoint_dir="", progress=False, train_metrics=False, seed=seed, threads=threads
    )
    ex_train = demo_examples(train, "train", loss_scale, grid_cell, clearance)
    ex_val = demo_examples(val, "val", loss_scale, grid_cell, clearance) if val else ()
    res = trainer.fit(learner, ex_train, ex_val)
    heuristic = NavigationHeuristic(res.model, grid_cell=grid_cell, clearance=clearance)
    heuristic.scale = fit_scale(heuristic, train)
    summary = {
        "history": res.history,
        "train_objective": [r.get("train/objective") for r in res.history if "train/objective" in r],
        "val_objective": [r.get("val/objective") for r in res.history if "val/objective" in r],
        "scale": heuristic.scale,
    }
    return heuristic, summary


def engineered_heuristic(
    train: Sequence[Demonstration], grid_cell: float | None = None
) -> NavigationHeuristic:
    """The hand-engineered cost map's heuristic on the 2-D grid of ``grid_cell`` m, its scale fitted like the
    learned one's."""
    h = NavigationHeuristic(None, grid_cell=grid_cell)
    h.scale = fit_scale(h, train)
    return h
