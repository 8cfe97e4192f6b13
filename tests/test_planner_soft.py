"""The soft (MaxEnt / Gibbs) planner against independent oracles: dense linear algebra of the path-sum
equations, brute-force enumeration of goal-reaching paths, finite differences, the hard planner (T -> 0) and
sampling frequencies."""

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import concurrent_events
from soft_oracles import TIGHT, dense_oracle, enumerate_paths, random_costs

from learch_torch.planning import NoPathError, cost_to_go
from learch_torch.planning.soft import (
    NEIGHBOURS,
    SoftPlanProblem,
    gibbs_policy,
    sample_paths,
    soft_cost_to_go,
    soft_plan,
    soft_plan_batch,
)

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ value, policy, visits


@pytest.mark.parametrize(
    "shape,blocked,connectivity,temperature",
    [((2, 3), None, 8, 1.0), ((3, 3), (1, 1), 8, 0.7), ((3, 3), None, 4, 1.5), ((3, 3), (0, 1), 8, 2.0)],
)
def test_value_policy_and_visits_equal_dense_linear_algebra(shape, blocked, connectivity, temperature):
    costs = random_costs(1, shape, 3.0, 8.0)
    if blocked:
        costs[blocked] = np.inf
    start, goal = (0, 0), (shape[0] - 1, shape[1] - 1)
    d0 = np.zeros(shape)
    d0[start] = 1.0
    V, P, D, grad = dense_oracle(costs, goal, temperature, d0, connectivity)
    plan = soft_plan(
        costs, start, goal, temperature=temperature, connectivity=connectivity, policy=True, **TIGHT
    )
    assert plan.converged and not plan.field.diverged
    fin = np.isfinite(V)
    np.testing.assert_array_equal(np.isfinite(plan.value), fin)
    np.testing.assert_allclose(plan.value[fin], V[fin], rtol=1e-11, atol=1e-11)
    assert plan.soft_cost == pytest.approx(V[start], rel=1e-11)
    np.testing.assert_allclose(plan.visits, D, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(plan.cost_gradient, grad, rtol=1e-9, atol=1e-11)
    assert plan.visits[goal] == pytest.approx(1.0, abs=1e-10)  # every path is absorbed at the goal
    # policy[r, c, k] is the oracle's transition probability to the cell NEIGHBOURS[k] away.
    H, W = shape
    for r, c in itertools.product(range(H), range(W)):
        for k, (dr, dc) in enumerate(NEIGHBOURS[:connectivity]):
            nr, nc = r + dr, c + dc
            want = P[r * W + c, nr * W + nc] if (0 <= nr < H and 0 <= nc < W) else 0.0
            assert plan.policy[r, c, k] == pytest.approx(want, abs=1e-11)
    np.testing.assert_allclose(gibbs_policy(plan.field), plan.policy, atol=1e-15)


def test_brute_force_enumeration_of_all_paths_on_2x2():
    """Simple and non-simple paths, up to 10 steps (the rest weigh < 1e-9 of the total at these costs)."""
    costs = np.array([[4.0, 5.0], [6.0, 3.0]])
    temperature = 1.0
    start, goal = (0, 0), (1, 1)
    paths = enumerate_paths(costs, start, goal, max_steps=10)
    assert len(paths) > 1000
    w = np.array([np.exp(-cost / temperature) for _, cost, _ in paths])
    V = -temperature * np.log(w.sum())
    prob = w / w.sum()
    visits = np.zeros(4)
    for p, (path, _, _) in zip(prob, paths, strict=True):
        np.add.at(visits, path, p)
    grad = sum(p * weights for p, (_, _, weights) in zip(prob, paths, strict=True))
    first_step = np.zeros(4)
    for p, (path, _, _) in zip(prob, paths, strict=True):
        first_step[path[1]] += p

    plan = soft_plan(costs, start, goal, temperature=temperature, policy=True, **TIGHT)
    assert plan.soft_cost == pytest.approx(V, rel=1e-8)
    np.testing.assert_allclose(plan.visits.ravel(), visits, rtol=1e-6)
    np.testing.assert_allclose(plan.cost_gradient.ravel(), grad, rtol=1e-6)
    # From (0, 0): right (k=3) to cell 1, down (k=1) to cell 2, diagonal (k=7) to the goal.
    np.testing.assert_allclose(plan.policy[0, 0, [3, 1, 7]], first_step[[1, 2, 3]], rtol=1e-6)
    # The expected path cost is the gradient dotted with the costs (cost is linear in the cell weights).
    expected_cost = float(np.dot(prob, [cost for _, cost, _ in paths]))
    assert float((plan.cost_gradient * costs).sum()) == pytest.approx(expected_cost, rel=1e-6)


@pytest.mark.parametrize("connectivity", [8, 4])
def test_cost_gradient_equals_finite_differences(connectivity):
    costs = random_costs(3, (4, 5), 2.0, 6.0)
    costs[1, 2] = costs[2, 3] = np.inf
    start, goal, T = (0, 0), (3, 4), 0.8
    plan = soft_plan(costs, start, goal, temperature=T, connectivity=connectivity, **TIGHT)
    assert plan.converged
    h = 1e-5
    fd = np.zeros_like(costs)
    for cell in zip(*np.nonzero(np.isfinite(costs)), strict=True):
        up, down = costs.copy(), costs.copy()
        up[cell] += h
        down[cell] -= h
        vu = soft_plan(up, start, goal, temperature=T, connectivity=connectivity, **TIGHT).soft_cost
        vd = soft_plan(down, start, goal, temperature=T, connectivity=connectivity, **TIGHT).soft_cost
        fd[cell] = (vu - vd) / (2 * h)
    np.testing.assert_allclose(plan.cost_gradient, fd, rtol=1e-6, atol=1e-8)
    assert np.all(plan.cost_gradient[~np.isfinite(costs)] == 0)


def test_start_distribution_is_the_weighted_sum_of_single_starts():
    costs = random_costs(4, (6, 7), 2.0, 9.0, block=0.1)
    goal = (5, 6)
    costs[goal] = 2.0
    hard = cost_to_go(costs, goal)
    d0 = np.where(np.isfinite(hard), np.random.default_rng(0).random(costs.shape), 0.0)
    mixed = soft_plan(costs, None, goal, temperature=1.0, start_distribution=d0, **TIGHT)
    singles = [soft_plan(costs, tuple(cell), goal, temperature=1.0, **TIGHT) for cell in np.argwhere(d0 > 0)]
    weights = d0[d0 > 0]
    assert mixed.soft_cost == pytest.approx(
        sum(w * p.soft_cost for w, p in zip(weights, singles, strict=True)), rel=1e-10
    )
    np.testing.assert_allclose(
        mixed.visits, sum(w * p.visits for w, p in zip(weights, singles, strict=True)), rtol=1e-8, atol=1e-10
    )
    np.testing.assert_allclose(
        mixed.cost_gradient,
        sum(w * p.cost_gradient for w, p in zip(weights, singles, strict=True)),
        rtol=1e-8,
        atol=1e-10,
    )
    assert mixed.visits[goal] == pytest.approx(d0.sum(), rel=1e-9)


def test_small_temperature_converges_to_the_hard_cost_to_go():
    costs = random_costs(5, (30, 40), block=0.15)
    goal = (29, 39)
    costs[goal] = 1.0
    hard = cost_to_go(costs, goal)
    fin = np.isfinite(hard)
    gaps = []
    for T in (1.0, 0.1, 1e-3):
        f = soft_cost_to_go(costs, goal, temperature=T)
        assert f.converged
        np.testing.assert_allclose(f.hard[fin], hard[fin], rtol=1e-12)
        np.testing.assert_array_equal(np.isfinite(f.value), fin)
        gap = hard[fin] - f.value[fin]
        assert np.all(gap >= -1e-9)  # the soft-min never exceeds the min
        gaps.append(gap.max())
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-2


def test_start_equals_goal_and_unreachable_cells():
    costs = np.full((4, 5), 3.0)
    costs[:, 2] = np.inf
    plan = soft_plan(costs, (1, 3), (1, 3), temperature=1.0)
    assert plan.soft_cost == 0.0
    assert plan.visits[1, 3] == 1.0 and plan.visits.sum() == 1.0
    assert np.all(plan.cost_gradient == 0)
    assert np.all(np.isinf(plan.value[:, :3]))  # blocked or cut off from the goal
    with pytest.raises(NoPathError, match="no path from \\(0, 0\\)"):
        soft_plan(costs, (0, 0), (1, 3), temperature=1.0)
    with pytest.raises(NoPathError, match="cannot reach the goal"):
        soft_plan(
            costs, None, (1, 3), temperature=1.0, start_distribution=np.ones((4, 5)) * np.isfinite(costs)
        )


def test_too_high_a_temperature_is_reported_as_divergent():
    """On a uniform 8-connected grid of cost 1 the path sum is finite only for T below about 1 / 1.78."""
    costs = np.ones((20, 20))
    ok = soft_plan(costs, (0, 0), (19, 19), temperature=0.5)
    assert ok.converged and not ok.field.diverged
    bad = soft_plan(costs, (0, 0), (19, 19), temperature=1.0)
    assert bad.field.diverged and not bad.converged and bad.field.iterations < 200
    assert np.isnan(bad.visits).all() and np.isnan(bad.cost_gradient).all()
    assert soft_cost_to_go(costs, (0, 0), temperature=0.7).diverged
    assert not soft_cost_to_go(costs, (0, 0), temperature=0.7, connectivity=4).diverged  # 4 e^{-1/T} < 1


# ------------------------------------------------------------------ sampling


def test_sampled_paths_follow_the_gibbs_distribution():
    costs = np.array([[2.0, 3.0, 2.5], [2.0, 4.0, 2.0], [3.0, 2.0, 2.0]])
    start, goal = (0, 0), (2, 2)
    plan = soft_plan(costs, start, goal, temperature=1.5, policy=True, **TIGHT)
    n = 20_000
    samples = sample_paths(plan.field, start, n, rng=np.random.default_rng(7))
    assert samples.reached.all() and len(samples.paths) == n
    for p in samples.paths[:200]:
        assert tuple(p[0]) == start and tuple(p[-1]) == goal
        assert np.all(np.abs(np.diff(p, axis=0)).max(axis=1) == 1)
        assert not (p[:-1] == goal).all(axis=1).any()  # absorbed at the first arrival
    # First steps: frequencies within 4 standard errors of the policy.
    first = np.array([NEIGHBOURS.tolist().index((p[1] - p[0]).tolist()) for p in samples.paths])
    freq = np.bincount(first, minlength=8) / n
    pi = plan.policy[start]
    assert np.all(np.abs(freq - pi) <= 4 * np.sqrt(pi * (1 - pi) / n) + 1e-12)
    # Mean visits per cell against the expected visits (a visit count's spread is below 1.5 here).
    counts = np.zeros(costs.shape)
    for p in samples.paths:
        np.add.at(counts, (p[:, 0], p[:, 1]), 1)
    np.testing.assert_allclose(counts / n, plan.visits, atol=4 * 1.5 / np.sqrt(n))
    # Seeded: the same generator state gives the same paths; max_length cuts paths.
    again = sample_paths(plan.field, start, 50, rng=np.random.default_rng(7))
    assert all(np.array_equal(a, b) for a, b in zip(again.paths, samples.paths[:50], strict=True))
    short = sample_paths(plan.field, start, 100, rng=np.random.default_rng(1), max_length=2)
    assert all(len(p) <= 2 for p in short.paths)
    assert short.reached.sum() == sum(tuple(p[-1]) == goal for p in short.paths) < 100


# ------------------------------------------------------------------ batch, threads


def test_batch_equals_sequential_on_one_and_two_threads():
    shared = random_costs(6, (40, 40), 2.0, 9.0, block=0.1)
    shared[0, 0] = shared[39, 39] = shared[5, 30] = 2.0
    problems = [SoftPlanProblem(shared, (0, 0), (39, 39), 1.0), (shared, (5, 30), (39, 39), 0.8)]
    for i in range(10):
        m = random_costs(100 + i, (10 + 3 * i, 12 + 2 * i), 2.0, 8.0)
        problems.append(
            SoftPlanProblem(m, (0, 0), (m.shape[0] - 1, m.shape[1] - 1), 0.5 + 0.1 * i, [4, 8][i % 2])
        )
    seq = []
    for p in problems:
        p = p if isinstance(p, SoftPlanProblem) else SoftPlanProblem(*p)
        seq.append(
            soft_plan(p.costs, p.start, p.goal, temperature=p.temperature, connectivity=p.connectivity)
        )
    assert all(p.converged for p in seq)
    for threads in (1, 2):
        par = soft_plan_batch(problems, threads=threads)
        for a, b in zip(seq, par, strict=True):
            assert a.soft_cost == b.soft_cost and a.field.iterations == b.field.iterations
            assert np.array_equal(a.value, b.value) and np.array_equal(a.visits, b.visits)
            assert np.array_equal(a.cost_gradient, b.cost_gradient) and a.converged == b.converged
    assert soft_plan_batch([]) == []


def test_batch_no_path_handling():
    cut = np.ones((4, 4)) * 3
    cut[:, 1] = np.inf
    probs = [(np.full((3, 3), 3.0), (0, 0), (2, 2), 1.0), (cut, (0, 0), (0, 3), 1.0)]
    with pytest.raises(NoPathError, match="problem 1"):
        soft_plan_batch(probs)
    out = soft_plan_batch(probs, raise_on_no_path=False)
    assert out[0] is not None and out[1] is None


def test_releases_the_gil():
    """Two Python threads solving at once both start before either ends."""
    costs = random_costs(0, (200, 200), 2.0, 10.0)
    events = concurrent_events(lambda: soft_plan(costs, (0, 0), (199, 199), temperature=1.0))
    assert [e[0] for e in events][:2] == ["start", "start"]


# ------------------------------------------------------------------ errors


def test_errors_name_the_problem():
    costs = np.full((3, 4), 2.0)
    costs[1, 1] = np.inf
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="temperature must be finite and > 0"):
            soft_plan(costs, (0, 0), (2, 3), temperature=bad)
    with pytest.raises(TypeError, match="temperature must be a real number"):
        soft_cost_to_go(costs, (2, 3), temperature="hot")
    nan = costs.copy()
    nan[2, 0] = np.nan
    with pytest.raises(ValueError, match="costs\\[2, 0\\] is NaN"):
        soft_plan(nan, (0, 0), (2, 3), temperature=1.0)
    with pytest.raises(ValueError, match="costs\\[0, 1\\] is 0.0"):
        soft_cost_to_go(np.where(np.arange(4) == 1, 0.0, costs), (2, 3), temperature=1.0)
    with pytest.raises(ValueError, match="start \\(1, 1\\) is on a blocked cell"):
        soft_plan(costs, (1, 1), (2, 3), temperature=1.0)
    with pytest.raises(ValueError, match="goal \\(1, 1\\) is on a blocked cell"):
        soft_cost_to_go(costs, (1, 1), temperature=1.0)
    with pytest.raises(ValueError, match="goal \\(3, 0\\) lies outside the map"):
        soft_plan(costs, (0, 0), (3, 0), temperature=1.0)
    with pytest.raises(ValueError, match="exactly one of start and start_distribution"):
        soft_plan(costs, (0, 0), (2, 3), temperature=1.0, start_distribution=np.ones((3, 4)))
    with pytest.raises(ValueError, match="exactly one of start and start_distribution"):
        soft_plan(costs, None, (2, 3), temperature=1.0)
    with pytest.raises(ValueError, match="start_distribution must have shape \\(3, 4\\)"):
        soft_plan(costs, None, (2, 3), temperature=1.0, start_distribution=np.ones((4, 3)))
    with pytest.raises(ValueError, match="start_distribution\\[0, 2\\] is -1.0"):
        soft_plan(
            costs, None, (2, 3), temperature=1.0, start_distribution=np.where(np.eye(3, 4, 2), -1.0, 0.0)
        )
    with pytest.raises(ValueError, match="weight on a blocked cell"):
        soft_plan(costs, None, (2, 3), temperature=1.0, start_distribution=np.ones((3, 4)))
    with pytest.raises(ValueError, match="positive total"):
        soft_plan(costs, None, (2, 3), temperature=1.0, start_distribution=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="tol must be finite and > 0"):
        soft_plan(costs, (0, 0), (2, 3), temperature=1.0, tol=0.0)
    with pytest.raises(ValueError, match="max_iterations must be >= 1"):
        soft_plan(costs, (0, 0), (2, 3), temperature=1.0, max_iterations=0)
    with pytest.raises(ValueError, match="connectivity must be 4 or 8"):
        soft_plan(costs, (0, 0), (2, 3), temperature=1.0, connectivity=6)
    field = soft_cost_to_go(costs, (2, 3), temperature=1.0)
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator"):
        sample_paths(field, (0, 0), 5, rng=np.random.RandomState(0))
    with pytest.raises(ValueError, match="n must be >= 0"):
        sample_paths(field, (0, 0), -1, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="max_length must be >= 1"):
        sample_paths(field, (0, 0), 1, rng=np.random.default_rng(0), max_length=0)
    with pytest.raises(TypeError, match="field must be a SoftValue"):
        gibbs_policy(costs)
    with pytest.raises(ValueError, match="problem 1: temperature must be finite and > 0"):
        soft_plan_batch([(costs, (0, 0), (2, 3), 1.0), (costs, (0, 0), (2, 3), -2.0)])
    with pytest.raises(TypeError, match="problem 0: must be a SoftPlanProblem"):
        soft_plan_batch([(costs, (0, 0), (2, 3))])
    with pytest.raises(ValueError, match="threads must be a positive integer"):
        soft_plan_batch([], threads=0)


# ------------------------------------------------------------------ benchmark script


def test_benchmark_quick_runs_ours_only():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "bench_soft_planner.py"), "--quick"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,  # a guard against a hang only: the test reads no clock
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = [line for line in proc.stdout.splitlines() if line.startswith("ours")]
    # --quick is small by the work it does: ours only, at 16^2, 64^2 and 128^2, no peers and no 512^2
    assert {line.split()[2] for line in rows} == {"16^2", "64^2", "128^2"}
    assert len(rows) == 6 and all("converged True" in line for line in rows)
    assert "peer" not in proc.stdout and "512^2" not in proc.stdout
