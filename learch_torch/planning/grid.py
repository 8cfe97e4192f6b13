"""A* and Dijkstra on 2-D cost grids: a compiled core (``_core.c``) behind a small typed API.

Edge model (the geometric model of ``skimage.graph.MCP_Geometric``): moving between neighbouring cells u and v
costs ``step_length(u, v) * (costs[u] + costs[v]) / 2`` with step length 1 or sqrt(2); ``inf`` blocks a cell.
Costs may be float32 or float64; the search always runs in double precision.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from learch_torch.planning import _validate as v
from learch_torch.planning._kernel import core
from learch_torch.planning.errors import NoPathError

_HEURISTIC_MODES = {None: 0, "octile": 1, "euclidean": 2}
_ARRAY_HEURISTIC = 3

Heuristic = str | np.ndarray | None


def path_weights(path: np.ndarray) -> np.ndarray:
    """(K,) weight of each cell of a grid path (K, 2): half the length of each step touching it.

    Under the geometric edge model the path's cost is ``sum_k weights[k] * costs[path[k]]``.
    """
    path = np.asarray(path)
    steps = np.hypot(*np.diff(path, axis=0).T.astype(np.float64)) if len(path) > 1 else np.zeros(0)
    w = np.zeros(len(path))
    w[:-1] += 0.5 * steps
    w[1:] += 0.5 * steps
    return w


@dataclass(frozen=True)
class PlanResult:
    """An optimal (or, with an inconsistent heuristic, a feasible) path on a grid.

    Attributes:
        path: (K, 2) int64 (row, col) cells, start first, goal last, consecutive cells neighbours.
        cost: path cost under the geometric edge model.
        expanded: number of node expansions the search made.
        shape: (H, W) of the cost grid, for ``visitation``.
    """

    path: np.ndarray
    cost: float
    expanded: int
    shape: tuple[int, int] = field(repr=False)

    @cached_property
    def path_weights(self) -> np.ndarray:
        """(K,) float64 weight of each path cell: half the length of each step touching it.

        The path cost is ``sum_k path_weights[k] * costs[path[k]]``: the visitation of LEARCH, sparse.
        """
        steps = (
            np.hypot(*np.diff(self.path, axis=0).T.astype(np.float64)) if len(self.path) > 1 else np.zeros(0)
        )
        w = np.zeros(len(self.path))
        w[:-1] += 0.5 * steps
        w[1:] += 0.5 * steps
        return w

    @cached_property
    def visitation(self) -> np.ndarray:
        """(H, W) float64 with ``(visitation * costs).sum() == cost``: the subgradient of the path cost."""
        vis = np.zeros(self.shape)
        vis[self.path[:, 0], self.path[:, 1]] = self.path_weights  # optimal paths visit a cell once
        return vis


@dataclass(frozen=True)
class PlanProblem:
    """One grid planning problem for :func:`astar_batch` (same meaning as :func:`astar`'s arguments)."""

    costs: np.ndarray
    start: Sequence[int]
    goal: Sequence[int]
    connectivity: int = 8
    heuristic: Heuristic = "octile"
    weight: float = 1.0


def _kernel_args(
    costs: np.ndarray,
    start: object,
    goal: object,
    connectivity: object,
    heuristic: object,
    weight: object,
) -> tuple:
    """Validate one problem (costs already checked) and pack it as the tuple ``_core`` expects."""
    shape = costs.shape
    s = v.as_cell(start, shape, "start")
    g = v.as_cell(goal, shape, "goal")
    for name, cell in (("start", s), ("goal", g)):
        if not np.isfinite(costs[cell]):
            raise ValueError(f"{name} {cell} is on a blocked cell (cost inf)")
    conn = v.as_connectivity(connectivity)
    w = v.as_weight(weight)
    if isinstance(heuristic, str) or heuristic is None:
        if heuristic not in _HEURISTIC_MODES:
            raise ValueError(
                f"heuristic must be 'octile', 'euclidean', None (Dijkstra) or an array, got {heuristic!r}"
            )
        mode, harr = _HEURISTIC_MODES[heuristic], None
    else:
        mode, harr = _ARRAY_HEURISTIC, v.as_heuristic(heuristic, shape)
    H, W = shape
    return (costs, H, W, s[0] * W + s[1], g[0] * W + g[1], conn, mode, harr, w)


def _to_result(raw: tuple, shape: tuple[int, int], start: Any, goal: Any) -> PlanResult:
    cost, expanded, path_bytes = raw
    if path_bytes is None:
        raise NoPathError(f"no path from {tuple(start)} to {tuple(goal)}: blocked cells (inf) separate them")
    path = np.frombuffer(path_bytes, dtype=np.int64).reshape(-1, 2)
    return PlanResult(path=path, cost=float(cost), expanded=int(expanded), shape=shape)


def astar(
    costs: np.ndarray,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    connectivity: int = 8,
    heuristic: Heuristic = "octile",
    weight: float = 1.0,
) -> PlanResult:
    """Find a minimum-cost path from ``start`` to ``goal`` on a cost grid.

    Args:
        costs: (H, W) float array, every entry > 0 or ``inf`` (blocked).
        start: (row, col) of the first cell.
        goal: (row, col) of the last cell.
        connectivity: 8 (axial and diagonal steps) or 4 (axial only).
        heuristic: ``"octile"`` (the grid's free-space distance, octile for 8- and Manhattan for
            4-connectivity, times the smallest finite cost: admissible and consistent), ``"euclidean"``
            (admissible, weaker), ``None`` (Dijkstra), or an (H, W) array of per-cell cost-to-goal estimates
            (learned heuristics).
        weight: factor on the heuristic. With ``weight > 1`` or an array heuristic that overestimates, the
            path is feasible but optimality is not promised (closed cells are reopened when improved, so an
            admissible array heuristic still gives the optimum).

    Returns:
        The :class:`PlanResult`; its ``cost`` is exact under the geometric model.

    Raises:
        ValueError: bad shape, non-positive or NaN cost, start/goal outside the map or blocked, bad options.
        NoPathError: the goal is unreachable.
    """
    arr = v.as_cost_grid(costs)
    args = _kernel_args(arr, start, goal, connectivity, heuristic, weight)
    return _to_result(core.grid_search(args), arr.shape, start, goal)


def astar_batch(
    problems: Sequence[PlanProblem | tuple],
    *,
    threads: int | None = None,
    raise_on_no_path: bool = True,
) -> list[PlanResult | None]:
    """Plan many problems in parallel threads with the GIL released.

    Problems may share one cost array: it is validated once and never copied. Results equal planning each
    problem with :func:`astar`, in the same order.

    Args:
        problems: :class:`PlanProblem` objects or ``(costs, start, goal)`` tuples.
        threads: worker threads (default: the CPUs this process may use).
        raise_on_no_path: raise :class:`NoPathError` for an unreachable goal (default), else return ``None``
            in its place.

    Returns:
        One :class:`PlanResult` (or ``None``) per problem.
    """
    threads = v.as_threads(threads)
    checked: dict[int, np.ndarray] = {}  # id(costs) -> validated array, so shared maps are checked once
    packed, ends = [], []
    for i, prob in enumerate(problems):
        if not isinstance(prob, PlanProblem):
            if not isinstance(prob, tuple) or len(prob) != 3:
                raise TypeError(f"problem {i} must be a PlanProblem or a (costs, start, goal) tuple")
            prob = PlanProblem(*prob)
        key = id(prob.costs)
        if key not in checked:
            try:
                checked[key] = v.as_cost_grid(prob.costs)
            except (ValueError, TypeError) as exc:
                raise type(exc)(f"problem {i}: {exc}") from None
        arr = checked[key]
        try:
            packed.append(
                _kernel_args(arr, prob.start, prob.goal, prob.connectivity, prob.heuristic, prob.weight)
            )
        except (ValueError, TypeError) as exc:
            raise type(exc)(f"problem {i}: {exc}") from None
        ends.append((arr.shape, prob.start, prob.goal))
    raws = core.grid_search_batch(packed, threads)
    results: list[PlanResult | None] = []
    for i, (raw, (shape, s, g)) in enumerate(zip(raws, ends, strict=True)):
        try:
            results.append(_to_result(raw, shape, s, g))
        except NoPathError as exc:
            if raise_on_no_path:
                raise NoPathError(f"problem {i}: {exc}") from None
            results.append(None)
    return results


def cost_to_go(costs: np.ndarray, goal: Sequence[int], *, connectivity: int = 8) -> np.ndarray:
    """The exact cost of the best path from every cell to ``goal`` (a full Dijkstra from the goal).

    The geometric edge cost is symmetric, so cost-to-go equals cost-from-goal.

    Args:
        costs: (H, W) float array, every entry > 0 or ``inf`` (blocked).
        goal: (row, col) of the goal cell (not blocked).
        connectivity: 8 or 4.

    Returns:
        (H, W) float64 field: 0 at the goal, ``inf`` at blocked and unreachable cells.
    """
    arr = v.as_cost_grid(costs)
    g = v.as_cell(goal, arr.shape, "goal")
    if not np.isfinite(arr[g]):
        raise ValueError(f"goal {g} is on a blocked cell (cost inf)")
    conn = v.as_connectivity(connectivity)
    out = np.empty(arr.shape, dtype=np.float64)
    H, W = arr.shape
    core.grid_cost_to_go(arr, H, W, g[0] * W + g[1], conn, out)
    return out
