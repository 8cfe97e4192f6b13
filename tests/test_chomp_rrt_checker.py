"""The arm planner's RRT validity test: the dense check's exact clearance (``rrt.checker: exact``) or the
optimiser's distance-field model (``model``), on the household scene of conf/arm/wam.yaml."""

import dataclasses
import itertools
import math
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from learch_torch.chomp import RRTConfig
from learch_torch.chomp.collision import upsample_trajectory

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def planner():
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="plan_arm", overrides=["arm.planner.device=cpu", "arm.planner.threads=1"])
    return instantiate(cfg.arm.planner)


def _colliding_pairs(planner, count: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The first ``count`` household pairs (every 7th) whose straight line fails the dense check."""
    ends = torch.stack([planner.configuration(n) for n in planner.configurations])
    pairs = list(itertools.combinations(range(len(ends)), 2))[::7]
    start, goal = ends[[a for a, _ in pairs]], ends[[b for _, b in pairs]]
    line = start.unsqueeze(1) + torch.linspace(0, 1, 50).view(1, -1, 1) * (goal - start).unsqueeze(1)
    hit = torch.nonzero(~planner.checker.check(line).success).flatten()[:count]
    assert len(hit) == count
    return start[hit], goal[hit]


def test_exact_rrt_paths_pass_the_dense_check_at_the_rrt_resolution(planner):
    assert planner.rrt.checker == "exact"  # the shipped default
    start, goal = _colliding_pairs(planner, 4)
    res = planner.rrt_path(start, goal, seeds=torch.arange(4))
    assert res.success.all()
    path = res.path.double()
    assert torch.allclose(path[:, 0], start.double()) and torch.allclose(path[:, -1], goal.double())
    step = float((path[:, 1:] - path[:, :-1]).abs().amax())
    dense = upsample_trajectory(path, max(1, math.ceil(step / planner.rrt.resolution)))
    assert float((dense[:, 1:] - dense[:, :-1]).abs().amax()) <= planner.rrt.resolution + 1e-9
    # the oracle: the torch clearance (pytorch-kinematics and the scene's own box distances), not the kernel
    clearance = planner.checker.clearance(dense.reshape(-1, 7), backend="torch").reshape(4, -1)
    assert (clearance.amin(1) > planner.checker.margin).all()
    lo, hi = planner.robot.limits(path)
    assert ((path >= lo - 1e-6) & (path <= hi + 1e-6)).all()


def test_the_checkers_agree_on_clearly_free_and_clearly_colliding_states(planner):
    # states along every household straight line: free ones and ones deep in the furniture
    ends = torch.stack([planner.configuration(n) for n in planner.configurations])
    a, b = (torch.tensor(i) for i in zip(*itertools.combinations(range(len(ends)), 2), strict=True))
    t = torch.linspace(0, 1, 12).view(1, -1, 1)
    q = (ends[a].unsqueeze(1) + t * (ends[b] - ends[a]).unsqueeze(1)).reshape(-1, 7)
    truth = planner.checker.clearance(q.double(), backend="torch")
    clear = ((truth > 0.1) | (truth < -0.05)).nonzero().flatten()
    free_truth = truth[clear] > 0
    assert 20 < int(free_truth.sum()) < len(clear) - 20  # both kinds are represented
    assert torch.equal(planner.is_free_exact(q[clear], margin=0.0), free_truth)
    assert torch.equal(planner.is_free(q[clear], margin=0.0), free_truth)


def test_the_model_checker_remains_an_option(planner, monkeypatch):
    start, goal = _colliding_pairs(planner, 1)
    calls = []

    def spy(q, margin=None):
        calls.append(margin)
        return type(planner).is_free(planner, q, margin)

    monkeypatch.setattr(planner, "is_free", spy)
    monkeypatch.setattr(planner, "is_free_exact", lambda q, margin=None: pytest.fail("exact checker used"))
    monkeypatch.setattr(planner, "rrt", dataclasses.replace(planner.rrt, checker="model", max_iterations=300))
    planner.rrt_path(start, goal, margin=-0.02)
    assert calls and set(calls) == {-0.02}


def test_a_bad_checker_is_one_clear_error():
    with pytest.raises(ValueError, match=r"rrt checker must be one of \('exact', 'model'\), got 'spheres'"):
        RRTConfig(checker="spheres")
