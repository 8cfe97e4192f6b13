"""The soft planner on general graphs (CSR) against the grid version on the grid's own graph, finite
differences of the edge costs, a dense oracle and sampling frequencies."""

from __future__ import annotations

import numpy as np
import pytest
from soft_oracles import TIGHT, grid_as_csr, random_costs

from learch_torch.planning import NoPathError
from learch_torch.planning.soft import (
    NEIGHBOURS,
    GraphSoftValue,
    graph_gibbs_policy,
    graph_sample_paths,
    graph_soft_cost_to_go,
    graph_soft_plan,
    soft_plan,
)


@pytest.mark.parametrize("connectivity", [8, 4])
def test_graph_version_equals_grid_version_on_the_grid_as_csr(connectivity):
    costs = random_costs(8, (7, 9), 2.0, 9.0, block=0.15)
    start, goal = (0, 0), (6, 8)
    costs[start] = costs[goal] = 2.0
    T = 1.2
    grid = soft_plan(costs, start, goal, temperature=T, connectivity=connectivity, policy=True, **TIGHT)
    indptr, indices, weights, src, lengths = grid_as_csr(costs, connectivity)
    W = costs.shape[1]
    graph = graph_soft_plan(
        indptr, indices, weights, start[0] * W + start[1], goal[0] * W + goal[1], temperature=T, policy=True,
        **TIGHT,
    )  # fmt: skip
    assert graph.converged
    np.testing.assert_array_equal(np.isfinite(graph.value), np.isfinite(grid.value.ravel()))
    fin = np.isfinite(graph.value)
    np.testing.assert_allclose(graph.value[fin], grid.value.ravel()[fin], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(graph.field.hard[fin], grid.field.hard.ravel()[fin], rtol=1e-12)
    assert graph.soft_cost == pytest.approx(grid.soft_cost, rel=1e-12)
    np.testing.assert_allclose(graph.visits, grid.visits.ravel(), rtol=1e-9, atol=1e-12)
    # Chain rule: each edge weight is length * (c[u] + c[v]) / 2, so d/dc[x] = sum of edge visits * length / 2.
    per_cell = np.zeros(costs.size)
    np.add.at(per_cell, src, graph.edge_visits * lengths / 2)
    np.add.at(per_cell, indices, graph.edge_visits * lengths / 2)
    np.testing.assert_allclose(per_cell, grid.cost_gradient.ravel(), rtol=1e-9, atol=1e-12)
    # Edge policies equal the grid policy of the same step.
    step = np.stack(np.divmod(indices, W), 1) - np.stack(np.divmod(src, W), 1)
    k = [NEIGHBOURS.tolist().index(s.tolist()) for s in step]
    np.testing.assert_allclose(graph.policy, grid.policy.reshape(-1, connectivity)[src, k], atol=1e-12)
    np.testing.assert_allclose(graph_gibbs_policy(graph.field), graph.policy, atol=1e-15)


def random_digraph(seed, n, p):
    rng = np.random.default_rng(seed)
    dense = np.where(rng.random((n, n)) < p, rng.uniform(1.5, 4.0, (n, n)), 0.0)
    np.fill_diagonal(dense, 0.0)
    rows, cols = np.nonzero(dense)
    indptr = np.searchsorted(rows, np.arange(n + 1))
    return indptr, cols.astype(np.int64), dense[rows, cols], rows


def test_graph_edge_visits_equal_finite_differences_and_dense_oracle():
    indptr, indices, weights, src = random_digraph(2, 8, 0.45)
    start, goal, T = 0, 7, 1.0
    plan = graph_soft_plan(indptr, indices, weights, start, goal, temperature=T, **TIGHT)
    assert plan.converged
    # Dense oracle: Z = M Z + e_goal over the graph, goal absorbing.
    n = 8
    M = np.zeros((n, n))
    np.add.at(M, (src, indices), np.where(src == goal, 0.0, np.exp(-weights / T)))
    Z = np.linalg.solve(np.eye(n) - M, np.eye(n)[goal])
    fin = Z > 0
    np.testing.assert_allclose(plan.value[fin], -T * np.log(Z[fin]), rtol=1e-11)
    assert np.all(np.isinf(plan.value[~fin]))
    h = 1e-6
    fd = np.zeros_like(weights)
    for e in range(len(weights)):
        up, down = weights.copy(), weights.copy()
        up[e] += h
        down[e] -= h
        fd[e] = (
            graph_soft_plan(indptr, indices, up, start, goal, temperature=T, **TIGHT).soft_cost
            - graph_soft_plan(indptr, indices, down, start, goal, temperature=T, **TIGHT).soft_cost
        ) / (2 * h)
    np.testing.assert_allclose(plan.edge_visits, fd, rtol=1e-5, atol=1e-8)
    assert plan.visits[goal] == pytest.approx(1.0, abs=1e-10)


def test_graph_sampling_and_divergence():
    indptr, indices, weights, src = random_digraph(2, 8, 0.45)
    field = graph_soft_cost_to_go(indptr, indices, weights, 7, temperature=1.0)
    assert isinstance(field, GraphSoftValue) and field.converged
    pi = graph_gibbs_policy(field)
    n = 20_000
    samples = graph_sample_paths(field, 0, n, rng=np.random.default_rng(3))
    assert samples.reached.all()
    out0 = slice(indptr[0], indptr[1])
    first = np.array([p[1] for p in samples.paths])
    freq = np.array([(first == t).mean() for t in indices[out0]])
    p0 = pi[out0]
    assert np.all(np.abs(freq - p0) <= 4 * np.sqrt(p0 * (1 - p0) / n) + 1e-12)
    # Two zero-cost ways round a cycle (0 -> 1 twice, 1 -> 0) make the path sum infinite at any temperature.
    ip, ix, w = np.array([0, 3, 4, 4]), np.array([1, 1, 2, 0]), np.array([0.0, 0.0, 1.0, 0.0])
    cyc = graph_soft_plan(ip, ix, w, 0, 2, temperature=1.0)
    assert cyc.field.diverged and not cyc.converged and np.isnan(cyc.edge_visits).all()


def test_graph_errors_name_the_problem():
    ip, ix, w = np.array([0, 1, 1]), np.array([1]), np.array([1.0])
    with pytest.raises(ValueError, match="goal 2 is outside the graph's nodes"):
        graph_soft_cost_to_go(ip, ix, w, 2, temperature=1.0)
    with pytest.raises(ValueError, match="weights\\[0\\]"):
        graph_soft_plan(ip, ix, np.array([np.nan]), 0, 1, temperature=1.0)
    with pytest.raises(ValueError, match="temperature must be finite and > 0"):
        graph_soft_plan(ip, ix, w, 0, 1, temperature=0.0)
    with pytest.raises(NoPathError, match="no path from node 1 to node 0"):
        graph_soft_plan(ip, ix, w, 1, 0, temperature=1.0)
