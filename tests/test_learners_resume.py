"""Every new learner resumes exactly: a run interrupted and resumed equals an uninterrupted one (learner state
such as iterate averages and bundle cuts travels in the checkpoint)."""

import pytest
import torch
from helpers import two_terrain_examples

from learch_torch.core import MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.core.learners.bundle import FunctionalBundle
from learch_torch.core.learners.linear_mmp import LinearMMP, SubgradientStep
from learch_torch.core.learners.loglinear import LogLinearLearch
from learch_torch.core.learners.mmpboost import MmpBoost
from learch_torch.core.regressors import TreeRegressor
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.navigation import NavigationTask

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def small():
    return MLPEnsembleRegressor(members=2, hidden=4, steps=30, max_samples=256)


LEARNERS = {
    "linear_mmp_incremental_averaged": lambda: LinearMMP(
        step_size=SubgradientStep("sqrt", 0.5), mode="incremental", average=True
    ),
    "linear_mmp_batch_last": lambda: LinearMMP(
        step_size=SubgradientStep("inverse_lambda", alpha0=0.1), l2=0.1, average=False
    ),
    "loglinear": lambda: LogLinearLearch(step_size=StepSize("sqrt", 0.5)),
    "mmpboost_tree": lambda: MmpBoost(
        regressor=TreeRegressor(), inner_iterations=3, step_size=SubgradientStep(alpha0=0.1)
    ),
    "mmpboost_mlp": lambda: MmpBoost(
        regressor=small(), inner_iterations=3, step_size=SubgradientStep(alpha0=0.1)
    ),
    "bundle": lambda: FunctionalBundle(regressor=small(), l2=2.0, prox=0.0),
    "bundle_values": lambda: FunctionalBundle(regressor=small(), variant="values", l2=2.0, prox=0.0),
}


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_resume_equals_uninterrupted(name, tmp_path):
    examples, _ = two_terrain_examples(n=3, seed=1)
    val, _ = two_terrain_examples(n=2, seed=5)
    task = NavigationTask()

    def run(iterations, folder, resume=False):
        trainer = Trainer(
            iterations=iterations, checkpoint_dir=str(folder), progress=False, resume=resume, seed=3
        )
        return trainer.fit(LEARNERS[name](), examples, val, hooks=task, config={"seed": 3})

    full = run(5, tmp_path / "full")
    run(2, tmp_path / "part")
    resumed = run(5, tmp_path / "part", resume=True)

    def strip(row):
        return {k: v for k, v in row.items() if not k.startswith("time/")}

    assert [strip(r) for r in full.history] == [strip(r) for r in resumed.history]
    for ex in val:
        torch.testing.assert_close(
            full.model.costs(ex.features), resumed.model.costs(ex.features), rtol=0, atol=0
        )
    assert load_checkpoint(tmp_path / "part" / "last.pt")["iteration"] == 5
