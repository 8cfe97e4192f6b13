"""The functional bundle (thesis 4.3, 11.2): the dual QP on the simplex against its optimality conditions and a
brute-force solution, the primal-dual connection against a direct primal solve, and the MMP learner."""

import itertools
import tempfile

import numpy as np
import pytest
from helpers import two_terrain_examples
from learner_problems import nonlinear_terrain_examples
from scipy.optimize import minimize

from learch_torch.core import MLPEnsembleRegressor, Trainer
from learch_torch.core.learners.bundle import FunctionalBundle, bundle_value, combination_coefficients
from learch_torch.core.qp import project_simplex, solve_simplex_qp
from learch_torch.core.regressors import LinearCombination, TreeRegressor
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _brute_force(c, b, lam):
    """Best KKT point over every support: the equality-constrained QP on S, kept when feasible."""
    t = len(b)
    best, best_beta = -np.inf, None
    for k in range(1, t + 1):
        for s in itertools.combinations(range(t), k):
            s = list(s)
            kkt = np.zeros((k + 1, k + 1))
            kkt[:k, :k] = c[np.ix_(s, s)] / lam
            kkt[:k, k] = kkt[k, :k] = 1.0
            sol = np.linalg.lstsq(kkt, np.concatenate([b[s], [1.0]]), rcond=None)[0]
            if np.any(sol[:k] < -1e-12):
                continue
            beta = np.zeros(t)
            beta[s] = np.maximum(sol[:k], 0) / np.maximum(sol[:k], 0).sum()
            val = b @ beta - beta @ c @ beta / (2 * lam)
            if val > best:
                best, best_beta = val, beta
    return best, best_beta


@pytest.mark.parametrize("seed", range(5))
def test_dual_qp_satisfies_its_optimality_conditions(seed):
    rng = np.random.default_rng(seed)
    t = 6
    m = rng.standard_normal((t, 3))  # rank-deficient C, as bundles of similar cuts give
    c = m @ m.T + (0.0 if seed % 2 else 0.1) * np.eye(t)
    b = rng.standard_normal(t)
    lam = 0.3 + seed * 0.4
    sol = solve_simplex_qp(c, b, lam, tol=1e-12)
    beta = sol.beta
    assert np.all(beta >= 0) and beta.sum() == pytest.approx(1.0, abs=1e-12)
    grad = b - c @ beta / lam
    nu = grad.max()
    assert np.all(grad[beta > 1e-9] >= nu - 1e-8), "KKT: every active cut attains the largest dual gradient"
    assert sol.gap <= 1e-10 * (1 + abs(sol.dual))
    assert sol.primal - sol.dual == pytest.approx(nu - beta @ grad, abs=1e-12)
    best, _ = _brute_force(c, b, lam)
    assert sol.dual == pytest.approx(best, abs=1e-9)


def test_projection_onto_the_simplex():
    rng = np.random.default_rng(0)
    for _ in range(20):
        v = 3 * rng.standard_normal(7)
        p = project_simplex(v)
        assert np.all(p >= 0) and p.sum() == pytest.approx(1.0)
        # The projection is closer to v than random simplex points.
        for _ in range(20):
            q = rng.dirichlet(np.ones(7))
            assert np.linalg.norm(p - v) <= np.linalg.norm(q - v) + 1e-12


