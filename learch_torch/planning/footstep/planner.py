"""Footstep planning: A* over the board's lattice with a per-state heuristic and a weight (thesis 6.6.2).

``plan_footsteps(lattice, start, goal)`` snaps the start body pose to its lattice state, marks the goal region
(every feasible state whose body lies within ``radius`` of the goal point), joins it to one virtual goal node by
zero-cost edges and runs the compiled :func:`~learch_torch.planning.graph_astar` over the lattice's CSR arrays.
The three settings of Fig. 6.10 are ``weight=1`` (uninflated), ``weight=2.5`` (inflated) and best-first,
``weight=BEST_FIRST_WEIGHT`` (infinity): greedy best-first search, which expands states in the order of the
heuristic alone with a closed list and no reopening (each state is expanded at most once; a state keeps the
parent that first generated it). It runs on the same compiled search with every edge weight set to 0, so that
``f = h`` exactly and no state is ever reopened; the plan's cost is then the sum of its true step costs. A large
finite weight (say 1e6) is weighted A* instead: path costs break ties, but a state reached again by a cheaper
path is reopened and expanded again, which in a local minimum of the heuristic re-expands the whole basin
many times over.

Heuristics are (S,) or (S + 1,) arrays over the lattice's states: :func:`euclidean_heuristic` (admissible and
consistent: the lattice's smallest cost per metre of body motion times the distance to the goal region) and
:func:`grid_heuristic` (a 2-D cost-to-go field on the lattice's xy grid read at each state's body cell and
scaled to footstep-cost units: learned or engineered navigation planners).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from learch_torch.planning.errors import NoPathError
from learch_torch.planning.footstep.costs import REASONS
from learch_torch.planning.footstep.lattice import FootstepLattice
from learch_torch.planning.footstep.robots import Biped
from learch_torch.planning.graph import graph_astar

BEST_FIRST_WEIGHT = float("inf")
FOOT_NAMES = ("left", "right")


def perfect_speedup(expanded: np.ndarray | float, optimal_steps: np.ndarray | float) -> np.ndarray:
    """The speed-up over a best-first search that expanded ``expanded`` states of one that expands only the optimal
    plan's states (``optimal_steps + 1``) and the virtual goal node: ``expanded / (optimal_steps + 2)``
    (element-wise, float64), the reference for a perfect heuristic.

    Not a strict bound: greedy search may return a plan of fewer, dearer steps than the optimal one and so expand
    fewer states (on 1 of 90 held-out walls-large quadruped boards a learned heuristic did).
    """
    return np.asarray(expanded, dtype=np.float64) / (np.asarray(optimal_steps, dtype=np.float64) + 2.0)


class InfeasibleStartError(ValueError):
    """The start stance cannot be stood on (off the board, too steep, too uneven, beyond the legs' reach)."""


class GoalUnreachableError(NoPathError):
    """No footstep sequence reaches the goal region (or the region holds no feasible stance)."""


@dataclass(frozen=True)
class FootstepPlan:
    """A footstep plan.

    Attributes:
        states: (K,) int64 lattice states, start first, the first goal-region state last.
        body: (K, 3) float64 body poses (x, y, heading) in the map frame.
        footholds: (K, 2) the stance foot of each state (biped) or (K, 4, 2) the four feet (quadruped).
        stance: (K,) int64 stance foot, 0 left and 1 right (biped), -1 (quadruped).
        step_costs: (K - 1,) float64 cost of each step.
        cost: total cost (the sum of ``step_costs``).
        expanded: node expansions of the search: states taken off the open list and closed, the virtual goal
            node included (re-expansions of reopened states count again; best-first never reopens).
        seconds: wall time of the search (CSR assembly and heuristic excluded).
    """

    states: np.ndarray
    body: np.ndarray
    footholds: np.ndarray
    stance: np.ndarray
    step_costs: np.ndarray
    cost: float
    expanded: int
    seconds: float

    @property
    def num_steps(self) -> int:
        return len(self.states) - 1


def _pose(value: object, name: str, n: int) -> tuple[float, ...]:
    v = np.asarray(value, dtype=np.float64).reshape(-1) if value is not None else np.zeros(0)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        what = "(x, y, heading)" if n == 3 else "(x, y)"
        raise ValueError(f"{name} must be {what} with finite numbers (metres, radians), got {value!r}")
    return tuple(float(x) for x in v)


def start_state(lattice: FootstepLattice, start: object, foot: int | str = "right") -> int:
    """The lattice state of a start body pose.

    Args:
        lattice: the board's lattice.
        start: (x, y, heading) of the body in the map frame (m, rad).
        foot: the biped's stance foot (``"left"``/``"right"`` or 0/1; the other foot swings first).

    Raises:
        ValueError: the pose lies outside the lattice.
        InfeasibleStartError: the stance is infeasible (the message says why).
    """
    x, y, heading = _pose(start, "start", 3)
    t = int(np.rint(heading / (2 * np.pi) * lattice.headings)) % lattice.headings
    f = 0
    if isinstance(lattice.robot, Biped):
        if isinstance(foot, str):
            if foot not in FOOT_NAMES:
                raise ValueError(f"foot must be 'left' or 'right', got {foot!r}")
            f = FOOT_NAMES.index(foot)
        elif foot in (0, 1):
            f = int(foot)
        else:
            raise ValueError(f"foot must be 'left', 'right', 0 or 1, got {foot!r}")
        theta = 2 * np.pi * t / lattice.headings
        side = (-1.0 if f == 0 else 1.0) * lattice.robot.separation / 2  # the foot sits -side from the body
        x, y = x + np.sin(theta) * side, y - np.cos(theta) * side
    ny, nx = lattice.shape
    r, c = int(np.rint(y / lattice.cell)), int(np.rint(x / lattice.cell))
    if not (0 <= r < ny and 0 <= c < nx):
        raise ValueError(
            f"start foot/body position ({x:.3f}, {y:.3f}) m lies outside the board's lattice "
            f"[0, {(nx - 1) * lattice.cell:.2f}] x [0, {(ny - 1) * lattice.cell:.2f}] m"
        )
    s = lattice.index(f, t, r, c)
    reason = int(lattice.placement.reason[t, r, c])
    if reason:
        who = f"{FOOT_NAMES[f]} stance foot" if isinstance(lattice.robot, Biped) else "stance"
        raise InfeasibleStartError(
            f"the start {who} at ({c * lattice.cell:.2f}, {r * lattice.cell:.2f}) m, heading {t}/{lattice.headings}"
            f" is infeasible: {REASONS[reason]}"
        )
    return s


def goal_region(lattice: FootstepLattice, goal: object, radius: float) -> np.ndarray:
    """(S,) bool: feasible states whose body lies within ``radius`` (m) of the goal point (x, y)."""
    gx, gy = _pose(goal, "goal", 2)
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"goal radius must be > 0, got {radius!r}")
    ny, nx = lattice.shape
    ext_x, ext_y = (nx - 1) * lattice.cell, (ny - 1) * lattice.cell
    if not (0 <= gx <= ext_x and 0 <= gy <= ext_y):
        raise ValueError(
            f"goal ({gx:.3f}, {gy:.3f}) m lies outside the board [0, {ext_x:.2f}] x [0, {ext_y:.2f}] m"
        )
    d = np.hypot(lattice.body[:, 0] - gx, lattice.body[:, 1] - gy)
    return (d <= radius) & lattice.feasible


