"""Linear MMP (thesis 5.3): the subgradient of Eq. 5.8 against finite differences, Algorithm 10's projection
property, convergence of the averaged iterate to the optimum of Eq. 5.7 found by a QP solver, and a toy world."""

import numpy as np
import pytest
import torch
from helpers import two_terrain_examples
from learner_problems import argmin_examples, noisy_grid_examples
from scipy.optimize import minimize

from learch_torch.core import Standardizer, Trainer
from learch_torch.core.learners.linear_mmp import (
    LinearDesign,
    LinearMMP,
    SubgradientStep,
    approximate_projection,
)
from learch_torch.planning import astar
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _design(examples, positivity="augmented"):
    std = Standardizer.fit([ex.features for ex in examples])
    return std, LinearDesign(std, examples, loss_floor=0.05, positivity=positivity)


def independent_risk(w, design, examples, l2):
    """Eq. 5.7 with 1/B_i, computed from scratch: costs X w, loss-augmented A* from the planning module."""
    total = 0.0
    for i, ex in enumerate(examples):
        c = (design.designs[design.block_of[i]].numpy() @ w).reshape(ex.info["shape"])
        aug = c - ex.loss.reshape(ex.info["shape"])
        assert aug.min() > 0.05, "test precondition: the loss-augmentation floor must not bind"
        plan = astar(aug, ex.planner.start, ex.planner.goal)
        total += (ex.demo.dot(c.ravel()) - plan.cost) / ex.demo.total
    return total / len(examples) + 0.5 * l2 * float(w @ w)


def test_subgradient_equals_numerical_gradient():
    examples = noisy_grid_examples(n=3, size=10, seed=1)
    _, design = _design(examples)
    rng = np.random.default_rng(0)
    w = np.array([0.4, 0.2, 0.1, 2.5]) + 0.05 * rng.standard_normal(4)
    l2 = 0.1
    risk, grad = design.risk_and_subgradient(torch.from_numpy(w), l2, "path_length")
    assert risk == pytest.approx(independent_risk(w, design, examples, l2), abs=1e-12)
    eps = 1e-6
    numeric = np.array(
        [
            (
                independent_risk(w + eps * e, design, examples, l2)
                - independent_risk(w - eps * e, design, examples, l2)
            )
            / (2 * eps)
            for e in np.eye(4)
        ]
    )
    np.testing.assert_allclose(grad.numpy(), numeric, atol=1e-6)
    assert np.linalg.norm(grad.numpy()) > 0.1  # a non-trivial point


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("kind", ["nonnegative", "standardised"])
def test_algorithm10_is_feasible_and_no_farther_from_any_feasible_point(seed, kind):
    rng = np.random.default_rng(seed)
    n, d = 80, 4
    f = rng.random((n, d - 1)) if kind == "nonnegative" else rng.standard_normal((n, d - 1))
    f = np.concatenate([f, np.ones((n, 1))], axis=1)  # a constant feature, as every task has
    c = rng.uniform(0.1, 1.0, n)
    w = 2.0 * rng.standard_normal(d)
    p, info = approximate_projection(torch.from_numpy(w), torch.from_numpy(f), torch.from_numpy(c))
    p = p.numpy()
    assert info.steps > 0 and info.violation <= 1e-9
    assert np.all(f @ p >= c - 1e-9), "the result satisfies every constraint"
    for _ in range(50):  # random feasible points: any z, lifted by its bias until feasible
        z = 3.0 * rng.standard_normal(d)
        z[-1] += max(0.0, float(np.max(c - f @ z))) + rng.uniform(0, 0.5)
        assert np.all(f @ z >= c - 1e-12)
        assert np.linalg.norm(p - z) <= np.linalg.norm(w - z) + 1e-10
    # A feasible input is left where it is.
    q, info = approximate_projection(torch.from_numpy(p), torch.from_numpy(f), torch.from_numpy(c))
    assert info.steps == 0 and np.array_equal(q.numpy(), p)


