"""Planners over *elements*: the narrow interface LEARCH learners plan through.

An element planner maps a positive cost per element, shape (M,), to the optimal visitation: the sparse weights
mu with ``plan cost == mu . costs``. Grids plan paths with A*; footstep and grasp prediction are an argmin over
candidates. Learners call :func:`plan_many`, which hands each group of planners of one type to its
``plan_batch`` (grid paths: one threaded ``astar_batch`` call).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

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
    """What an element planner returns.

    Attributes:
        visitation: optimal visitation under the costs planned on.
        cost: its cost, ``visitation.dot(costs)``.
        path: task-readable form of the plan (grid: (K, 2) cells; argmin: (1,) chosen element).
    """

    visitation: Visitation
    cost: float
    path: np.ndarray


@runtime_checkable
class ElementPlanner(Protocol):
    """Anything that plans on a positive cost per element."""

    num_elements: int

    def plan(self, costs: np.ndarray) -> ElementPlan:
        """Plan on (M,) positive costs."""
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
            flat = r.path[:, 0] * p.shape[1] + r.path[:, 1]
            out.append(ElementPlan(Visitation(flat, r.path_weights), r.cost, r.path))
        return out


@dataclass(frozen=True)
class ArgminPlanner:
    """Pick the single cheapest of ``num_elements`` candidates (footholds, grasp cells): visitation one-hot."""

    num_elements: int

    def plan(self, costs: np.ndarray) -> ElementPlan:
        if costs.shape != (self.num_elements,):
            raise ValueError(f"costs must have shape ({self.num_elements},), got {costs.shape}")
        k = int(np.argmin(costs))
        return ElementPlan(Visitation(np.array([k]), np.array([1.0])), float(costs[k]), np.array([k]))


def visitation_from_path(path: np.ndarray, width: int) -> Visitation:
    """Visitation of a grid path (K, 2): each cell weighted by half the length of the steps touching it,
    so that its cost under the geometric edge model is ``visitation.dot(costs.ravel())``."""
    path = np.asarray(path, dtype=np.int64)
    w = path_weights(path)
    flat = path[:, 0] * width + path[:, 1]
    uniq, inv = np.unique(flat, return_inverse=True)  # a demonstrated path may revisit a cell
    return Visitation(uniq, np.bincount(inv, weights=w, minlength=len(uniq)))


def plan_many(
    planners: Sequence[ElementPlanner], costs: Sequence[np.ndarray], threads: int | None = None
) -> list[ElementPlan]:
    """Plan every (planner, costs) pair; planners with a ``plan_batch`` are batched by type."""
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
