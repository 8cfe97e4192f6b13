"""Loss augmentation, the MMP objective and the impulses of Eq. 6.2 against brute force."""

import numpy as np
import pytest
import torch

from learch_torch.core import Example, build_impulses, example_impulses, loss_augment, mmp_objective
from learch_torch.planning import ArgminPlanner, ElementPlan, Visitation


def test_loss_augment_floor_and_bounds():
    c = np.array([2.0, 0.5, 0.01, 3.0])
    loss = np.array([0.0, 1.0, 1.0, 0.5])
    aug = loss_augment(c, loss, floor=0.05)
    np.testing.assert_allclose(aug, [2.0, 0.05, 0.01, 2.5])
    assert np.all(aug > 0) and np.all(aug <= c)
    with pytest.raises(ValueError, match="floor"):
        loss_augment(c, loss, 0.0)


def test_objective_nonnegative_brute_force():
    """On an argmin problem, Eq. 6.1's term equals demo cost minus the brute-force loss-augmented minimum."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        m = 20
        c = rng.uniform(0.1, 3, m)
        k = int(rng.integers(m))
        loss = rng.uniform(0, 1, m)
        loss[k] = 0
        aug = loss_augment(c, loss, 0.05)
        j = int(np.argmin(aug))
        plan = ElementPlan(Visitation(np.array([j]), np.array([1.0])), float(aug[j]), np.array([j]))
        demo = Visitation(np.array([k]), np.array([1.0]))
        obj = mmp_objective(c, demo, plan)
        assert obj == pytest.approx(c[k] - aug.min())
        assert obj >= 0


def brute_force_gradient(m, demos, plans):
    """Eq. 6.2 per element: sum of mu* minus sum of mu, by dense accumulation."""
    grads = []
    for demo, plan in zip(demos, plans, strict=True):
        g = np.zeros(m)
        for i, w in zip(plan.indices, plan.weights, strict=True):
            g[i] += w
        for i, w in zip(demo.indices, demo.weights, strict=True):
            g[i] -= w
        grads.append(g)
    return grads


def test_impulses_equal_brute_force():
    rng = np.random.default_rng(1)
    m, d = 30, 4
    feats = [torch.from_numpy(rng.normal(size=(m, d)).astype(np.float32)) for _ in range(3)]
    demos, plans = [], []
    for _ in range(3):
        a = rng.choice(m, 8, replace=False)
        b = np.concatenate([a[:3], rng.choice(np.setdiff1d(np.arange(m), a), 5, replace=False)])
        demos.append(Visitation(a, rng.uniform(0.5, 1.5, 8)))
        plans.append(Visitation(b, rng.uniform(0.5, 1.5, 8)))
    examples = [
        Example(features=f, demo=d, loss=np.zeros(m), planner=ArgminPlanner(m))
        for f, d in zip(feats, demos, strict=True)
    ]
    imp = build_impulses(examples, plans)
    ref = brute_force_gradient(m, demos, plans)
    dense = [np.zeros(m) for _ in range(3)]
    for ex, el, g in zip(imp.example, imp.element, imp.signed.numpy(), strict=True):
        dense[ex][el] += g
    for i in range(3):
        np.testing.assert_allclose(dense[i], ref[i], rtol=1e-6, atol=1e-7)
        rows = imp.example == i
        torch.testing.assert_close(imp.features[torch.from_numpy(rows)], feats[i][imp.element[rows]])
    assert torch.all(imp.weights > 0) and set(imp.targets.tolist()) <= {-1.0, 1.0}


def test_impulse_normalisations_and_l2():
    demo = Visitation(np.array([0, 1, 2]), np.array([1.0, 2.0, 1.0]))
    plan = Visitation(np.array([2, 3]), np.array([1.0, 3.0]))
    e, g = example_impulses(demo, plan)
    assert dict(zip(e.tolist(), g.tolist(), strict=True)) == {0: -1.0, 1: -2.0, 3: 3.0}  # element 2 cancels
    e, g = example_impulses(demo, plan, normalize="path_length")
    np.testing.assert_allclose(g, np.array([-1.0, -2.0, 3.0]) / 4.0)
    e, g = example_impulses(demo, plan, normalize="example")
    assert np.abs(g).sum() == pytest.approx(1.0)
    score = np.array([0.5, -1.0, 2.0, 1.0])
    e, g = example_impulses(demo, plan, score=score, l2=0.1)  # Eq. 4.21: + lambda * f(x) at data points
    np.testing.assert_allclose(g, [-1.0 + 0.05, -2.0 - 0.1, 0.2, 3.0 + 0.1])
    with pytest.raises(ValueError, match="normalize"):
        example_impulses(demo, plan, normalize="bogus")
