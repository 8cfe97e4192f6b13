"""The parametric deep learners through the real command line: learch-train trains, writes best.pt and
last.pt, resumes (2 + 1 iterations equal 3 uninterrupted ones), and learch-evaluate and learch-predict use the
checkpoint with no learner-specific code."""

import json

import numpy as np
import pytest
from cli_runner import TINY_NAVIGATION, one_error, run_tools, train_resume_evaluate_predict

from learch_torch.io.checkpoint import load_checkpoint

SMALL = [
    "regressor=cnn",
    "task.features=pixels",
    "regressor.width=4",
    "regressor.tile=16",
    "learner.steps=3",
    *TINY_NAVIGATION,
]


@pytest.mark.parametrize("learner", ["maxent_deep", "direct_mmp", "blackbox"])
def test_train_resume_evaluate_predict(learner, tmp_path):
    results = train_resume_evaluate_predict([f"learner={learner}", *SMALL], tmp_path)
    run, straight = tmp_path / "run", tmp_path / "straight"
    best, last = run / "checkpoints" / "best.pt", run / "checkpoints" / "last.pt"
    assert best.is_file() and last.is_file()
    resumed, whole = load_checkpoint(last), load_checkpoint(straight / "checkpoints" / "last.pt")
    assert resumed["iteration"] == whole["iteration"] == 3
    keys = ("train/objective", "val/objective", "val/cost_ratio")
    for a, b in zip(resumed["history"], whole["history"], strict=True):
        assert [a.get(k) for k in keys] == [b.get(k) for k in keys], (a, b)
    assert resumed["learner"]["net"]["kind"] == "ConvEnsemble" and len(resumed["model"]["terms"]) == 1
    metrics = json.loads(results[3]["stdout"][results[3]["stdout"].index("{") :])
    row = next(r for r in resumed["history"] if r["iteration"] == 3)
    assert np.isclose(metrics["objective"], row["val/objective"], rtol=1e-6), (metrics, row)
    answer = json.loads((tmp_path / "pred" / "prediction.json").read_text())
    assert answer["path"][0] == [1, 2] and answer["path"][-1] == [37, 35] and np.isfinite(answer["cost"])


def test_a_regressor_that_is_not_a_network_is_one_line(tmp_path):
    jobs = [("train", ["learner=direct_mmp", "logger=none", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)]
    (result,) = run_tools(jobs, tmp_path / "jobs.json")
    assert "learner=direct_mmp trains one convolutional network: add regressor=cnn" in one_error(result)
