"""Planners over *elements*: the narrow interface LEARCH learners plan through.

An element planner maps a positive cost per element, shape (M,), to a plan *by value and gradient*: the optimal
(or, for a soft planner, soft-optimal) value of the planning problem and its gradient with respect to the
per-element costs, the visitation mu. For a hard planner ``value == mu . costs`` (mu is the optimal plan's
visitation, the subgradient of the min); for a soft planner ``value = -T log sum_xi exp(-costs . mu_xi / T)``
and mu is the expected visitation, dense over every element it reaches. Grids plan paths with A*; graphs
(footstep lattices, road networks) with the compiled graph search; footstep and grasp prediction are an argmin
over candidates. Learners call :func:`plan_many`, which hands each group of planners of one type to its
``plan_batch`` (grid paths: one threaded ``astar_batch`` call; argmins: one array operation).
"""

from __future__ import annotations

import threading
import time
from collections import defaultdict
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from learch_torch.planning._validate import default_threads
from learch_torch.planning.graph import graph_astar
from learch_torch.planning.grid import PlanProblem, astar_batch, path_weights


@dataclass(frozen=True)
class Visitation:
    """Sparse visitation: element ``indices`` (K,) int64 with ``weights`` (K,) float64 (no duplicates)."""

    indices: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        if self.indices.shape != self.weights.shape or self.indices.ndim != 1:
            raise ValueError(
                f"visitation indices {self.indices.shape} and weights {self.weights.shape} must be equal 1-D"
            )

    @classmethod
    def from_dense(cls, weights: np.ndarray) -> Visitation:
        """The visitation of a dense (M,) weight vector (expected counts of a soft planner): its nonzeros."""
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        idx = np.flatnonzero(w)
        return cls(idx, w[idx])

    def dot(self, values: np.ndarray) -> float:
        """``sum_k weights[k] * values[indices[k]]``: the cost of this visitation under ``values`` (M,)."""
        return float(np.dot(self.weights, values[self.indices]))

    def dense(self, size: int) -> np.ndarray:
        """(size,) float64 dense visitation vector."""
        out = np.zeros(size)
        np.add.at(out, self.indices, self.weights)
        return out

    @property
    def total(self) -> float:
        """Sum of the weights (a path's length in cells for grid paths)."""
        return float(self.weights.sum())


@dataclass(frozen=True)
class ElementPlan:
    """What an element planner returns: the value of the planning problem and its gradient.

    Attributes:
        visitation: d value / d costs: the optimal plan's visitation (hard planners) or the expected visitation
            (soft planners).
        value: the optimal value (hard: ``visitation.dot(costs)``) or the soft-optimal value.
        path: task-readable form of the plan (grid: (K, 2) cells; argmin: (1,) chosen element; soft planners:
            the most likely path, or empty).
    """

    visitation: Visitation
    value: float
    path: np.ndarray

    @property
    def cost(self) -> float:
        """The plan's value (the cost of the optimal plan, for a hard planner)."""
        return self.value


@runtime_checkable
class ElementPlanner(Protocol):
    """Anything that plans on a positive cost per element."""

    @property
    def num_elements(self) -> int:
        """M, the number of elements the costs are given over."""
        ...

    def plan(self, costs: np.ndarray) -> ElementPlan:
        """Plan on (M,) positive costs."""
        ...


@runtime_checkable
class BatchElementPlanner(ElementPlanner, Protocol):
    """An element planner that also plans many problems of its type at once (threads, or one array op)."""

    @staticmethod
    def plan_batch(
        planners: Sequence[BatchElementPlanner], costs: Sequence[np.ndarray], threads: int | None = None
    ) -> list[ElementPlan]:
        """Plan ``planners[i]`` on ``costs[i]`` for every i (all planners of this class)."""
        ...


@dataclass(frozen=True)
class GridPathPlanner:
    """A* path between two cells of an (H, W) grid; elements are the cells in row-major order."""

    shape: tuple[int, int]
    start: tuple[int, int]
    goal: tuple[int, int]
    connectivity: int = 8

    @property
    def num_elements(self) -> int:
        return self.shape[0] * self.shape[1]

    def problem(self, costs: np.ndarray) -> PlanProblem:
        return PlanProblem(costs.reshape(self.shape), self.start, self.goal, self.connectivity)

    def plan(self, costs: np.ndarray) -> ElementPlan:
        return self.plan_batch([self], [costs], threads=1)[0]

    @staticmethod
    def plan_batch(
        planners: Sequence[GridPathPlanner], costs: Sequence[np.ndarray], threads: int | None = None
    ) -> list[ElementPlan]:
        """Plan all problems in one threaded ``astar_batch`` call (shared cost arrays are not copied)."""
        results = astar_batch([p.problem(c) for p, c in zip(planners, costs, strict=True)], threads=threads)
        out = []
        for p, r in zip(planners, results, strict=True):
            assert r is not None  # astar_batch raises NoPathError instead of returning None here
            flat = r.path[:, 0] * p.shape[1] + r.path[:, 1]
            out.append(ElementPlan(Visitation(flat, r.path_weights), r.cost, r.path))  # value = path cost
        return out