def euclidean_heuristic(lattice: FootstepLattice, goal: object, radius: float) -> np.ndarray:
    """(S,) admissible, consistent heuristic: ``k * max(|body - goal| - radius, 0)`` with ``k`` the lattice's
    smallest step cost per metre of body motion (:attr:`FootstepLattice.euclidean_rate`)."""
    gx, gy = _pose(goal, "goal", 2)
    d = np.hypot(lattice.body[:, 0] - gx, lattice.body[:, 1] - gy)
    return lattice.euclidean_rate * np.maximum(d - radius, 0.0)


def grid_shape(lattice: FootstepLattice, cell: float | None = None) -> tuple[int, int]:
    """(ny, nx) of a 2-D grid with ``cell`` metres per cell (default the lattice's) over the lattice's extent.

    Cell (r, c) of the grid is centred at ``(c, r) * cell`` in the map frame, like the lattice's own cells.
    """
    if cell is None or cell == lattice.cell:
        return lattice.shape
    if not (np.isfinite(cell) and cell > 0):
        raise ValueError(f"grid cell must be > 0 (m), got {cell!r}")
    ny, nx = lattice.shape
    return (
        int(np.floor((ny - 1) * lattice.cell / cell + 1e-9)) + 1,
        int(np.floor((nx - 1) * lattice.cell / cell + 1e-9)) + 1,
    )


