"""Soft (MaxEnt / Gibbs) element planners: the learner-facing side of :mod:`learch_torch.planning.soft`.

A :class:`SoftGridPlanner` (and its graph twin :class:`SoftGraphPlanner`) plans *by value and gradient* like every element planner (see
:mod:`learch_torch.planning.elements`), but its value is the soft cost-to-go of the start,
``-T log sum_xi exp(-cost(xi) / T)`` over every goal-reaching 8- (or 4-) connected path, and its visitation is
the gradient of that value with respect to the per-element costs: the expected visitation of the MaxEnt path
distribution in ``path_weights`` units (``SoftPlan.cost_gradient``). So with a learner's ``objective_kind=nll``
one example's term ``mu . c - value`` is T times the negative log-likelihood of its demonstration (thesis
Eq. 9.3 for the MaxEnt / soft cost-to-go model) and its impulses ``visitation - mu`` are minus the gradient.

Elements are the cells of an (H, W) grid in row-major order, or only its ``free`` cells (blocked cells then get
cost ``inf`` and no element). The plan's ``path`` is the most likely path, which under ``P(xi) ∝ exp(-cost /
T)`` is the minimum-cost (A*) path.

Existence: the soft value is finite only when the costs are large enough for the temperature (about
``cost / T > 1.78`` on a uniform 8-connected grid); otherwise :class:`SoftPlanDivergedError` says so. A planner
with a ``floor`` plans with ``costs + floor`` instead: with ``floor / T`` above that bound (:func:`floor_bound`)
the soft value exists for *every* nonnegative cost vector, so a learner can never step outside the model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from learch_torch.planning.elements import ElementPlan, Visitation
from learch_torch.planning.errors import SoftPlanDivergedError
from learch_torch.planning.graph import graph_astar
from learch_torch.planning.grid import PlanProblem, astar_batch
from learch_torch.planning.soft import (
    DEFAULT_SOLVER,
    SOLVERS,
    SoftPlan,
    SoftPlanProblem,
    graph_soft_plan,
    soft_plan_batch,
)

__all__ = ["EMPTY_PATH", "SoftGraphPlanner", "SoftGridPlanner", "SoftPlanDivergedError", "floor_bound"]

EMPTY_PATH = np.zeros((0, 2), dtype=np.int64)
EMPTY_PATH.flags.writeable = False


def floor_bound(connectivity: int = 8) -> float:
    """The smallest ``kappa`` with ``sum_moves exp(-kappa * step_length) <= 1``: the per-move weights of
    costs ``>= kappa T`` then sum to at most 1 at every cell, so the MaxEnt path sum converges on any finite
    (sub)grid. 8-connected: ``4 e^-k + 4 e^(-sqrt2 k) = 1``, k = 1.7804; 4-connected: ``log 4``."""
    if connectivity == 4:
        return float(np.log(4.0))
    if connectivity != 8:
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
    lo, hi = 1.0, 3.0
    for _ in range(60):  # bisection on the decreasing 4 e^-k + 4 e^(-sqrt2 k) - 1
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 4 * np.exp(-mid) + 4 * np.exp(-np.sqrt(2) * mid) > 1 else (lo, mid)
    return hi


@dataclass(frozen=True, eq=False)
class SoftGridPlanner:
    """MaxEnt path distribution between two cells of an (H, W) grid, as an element planner.

    Args:
        shape: (H, W).
        start: (row, col) of the start.
        goal: (row, col) of the absorbing goal.
        temperature: T > 0 of ``P(xi) ∝ exp(-cost(xi) / T)``.
        connectivity: 8 or 4.
        free: optional (H, W) bool mask; the elements are then the free cells in row-major order and every
            other cell is blocked. ``None``: every cell is an element.
        most_likely_path: also return the most likely (minimum-cost) path as ``ElementPlan.path``; else an
            empty (0, 2) array.
        floor: a cost added to every element before planning (>= 0). The model is then the MaxEnt
            distribution of the costs ``c + floor``; ``floor > floor_bound() * T`` keeps it finite for all
            ``c >= 0``. The visitation (d value / d c) is unchanged by the shift.
        floor_weight: the returned value is ``V_soft(c + floor) - floor * floor_weight``. With
            ``floor_weight`` = the demonstration's total path weight ``sum(mu)``, a learner's term
            ``mu . c - value = mu . (c + floor) - V_soft(c + floor)`` is exactly T times the demonstration's NLL
            under the floored model (Eq. 9.3).
        solver: the grid value solver (:data:`~learch_torch.planning.soft.SOLVERS`): ``"log"`` (default,
            log-sum-exp sweeps), ``"linear"`` (the scaled linear system, several times faster, equal to
            about 1e-9 relative) or ``"active"`` (``"linear"`` sweeping only the blocks still changing).
    """

    shape: tuple[int, int]
    start: tuple[int, int]
    goal: tuple[int, int]
    temperature: float
    connectivity: int = 8
    free: np.ndarray | None = None
    most_likely_path: bool = True
    floor: float = 0.0
    floor_weight: float = 0.0
    solver: str = DEFAULT_SOLVER

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(map(repr, SOLVERS))}, got {self.solver!r}")
        shape = tuple(int(s) for s in self.shape)
        if len(shape) != 2 or min(shape) < 1:
            raise ValueError(f"shape must be (H, W) with H, W >= 1, got {self.shape!r}")
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "start", (int(self.start[0]), int(self.start[1])))
        object.__setattr__(self, "goal", (int(self.goal[0]), int(self.goal[1])))
        if not (np.isfinite(self.temperature) and self.temperature > 0):
            raise ValueError(f"temperature must be finite and > 0, got {self.temperature!r}")
        for name in ("floor", "floor_weight"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if self.free is None:
            cells = None
        else:
            free = np.asarray(self.free)
            if free.shape != shape or free.dtype != np.bool_:
                raise ValueError(
                    f"free must be a ({shape[0]}, {shape[1]}) bool mask, got {free.dtype} {free.shape}"
                )
            for name, cell in (("start", self.start), ("goal", self.goal)):
                if not (0 <= cell[0] < shape[0] and 0 <= cell[1] < shape[1]) or not free[cell]:
                    raise ValueError(f"{name} {cell} is not a free cell of the map")
            cells = np.flatnonzero(free.ravel())
        object.__setattr__(self, "_cells", cells)

    @property
    def num_elements(self) -> int:
        cells = self._cells  # type: ignore[attr-defined]
        return int(self.shape[0] * self.shape[1] if cells is None else len(cells))

    def grid_costs(self, costs: np.ndarray) -> np.ndarray:
        """(H, W) float64 grid costs of (M,) element costs: ``inf`` on blocked cells."""
        c = np.asarray(costs, dtype=np.float64)
        if c.shape != (self.num_elements,):
            raise ValueError(f"costs must have shape ({self.num_elements},), got {c.shape}")
        cells = self._cells  # type: ignore[attr-defined]
        if cells is None:
            return c.reshape(self.shape)
        grid = np.full(self.shape[0] * self.shape[1], np.inf)
        grid[cells] = c
        return grid.reshape(self.shape)

    def element_values(self, grid: np.ndarray) -> np.ndarray:
        """(M,) the element entries of an (H, W) grid (the inverse of :meth:`grid_costs` on elements)."""
        cells = self._cells  # type: ignore[attr-defined]
        flat = np.asarray(grid).reshape(-1)
        return flat.copy() if cells is None else flat[cells]

    def planning_costs(self, costs: np.ndarray) -> np.ndarray:
        """(H, W) the grid the soft planner solves: :meth:`grid_costs` plus ``floor`` (blocked cells ``inf``)."""
        grid = self.grid_costs(costs)
        return grid + self.floor if self.floor else grid

    def plan(self, costs: np.ndarray) -> ElementPlan:
        return self.plan_batch([self], [costs], threads=1)[0]

    def plan_soft(self, costs: np.ndarray) -> SoftPlan:
        """The full :class:`~learch_torch.planning.soft.SoftPlan` (value field, visits, Gibbs policy)."""
        res = soft_plan_batch(
            [
                SoftPlanProblem(
                    self.planning_costs(costs), self.start, self.goal, self.temperature, self.connectivity
                )
            ],
            threads=1,
            solver=self.solver,
        )[0]
        assert res is not None
        _check_diverged(res, self, 0)
        return res

    @staticmethod
    def plan_batch(
        planners: Sequence[SoftGridPlanner], costs: Sequence[np.ndarray], threads: int | None = None
    ) -> list[ElementPlan]:
        """Plan every problem in one threaded ``soft_plan_batch`` call (and one ``astar_batch`` for the most
        likely paths). Planners given the same cost array (examples sharing a map) share one grid.

        Raises:
            SoftPlanDivergedError: a problem's path sum is infinite (temperature too high for its costs).
        """
        solvers = sorted({p.solver for p in planners})
        if len(solvers) > 1:  # one batch call per solver, answers in the planners' order
            by_index: dict[int, ElementPlan] = {}
            for solver in solvers:
                idx = [i for i, p in enumerate(planners) if p.solver == solver]
                part = SoftGridPlanner.plan_batch(
                    [planners[i] for i in idx], [costs[i] for i in idx], threads
                )
                by_index.update(zip(idx, part, strict=True))
            return [by_index[i] for i in range(len(planners))]
        grids: dict[tuple, np.ndarray] = {}
        problems = []
        for p, c in zip(planners, costs, strict=True):
            arr = np.asarray(c)
            key = (arr.__array_interface__["data"][0], arr.shape, arr.strides, id(p.free), p.shape, p.floor)
            if key not in grids:
                grids[key] = p.planning_costs(arr)
            problems.append(SoftPlanProblem(grids[key], p.start, p.goal, p.temperature, p.connectivity))
        results = soft_plan_batch(problems, threads=threads, solver=solvers[0] if solvers else DEFAULT_SOLVER)
        want = [i for i, p in enumerate(planners) if p.most_likely_path]
        paths: dict[int, np.ndarray] = {}
        if want:
            hard = astar_batch(
                [
                    PlanProblem(
                        problems[i].costs, planners[i].start, planners[i].goal, planners[i].connectivity
                    )
                    for i in want
                ],
                threads=threads,
            )
            paths = {i: r.path for i, r in zip(want, hard, strict=True) if r is not None}
        out = []
        for i, (p, res) in enumerate(zip(planners, results, strict=True)):
            assert res is not None  # soft_plan_batch raises NoPathError for an unreachable goal
            _check_diverged(res, p, i)
            grad = p.element_values(res.cost_gradient)
            value = res.soft_cost - p.floor * p.floor_weight
            out.append(ElementPlan(Visitation.from_dense(grad), value, paths.get(i, EMPTY_PATH)))
        return out


def _check_diverged(res: SoftPlan, planner: SoftGridPlanner, i: int) -> None:
    if res.field.diverged or not np.isfinite(res.soft_cost) or not np.isfinite(res.cost_gradient).all():
        finite = res.field.costs[np.isfinite(res.field.costs)]
        raise SoftPlanDivergedError(
            f"soft planning problem {i} ({planner.start} -> {planner.goal}) has no finite soft value: the "
            f"costs (smallest {finite.min():.3g}) are too small for temperature T={planner.temperature:g} "
            "(a uniform 8-connected grid needs cost / T > 1.78); lower the temperature or raise the costs"
        )


@dataclass(frozen=True, eq=False)
class SoftGraphPlanner:
    """MaxEnt path distribution between two nodes of a CSR graph; the elements are its (E,) directed edges.

    ``plan(costs)``: value = soft cost ``-T log sum_xi exp(-cost(xi) / T)`` from ``start`` to ``goal``, visitation
    = its gradient (expected edge traversals, ``graph_soft_plan``), path = the most likely (min-cost) node path.
    It knows no task: the taxi task plans each trip with one (origin -> destination on the road network).

    Args:
        indptr: (n + 1,) CSR row pointers of the directed graph.
        head: (E,) head node of each edge; edge e's cost is ``costs[e]``.
        start: start node.
        goal: absorbing goal node.
        temperature: T > 0 of ``P(xi) ∝ exp(-cost(xi) / T)``.

    Raises:
        SoftPlanDivergedError: from ``plan``, when the path sum is infinite (costs too small for T).
    """

    indptr: np.ndarray
    head: np.ndarray
    start: int
    goal: int
    temperature: float

    @property
    def num_elements(self) -> int:
        return int(self.head.size)

    def plan(self, costs: np.ndarray) -> ElementPlan:
        c = np.asarray(costs, dtype=np.float64)
        res = graph_soft_plan(self.indptr, self.head, c, self.start, self.goal, temperature=self.temperature)
        if res.field.diverged or not np.isfinite(res.soft_cost):
            raise SoftPlanDivergedError(
                f"the costs are too small for task.temperature={self.temperature}: no finite soft value"
            )
        path = graph_astar(self.indptr, self.head, c, self.start, self.goal).path
        return ElementPlan(Visitation.from_dense(res.edge_visits), float(res.soft_cost), path)
