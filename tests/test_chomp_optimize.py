"""The optimisers: the covariant step uses A^-1, batches equal single problems, restarts, bad input."""

import chomp_problems
import numpy as np
import pytest
import torch
from chomp_problems import BLOCK, SLAB, distance_field

from learch_torch.chomp import (
    ArmRobot,
    Chomp,
    ChompConfig,
    ChompObjective,
    DenseCollisionChecker,
    Scene,
    SmoothnessPrior,
    straight_line,
)

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")

SCENE = Scene((BLOCK, SLAB))
# collision-free ends whose straight lines pass through the boxes
START = chomp_problems.START * 2
GOAL = chomp_problems.GOAL + [
    [1.02, 0.9, 0.02, 1.84, -0.99, 0.77, 0.72],
    [1.02, 0.76, 0.13, 1.72, 0.57, 0.65, 0.12],
]


@pytest.fixture(scope="module")
def world():
    robot = ArmRobot.from_urdf()
    return robot, distance_field(SCENE, 40)


def _objective(world, n=16, **kw):
    robot, field = world
    return ChompObjective(robot, field, SmoothnessPrior(n, (1.0, 0.1)), obstacle_weight=10.0, **kw)


def test_covariant_update_uses_the_inverse_metric(world):
    obj = _objective(world)
    start, goal = torch.tensor(START, dtype=torch.float64), torch.tensor(GOAL, dtype=torch.float64)
    n = obj.waypoints
    xi0 = straight_line(start, goal, n)
    g = obj.evaluate(xi0, start, goal, obj.prior.linear_term(start, goal)).grad
    A = obj.prior.metric.A.numpy()
    step = 0.05
    expect = xi0.numpy() - step * np.einsum(
        "ij,bjm->bim", np.linalg.inv(A), g.numpy()
    )  # Eq. 10.4's minimiser
    cfg = ChompConfig(method="covariant", iterations=1, step=step, keep_best=False)
    got = Chomp(obj, cfg).plan(start, goal).trajectory[:, 1:-1]
    lo, hi = obj.robot.limits(got)
    expect_t = torch.minimum(torch.maximum(torch.tensor(expect), lo), hi)
    assert torch.allclose(got, expect_t, atol=1e-10)
    # the Euclidean step is a different direction, g itself scaled by 1 / ||A||
    eu = Chomp(obj, ChompConfig(method="euclidean", iterations=1, step=step, keep_best=False)).plan(
        start, goal
    )
    eu_expect = xi0 - step / np.linalg.eigvalsh(A).max() * g
    assert torch.allclose(eu.trajectory[:, 1:-1], torch.minimum(torch.maximum(eu_expect, lo), hi), atol=1e-10)
    d_cov, d_eu = (got - xi0).flatten(), (eu.trajectory[:, 1:-1] - xi0).flatten()
    assert float(d_cov @ d_eu / (d_cov.norm() * d_eu.norm())) < 0.99


@pytest.mark.parametrize(
    "method, budget",
    [("covariant", None), ("hmc", None), ("euclidean", None), ("covariant", 40), ("hmc", 40)],
)
def test_batch_equals_one_by_one(world, method, budget):
    obj = _objective(world)
    start, goal = torch.tensor(START, dtype=torch.float64), torch.tensor(GOAL, dtype=torch.float64)
    seeds = torch.tensor([11, 22, 33, 44])
    # with a budget past `iterations`, solved problems leave the batch while the others restart
    cfg = ChompConfig(
        method=method, iterations=12, max_iterations=budget, step=0.05, restart_every=5, temperature=0.5
    )
    chomp = Chomp(obj, cfg)
    batch = chomp.plan(start, goal, seeds=seeds)
    for i in range(4):
        one = chomp.plan(start[i : i + 1], goal[i : i + 1], seeds=seeds[i : i + 1])
        assert torch.allclose(one.trajectory[0], batch.trajectory[i], atol=1e-9)
        steps = one.history["objective"].shape[0]
        assert torch.allclose(
            one.history["objective"][:, 0], batch.history["objective"][:steps, i], atol=1e-9
        )
        assert int(one.first_free[0]) == int(batch.first_free[i]) and int(one.restarts[0]) == int(
            batch.restarts[i]
        )