@dataclass(frozen=True)
class ArgminPlanner:
    """Pick the single cheapest of ``num_elements`` candidates (footholds, grasp cells): visitation one-hot."""

    num_elements: int

    def plan(self, costs: np.ndarray) -> ElementPlan:
        return self.plan_batch([self], [costs])[0]

    @staticmethod
    def plan_batch(
        planners: Sequence[ArgminPlanner], costs: Sequence[np.ndarray], threads: int | None = None
    ) -> list[ElementPlan]:
        """Every argmin at once: problems of equal size are stacked into one (N, M) array and reduced in one
        operation (ties go to the lowest index, as ``np.argmin``). ``threads`` is unused."""
        del threads
        out: list[ElementPlan | None] = [None] * len(planners)
        by_size: dict[int, list[int]] = defaultdict(list)
        for i, (p, c) in enumerate(zip(planners, costs, strict=True)):
            if np.shape(c) != (p.num_elements,):
                raise ValueError(f"costs must have shape ({p.num_elements},), got {np.shape(c)}")
            by_size[p.num_elements].append(i)
        one = np.ones(1)
        for idx in by_size.values():
            stacked = np.stack([np.asarray(costs[i], dtype=np.float64) for i in idx])  # (N, M)
            best = stacked.argmin(axis=1)
            values = stacked[np.arange(len(idx)), best]
            for i, k, v in zip(idx, best.tolist(), values.tolist(), strict=True):
                chosen = np.array([k], dtype=np.int64)
                out[i] = ElementPlan(Visitation(chosen, one), v, chosen)
        return out  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class GraphPathPlanner:
    """Minimum-cost path between two nodes of a directed graph in CSR form, with costs per node or per edge.

    ``elements="nodes"``: the costs are per node and the edge u -> v costs ``length * (c[u] + c[v]) / 2`` (the
    grid planner's model on a general graph), so each traversed edge adds ``length / 2`` to the visitation of
    both of its nodes. ``elements="edges"``: the costs are per edge and edge e costs ``length[e] * c[e]``; the
    visitation is ``length[e]`` on each traversed edge. In both cases ``value == visitation . costs``.

    Args:
        indptr: (n + 1,) CSR offsets; node u's out-edges are ``indices[indptr[u]:indptr[u + 1]]``.
        indices: (E,) target node of each edge.
        lengths: (E,) edge lengths >= 0 (the multiplier of the per-element cost).
        start: source node.
        goal: target node.
        elements: ``nodes`` or ``edges``.
    """

    indptr: np.ndarray
    indices: np.ndarray
    lengths: np.ndarray
    start: int
    goal: int
    elements: str = "nodes"

    def __post_init__(self) -> None:
        if self.elements not in ("nodes", "edges"):
            raise ValueError(f"elements must be 'nodes' or 'edges', got {self.elements!r}")
        object.__setattr__(self, "indptr", np.ascontiguousarray(self.indptr, dtype=np.int64))
        object.__setattr__(self, "indices", np.ascontiguousarray(self.indices, dtype=np.int64))
        object.__setattr__(self, "lengths", np.ascontiguousarray(self.lengths, dtype=np.float64))
        if self.lengths.shape != self.indices.shape:
            raise ValueError(f"lengths {self.lengths.shape} must match indices {self.indices.shape}")
        # the source node of every edge, for the per-node edge costs
        sources = np.repeat(np.arange(len(self.indptr) - 1), np.diff(self.indptr))
        object.__setattr__(self, "_sources", sources)

    @property
    def num_elements(self) -> int:
        return int(len(self.indptr) - 1 if self.elements == "nodes" else len(self.indices))

    def edge_weights(self, costs: np.ndarray) -> np.ndarray:
        """(E,) edge costs under per-element ``costs``."""
        c = np.asarray(costs, dtype=np.float64)
        if c.shape != (self.num_elements,):
            raise ValueError(f"costs must have shape ({self.num_elements},), got {c.shape}")
        if self.elements == "edges":
            return self.lengths * c
        return self.lengths * 0.5 * (c[self._sources] + c[self.indices])  # type: ignore[attr-defined]

    def _plan(self, costs: np.ndarray) -> ElementPlan:
        weights = self.edge_weights(costs)
        res = graph_astar(self.indptr, self.indices, weights, self.start, self.goal)
        path = res.path
        edges = _path_edges(self.indptr, self.indices, weights, path)
        if self.elements == "edges":
            uniq, inv = np.unique(edges, return_inverse=True)
            w = np.bincount(inv, weights=self.lengths[edges], minlength=len(uniq))
        else:
            nodes = np.concatenate([path[:-1], path[1:]])
            half = np.tile(0.5 * self.lengths[edges], 2)
            uniq, inv = np.unique(nodes, return_inverse=True)
            w = np.bincount(inv, weights=half, minlength=len(uniq))
        return ElementPlan(Visitation(uniq, w), float(res.cost), path)

    def plan(self, costs: np.ndarray) -> ElementPlan:
        return self._plan(costs)

    @staticmethod
    def plan_batch(
        planners: Sequence[GraphPathPlanner], costs: Sequence[np.ndarray], threads: int | None = None
    ) -> list[ElementPlan]:
        """Plan every problem on a thread pool; the compiled search releases the GIL, so threads run in
        parallel (``threads``: None = all CPUs available)."""
        n = len(planners)
        workers = min(n, threads or default_threads())
        if workers <= 1:
            return [p._plan(c) for p, c in zip(planners, costs, strict=True)]
        with ThreadPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(lambda pc: pc[0]._plan(pc[1]), zip(planners, costs, strict=True)))


