"""The learners through a non-grid planner: an argmin over candidates (footstep/grasp-style examples).

Each example offers 961 candidate elements with random features; the expert picks the candidate of least
hidden cost exp(w . x). LEARCH must recover choices on held-out candidate sets that a uniform cost cannot.
"""

import numpy as np
import torch

from learch_torch.core import Example, ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.planning import ArgminPlanner, GridPathPlanner, Visitation, plan_many

W_TRUE = np.array([1.5, -1.0, 0.5, 0.0])


def candidate_examples(n, seed, m=961):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        x = rng.normal(size=(m, 4)).astype(np.float32)
        cost = np.exp(x @ W_TRUE)
        k = int(np.argmin(cost))
        loss = np.ones(m)
        loss[k] = 0.0  # Hamming loss over candidates
        out.append(
            Example(
                features=torch.from_numpy(np.concatenate([x, np.ones((m, 1), np.float32)], 1)),
                demo=Visitation(np.array([k]), np.array([1.0])),
                loss=0.5 * loss,
                planner=ArgminPlanner(m),
                name=f"cand{i}",
                info={"choice": k, "hidden": cost},
            )
        )
    return out


class ChoiceMetrics:
    def metrics(self, examples, costs, plans):
        hidden = [
            ex.info["hidden"][p.path[0]] / ex.info["hidden"][ex.info["choice"]]
            for ex, p in zip(examples, plans, strict=True)
        ]
        return {"cost_ratio": float(np.mean(hidden))}


def test_argmin_examples_are_learned():
    train, test = candidate_examples(20, 0), candidate_examples(10, 1)
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=4, hidden=8, steps=100),
        step_size=StepSize("sqrt", 1.0),
        novelty=0.0,
    )
    res = Trainer(iterations=15, checkpoint_dir="", progress=False).fit(
        learner, train, test, hooks=ChoiceMetrics()
    )
    first, last = res.history[0], res.history[-1]
    # Uniform costs pick candidate 0: about the median hidden cost, far above the expert's minimum.
    assert first["val/cost_ratio"] > 5.0
    assert last["val/cost_ratio"] < 1.5
    assert last["val/objective"] < first["val/objective"]


def test_plan_many_mixes_planner_types_in_order():
    grid = np.ones((5, 5))
    planners = [ArgminPlanner(3), GridPathPlanner((5, 5), (0, 0), (4, 4)), ArgminPlanner(3)]
    costs = [np.array([3.0, 1.0, 2.0]), grid.ravel(), np.array([0.5, 1.0, 2.0])]
    plans = plan_many(planners, costs)
    assert plans[0].path.tolist() == [1] and plans[2].path.tolist() == [0]
    assert plans[1].cost == np.sqrt(2) * 4
    for p, c in zip(plans, costs, strict=True):
        assert np.isclose(p.visitation.dot(c), p.cost)
