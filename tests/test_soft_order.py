"""The scaled linear value solver (``solver="linear"``) against the log-space sweeps (``solver="log"``, the
original solver) as the oracle: same soft value, visits, gradient, policy and divergence verdict."""

import numpy as np
import pytest

from learch_torch.planning.soft import SOLVERS, SoftPlanProblem, soft_cost_to_go, soft_plan, soft_plan_batch

RTOL = 1e-9


def random_problem(rng, shape, blocked):
    costs = rng.uniform(0.5, 4.0, shape)
    costs[rng.random(shape) < blocked] = np.inf
    costs.flat[rng.integers(costs.size)] = 1.0  # at least one free cell
    free = np.argwhere(np.isfinite(costs))
    goal, start = (tuple(int(i) for i in free[rng.integers(len(free))]) for _ in range(2))
    return costs, start, goal


def assert_same_plan(a, b):
    """Values elementwise to RTOL (inf where the goal is unreachable); visits and gradient to RTOL of their
    largest entry (cells the flow never reaches carry no relative precision)."""
    assert a.field.diverged == b.field.diverged and a.converged == b.converged
    fin = np.isfinite(b.value)
    assert np.array_equal(fin, np.isfinite(a.value))
    np.testing.assert_allclose(a.value[fin], b.value[fin], rtol=RTOL, atol=0)
    for x, y in ((a.visits, b.visits), (a.cost_gradient, b.cost_gradient)):
        assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y))
    assert abs(a.soft_cost - b.soft_cost) <= RTOL * abs(b.soft_cost)


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (9, 5), (24, 31), (64, 64)])
def test_linear_solver_equals_log_solver_on_random_maps(shape, connectivity):
    rng = np.random.default_rng(1000 * shape[0] + 10 * shape[1] + connectivity)
    compare_on_random_maps(rng, shape, connectivity, "linear", (0.1, 0.5, 1.0))


def compare_on_random_maps(rng, shape, connectivity, solver, temperatures):
    """`solver` against the log solver on two random maps per temperature (one with blocked cells)."""
    for temperature in temperatures:
        for blocked in (0.0, 0.2):
            costs, start, goal = random_problem(rng, shape, blocked)
            if not np.isfinite(cost_to_go_from(costs, goal, connectivity)[start]):
                start = goal
            kw = {"temperature": temperature, "connectivity": connectivity}
            ref = soft_plan(costs, start, goal, solver="log", **kw)
            new = soft_plan(costs, start, goal, solver=solver, **kw)
            if ref.field.diverged:
                assert new.field.diverged and np.isnan(new.visits).all()
                continue
            assert ref.converged and new.converged and new.field.residual <= 1e-10
            assert_same_plan(new, ref)


def cost_to_go_from(costs, goal, connectivity):
    return soft_cost_to_go(costs, goal, temperature=1e-3, connectivity=connectivity).hard


def test_linear_solver_recentres_near_the_existence_limit():
    """exp(-(V - J*) / T) exceeds 1e30 on this map (V is far below J*): the solver must move its centre."""
    costs = np.random.default_rng(3).uniform(1.0, 1.2, (60, 60))
    T = 0.5  # the path sum converges (8 e^{-2} < 1), slowly, with a large entropy per step
    ref = soft_plan(costs, (0, 0), (59, 59), temperature=T, solver="log")
    new = soft_plan(costs, (0, 0), (59, 59), temperature=T, solver="linear")
    assert ref.converged and ((ref.field.hard - ref.value) / T).max() > np.log(1e30)
    assert_same_plan(new, ref)


@pytest.mark.parametrize("solver", ["linear", "active"])
def test_divergence_and_iteration_limit_agree(solver):
    costs = np.ones((20, 20))
    for T in (0.7, 1.0, 3.0):  # 8-connected cost 1: divergent above T ~ 0.56
        ref = soft_plan(costs, (0, 0), (19, 19), temperature=T, solver="log")
        new = soft_plan(costs, (0, 0), (19, 19), temperature=T, solver=solver)
        assert ref.field.diverged and new.field.diverged and not new.converged
        assert np.isnan(new.cost_gradient).all() and np.isnan(new.visits).all()
    short = soft_cost_to_go(np.full((30, 30), 2.0), (0, 0), temperature=1.0, max_iterations=3, solver=solver)
    assert short.iterations == 3 and not short.converged and not short.diverged


@pytest.mark.parametrize("solver", ["linear", "active"])
def test_start_distribution_policy_and_batch_agree(solver):
    rng = np.random.default_rng(7)
    costs, _, goal = random_problem(rng, (20, 26), 0.1)
    d0 = np.where(np.isfinite(costs), rng.random(costs.shape), 0.0)
    hard = cost_to_go_from(costs, goal, 8)
    d0[~np.isfinite(hard)] = 0.0
    kw = {"temperature": 0.3, "start_distribution": d0, "policy": True}
    ref = soft_plan(costs, None, goal, solver="log", **kw)
    new = soft_plan(costs, None, goal, solver=solver, **kw)
    assert_same_plan(new, ref)
    assert np.max(np.abs(new.policy - ref.policy)) <= RTOL
    problems = [SoftPlanProblem(costs, None, goal, 0.3, 8, d0)] * 3
    for p in soft_plan_batch(problems, threads=2, solver=solver):
        assert_same_plan(p, ref)


def test_unknown_solver_is_named():
    assert SOLVERS == ("active", "linear", "log")
    with pytest.raises(ValueError, match="solver must be one of 'active', 'linear', 'log', got 'fast'"):
        soft_plan(np.ones((3, 3)), (0, 0), (2, 2), temperature=0.3, solver="fast")
