"""The navigation straight-line baseline against skimage's Bresenham line and the A* plan of its costs,
learch-evaluate reporting it (against the task's metrics of the line itself), and the study's --quick run."""

import numpy as np
import pytest
from omegaconf import OmegaConf
from skimage.draw import line as bresenham
from test_repro_scripts import run_quick

from learch_torch.apps.common import load_trained
from learch_torch.apps.evaluate import evaluate
from learch_torch.core.evaluation import plan_examples
from learch_torch.experiments.common_baselines import train_run
from learch_torch.experiments.navigation_baselines import QUICK, example_scores
from learch_torch.planning.elements import ElementPlan, Visitation
from learch_torch.tasks.navigation.baselines import straight_line, straight_line_costs
from learch_torch.tasks.navigation.task import NavigationTask


def test_straight_line_is_bresenham_up_to_ties():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, b = rng.integers(0, 60, 2), rng.integers(0, 60, 2)
        got = straight_line(a, b)
        rr, cc = bresenham(int(a[0]), int(a[1]), int(b[0]), int(b[1]))
        want = np.stack([rr, cc], 1)
        assert got.shape == want.shape
        assert (got[0] == a).all() and (got[-1] == b).all()
        assert (np.abs(np.diff(got, axis=0)).max(initial=0) <= 1).all()  # 8-connected
        major = int(np.argmax(np.abs(b - a)))
        minor = 1 - major
        for g, w in zip(got, want, strict=True):  # same cell, or the exact line passes half-way between them
            assert g[major] == w[major]
            if g[minor] != w[minor]:
                t = (g[major] - a[major]) / (b[major] - a[major])
                exact = a[minor] + t * (b[minor] - a[minor])
                assert abs(abs(exact - g[minor]) - 0.5) < 1e-9


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    ck = train_run(
        ["task=navigation", "seed=5", "task.data.generated.seed=5", *QUICK, "trainer.iterations=1"],
        tmp_path_factory.mktemp("nav"),
    )
    return ck, load_trained(str(ck)).task


def test_astar_on_the_line_costs_follows_the_line_and_evaluate_reports_it(run, monkeypatch):
    ck, task = run
    test = task.examples("test")
    costs = straight_line_costs(test)
    plans = plan_examples(test, costs)
    lines = [straight_line(ex.info["path"][0], ex.info["path"][-1]) for ex in test]
    for p, want in zip(plans, lines, strict=True):
        np.testing.assert_array_equal(p.path, want)
    # the task's metrics of the lines themselves (no planner involved) against learch-evaluate's
    fake = [ElementPlan(Visitation(np.zeros(0, np.int64), np.zeros(0)), 0.0, ln) for ln in lines]
    want = task.metrics(test, costs, fake)
    cfg = OmegaConf.create(
        {"checkpoint": str(ck), "split": "test", "device": "cpu", "threads": 1, "task": None}
    )
    read = NavigationTask.examples

    def no_train(self, split, *args, **kwargs):  # the line fits nothing: evaluate must not read train
        assert split != "train", "learch-evaluate read the train split for a rule that fits nothing"
        return read(self, split, *args, **kwargs)

    monkeypatch.setattr(NavigationTask, "examples", no_train)
    got = evaluate(cfg)["baseline_straight_line"]
    assert "objective" not in got  # the line's 1 / 1e6 costs make an MMP objective that measures nothing
    assert got["path_match"] == pytest.approx(want["path_match"])
    assert got["cost_ratio"] == pytest.approx(want["cost_ratio"])
    scores = example_scores(task, test, costs)
    assert scores["path_match"].mean() == pytest.approx(want["path_match"])
    assert scores["cost_ratio"].mean() == pytest.approx(want["cost_ratio"])


def test_quick_run_writes_the_table(tmp_path):
    r = run_quick("repro_navigation_baselines.py", tmp_path)
    assert "straight_line" in (tmp_path / "table.md").read_text()
    assert set(r["means"]) == {"learned", "straight_line", "uniform"}
    assert r["seeds"] == [10] and len(r["paired"]) == 2 * 2
    for p in r["paired"].values():
        assert np.isfinite(p["mean"]) and p["se"] > 0
