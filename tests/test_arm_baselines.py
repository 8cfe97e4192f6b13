"""The arm's default-planner baseline against CHOMP without a workspace cost field, learch-evaluate reporting it,
the per-problem scores against the task's own means, and the study's --quick run."""

import numpy as np
import pytest
from omegaconf import OmegaConf
from test_repro_scripts import run_quick

from learch_torch.apps.common import load_trained
from learch_torch.apps.evaluate import evaluate
from learch_torch.experiments.arm_baselines import QUICK, problem_scores
from learch_torch.experiments.common_baselines import train_run
from learch_torch.tasks.arm import ChompElementPlanner


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    ck = train_run(
        ["task=arm", "seed=4", "task.data.generated.seed=4", *QUICK], tmp_path_factory.mktemp("arm")
    )
    return ck, load_trained(str(ck)).task


def test_default_planner_is_chomp_without_a_cost_field_and_evaluate_reports_it(run):
    ck, task = run
    test = task.examples("test")
    planners = [ex.planner for ex in test]
    plain = ChompElementPlanner.plan_batch(planners, None)  # the oracle: no extra field in CHOMP at all
    rule = task.baselines(task.examples("train"), test)["default_planner"]
    zero = ChompElementPlanner.plan_batch(planners, rule)
    for a, b in zip(plain, zero, strict=True):
        np.testing.assert_allclose(a.path, b.path, rtol=0, atol=1e-6)
    cfg = OmegaConf.create(
        {"checkpoint": str(ck), "split": "test", "device": "cpu", "threads": 1, "task": None}
    )
    got = evaluate(cfg)["baseline_default_planner"]
    want = task.metrics(test, rule, plain)
    assert got["path_distance_cm"] == pytest.approx(want["path_distance_cm"], rel=1e-5)
    assert got["success"] == want["success"]
    assert got["preference_ratio"] == pytest.approx(want["preference_ratio"], rel=1e-5)


def test_problem_scores_average_to_the_task_metrics(run):
    _, task = run
    test = task.examples("test")
    costs = [np.ones(ex.num_elements) for ex in test]
    plans = ChompElementPlanner.plan_batch([ex.planner for ex in test], costs)
    want = task.metrics(test, costs, plans)
    got = problem_scores(task, test, plans)
    for key, v in got.items():
        assert v.mean() == pytest.approx(want[key], rel=1e-12)


def test_quick_run_writes_the_table(tmp_path):
    r = run_quick("repro_arm_baselines.py", tmp_path)
    assert "default_planner" in (tmp_path / "table.md").read_text()
    assert set(r["means"]) == {"learned", "default_planner", "uniform"}
    assert r["seeds"] == [10] and len(r["paired"]) == 2 * 3


@pytest.mark.slow
def test_quick_curve_sets_the_training_scenes(tmp_path):
    import json

    from learch_torch.experiments.arm_baselines import main

    main(["--quick", "--curve", "2", "--out", str(tmp_path)])
    r = json.loads((tmp_path / "results.json").read_text())
    assert r["sizes"] == [2] and r["seeds"] == [10] and r["iterations"] == 2
    assert set(r["curve/learned"]) == {"2/default_planner", "2/uniform"}
    assert "seeds learned wins" in (tmp_path / "table.md").read_text()
