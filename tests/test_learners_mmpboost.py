"""MmpBoost (thesis 6.6, Algorithm 12), its regression trees, and the cached re-weighting of learned features."""

import numpy as np
import pytest
import torch
from learner_problems import nonlinear_terrain_examples
from sklearn.tree import DecisionTreeRegressor

from learch_torch.core import CostFunction, MLPEnsemble, ScoreCache, Standardizer, Trainer
from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.learners.linear_mmp import LinearMMP, SubgradientStep
from learch_torch.core.learners.mmpboost import MmpBoost
from learch_torch.core.regressors import (
    FUNCTIONS,
    LinearCombination,
    RegressionTree,
    TreeRegressor,
    function_from_state,
    function_state,
)
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_regression_tree_module_equals_scikit_learn():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((500, 4)).astype(np.float32)
    y = np.sin(2 * x[:, 0]) + (x[:, 1] > 0.3) + 0.1 * rng.standard_normal(500)
    w = rng.random(500) + 0.1
    tree = DecisionTreeRegressor(max_leaf_nodes=10, random_state=0).fit(x, y, sample_weight=w)
    fn = RegressionTree.from_sklearn(tree, 4)
    xt = rng.standard_normal((300, 4)).astype(np.float32)
    xt[:50, 0] = tree.tree_.threshold[0]  # exactly on the root's threshold
    np.testing.assert_allclose(fn(torch.from_numpy(xt)).double().numpy(), tree.predict(xt), rtol=1e-6)
    again = function_from_state(function_state(fn))
    torch.testing.assert_close(again(torch.from_numpy(xt)), fn(torch.from_numpy(xt)))
    # The regressor fits impulses by weighted least squares with at most 10 leaves.
    data = ImpulseSet(
        torch.from_numpy(x),
        torch.from_numpy(np.sign(y - 0.5)).float(),
        torch.from_numpy(w).float(),
        np.zeros(500, np.int64),
        np.arange(500),
    )
    fitted, loss = TreeRegressor(max_leaf_nodes=10).fit(data, torch.Generator().manual_seed(0))
    assert len(torch.unique(fitted(torch.from_numpy(xt)))) <= 10 and loss < 0.5


def test_score_cache_reweights_cached_components_and_equals_replay(monkeypatch):
    gen = torch.Generator().manual_seed(0)
    blocks = [torch.randn(50, 3, generator=gen), torch.randn(30, 3, generator=gen)]
    model = CostFunction(Standardizer.fit(blocks), link="linear", init=1.0)
    calls = {"n": 0}

    class Counted(MLPEnsemble):
        def forward(self, x):
            calls["n"] += 1
            return super().forward(x)

    c1, c2 = Counted(3, 2, 4), Counted(3, 2, 4)
    c1.reset(gen)
    c2.reset(gen)
    cache = ScoreCache(model, blocks)
    w = torch.tensor([0.3, -0.2, 0.1], dtype=torch.float64)
    for comps, gamma in (([c1], [0.5]), ([c1, c2], [0.2, -1.0]), ([c1, c2], [0.7, 0.4])):
        model.append(LinearCombination.of(3, w=w, bias=1.0, components=comps, gamma=gamma), 1.0, 0.0)
        cache.advance(model.terms[-1])
    assert calls["n"] == 2 * len(blocks), (
        "each component is evaluated once per block, however often re-weighted"
    )
    for i, b in enumerate(blocks):
        torch.testing.assert_close(cache.score(i), model.score(b), rtol=0, atol=1e-12)
    monkeypatch.setitem(FUNCTIONS, "Counted", Counted)  # checkpoints restore registered kinds only
    restored = CostFunction.from_state_dict(model.state_dict())
    for b in blocks:
        torch.testing.assert_close(restored.score(b), model.score(b), rtol=0, atol=0)


def test_mmpboost_learns_a_cost_linear_mmp_cannot_express():
    train = nonlinear_terrain_examples(n=4, seed=0)
    test = nonlinear_terrain_examples(n=3, seed=9)
    task = NavigationTask()
    boost = MmpBoost(regressor=TreeRegressor(max_leaf_nodes=10), step_size=SubgradientStep("sqrt", 0.5))
    res = Trainer(iterations=6, checkpoint_dir="", progress=False).fit(boost, train, test, hooks=task)
    linear = LinearMMP(step_size=SubgradientStep("sqrt", 0.5))
    lin = Trainer(iterations=30, checkpoint_dir="", progress=False).fit(linear, train, test, hooks=task)
    assert res.history[-1]["val/cost_ratio"] < 1.05 and res.history[-1]["val/path_match"] > 0.9
    assert lin.history[-1]["val/cost_ratio"] > 1.2, "linear costs of [v, 1] cannot make the band cheapest"
    obj = [r["train/objective"] for r in res.history if "train/objective" in r]
    assert obj[-1] < 0.5 * obj[0]
    fn = res.model.terms[-1].fn
    assert isinstance(fn, LinearCombination) and len(fn.components) == 6 and len(res.model.terms) == 1
    c = res.model.costs(train[0].features).numpy().reshape(16, 16)
    terrain = train[0].info["terrain"]
    assert c[terrain == 0].max() < c[terrain == 1].min()


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="inner_iterations"):
        MmpBoost(inner_iterations=0, step_size=SubgradientStep(alpha0=0.1))
    with pytest.raises(ValueError, match="max_leaf_nodes"):
        TreeRegressor(max_leaf_nodes=1)