def test_float32_follows_float64_and_descent_lowers_the_objective(world):
    obj = _objective(world)
    cfg = ChompConfig(method="covariant", iterations=30, step=0.05)
    res = {}
    for dtype in (torch.float32, torch.float64):
        start, goal = torch.tensor(START, dtype=dtype), torch.tensor(GOAL, dtype=dtype)
        res[dtype] = Chomp(obj, cfg).plan(start, goal)
        assert res[dtype].trajectory.dtype == dtype
    assert torch.allclose(res[torch.float32].trajectory.double(), res[torch.float64].trajectory, atol=2e-3)
    # with the exact gradient and without the heuristic (whose mask makes U jump) small steps descend
    exact = _objective(world, gradient="discrete", heuristic=False)
    start, goal = torch.tensor(START, dtype=torch.float64), torch.tensor(GOAL, dtype=torch.float64)
    h = (
        Chomp(exact, ChompConfig(method="covariant", iterations=30, step=0.01))
        .plan(start, goal)
        .history["objective"]
    )
    assert (h[1:] <= h[:-1] + 1e-9).all() and (h[-1] < 0.9 * h[0]).all()


def test_restarts_return_to_the_initial_trajectory(world):
    obj = _objective(world, n=10)
    start, goal = torch.tensor(START[:1], dtype=torch.float64), torch.tensor(GOAL[:1], dtype=torch.float64)
    cfg = ChompConfig(
        method="hmc", iterations=6, step=1e-4, restart_every=3, temperature=0.0, keep_best=False
    )
    res = Chomp(obj, cfg).plan(start, goal)
    h = res.history["objective"][:, 0]
    assert (
        int(res.restarts[0]) == 1 and int(res.first_free[0]) == -1
    )  # never free: one restart at iteration 3
    assert float(h[3]) == pytest.approx(float(h[0]), rel=1e-12)  # back at the straight line


def test_bad_input(world):
    obj = _objective(world)
    chomp = Chomp(obj, ChompConfig(iterations=1))
    ok = torch.zeros(1, 7, dtype=torch.float64)
    with pytest.raises(ValueError, match="outside its limits"):
        chomp.plan(torch.tensor([[3.0, 0, 0, 0, 0, 0, 0]], dtype=torch.float64), ok)
    with pytest.raises(ValueError, match="shape"):
        chomp.plan(torch.zeros(1, 6, dtype=torch.float64), torch.zeros(1, 6, dtype=torch.float64))
    with pytest.raises(ValueError, match="non-finite"):
        chomp.plan(torch.full((1, 7), float("nan"), dtype=torch.float64), ok)
    with pytest.raises(ValueError, match="init"):
        chomp.plan(ok, ok, init=torch.zeros(1, 3, 7, dtype=torch.float64))
    with pytest.raises(ValueError, match="method"):
        ChompConfig(method="rrt")
    with pytest.raises(ValueError, match="gradient"):
        _objective(world, gradient="numerical")


@pytest.mark.slow
def test_end_to_end_plan_is_collision_free(world):
    robot, _ = world
    obj = _objective(world, n=24)
    start, goal = torch.tensor(START[:1], dtype=torch.float32), torch.tensor(GOAL[:1], dtype=torch.float32)
    checker = DenseCollisionChecker(SCENE, robot)
    line = torch.cat([start[:, None], straight_line(start, goal, 24), goal[:, None]], 1)
    assert not bool(checker.check(line).success[0])  # the straight line goes through the block
    for method in ("covariant", "hmc", "euclidean"):
        res = Chomp(obj, ChompConfig(method=method, iterations=80, step=0.1)).plan(start, goal)
        report = checker.check(res.trajectory)
        # the thesis's finding in miniature: Euclidean descent does not pull the trajectory free
        assert bool(report.success[0]) == (method != "euclidean")
