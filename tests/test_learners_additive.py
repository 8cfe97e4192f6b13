"""Additive LEARCH with truncation (thesis 6.3, 6.4.2): the linear direction's closed form, cost positivity by
truncation at the minimum cost, and the linear-MMP-by-boosting baseline on a toy world."""

import numpy as np
import pytest
import torch
from helpers import two_terrain_examples

from learch_torch.core import AdditiveLearch, StepSize, Trainer
from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.regressors import LinearCombination, LinearRegressor
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_linear_regressor_is_weighted_least_squares():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((200, 3))
    y = np.sign(x @ [1.0, -2.0, 0.5] + 0.3 + 0.2 * rng.standard_normal(200))
    w = rng.random(200) + 0.1
    data = ImpulseSet(
        torch.from_numpy(x).float(),
        torch.from_numpy(y).float(),
        torch.from_numpy(w).float(),
        np.zeros(200, np.int64),
        np.arange(200),
    )
    fn, _ = LinearRegressor(ridge=0.0).fit(data, torch.Generator())
    x1 = np.concatenate([x.astype(np.float32).astype(np.float64), np.ones((200, 1))], 1)
    sw = np.sqrt(w.astype(np.float32).astype(np.float64))
    coef = np.linalg.lstsq(sw[:, None] * x1, sw * y, rcond=None)[0]
    assert isinstance(fn, LinearCombination)
    np.testing.assert_allclose(fn.w.numpy(), coef[:3], rtol=1e-6, atol=1e-8)
    assert float(fn.bias) == pytest.approx(coef[3], abs=1e-8)


def test_additive_linear_boosting_truncates_and_learns_the_two_terrain_world():
    """6.4.2's linear MMP: functional gradient boosting of linear hypotheses, costs truncated at a minimum."""
    train, _ = two_terrain_examples(n=4, seed=0)
    test, _ = two_terrain_examples(n=3, seed=9)
    learner = AdditiveLearch(regressor=LinearRegressor(), step_size=StepSize("constant", 1.5), min_cost=0.05)
    res = Trainer(iterations=8, checkpoint_dir="", progress=False).fit(
        learner, train, test, hooks=NavigationTask()
    )
    assert res.history[-1]["val/cost_ratio"] < 1.05 and res.history[-1]["val/path_match"] > 0.9
    model = res.model
    s = model.score(train[0].features)
    c = model.costs(train[0].features)
    assert float(s.min()) < 0.05, "the steps push some scores below the minimum cost"
    assert float(c.min()) == pytest.approx(0.05) and torch.equal(c, s.clamp_min(0.05)), "truncation, 6.4.2"
    terrain = train[0].info["terrain"].ravel()
    assert c[terrain == 0].mean() < 0.7 * c[terrain == 1].mean()
