"""A* and Dijkstra over a directed graph in CSR adjacency form, for planners that are not grids
(footstep lattices, candidate sets). The same compiled core as the grid planner."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from learch_torch.planning import _validate as v
from learch_torch.planning._kernel import core
from learch_torch.planning.errors import NoPathError


@dataclass(frozen=True)
class GraphPlanResult:
    """A minimum-cost path through a graph.

    Attributes:
        path: (K,) int64 node indices, start first, goal last.
        cost: sum of the traversed edge weights.
        expanded: number of node expansions.
    """

    path: np.ndarray
    cost: float
    expanded: int


def _as_csr(
    indptr: object, indices: object, weights: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Validate CSR arrays: node u's out-edges are ``indices[indptr[u]:indptr[u+1]]`` with ``weights``."""
    ip = np.asarray(indptr)
    ix = np.asarray(indices)
    wt = np.asarray(weights)
    for name, a in (("indptr", ip), ("indices", ix)):
        if a.ndim != 1 or (a.size and a.dtype.kind not in "iu"):
            raise TypeError(f"{name} must be a 1-D integer array, got dtype {a.dtype} and shape {a.shape}")
    if wt.ndim != 1 or (wt.size and (wt.dtype == np.bool_ or wt.dtype.kind not in "iuf")):
        raise TypeError(f"weights must be a 1-D real array, got dtype {wt.dtype} and shape {wt.shape}")
    if ip.size < 2:
        raise ValueError("indptr must have n + 1 >= 2 entries for a graph of n >= 1 nodes")
    n = ip.size - 1
    ip = np.ascontiguousarray(ip, dtype=np.int64)
    ix = np.ascontiguousarray(ix, dtype=np.int64)
    wt = np.ascontiguousarray(wt, dtype=np.float64)
    if ip[0] != 0 or np.any(np.diff(ip) < 0):
        raise ValueError("indptr must start at 0 and never decrease")
    if ip[-1] != ix.size or ix.size != wt.size:
        raise ValueError(
            f"indptr[-1] ({ip[-1]}), len(indices) ({ix.size}) and len(weights) ({wt.size}) must be equal"
        )
    if ix.size and (ix.min() < 0 or ix.max() >= n):
        bad = int(np.argmax((ix < 0) | (ix >= n)))
        raise ValueError(f"indices[{bad}] = {ix[bad]} is not a node in [0, {n})")
    badw = ~(np.isfinite(wt) & (wt >= 0))
    if badw.any():
        bad = int(np.argmax(badw))
        raise ValueError(f"weights[{bad}] = {float(wt[bad])!r}; edge weights must be finite and >= 0")
    return ip, ix, wt, n


def graph_astar(
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    start: int,
    goal: int,
    *,
    heuristic: np.ndarray | None = None,
    weight: float = 1.0,
) -> GraphPlanResult:
    """Minimum-cost path from ``start`` to ``goal`` over CSR adjacency.

    Args:
        indptr: (n + 1,) int offsets into ``indices``/``weights``.
        indices: (E,) int target node of each edge.
        weights: (E,) float edge costs, finite and >= 0.
        start: source node index.
        goal: target node index.
        heuristic: optional (n,) per-node cost-to-goal estimate (>= 0); ``None`` is Dijkstra. Optimality holds
            for admissible heuristics with ``weight <= 1``, not otherwise.
        weight: factor on the heuristic.

    Raises:
        ValueError: malformed CSR arrays, bad weights, nodes out of range.
        NoPathError: ``goal`` is unreachable from ``start``.
    """
    ip, ix, wt, n = _as_csr(indptr, indices, weights)
    s = v.as_node(start, n, "start")
    g = v.as_node(goal, n, "goal")
    h = None if heuristic is None else v.as_heuristic(heuristic, (n,))
    w = v.as_weight(weight)
    dist = np.empty(n, dtype=np.float64)
    cost, expanded, path_bytes = core.graph_search(ip, ix, wt, n, s, g, h, w, dist)
    if path_bytes is None:
        raise NoPathError(f"no path from node {s} to node {g}")
    return GraphPlanResult(np.frombuffer(path_bytes, dtype=np.int64), float(cost), int(expanded))


def graph_dijkstra(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, source: int) -> np.ndarray:
    """(n,) float64 cost of the best path from ``source`` to every node along the directed edges, inf where
    unreachable. For cost-to-go toward a goal, pass the transposed graph."""
    ip, ix, wt, n = _as_csr(indptr, indices, weights)
    s = v.as_node(source, n, "source")
    dist = np.empty(n, dtype=np.float64)
    core.graph_search(ip, ix, wt, n, s, -1, None, 1.0, dist)
    return dist
