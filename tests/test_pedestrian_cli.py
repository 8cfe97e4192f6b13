"""task=pedestrian through the real command line: learch-train (MaxEnt, exp_learch with objective_kind=nll),
learch-evaluate (nll_per_step, next_step_accuracy among its keys) and learch-predict (a single query)."""

import json

import pytest
from helpers import predict_pedestrian_query, run_script
from test_pedestrian import tiny_root

pytestmark = pytest.mark.slow


def test_train_evaluate_predict_maxent(tmp_path):
    root = tiny_root(tmp_path / "data")
    run_dir = tmp_path / "run"
    run_script(
        "train.py",
        "task=pedestrian",
        f"task.data.root={root}",
        "learner.objective_kind=nll",
        "task.samples=10",
        "regressor.steps=20",
        "regressor.members=2",
        "trainer.iterations=2",
        f"hydra.run.dir={run_dir}",
        threads=1,
    )
    ck = run_dir / "checkpoints" / "best.pt"
    assert ck.is_file()
    proc = run_script("evaluate.py", f"checkpoint={ck}", "split=test", threads=1)
    metrics = json.loads(proc.stdout)
    assert {"nll_per_step", "next_step_accuracy", "coverage"} <= set(metrics)
    assert metrics["nll_per_step"] > 0 and 0 <= metrics["next_step_accuracy"] <= 1
    out = tmp_path / "pred"
    answer = predict_pedestrian_query(ck, root, out)
    assert {"next_step", "occupancy", "futures"} <= set(answer)
    assert (out / "occupancy.png").is_file() and (out / "costmap.png").is_file()
