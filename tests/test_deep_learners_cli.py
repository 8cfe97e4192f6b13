"""The parametric deep learners through the real command line: learch-train trains, writes best.pt and
last.pt, resumes (2 + 1 iterations equal 3 uninterrupted ones), and learch-evaluate and learch-predict use the
checkpoint with no learner-specific code."""

import json

import cv2
import numpy as np
import pytest
from cli_runner import one_error, run_tools

from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.navigation.world import generate_world

SMALL = [
    "regressor=cnn",
    "task.features=pixels",
    "regressor.width=4",
    "regressor.tile=16",
    "learner.steps=3",
    "task.data.generated.num_train=2",
    "task.data.generated.num_val=1",
    "task.data.generated.num_test=1",
    "task.data.generated.size=24",
    "trainer.threads=1",
    "trainer.torch_threads=1",
    "logger=none",
]


@pytest.mark.parametrize("learner", ["maxent_deep", "direct_mmp", "blackbox"])
def test_train_resume_evaluate_predict(learner, tmp_path):
    image = generate_world(40, np.random.default_rng(7)).image
    cv2.imwrite(str(tmp_path / "map.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    run, straight = tmp_path / "run", tmp_path / "straight"
    best, last = run / "checkpoints" / "best.pt", run / "checkpoints" / "last.pt"
    args = [f"learner={learner}", *SMALL]
    jobs = [
        ("train", [*args, "trainer.iterations=2", f"hydra.run.dir={run}"], tmp_path),
        ("train", [*args, "trainer.iterations=3", "trainer.resume=true", f"hydra.run.dir={run}"], tmp_path),
        ("train", [*args, "trainer.iterations=3", f"hydra.run.dir={straight}"], tmp_path),
        ("evaluate", [f"checkpoint={last}", "split=val"], tmp_path),
        (
            "predict",
            [f"checkpoint={best}", "image=map.png", "start=[1,2]", "goal=[37,35]", "out_dir=pred"],
            tmp_path,
        ),
    ]
    results = run_tools(jobs, tmp_path / "jobs.json")
    for r in results:
        assert r["rc"] == 0, r["stderr"]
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
