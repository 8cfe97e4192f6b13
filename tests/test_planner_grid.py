"""Grid A*/Dijkstra against independent oracles: scikit-image's MCP_Geometric (same edge model) and
hand-computed answers on tiny grids."""

import numpy as np
import pytest
from helpers import concurrent_events
from hypothesis import given
from hypothesis import strategies as st
from skimage.graph import MCP_Geometric

from learch_torch.planning import NoPathError, PlanProblem, astar, astar_batch, cost_to_go

SQRT2 = np.sqrt(2.0)


def oracle_field(costs, goal, connectivity=8):
    """Cost from ``goal`` to every cell under MCP_Geometric (inf where unreachable)."""
    offsets = None
    if connectivity == 4:
        offsets = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    mcp = MCP_Geometric(costs, offsets=offsets, fully_connected=connectivity == 8)
    field, _ = mcp.find_costs([goal])
    return field


def random_map(seed, shape, kind, block_frac=0.0, dtype=np.float64):
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        costs = rng.uniform(1, 10, shape)
    elif kind == "lognormal":  # high dynamic range: exp(N(0, 2))
        costs = np.exp(rng.normal(0.0, 2.0, shape))
    else:
        costs = rng.uniform(1, 1.5, shape)
    if block_frac:
        costs[rng.random(shape) < block_frac] = np.inf
    return costs.astype(dtype)


def assert_valid_path(res, costs, start, goal, connectivity=8):
    path = res.path
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == tuple(start) and tuple(path[-1]) == tuple(goal)
    steps = np.abs(np.diff(path, axis=0))
    assert np.all(steps.max(axis=1) == 1), "consecutive cells must be neighbours"
    if connectivity == 4:
        assert np.all(steps.sum(axis=1) == 1)
    assert np.all(np.isfinite(costs[path[:, 0], path[:, 1]])), "path crosses a blocked cell"
    # The path's own cost, recomputed by hand, is the reported cost, and visitation is its subgradient.
    c = costs.astype(np.float64)[path[:, 0], path[:, 1]]
    by_hand = np.sum(np.hypot(*np.diff(path, axis=0).T) * (c[:-1] + c[1:]) / 2)
    assert res.cost == pytest.approx(by_hand, rel=1e-12)
    fin = np.isfinite(costs)  # 0 * inf would be NaN: visitation is 0 on blocked cells
    assert np.all(res.visitation[~fin] == 0)
    vis_cost = (res.visitation[fin] * costs[fin].astype(np.float64)).sum()
    assert vis_cost == pytest.approx(res.cost, rel=1e-12, abs=1e-12)


def test_tiny_grid_exact_answer():
    costs = np.array([[1.0, 1.0, 1.0], [1.0, 100.0, 1.0], [1.0, 1.0, 1.0]])
    res = astar(costs, (0, 0), (2, 2))
    # Around the expensive centre: axial, diagonal past the centre, axial (2 + sqrt2), against two
    # diagonals through the centre (2 * sqrt2 * 50.5) or four axial steps along the border (4).
    assert res.cost == pytest.approx(2 + SQRT2)
    assert len(res.path) == 4 and [1, 1] not in res.path.tolist()
    # Through a uniform grid the diagonal is taken.
    res = astar(np.ones((3, 3)), (0, 0), (2, 2))
    assert res.cost == pytest.approx(2 * SQRT2)
    assert res.path.tolist() == [[0, 0], [1, 1], [2, 2]]
    np.testing.assert_allclose(res.path_weights, [SQRT2 / 2, SQRT2, SQRT2 / 2])


def test_start_equals_goal():
    res = astar(np.ones((4, 4)), (1, 2), (1, 2))
    assert res.cost == 0.0 and res.path.tolist() == [[1, 2]]
    assert res.visitation.sum() == 0.0


@pytest.mark.parametrize("kind", ["uniform", "lognormal", "lowcontrast"])
@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("heuristic", ["octile", "euclidean", None])
def test_matches_mcp_geometric(kind, connectivity, heuristic):
    for seed in range(3):
        costs = random_map(seed, (40, 55), kind, block_frac=0.15)
        rng = np.random.default_rng(100 + seed)
        free = np.argwhere(np.isfinite(costs))
        start, goal = (tuple(map(int, free[i])) for i in rng.choice(len(free), 2, replace=False))
        field = oracle_field(costs, goal, connectivity)
        if not np.isfinite(field[start]):
            with pytest.raises(NoPathError):
                astar(costs, start, goal, connectivity=connectivity, heuristic=heuristic)
            continue
        res = astar(costs, start, goal, connectivity=connectivity, heuristic=heuristic)
        assert res.cost == pytest.approx(field[start], rel=1e-9)
        assert_valid_path(res, costs, start, goal, connectivity)


@st.composite
def grid_problems(draw):
    h = draw(st.integers(1, 24))
    w = draw(st.integers(1, 24))
    seed = draw(st.integers(0, 2**31 - 1))
    kind = draw(st.sampled_from(["uniform", "lognormal", "lowcontrast"]))
    block = draw(st.sampled_from([0.0, 0.1, 0.3]))
    dtype = draw(st.sampled_from([np.float32, np.float64]))
    costs = random_map(seed, (h, w), kind, block, dtype)
    start = (draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1)))
    goal = (draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1)))
    costs[start] = costs[goal] = 1.0
    return costs, start, goal, draw(st.sampled_from([4, 8]))


