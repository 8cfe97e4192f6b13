"""Independent oracles of the soft (MaxEnt / Gibbs) planner's tests: the grid's step graph, the dense linear
algebra of the path-sum equations, brute-force enumeration of goal-reaching paths."""

from __future__ import annotations

import itertools

import numpy as np

from learch_torch.planning.soft import NEIGHBOURS

TIGHT = {"tol": 1e-13, "max_iterations": 100_000}


def grid_edges(costs, connectivity=8):
    """Every directed step (u, v, step_length, cost) between free neighbours, cells flattened row-major."""
    H, W = costs.shape
    out = []
    for r, c in itertools.product(range(H), range(W)):
        for dr, dc in NEIGHBOURS[:connectivity]:
            nr, nc = r + dr, c + dc
            if 0 <= nr < H and 0 <= nc < W and np.isfinite(costs[r, c]) and np.isfinite(costs[nr, nc]):
                length = float(np.hypot(dr, dc))
                out.append((r * W + c, nr * W + nc, length, length * (costs[r, c] + costs[nr, nc]) / 2))
    return out


def dense_oracle(costs, goal, temperature, d0, connectivity=8):
    """Solve the path-sum equations exactly: Z = M Z + e_goal with M = exp(-q / T) (goal absorbing),
    V = -T log Z, P = M Z' / Z, visits D = d0 + P^T D, gradient = expected step lengths / 2 per cell."""
    H, W = costs.shape
    n = H * W
    g = goal[0] * W + goal[1]
    M = np.zeros((n, n))
    L = np.zeros((n, n))
    for u, w, length, q in grid_edges(costs, connectivity):
        if u != g:
            M[u, w] = np.exp(-q / temperature)
            L[u, w] = length
    e = np.zeros(n)
    e[g] = 1.0
    Z = np.linalg.solve(np.eye(n) - M, e)
    with np.errstate(divide="ignore"):
        V = -temperature * np.log(np.where(Z > 0, Z, 0.0))
    V[Z <= 0] = np.inf
    P = np.where(Z[:, None] > 0, M * Z[None, :] / np.where(Z > 0, Z, 1.0)[:, None], 0.0)
    D = np.linalg.solve(np.eye(n) - P.T, d0.ravel())
    N = D[:, None] * P  # expected traversals of each step
    grad = 0.5 * ((N * L).sum(axis=1) + (N * L).sum(axis=0))
    return V.reshape(H, W), P, D.reshape(H, W), grad.reshape(H, W)


def enumerate_paths(costs, start, goal, max_steps, connectivity=8):
    """Every path from start to goal with at most max_steps steps that touches the goal only at its end,
    simple or not, with its cost and per-cell weights (half the length of each step touching a cell)."""
    H, W = costs.shape
    nbrs = {}
    for u, w, length, q in grid_edges(costs, connectivity):
        nbrs.setdefault(u, []).append((w, length, q))
    s, g = start[0] * W + start[1], goal[0] * W + goal[1]
    out = []
    stack = [(s, [s], 0.0, np.zeros(H * W))]
    while stack:
        u, path, cost, weights = stack.pop()
        if u == g:
            out.append((path, cost, weights))
            continue
        if len(path) > max_steps:
            continue
        for w, length, q in nbrs.get(u, []):
            nw = weights.copy()
            nw[u] += length / 2
            nw[w] += length / 2
            stack.append((w, path + [w], cost + q, nw))
    return out


def random_costs(seed, shape, low=1.0, high=10.0, block=0.0):
    rng = np.random.default_rng(seed)
    costs = rng.uniform(low, high, shape)
    if block:
        costs[rng.random(shape) < block] = np.inf
    return costs


def grid_as_csr(costs, connectivity=8):
    """The grid's step graph in CSR form (edges sorted by source), and each edge's (u, v, step_length)."""
    edges = sorted(grid_edges(costs, connectivity))
    n = costs.size
    src = np.array([e[0] for e in edges], dtype=np.int64)
    indptr = np.searchsorted(src, np.arange(n + 1))
    indices = np.array([e[1] for e in edges], dtype=np.int64)
    weights = np.array([e[3] for e in edges])
    lengths = np.array([e[2] for e in edges])
    return indptr, indices, weights, src, lengths