def _path_edges(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(K - 1,) the edge taken at each step of a node path: the cheapest edge from path[k] to path[k + 1]."""
    lo, hi = indptr[path[:-1]], indptr[path[:-1] + 1]
    lens = hi - lo
    step = np.repeat(np.arange(len(lo)), lens)  # the step each candidate edge belongs to
    first = np.repeat(np.cumsum(lens) - lens, lens)
    cand = np.repeat(lo, lens) + (np.arange(int(lens.sum())) - first)
    hit = indices[cand] == path[1:][step]
    cand, step = cand[hit], step[hit]
    order = np.lexsort((weights[cand], step))  # by step, cheapest first
    cand, step = cand[order], step[order]
    keep = np.ones(len(step), dtype=bool)
    keep[1:] = step[1:] != step[:-1]
    return cand[keep]


def visitation_from_path(path: np.ndarray, width: int) -> Visitation:
    """Visitation of a grid path (K, 2): each cell weighted by half the length of the steps touching it,
    so that its cost under the geometric edge model is ``visitation.dot(costs.ravel())``."""
    path = np.asarray(path, dtype=np.int64)
    w = path_weights(path)
    flat = path[:, 0] * width + path[:, 1]
    uniq, inv = np.unique(flat, return_inverse=True)  # a demonstrated path may revisit a cell
    return Visitation(uniq, np.bincount(inv, weights=w, minlength=len(uniq)))


class _PlanningClock(threading.local):
    """Seconds this thread spent in :func:`plan_many` (per thread, so parallel callers do not mix)."""

    seconds = 0.0


_CLOCK = _PlanningClock()


def planning_seconds() -> float:
    """Wall seconds the calling thread has spent in :func:`plan_many` so far: the planning clock that phase
    times read, so that plans a learner makes inside its step (MmpBoost, averaged linear MMP) count as
    planning, not fitting."""
    return _CLOCK.seconds


def plan_many(
    planners: Sequence[ElementPlanner], costs: Sequence[np.ndarray], threads: int | None = None
) -> list[ElementPlan]:
    """Plan every (planner, costs) pair; planners with a ``plan_batch`` are batched by type. The time goes to
    the calling thread's planning clock (:func:`planning_seconds`)."""
    start = time.perf_counter()
    try:
        return _plan_many(planners, costs, threads)
    finally:
        _CLOCK.seconds += time.perf_counter() - start


def _plan_many(
    planners: Sequence[ElementPlanner], costs: Sequence[np.ndarray], threads: int | None
) -> list[ElementPlan]:
    out: list[ElementPlan | None] = [None] * len(planners)
    groups: dict[type, list[int]] = defaultdict(list)
    for i, p in enumerate(planners):
        groups[type(p)].append(i)
    for cls, idx in groups.items():
        batch = getattr(cls, "plan_batch", None)
        if batch is not None:
            plans = batch([planners[i] for i in idx], [costs[i] for i in idx], threads=threads)
        else:
            plans = [planners[i].plan(costs[i]) for i in idx]
        for i, plan in zip(idx, plans, strict=True):
            out[i] = plan
    return out  # type: ignore[return-value]
