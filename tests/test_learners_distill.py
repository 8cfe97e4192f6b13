"""Distillation (thesis 11.2): one network reproduces a trained ensemble's log-cost, and its checkpoint predicts."""

import numpy as np
import pytest
import torch

from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.core.distill import distill, parameter_count
from learch_torch.core.evaluation import evaluate, example_costs
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_distilled_network_reproduces_the_ensembles_log_cost():
    task = NavigationTask(
        data={"generated": {"num_train": 4, "num_val": 2, "num_test": 0, "size": 32, "seed": 3}},
        loss_scale=0.3,
    )
    train, val = task.examples("train"), task.examples("val")
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=4, hidden=8, steps=60),
        step_size=StepSize("sqrt", 1.0),
        novelty=0.0,
    )
    teacher = (
        Trainer(iterations=4, checkpoint_dir="", progress=False, train_metrics=False)
        .fit(learner, train)
        .model
    )
    student, report = distill(
        teacher,
        [ex.features for ex in train],
        [ex.features for ex in val],
        hidden=32,
        steps=600,
        lr=0.02,
        generator=torch.Generator().manual_seed(0),
    )
    assert len(student.terms) == 1 and student.link == "exp"
    assert report.teacher_terms == 4 and report.student_parameters == parameter_count(student)
    # The stated tolerance: log-cost RMSE within 10% of the log-cost's spread on the training elements and
    # within 20% on held-out maps.
    assert report.score_std > 0.1
    assert report.rmse_train <= 0.10 * report.score_std, report
    assert report.rmse_heldout <= 0.20 * report.score_std, report
    # Independent check of the report: recompute the held-out RMSE.
    err = torch.cat([student.score(ex.features) - teacher.score(ex.features) for ex in val[::3]])
    assert float(err.pow(2).mean().sqrt()) <= 0.2 * report.score_std
    # The planner sees nearly the same costs: the held-out path match moves little.
    m = {}
    for name, model in (("teacher", teacher), ("student", student)):
        costs = example_costs(val, model.score, model.costs_from_score)
        m[name] = evaluate(val, costs, 0.05, task)[0]
    assert abs(m["student"]["path_match"] - m["teacher"]["path_match"]) < 0.1
    assert np.isfinite(m["student"]["cost_ratio"])


def test_the_teachers_prior_is_carried_over_not_fitted():
    """A prior far outside the training sample (the novelty prior's whole point) survives distillation exactly:
    the student fits the recursion alone and keeps the teacher's prior term, so on novel held-out features its
    score differs from the teacher's only by the recursion's fit error (independent oracle: the prior evaluated
    directly, and the recursion of one constant term, which a network fits exactly)."""
    from learch_torch.core.cost_function import CostFunction, Standardizer
    from learch_torch.core.regressors import fit_novelty

    gen = torch.Generator().manual_seed(0)
    train = torch.randn(500, 3, generator=gen)
    novel = 8.0 + torch.randn(200, 3, generator=gen)  # far from every training row
    teacher = CostFunction(Standardizer.fit([train]), link="exp")

    class Constant(torch.nn.Module):
        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return torch.full((x.shape[0],), 0.7)

    teacher.append(Constant(), 0.5, 1.0)  # the recursion: a constant 0.5 * 0.7
    prior = fit_novelty(teacher.standardizer(train), gen, clusters=4, cap=4.0)
    teacher.set_prior(prior, 2.0)
    student, report = distill(teacher, [train], [novel], hidden=4, steps=200, generator=gen)
    expected_prior = 2.0 * prior(teacher.standardizer(novel)).double()
    assert float(expected_prior.min()) > 2.0  # the held-out rows are novel: the prior is large there
    assert student.prior is not None
    assert torch.allclose(student.prior_score(novel), expected_prior)
    # Tolerance: the network's extrapolation of a constant, far below the prior it would otherwise have to learn
    # from rows that never show it (> 2 on every held-out row).
    assert report.rmse_heldout < 0.5, report


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="hidden"):
        distill(None, [torch.zeros(2, 2)], hidden=0)
