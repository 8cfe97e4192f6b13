"""The active-set linear solver (``solver="active"``) against the log-space sweeps (``solver="log"``, the
original solver) and against dense linear algebra: same soft value, visits, gradient, policy and divergence
verdict."""

import numpy as np
import pytest
from soft_oracles import TIGHT, dense_oracle, random_costs
from test_soft_order import assert_same_plan, compare_on_random_maps

from learch_torch.planning.soft import soft_plan


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (9, 5), (24, 31), (64, 64), (17, 600)])
def test_active_solver_equals_log_solver_on_random_maps(shape, connectivity):
    """Goals anywhere, blocked cells (some cells cannot reach the goal), low temperatures (exp underflows)."""
    rng = np.random.default_rng(1000 * shape[0] + 10 * shape[1] + connectivity + 5)
    compare_on_random_maps(rng, shape, connectivity, "active", (0.05, 0.1, 0.5, 1.0))


@pytest.mark.parametrize("connectivity", [4, 8])
def test_active_solver_equals_log_solver_on_a_larger_map(connectivity):
    """Many blocks, most of them converged long before the last sweep; at a tight tolerance both solvers are
    closer to the fixed point than 1e-9, so any block the active set skipped wrongly would show."""
    rng = np.random.default_rng(connectivity)
    costs = rng.uniform(2.0, 4.0, (160, 160))
    costs[rng.random(costs.shape) < 0.1] = np.inf
    costs[0, 0] = costs[-1, -1] = 3.0
    kw = {"temperature": 1.0, "connectivity": connectivity, "tol": 1e-12}
    ref = soft_plan(costs, (0, 0), (159, 159), solver="log", **kw)
    new = soft_plan(costs, (0, 0), (159, 159), solver="active", **kw)
    assert ref.converged and np.isinf(ref.value).any()
    assert_same_plan(new, ref)


@pytest.mark.parametrize("connectivity", [8, 4])
def test_active_solver_equals_dense_linear_algebra(connectivity):
    costs = random_costs(3, (4, 5), 2.0, 6.0)
    costs[1, 2] = costs[2, 3] = np.inf
    start, goal, T = (0, 0), (3, 4), 0.8
    plan = soft_plan(costs, start, goal, temperature=T, connectivity=connectivity, solver="active", **TIGHT)
    d0 = np.zeros(costs.shape)
    d0[start] = 1.0
    V, _, D, grad = dense_oracle(costs, goal, T, d0, connectivity)
    fin = np.isfinite(V)
    np.testing.assert_allclose(plan.value[fin], V[fin], rtol=1e-12)
    np.testing.assert_allclose(plan.visits, D, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plan.cost_gradient, grad, rtol=1e-9, atol=1e-12)


def test_active_solver_recentres_near_the_existence_limit():
    """exp(-(V - J*) / T) exceeds 1e30 on this map: the solver moves its centre with blocks skipped."""
    costs = np.random.default_rng(3).uniform(1.0, 1.2, (60, 60))
    ref = soft_plan(costs, (0, 0), (59, 59), temperature=0.5, solver="log")
    new = soft_plan(costs, (0, 0), (59, 59), temperature=0.5, solver="active")
    assert ref.converged and ((ref.field.hard - ref.value) / 0.5).max() > np.log(1e30)
    assert_same_plan(new, ref)


def test_active_solver_reports_divergence_and_the_iteration_limit():
    """Also "linear": where the scaled values pass 1e30 every sweep (T = 3 here) the certificate must still be
    checked on the sweeps that move the centre."""
    costs = np.ones((40, 40))
    for solver in ("active", "linear"):
        for T in (0.57, 0.7, 1.0, 3.0):  # 8-connected cost 1: divergent above T ~ 0.56
            new = soft_plan(costs, (0, 0), (39, 39), temperature=T, solver=solver)
            assert new.field.diverged and not new.converged and new.field.iterations < 100
            assert np.isnan(new.cost_gradient).all() and np.isnan(new.visits).all()
            assert not np.isnan(new.value).any()
