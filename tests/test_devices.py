"""Training and inference follow the features' device: CPU always, CUDA where present."""

import pytest
import torch
from helpers import two_terrain_examples

from learch_torch.core import CostFunction, ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.mark.parametrize("device", DEVICES)
def test_training_runs_on_device(device, tmp_path):
    examples, _ = two_terrain_examples(n=2)
    for ex in examples:
        ex.features = ex.features.to(device)
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=4, steps=20, device=device),
        step_size=StepSize("sqrt", 0.5),
        novelty=0.0,
    )
    res = Trainer(iterations=2, checkpoint_dir=str(tmp_path), progress=False, train_metrics=False).fit(
        learner, examples
    )
    assert res.model.device.type == device
    assert all(p.device.type == device for t in res.model.terms for p in t.fn.parameters())
    costs = res.model.costs(examples[0].features)
    assert costs.device.type == device and costs.dtype == torch.float64 and torch.all(costs > 0)
    restored = CostFunction.from_state_dict(res.model.state_dict(), device)
    torch.testing.assert_close(restored.costs(examples[0].features), costs)
    resumed = Trainer(
        iterations=3, checkpoint_dir=str(tmp_path), progress=False, train_metrics=False, resume=True
    )
    assert resumed.fit(learner, examples).model.device.type == device