def body_cells(
    lattice: FootstepLattice, states: np.ndarray | None = None, cell: float | None = None
) -> np.ndarray:
    """(K, 2) int64 (row, col) of the 2-D grid (``cell`` m per cell, default the lattice's) nearest each state's
    body (all states by default)."""
    body = lattice.body if states is None else lattice.body[np.asarray(states, dtype=np.int64)]
    return nearest_cells(lattice, body, cell)


def nearest_cells(lattice: FootstepLattice, xy: np.ndarray, cell: float | None = None) -> np.ndarray:
    """(K, 2) int64 (row, col) of the 2-D grid over the lattice's extent (``cell`` m per cell, default the
    lattice's) nearest each of the ``(K, 2)`` points ``xy`` (metres, x along columns), clipped to the grid."""
    step = lattice.cell if cell is None else float(cell)
    ny, nx = grid_shape(lattice, cell)
    rc = np.rint(np.asarray(xy)[:, ::-1] / step).astype(np.int64)
    return np.column_stack([np.clip(rc[:, 0], 0, ny - 1), np.clip(rc[:, 1], 0, nx - 1)])


def grid_heuristic(
    lattice: FootstepLattice, field: np.ndarray, scale: float = 1.0, *, cell: float | None = None
) -> np.ndarray:
    """(S,) heuristic from a 2-D cost-to-go field: ``scale * field`` read bilinearly at each state's body position.

    Bilinear reading (rather than the nearest cell) keeps states of one cell apart in best-first search. The
    field may be coarser than the lattice (``cell``): a cheap 2-D planner over a finer footstep lattice.

    Args:
        lattice: the board's lattice.
        field: (ny, nx) cost-to-go of a 2-D planner on the grid :func:`grid_shape` (cell (r, c) at
            ``(c, r) * cell``, e.g. :func:`~learch_torch.planning.cost_to_go` of a learned cost map); ``inf``
            (unreachable cells) becomes twice the largest finite value.
        scale: footstep-cost units per unit of the field.
        cell: metres per cell of the field's grid (default the lattice's cell).
    """
    f = np.asarray(field, dtype=np.float64)
    shape = grid_shape(lattice, cell)
    if f.shape != shape:
        what = "the lattice's shape" if shape == lattice.shape else f"the shape of its {cell} m grid"
        raise ValueError(f"field must have {what} {shape}, got {f.shape}")
    if not (np.isfinite(scale) and scale >= 0):
        raise ValueError(f"scale must be finite and >= 0, got {scale!r}")
    finite = np.isfinite(f)
    if not finite.any():
        raise ValueError("field has no finite value")
    f = np.maximum(np.where(finite, f, 2 * f[finite].max()), 0.0)
    ny, nx = shape
    step = lattice.cell if cell is None else float(cell)
    row = np.clip(lattice.body[:, 1] / step, 0, ny - 1)
    col = np.clip(lattice.body[:, 0] / step, 0, nx - 1)
    r0 = np.minimum(np.floor(row).astype(np.int64), max(ny - 2, 0))
    c0 = np.minimum(np.floor(col).astype(np.int64), max(nx - 2, 0))
    r1, c1 = np.minimum(r0 + 1, ny - 1), np.minimum(c0 + 1, nx - 1)
    fr, fc = row - r0, col - c0
    top = f[r0, c0] * (1 - fc) + f[r0, c1] * fc
    bottom = f[r1, c0] * (1 - fc) + f[r1, c1] * fc
    return scale * (top * (1 - fr) + bottom * fr)