def test_restricted_bundle_coefficients_solve_the_primal():
    """gamma from the dual (4.3.3) minimises max_t (b_t + a_t . G^T gamma) + lambda/2 gamma^T G D G^T gamma."""
    rng = np.random.default_rng(3)
    n, t, k, lam, rho = 12, 4, 3, 0.7, 1.0 / 12
    a = rng.standard_normal((t, n))
    b = rng.standard_normal(t)
    g = rng.standard_normal((k, n))
    p, kk = g @ a.T, rho * g @ g.T
    gamma, sol = combination_coefficients(p, kk, b, lam, ridge=0.0, tol=1e-13)

    def primal(v):  # epigraph form: v = (gamma, z)
        return v[-1] + 0.5 * lam * v[:k] @ kk @ v[:k]

    cons = [{"type": "ineq", "fun": lambda v, i=i: v[-1] - b[i] - a[i] @ g.T @ v[:k]} for i in range(t)]
    res = minimize(primal, np.zeros(k + 1), constraints=cons, method="SLSQP", options={"ftol": 1e-14})
    assert res.success
    np.testing.assert_allclose(gamma, res.x[:k], atol=1e-5)
    f = g.T @ gamma
    assert bundle_value(a, b, f, lam, rho) == pytest.approx(res.fun, abs=1e-8)
    assert sol.primal == pytest.approx(res.fun, abs=1e-8) and sol.gap < 1e-10
    # Unrestricted (G spans every point): the dual connection of Eq. 4.26, f* = -D^{-1} A^T beta / lambda.
    full = solve_simplex_qp(a @ a.T / rho, b, lam, tol=1e-13)
    f_star = -(a.T @ full.beta) / (lam * rho)
    free = minimize(
        lambda v: v[-1] + 0.5 * lam * rho * v[:n] @ v[:n],
        np.zeros(n + 1),
        constraints=[{"type": "ineq", "fun": lambda v, i=i: v[-1] - b[i] - a[i] @ v[:n]} for i in range(t)],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    np.testing.assert_allclose(f_star, free.x[:n], atol=1e-4)
    assert full.primal == pytest.approx(bundle_value(a, b, f_star, lam, rho), abs=1e-9)


def test_proximal_bundle_coefficients_solve_the_proximal_primal():
    """With prox mu and a centre c, gamma minimises max_t (b_t + a_t . G^T gamma) + lambda/2 gamma^T K gamma
    + mu/2 (gamma - c)^T K (gamma - c) (a direct SLSQP solve of the epigraph form); mu = 0 is the plain bundle."""
    rng = np.random.default_rng(5)
    n, t, k, lam, mu, rho = 10, 5, 4, 0.5, 2.0, 1.0 / 10
    a, b, g = rng.standard_normal((t, n)), rng.standard_normal(t), rng.standard_normal((k, n))
    c = rng.standard_normal(k)
    p, kk = g @ a.T, rho * g @ g.T
    gamma, sol = combination_coefficients(p, kk, b, lam, ridge=0.0, prox=mu, center=c, tol=1e-13)

    def primal(v):
        d = v[:k] - c
        return v[-1] + 0.5 * lam * v[:k] @ kk @ v[:k] + 0.5 * mu * d @ kk @ d

    cons = [{"type": "ineq", "fun": lambda v, i=i: v[-1] - b[i] - a[i] @ g.T @ v[:k]} for i in range(t)]
    res = minimize(primal, np.zeros(k + 1), constraints=cons, method="SLSQP", options={"ftol": 1e-14})
    assert res.success and sol.gap < 1e-10
    np.testing.assert_allclose(gamma, res.x[:k], atol=1e-5)
    plain, _ = combination_coefficients(p, kk, b, lam, ridge=0.0, tol=1e-13)
    same, _ = combination_coefficients(p, kk, b, lam, ridge=0.0, prox=0.0, center=c, tol=1e-13)
    np.testing.assert_array_equal(plain, same)
    # The centre pulls the solution: it is closer to c (in the K-norm) than the plain bundle's.
    assert (gamma - c) @ kk @ (gamma - c) < (plain - c) @ kk @ (plain - c)


def test_proximal_bundle_keeps_its_best_iterate_as_centre_and_resumes():
    """learner.prox: the centre is the iterate with the lowest regularised risk (serious steps only when it
    falls), and a run resumed from a checkpoint equals the uninterrupted one."""
    train, _ = two_terrain_examples(n=4, seed=0)
    test, _ = two_terrain_examples(n=3, seed=9)

    def run(iterations, ckdir, resume=False):
        reg = MLPEnsembleRegressor(members=2, hidden=6, steps=40, max_samples=512)
        learner = FunctionalBundle(regressor=reg, l2=1.0, prox=1.0)
        return Trainer(iterations=iterations, checkpoint_dir=str(ckdir), progress=False, resume=resume).fit(
            learner, train, test, hooks=NavigationTask()
        )

    res = run(6, "")
    rows = [r for r in res.history if "bundle/regularized" in r]  # iterations 1-6 (row 0: the initial model)
    risks = [r["bundle/regularized"] for r in rows]
    centre = [r["bundle/center_regularized"] for r in rows]
    assert centre == [min(risks[: i + 1]) for i in range(len(risks))]
    assert [r["bundle/serious_step"] for r in rows] == [
        float(i == 0 or risks[i] < min(risks[:i])) for i in range(len(risks))
    ]
    assert res.history[-1]["val/cost_ratio"] < 1.05

    with tempfile.TemporaryDirectory() as tmp:
        run(3, tmp)
        resumed = run(6, tmp, resume=True)
    assert [r["bundle/regularized"] for r in resumed.history if "bundle/regularized" in r] == risks


@pytest.mark.parametrize("variant", ["combination", "values"])
def test_bundle_learns_the_two_terrain_world(variant):
    train, _ = two_terrain_examples(n=4, seed=0)
    test, _ = two_terrain_examples(n=3, seed=9)
    reg = MLPEnsembleRegressor(members=4, hidden=6, steps=60, max_samples=512)
    learner = FunctionalBundle(regressor=reg, variant=variant, l2=1.0, prox=0.0)
    res = Trainer(iterations=5, checkpoint_dir="", progress=False).fit(
        learner, train, test, hooks=NavigationTask()
    )
    assert res.history[-1]["val/cost_ratio"] < 1.05 and res.history[-1]["val/path_match"] > 0.9
    gaps = [r["bundle/gap"] for r in res.history if "bundle/gap" in r]
    assert max(gaps) <= 1e-8
    fn = res.model.terms[-1].fn
    assert isinstance(fn, LinearCombination)
    assert len(fn.components) == (5 if variant == "combination" else 1)  # 11.2: constant size


def test_bundle_with_trees_learns_a_nonlinear_cost():
    train = nonlinear_terrain_examples(n=4, seed=0)
    test = nonlinear_terrain_examples(n=3, seed=9)
    learner = FunctionalBundle(regressor=TreeRegressor(), l2=1.0, prox=0.0)
    res = Trainer(iterations=6, checkpoint_dir="", progress=False).fit(
        learner, train, test, hooks=NavigationTask()
    )
    assert res.history[-1]["val/cost_ratio"] < 1.05


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="variant"):
        FunctionalBundle(variant="both", l2=2.0, prox=0.0)
    with pytest.raises(ValueError, match="lambda"):
        FunctionalBundle(l2=0.0, prox=0.0)
    with pytest.raises(ValueError, match="learner.prox"):
        FunctionalBundle(prox=-1.0, l2=2.0)
    with pytest.raises(ValueError, match="variant=combination"):
        FunctionalBundle(prox=1.0, variant="values", l2=2.0)
    with pytest.raises(ValueError, match="learner.prox"):
        FunctionalBundle(prox="some", l2=2.0)
    assert (
        FunctionalBundle(prox="auto", l2=2.0).prox == 2.0
        and FunctionalBundle(prox="auto", variant="values", l2=2.0).prox == 0
    )
    with pytest.raises(ValueError, match="lambda"):
        solve_simplex_qp(np.eye(2), np.zeros(2), 0.0)
