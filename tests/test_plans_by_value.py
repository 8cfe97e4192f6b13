"""Plans by value and gradient: the objective and impulses every learner uses are the MMP margin for hard
planners and the Gibbs / MaxEnt negative log-likelihood for soft ones, with no special case in the learners.

Oracles: brute-force enumeration of every simple path on a 3x3 grid, finite differences, np.argmin,
scipy's Dijkstra, and the grid planner itself for a grid written as a CSR graph."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from learch_torch.core import Example, ExampleSet, ExponentiatedLearch, MLPEnsembleRegressor, NLLObjective
from learch_torch.core.evaluation import loss_augmented
from learch_torch.core.learners.base import IterationInput
from learch_torch.planning import (
    ArgminPlanner,
    ElementPlan,
    GraphPathPlanner,
    GridPathPlanner,
    Visitation,
    path_weights,
    plan_many,
)

SHAPE = (3, 3)
START, GOAL = (0, 0), (2, 2)


def simple_paths(shape=SHAPE, start=START, goal=GOAL):
    """Every simple 8-connected path from start to goal, as (K, 2) arrays."""
    h, w = shape
    out = []

    def walk(path):
        r, c = path[-1]
        if (r, c) == goal:
            out.append(np.array(path))
            return
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nxt = (r + dr, c + dc)
                if (dr or dc) and 0 <= nxt[0] < h and 0 <= nxt[1] < w and nxt not in path:
                    walk([*path, nxt])

    walk([start])
    return out


PATHS = simple_paths()
# (P, 9) per-cell weights of every path: cost(path) = weights . costs under the geometric edge model
WEIGHTS = np.stack([np.bincount(p[:, 0] * 3 + p[:, 1], weights=path_weights(p), minlength=9) for p in PATHS])


class BruteForceSoftPlanner:
    """The Gibbs distribution over every simple path, P(xi) ∝ exp(-c . mu_xi / T): value -T log Z and the
    expected visitation (its gradient)."""

    num_elements = 9

    def __init__(self, temperature: float = 1.0) -> None:
        self.t = temperature

    def plan(self, costs: np.ndarray) -> ElementPlan:
        e = -(WEIGHTS @ costs) / self.t
        z = np.logaddexp.reduce(e)
        p = np.exp(e - z)
        best = int(np.argmax(p))
        return ElementPlan(Visitation.from_dense(p @ WEIGHTS), float(-self.t * z), PATHS[best])


def soft_examples(n=3, seed=0):
    rng = np.random.default_rng(seed)
    feats = torch.from_numpy(rng.normal(size=(9, 3)).astype(np.float32))
    out = []
    for i in range(n):
        j = int(rng.integers(len(PATHS)))
        mu = Visitation.from_dense(WEIGHTS[j])
        out.append(Example(feats, mu, np.zeros(9), BruteForceSoftPlanner(), f"soft{i}", {"path": PATHS[j]}))
    return ExampleSet.of(out)


def brute_nll(costs, demo_weights):
    """-log P(demo) = c . mu_demo + log sum_xi exp(-c . mu_xi) (T = 1)."""
    return float(demo_weights @ costs + np.logaddexp.reduce(-(WEIGHTS @ costs)))


def test_the_objective_of_a_soft_planner_is_the_demonstrations_nll():
    rng = np.random.default_rng(1)
    examples = soft_examples()
    costs = [rng.uniform(0.5, 3.0, 9) for _ in examples]
    _, terms = loss_augmented(examples, costs, NLLObjective())
    for ex, c, term in zip(examples, costs, terms, strict=True):
        assert term == pytest.approx(brute_nll(c, ex.demo.dense(9)), rel=1e-12)
        assert term > 0  # an NLL of a non-degenerate Gibbs distribution


def test_soft_impulses_are_minus_the_nll_gradient_by_finite_differences():
    rng = np.random.default_rng(2)
    examples = soft_examples(n=2, seed=3)
    c = rng.uniform(0.5, 3.0, 9)
    costs = [c, c]
    plans, _ = loss_augmented(examples, costs, NLLObjective())
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=3, steps=5),
        objective_kind="nll",
        normalize="none",
        novelty=0.0,
    )
    scores = [torch.from_numpy(np.log(c)) for _ in examples]
    out = learner.update(
        learner.init_model(_identity_standardizer()),
        IterationInput(1, examples, scores, plans, torch.Generator().manual_seed(0)),
    )
    imp = out.impulses
    for i, ex in enumerate(examples):
        g = np.zeros(9)
        rows = imp.example == i
        np.add.at(g, imp.element[rows], imp.signed.double().numpy()[rows])
        eps = 1e-6
        fd = np.array(
            [
                (
                    brute_nll(c + eps * np.eye(9)[k], ex.demo.dense(9))
                    - brute_nll(c - eps * np.eye(9)[k], ex.demo.dense(9))
                )
                / (2 * eps)
                for k in range(9)
            ]
        )
        np.testing.assert_allclose(g, -fd, rtol=1e-5, atol=1e-7)  # impulses = E[mu] - mu_demo = -dNLL/dc


def test_a_cold_soft_planner_tends_to_the_hard_one():
    rng = np.random.default_rng(4)
    c = rng.uniform(0.5, 3.0, 9)
    hard = GridPathPlanner(SHAPE, START, GOAL).plan(c)
    cold = BruteForceSoftPlanner(temperature=1e-3).plan(c)
    assert cold.value == pytest.approx(hard.value, abs=1e-2)
    np.testing.assert_allclose(cold.visitation.dense(9), hard.visitation.dense(9), atol=1e-6)


def _identity_standardizer():
    from learch_torch.core import Standardizer

    return Standardizer(3)


def test_batched_argmin_equals_numpy_one_by_one():
    rng = np.random.default_rng(5)
    costs = [rng.uniform(0.1, 2.0, 7) for _ in range(50)] + [rng.uniform(0.1, 2.0, 3) for _ in range(5)]
    costs[3][[1, 4]] = costs[3].min() - 1e-3  # a tie: the lowest index wins, as np.argmin
    planners = [ArgminPlanner(len(c)) for c in costs]
    plans = plan_many(planners, costs)
    for c, p in zip(costs, plans, strict=True):
        k = int(np.argmin(c))
        assert p.path.tolist() == [k] and p.value == c[k] and p.visitation.dense(len(c))[k] == 1.0
    with pytest.raises(ValueError, match=r"costs must have shape \(7,\)"):
        ArgminPlanner(7).plan(np.ones(6))


def grid_as_csr(shape):
    """The 8-connected grid as a CSR graph with Euclidean edge lengths."""
    h, w = shape
    rows, cols, lens = [], [], []
    for r in range(h):
        for c in range(w):
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if (dr or dc) and 0 <= r + dr < h and 0 <= c + dc < w:
                        rows.append(r * w + c)
                        cols.append((r + dr) * w + c + dc)
                        lens.append(np.hypot(dr, dc))
    m = csr_matrix((lens, (rows, cols)), shape=(h * w, h * w))
    return m.indptr, m.indices, m.data


def test_graph_planner_over_nodes_equals_the_grid_planner():
    rng = np.random.default_rng(6)
    shape = (9, 11)
    costs = rng.uniform(1.0, 10.0, shape[0] * shape[1])
    ip, ix, lens = grid_as_csr(shape)
    graph = GraphPathPlanner(ip, ix, lens, 0, shape[0] * shape[1] - 1, elements="nodes").plan(costs)
    grid = GridPathPlanner(shape, (0, 0), (shape[0] - 1, shape[1] - 1)).plan(costs)
    assert graph.value == pytest.approx(grid.value, rel=1e-12)
    assert graph.visitation.dot(costs) == pytest.approx(graph.value, rel=1e-12)  # value = mu . c


def test_graph_planner_over_edges_agrees_with_scipy_and_batches():
    rng = np.random.default_rng(7)
    n = 40
    dense = np.where(rng.random((n, n)) < 0.15, 1.0, 0.0)
    np.fill_diagonal(dense, 0)
    dense[np.arange(n - 1), np.arange(1, n)] = 1.0  # a chain keeps every goal reachable
    m = csr_matrix(dense)
    lengths = rng.uniform(0.5, 2.0, m.nnz)
    costs = [rng.uniform(0.5, 3.0, m.nnz) for _ in range(6)]
    planners = [GraphPathPlanner(m.indptr, m.indices, lengths, 0, g, elements="edges") for g in range(34, 40)]
    batch = GraphPathPlanner.plan_batch(planners, costs, threads=2)
    for p, c, plan in zip(planners, costs, batch, strict=True):
        oracle = dijkstra(csr_matrix((lengths * c, m.indices, m.indptr), shape=(n, n)), indices=0)[p.goal]
        assert plan.value == pytest.approx(oracle, rel=1e-12)
        assert plan.visitation.dot(c) == pytest.approx(plan.value, rel=1e-12)
        assert plan.value == pytest.approx(p.plan(c).value, rel=0)  # batch = one by one
    with pytest.raises(ValueError, match="elements must be 'nodes' or 'edges'"):
        GraphPathPlanner(m.indptr, m.indices, lengths, 0, 1, elements="cells")