def plan_footsteps(
    lattice: FootstepLattice,
    start: object,
    goal: object,
    *,
    radius: float = 0.15,
    foot: int | str = "right",
    heuristic: np.ndarray | None = None,
    weight: float = 1.0,
) -> FootstepPlan:
    """A* over the footstep lattice from a start body pose to the goal region.

    Args:
        lattice: the board's :class:`FootstepLattice` (:func:`build_lattice`).
        start: (x, y, heading) body pose (m, rad).
        goal: (x, y) goal point (m); the goal region is every feasible state with its body within ``radius``.
        radius: goal region radius (m).
        foot: the biped's stance foot at the start.
        heuristic: (S,) or (S + 1,) per-state estimates (>= 0, finite); ``None`` is Dijkstra. Goal-region
            states get 0. Optimal for admissible heuristics with ``weight <= 1``.
        weight: inflation: 1 uninflated, 2.5 inflated, :data:`BEST_FIRST_WEIGHT` (``inf``) greedy best-first
            search (order by the heuristic alone, closed list, no reopening; needs a heuristic).

    Returns:
        The :class:`FootstepPlan`.

    Raises:
        ValueError: bad start, goal, weight or heuristic shape, or best-first without a heuristic.
        InfeasibleStartError: the start stance is infeasible.
        GoalUnreachableError: the goal region is empty or unreachable.
    """
    if isinstance(weight, bool) or not isinstance(weight, (int, float, np.integer, np.floating)):
        raise TypeError(f"weight must be a real number, got {weight!r}")
    best_first = bool(weight == BEST_FIRST_WEIGHT)
    if not (best_first or (np.isfinite(weight) and weight >= 0)):
        raise ValueError(f"weight must be finite and >= 0, or BEST_FIRST_WEIGHT (inf), got {weight!r}")
    if best_first and heuristic is None:
        raise ValueError(
            "best-first search (weight=inf) orders states by the heuristic alone: pass a heuristic"
        )
    s = start_state(lattice, start, foot)
    region = goal_region(lattice, goal, radius)
    n = lattice.num_states
    if not region.any():
        raise GoalUnreachableError(
            f"the goal region (radius {radius} m around ({_pose(goal, 'goal', 2)[0]:.3f}, {_pose(goal, 'goal', 2)[1]:.3f})) holds no "
            "feasible stance"
        )
    h = None
    if heuristic is not None:
        harr = np.asarray(heuristic, dtype=np.float64)
        if harr.shape not in ((n,), (n + 1,)):
            raise ValueError(f"heuristic must have shape ({n},) or ({n + 1},), got {harr.shape}")
        h = np.zeros(n + 1)
        h[:n] = np.where(region, 0.0, harr[:n])
        if best_first:  # same order, but the virtual goal (0) before goal states (1) before the rest (2 + h):
            h[:n] = np.where(
                region, 1.0, 2.0 + h[:n]
            )  # with f = h alone, ties at 0 would be broken arbitrarily
    indptr, indices, weights = lattice.csr(region)
    t0 = time.perf_counter()
    try:
        if best_first:  # f = h exactly: zero edge weights leave g = 0, so no state is ever reopened
            res = graph_astar(indptr, indices, lattice.zero_weights, s, n, heuristic=h, weight=1.0)
        else:
            res = graph_astar(indptr, indices, weights, s, n, heuristic=h, weight=float(weight))
    except NoPathError:
        raise GoalUnreachableError(
            f"no footstep sequence reaches the goal region (radius {radius} m around "
            f"({_pose(goal, 'goal', 2)[0]:.3f}, {_pose(goal, 'goal', 2)[1]:.3f})) from the start: infeasible terrain separates them"
        ) from None
    seconds = time.perf_counter() - t0
    states = res.path[:-1]  # drop the virtual goal node
    src, dst = states[:-1], states[1:]
    match = lattice.targets[src] == dst[:, None]  # (K - 1, A): the action taken (cheapest if several)
    step_costs = np.where(match, lattice.weights[src], np.inf).min(1) if len(src) else np.zeros(0)
    foot_id, t, _, _ = lattice.decompose(states)
    body = np.column_stack([lattice.body[states], 2 * np.pi * t / lattice.headings])
    stance = foot_id if isinstance(lattice.robot, Biped) else np.full(len(states), -1, dtype=np.int64)
    return FootstepPlan(
        states=states,
        body=body,
        footholds=lattice.foot_positions(states),
        stance=stance,
        step_costs=step_costs,
        cost=float(step_costs.sum()) if best_first else float(res.cost),
        expanded=int(res.expanded),
        seconds=seconds,
    )