@given(grid_problems())
def test_property_optimal_and_valid(problem):
    costs, start, goal, connectivity = problem
    field = oracle_field(costs.astype(np.float64), goal, connectivity)
    for heuristic in ("octile", None):
        if not np.isfinite(field[start]):
            with pytest.raises(NoPathError):
                astar(costs, start, goal, connectivity=connectivity, heuristic=heuristic)
            continue
        res = astar(costs, start, goal, connectivity=connectivity, heuristic=heuristic)
        assert res.cost == pytest.approx(field[start], rel=1e-9, abs=1e-12)
        assert_valid_path(res, costs, start, goal, connectivity)


@given(grid_problems())
def test_property_cost_to_go_equals_oracle_field(problem):
    costs, _, goal, connectivity = problem
    ours = cost_to_go(costs, goal, connectivity=connectivity)
    ref = oracle_field(costs.astype(np.float64), goal, connectivity)
    blocked = ~np.isfinite(costs)
    assert np.all(np.isinf(ours[blocked]))
    np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref) & ~blocked)
    fin = np.isfinite(ours)
    np.testing.assert_allclose(ours[fin], ref[fin], rtol=1e-9, atol=1e-12)


def test_reversed_path_has_same_cost():
    costs = random_map(7, (60, 60), "lognormal")
    a = astar(costs, (3, 5), (50, 41))
    b = astar(costs, (50, 41), (3, 5))
    assert a.cost == pytest.approx(b.cost, rel=1e-12)


def test_float32_computed_in_double():
    costs64 = random_map(3, (80, 80), "lognormal")
    costs32 = costs64.astype(np.float32)
    res = astar(costs32, (0, 0), (79, 79))
    ref = oracle_field(costs32.astype(np.float64), (79, 79))
    assert res.cost == pytest.approx(ref[0, 0], rel=1e-12)


def test_integer_costs_are_accepted():
    res = astar(np.full((5, 5), 2, dtype=np.int32), (0, 0), (0, 4))
    assert res.cost == pytest.approx(8.0)


def test_array_heuristic_exact_is_optimal_and_expands_only_the_path():
    costs = random_map(11, (50, 50), "uniform")
    goal = (45, 47)
    h = cost_to_go(costs, goal)
    res = astar(costs, (2, 3), goal, heuristic=h)
    dij = astar(costs, (2, 3), goal, heuristic=None)
    assert res.cost == pytest.approx(dij.cost, rel=1e-12)
    assert res.expanded <= len(res.path) + 5 < dij.expanded


def test_inflated_heuristic_is_feasible_and_bounded():
    costs = random_map(12, (60, 60), "lowcontrast")
    opt = astar(costs, (0, 0), (59, 59))
    infl = astar(costs, (0, 0), (59, 59), weight=2.0)
    assert_valid_path(infl, costs, (0, 0), (59, 59))
    assert opt.cost <= infl.cost <= 2.0 * opt.cost + 1e-9
    assert infl.expanded <= opt.expanded


def test_low_contrast_astar_expands_fewer_than_dijkstra():
    costs = random_map(1, (100, 100), "lowcontrast")
    a = astar(costs, (0, 0), (99, 99))
    d = astar(costs, (0, 0), (99, 99), heuristic=None)
    assert a.cost == pytest.approx(d.cost, rel=1e-12)
    assert a.expanded < 0.8 * d.expanded


def test_cost_to_go_unreachable_is_inf():
    costs = np.ones((5, 5))
    costs[:, 2] = np.inf
    field = cost_to_go(costs, (0, 0))
    assert np.all(np.isinf(field[:, 2:]))
    assert field[4, 1] == pytest.approx(3 + SQRT2)  # three axial steps and one diagonal


def test_batch_equals_sequential_and_shares_memory():
    shared = random_map(5, (64, 64), "lognormal", block_frac=0.1)
    shared[0, 0] = shared[63, 63] = shared[10, 50] = 1.0
    rng = np.random.default_rng(0)
    problems = [PlanProblem(shared, (0, 0), (63, 63)), (shared, (10, 50), (63, 63))]
    for i in range(30):
        m = random_map(100 + i, (int(rng.integers(5, 70)), int(rng.integers(5, 70))), "uniform")
        problems.append(
            PlanProblem(
                m,
                (0, 0),
                (m.shape[0] - 1, m.shape[1] - 1),
                connectivity=[4, 8][i % 2],
                heuristic=[None, "octile"][i % 2],
            )
        )
    seq = [
        astar(p.costs, p.start, p.goal, connectivity=p.connectivity, heuristic=p.heuristic)
        if isinstance(p, PlanProblem)
        else astar(*p)
        for p in problems
    ]
    for threads in (1, 2, 4):
        par = astar_batch(problems, threads=threads)
        for a, b in zip(seq, par, strict=True):
            assert a.cost == b.cost and np.array_equal(a.path, b.path) and a.expanded == b.expanded


def test_batch_no_path_handling():
    costs = np.ones((4, 4))
    costs[:, 1] = np.inf
    probs = [(np.ones((3, 3)), (0, 0), (2, 2)), (costs, (0, 0), (0, 3))]
    with pytest.raises(NoPathError, match="problem 1"):
        astar_batch(probs)
    out = astar_batch(probs, raise_on_no_path=False)
    assert out[0] is not None and out[1] is None


def test_batch_empty():
    assert astar_batch([]) == []


def test_releases_the_gil():
    """Two Python threads calling astar run concurrently: each sees the other start before it ends."""
    costs = random_map(0, (600, 600), "uniform")
    events = concurrent_events(lambda: astar(costs, (0, 0), (599, 599), heuristic=None))
    assert [e[0] for e in events][:2] == ["start", "start"]
