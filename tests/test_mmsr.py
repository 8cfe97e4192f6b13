"""Maximum margin structured regression (thesis 8): the linear objective's subgradients (8.20-8.21 and the value
weights') against central finite differences at differentiable points of a small synthetic board, the optimal
2-D paths against scipy's Dijkstra on the 8-connected graph, and the objective's zero set (0 exactly when the
planned cost-to-go and the example paths' costs are within the margins of the targets)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from learch_torch.planning import cost_to_go
from learch_torch.tasks.footstep_heuristic.mmsr import (
    MmsrBoard,
    MmsrSettings,
    functional_step,
    init_state,
    linear_objective,
    objective,
    optimal_visitations,
    pair_terms,
    suffix_path,
    suffix_visitations,
)

SHAPE = (6, 7)
EPS = 0.05


def grid_graph(costs: np.ndarray) -> sparse.csr_matrix:
    """The 8-connected grid with edge costs ``|b - a| (c_a + c_b) / 2``, every pair of cells checked (the oracle)."""
    ny, nx = costs.shape
    r, c = np.divmod(np.arange(ny * nx), nx)
    dr, dc = np.abs(r[:, None] - r[None, :]), np.abs(c[:, None] - c[None, :])
    adjacent = (np.maximum(dr, dc) == 1).astype(float)
    flat = costs.reshape(-1)
    return sparse.csr_matrix(adjacent * np.hypot(dr, dc) * (flat[:, None] + flat[None, :]) / 2)


def random_walk_to(rng: np.random.Generator, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """(K, 2) a few random waypoints from ``start`` to ``goal`` (the states of a made-up plan)."""
    mid = [rng.integers(0, SHAPE[0]), rng.integers(0, SHAPE[1])]
    return np.array([start, mid, goal])


def board(seed: int, values: int = 2, scale_targets: tuple[float, float] = (0.6, 1.4)) -> MmsrBoard:
    """A synthetic board: positive features (constant column first), 4 pairs with made-up example paths."""
    rng = np.random.default_rng(seed)
    n = SHAPE[0] * SHAPE[1]
    feats = np.column_stack([np.ones(n), rng.uniform(0.1, 1.0, (n, 2))])
    goal = np.array([3, 5])
    starts, rows = [], []
    for _ in range(4):
        s = np.array([rng.integers(0, SHAPE[0]), rng.integers(0, 2)])
        path, at = suffix_path(random_walk_to(rng, s, goal), goal)
        rows.append(suffix_visitations(path, at[:1], SHAPE[1], n))
        starts.append(s[0] * SHAPE[1] + s[1])
    starts = np.array(starts)
    base = cost_to_go((feats @ np.array([1.0, 0.5, 0.5])).reshape(SHAPE), tuple(goal)).reshape(-1)[starts]
    targets = base * rng.uniform(*scale_targets, len(starts))
    return MmsrBoard(
        torch.from_numpy(feats).float(),
        SHAPE,
        int(goal[0] * SHAPE[1] + goal[1]),
        starts.astype(np.int64),
        targets,
        sparse.vstack(rows).tocsr(),
        rng.uniform(0.5, 2.0, (len(starts), values)),
    )


def finite_differences(f, theta: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return np.array([(f(theta + h * e) - f(theta - h * e)) / (2 * h) for e in np.eye(len(theta))])


def test_optimal_paths_cost_the_dijkstra_cost_to_go_of_the_8_connected_grid():
    rng = np.random.default_rng(0)
    costs = rng.uniform(0.2, 2.0, SHAPE)
    goal = (3, 5)
    field = cost_to_go(costs, goal)
    oracle = dijkstra(grid_graph(costs), indices=goal[0] * SHAPE[1] + goal[1])  # symmetric edges
    np.testing.assert_allclose(field.reshape(-1), oracle, rtol=1e-12)
    starts = np.arange(SHAPE[0] * SHAPE[1])
    mu = optimal_visitations(costs, field, starts, goal[0] * SHAPE[1] + goal[1])
    np.testing.assert_allclose(mu @ costs.reshape(-1), oracle, rtol=1e-12, atol=1e-12)
    # each path is a real 8-connected walk: its visitation sums to its length, >= the octile distance
    r, c = np.divmod(starts, SHAPE[1])
    dr, dc = np.abs(r - goal[0]), np.abs(c - goal[1])
    octile = np.maximum(dr, dc) + (np.sqrt(2) - 1) * np.minimum(dr, dc)
    assert np.all(np.asarray(mu.sum(axis=1)).reshape(-1) >= octile - 1e-12)


def test_example_suffix_costs_are_the_costs_of_the_paths_from_each_state():
    rng = np.random.default_rng(1)
    costs = rng.uniform(0.2, 2.0, SHAPE).reshape(-1)
    cells = np.array([[0, 0], [2, 3], [4, 3], [5, 6]])
    path, at = suffix_path(cells, np.array([3, 6]))
    assert np.all(np.abs(np.diff(path, axis=0)).max(axis=1) == 1)  # 8-connected, no repeats
    np.testing.assert_array_equal(path[at], cells)
    vis = suffix_visitations(path, at, SHAPE[1], costs.size) @ costs
    flat = path[:, 0] * SHAPE[1] + path[:, 1]
    step = np.hypot(*np.diff(path, axis=0).T) * (costs[flat[:-1]] + costs[flat[1:]]) / 2
    np.testing.assert_allclose(vis, [step[a:].sum() for a in at], rtol=1e-12)


@pytest.mark.parametrize(
    ("targets", "case"),
    [((50.0, 60.0), "lower"), ((0.0, 0.01), "upper"), ((0.6, 1.4), "mixed")],
)
def test_linear_subgradients_match_finite_differences(targets, case):
    boards = [board(s, scale_targets=targets) for s in (2, 3)]
    theta = np.array([0.8, 0.6, 0.4, 0.3, -0.2])  # w over 3 features, u over 2 value features
    terms = [pair_terms(b, b.features.double().numpy() @ theta[:3], theta[3:], EPS) for b in boards]
    low = np.concatenate([t.low_viol for t in terms])
    up = np.concatenate([t.up_viol for t in terms])
    # the case exercises the subgradient it names (8.20: lower violated only, 8.21: upper only, both)
    assert {"lower": low.all() and not up.any(), "upper": up.all() and not low.any()}.get(
        case, low.any() and up.any()
    )
    for t, b in zip(terms, boards, strict=True):  # differentiable: no pair at its margin
        assert np.abs(t.lower - (b.targets - EPS)).min() > 1e-3
        assert np.abs(t.upper - (b.targets + EPS)).min() > 1e-3
    for l2 in (0.0, 0.1):
        r, g = linear_objective(theta, boards, EPS, l2)
        fd = finite_differences(lambda th, l2=l2: linear_objective(th, boards, EPS, l2)[0], theta)
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7)
        assert r > 0


def test_the_objective_is_nonnegative_and_zero_exactly_within_the_margins():
    rng = np.random.default_rng(4)
    for seed in range(5):
        b = board(seed)
        theta = np.concatenate([rng.uniform(0.2, 1.0, 3), rng.normal(0, 0.3, 2)])
        assert linear_objective(theta, [b], EPS)[0] >= 0
    # example paths that are the planner's own optimal paths, targets within eps of their cost-to-go: 0
    b = board(7)
    w, u = np.array([1.0, 0.3, 0.2]), np.array([0.1, -0.05])
    costs = b.features.double().numpy() @ w
    field = cost_to_go(costs.reshape(SHAPE), np.unravel_index(b.goal, SHAPE))
    mu = optimal_visitations(costs.reshape(SHAPE), field, b.starts, b.goal)
    value = field.reshape(-1)[b.starts] + b.values @ u
    for offset in (0.0, 0.9 * EPS, -0.9 * EPS):
        exact = MmsrBoard(b.features, SHAPE, b.goal, b.starts, value + offset, mu, b.values)
        r, g = linear_objective(np.concatenate([w, u]), [exact], EPS)
        assert r == 0.0 and not g.any()
    # outside the margin it is the distance beyond it, mean over the pairs
    off = MmsrBoard(b.features, SHAPE, b.goal, b.starts, value + 3 * EPS, mu, b.values)
    assert linear_objective(np.concatenate([w, u]), [off], EPS)[0] == pytest.approx(2 * EPS)


def test_functional_steps_lower_the_objective_of_a_board_whose_costs_it_can_represent():
    # targets from a cost map the trees can represent: the costs of the planner's optimal paths under it
    b = board(5)
    feats = b.features.double().numpy()
    true = np.exp(1.5 * (feats[:, 1] > 0.5))
    field = cost_to_go(true.reshape(SHAPE), np.unravel_index(b.goal, SHAPE))
    starts = np.arange(SHAPE[0] * SHAPE[1])
    mu = optimal_visitations(true.reshape(SHAPE), field, starts, b.goal)
    data = MmsrBoard(b.features, SHAPE, b.goal, starts, field.reshape(-1), mu, np.zeros((len(starts), 0)))
    state = init_state([data], values=False)
    scores = [state.model.score(data.features)]
    settings = MmsrSettings(epsilon=0.01, alpha0=0.3, leaves=4)
    start = objective(state, [data], scores, settings.epsilon)[0]
    gen = torch.Generator().manual_seed(0)
    for t in range(1, 16):
        state, _ = functional_step(state, [data], scores, t, settings, gen)
    end = objective(state, [data], scores, settings.epsilon)[0]
    assert end < 0.5 * start
    np.testing.assert_allclose(scores[0].numpy(), state.model.score(data.features).numpy(), rtol=1e-12)


def test_bad_settings_name_their_key():
    with pytest.raises(ValueError, match=r"task\.mmsr\.epsilon must be a number > 0, got -1"):
        MmsrSettings(epsilon=-1)
    with pytest.raises(ValueError, match=r"task\.mmsr\.leaves must be an integer >= 2"):
        MmsrSettings(leaves=1)
