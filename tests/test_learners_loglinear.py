"""Log-linear LEARCH (thesis 6.4): the whitened step of Theorem 6.4.1 against its closed form and against the
weighted least-squares projection it is derived from, and a toy world with a known answer."""

import numpy as np
import pytest
import torch
from helpers import two_terrain_examples
from learner_problems import noisy_grid_examples

from learch_torch.core import Example, StepSize, Trainer
from learch_torch.core.cost_function import Standardizer
from learch_torch.core.evaluation import example_costs, loss_augmented
from learch_torch.core.learners import IterationInput
from learch_torch.core.learners.loglinear import LogLinearLearch
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _without_constant(examples):
    """Drop the constant column (the model's bias plays its part), so the design [x, 1] has full rank."""
    return [
        Example(ex.features[:, :2].contiguous(), ex.demo, ex.loss, ex.planner, ex.name, ex.info)
        for ex in examples
    ]


def _one_update(learner, model, examples, t):
    costs = example_costs(examples, model.score, model.costs_from_score)
    plans, _ = loss_augmented(examples, costs, learner.loss_floor)
    scores = [model.score(ex.features) for ex in examples]
    out = learner.update(model, IterationInput(t, examples, scores, plans, torch.Generator().manual_seed(0)))
    model.append(out.term.fn, out.term.alpha, out.term.decay)
    return plans


def _weights(model):
    fn = model.terms[-1].fn
    return np.concatenate([fn.w.numpy(), [float(fn.bias)]])


def test_whitened_step_equals_its_closed_form_and_the_least_squares_projection():
    examples = _without_constant(noisy_grid_examples(n=3, size=10, seed=4))
    eta, ridge = 0.7, 1e-3
    learner = LogLinearLearch(step_size=StepSize("constant", eta), ridge=ridge)
    model = learner.init_model(Standardizer.fit([ex.features for ex in examples]))
    w = np.zeros(3)
    for t in (1, 2):  # the first step from w = 0, the second from the learned weights
        plans = _one_update(learner, model, examples, t)
        xs = [
            np.concatenate(
                [model.standardizer(ex.features).double().numpy(), np.ones((ex.num_elements, 1))], 1
            )
            for ex in examples
        ]
        c, g = np.zeros((3, 3)), np.zeros(3)
        rows, targets, weights = [], [], []
        for ex, x, p in zip(examples, xs, plans, strict=True):
            b = ex.demo.total
            xd, md = x[ex.demo.indices], ex.demo.weights
            xp, mp = x[p.visitation.indices], p.visitation.weights
            c += (xd.T @ (md[:, None] * xd) + xp.T @ (mp[:, None] * xp)) / b
            g += (xd.T @ md - xp.T @ mp) / b
            rows += [xd, xp]
            targets += [-np.ones(len(md)), np.ones(len(mp))]
            weights += [md / b, mp / b]
        c, g = c / len(examples), g / len(examples)
        expected = w - eta * np.linalg.solve(c + ridge * np.trace(c) / 3 * np.eye(3), g)
        np.testing.assert_allclose(_weights(model), expected, rtol=1e-10, atol=1e-12)
        # Theorem 6.4.1's derivation: C^{-1} g is minus the weighted least-squares fit of the impulse data set
        # (+1 on the loss-augmented path, -1 on the demonstration, weights mu* and mu).
        sw = np.sqrt(np.concatenate(weights) / len(examples))
        u = np.linalg.lstsq(sw[:, None] * np.concatenate(rows), sw * np.concatenate(targets), rcond=None)[0]
        np.testing.assert_allclose(np.linalg.solve(c, g), -u, rtol=1e-8, atol=1e-10)
        w = _weights(model)
    assert np.linalg.norm(w) > 0.1


def test_loglinear_learns_the_two_terrain_world_and_stays_one_linear_function():
    train, _ = two_terrain_examples(n=4, seed=0)
    test, _ = two_terrain_examples(n=3, seed=9)
    learner = LogLinearLearch(step_size=StepSize("constant", 0.5))
    res = Trainer(iterations=6, checkpoint_dir="", progress=False).fit(
        learner, train, test, hooks=NavigationTask()
    )
    assert res.history[-1]["val/cost_ratio"] < 1.05 and res.history[-1]["val/path_match"] > 0.9
    assert len(res.model.terms) == 1 and res.model.link == "exp"
    c = res.model.costs(train[0].features).numpy().reshape(16, 16)
    terrain = train[0].info["terrain"]
    assert c[terrain == 0].mean() < 0.7 * c[terrain == 1].mean()


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="ridge"):
        LogLinearLearch(ridge=-1.0, step_size=StepSize("constant", 0.5))
    with pytest.raises(ValueError, match="normalize"):
        LogLinearLearch(normalize="example", step_size=StepSize("constant", 0.5))