def _qp_optimum(design, examples, l2):
    """Eq. 5.7 for argmin problems as a QP (variables w, xi), solved by SLSQP: the independent oracle."""
    xs = [design.designs[design.block_of[i]].numpy() for i in range(len(examples))]
    d, n = xs[0].shape[1], len(examples)
    rows = []  # xi_i >= (x_demo - x_k) . w + l_k
    for i, (ex, x) in enumerate(zip(examples, xs, strict=True)):
        k0 = int(ex.demo.indices[0])
        for k in range(x.shape[0]):
            rows.append((i, x[k0] - x[k], ex.loss[k]))
    cons = [
        {"type": "ineq", "fun": lambda v, i=i, a=a, b=b: v[d + i] - a @ v[:d] - b, "jac": None}
        for i, a, b in rows
    ]
    for ex, x in zip(examples, xs, strict=True):  # positivity of the loss-augmented costs
        cons += [
            {"type": "ineq", "fun": lambda v, r=r, lo=lo: r @ v[:d] - lo}
            for r, lo in zip(x, 0.05 + ex.loss, strict=True)
        ]

    def obj(v):
        return 0.5 * l2 * v[:d] @ v[:d] + v[d:].mean()

    v0 = np.zeros(d + n)
    v0[d - 1] = 2.0
    v0[d:] = 2.0
    res = minimize(obj, v0, constraints=cons, method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})
    assert res.success, res.message
    return res.x[:d], res.fun


def _risk_argmin(w, design, examples, l2):
    total = 0.0
    for i, ex in enumerate(examples):
        c = design.designs[design.block_of[i]].numpy() @ w
        total += c[ex.demo.indices[0]] - np.min(c - ex.loss)
    return total / len(examples) + 0.5 * l2 * float(w @ w)


@pytest.mark.parametrize("mode,iterations", [("batch", 400), ("incremental", 60)])
def test_averaged_iterate_reaches_the_qp_optimum(mode, iterations):
    examples, _ = argmin_examples(n=8, candidates=6, seed=2)
    l2 = 0.5
    learner = LinearMMP(
        step_size=SubgradientStep("inverse_lambda", alpha0=0.1),
        l2=l2,
        mode=mode,
        average=True,
        normalize="none",
    )
    res = Trainer(iterations=iterations, checkpoint_dir="", progress=False, train_metrics=False).fit(
        learner, examples
    )
    _, design = _design(examples)
    fn = res.model.terms[-1].fn
    w_avg = np.concatenate([fn.w.numpy(), [float(fn.bias)]])
    w_star, r_star = _qp_optimum(design, examples, l2)
    assert np.all(torch.cat(design.designs).numpy() @ w_avg >= torch.cat(design.min_costs).numpy() - 1e-9)
    gap = _risk_argmin(w_avg, design, examples, l2) - r_star
    # Theorem 3.2.2: average regret <= G^2 (1 + log T) / (2 lambda T) for lambda-strongly convex objectives.
    steps = iterations * (len(examples) if mode == "incremental" else 1)
    g = max(r["mmp/grad_norm"] for r in res.history if "mmp/grad_norm" in r)
    assert -1e-6 <= gap <= 2 * g**2 * (1 + np.log(steps)) / (2 * l2 * steps)
    assert gap < 0.005 and np.linalg.norm(w_avg - w_star) < 0.1


@pytest.mark.parametrize("mode", ["batch", "incremental"])
@pytest.mark.parametrize("average", [True, False])
def test_linear_mmp_learns_the_two_terrain_world(mode, average):
    train, _ = two_terrain_examples(n=4, seed=0)
    test, _ = two_terrain_examples(n=3, seed=9)
    learner = LinearMMP(step_size=SubgradientStep("sqrt", 0.5), mode=mode, average=average)
    res = Trainer(iterations=8, checkpoint_dir="", progress=False).fit(
        learner, train, test, hooks=NavigationTask()
    )
    assert res.history[0]["val/cost_ratio"] > 1.2
    assert res.history[-1]["val/cost_ratio"] < 1.05 and res.history[-1]["val/path_match"] > 0.9
    c = res.model.costs(train[0].features).numpy().reshape(16, 16)
    terrain = train[0].info["terrain"]
    assert c[terrain == 0].mean() < 0.7 * c[terrain == 1].mean()
    assert c.min() >= 0.05  # Algorithm 10 kept the costs positive


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="schedule"):
        SubgradientStep("cubic", alpha0=0.1)
    with pytest.raises(ValueError, match="l2 > 0"):
        LinearMMP(step_size=SubgradientStep("inverse_lambda", alpha0=0.1), l2=0.0)
    with pytest.raises(ValueError, match="mode"):
        LinearMMP(mode="online", step_size=SubgradientStep(alpha0=0.1))
    with pytest.raises(ValueError, match="positivity"):
        LinearMMP(positivity="sometimes", step_size=SubgradientStep(alpha0=0.1))
    assert SubgradientStep("inverse_lambda", alpha0=0.1)(4, l2=0.5) == 0.5
    assert SubgradientStep("sqrt", 2.0)(4) == 1.0
