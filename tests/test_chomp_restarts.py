"""Restarts until success and chains (10.3.2): counts, perturbation law, best chain, the verify hook."""

import numpy as np
import pytest
import torch
from chomp_problems import BLOCK, GOAL, START, distance_field

from learch_torch.chomp import (
    ArmRobot,
    Chomp,
    ChompConfig,
    ChompObjective,
    Scene,
    SmoothnessPrior,
    straight_line,
)

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")

SCENE = Scene((BLOCK,))


@pytest.fixture(scope="module")
def objective():
    robot = ArmRobot.from_urdf()
    field = distance_field(SCENE, 30)
    return ChompObjective(robot, field, SmoothnessPrior(8, (1.0,)), obstacle_weight=10.0)


def _ends(dtype=torch.float64):
    return torch.tensor(START, dtype=dtype), torch.tensor(GOAL, dtype=dtype)


def test_a_stuck_chain_restarts_every_period_until_the_budget(objective):
    start, goal = _ends()
    cfg = ChompConfig(iterations=6, max_iterations=13, restart_every=3, step=1e-9, keep_best=False)
    never = lambda traj: torch.zeros(traj.shape[0], dtype=torch.bool)  # noqa: E731
    res = Chomp(objective, cfg).plan(start, goal, verify=never)
    # restarts at iterations 3, 6, 9 and 12 (not at 13, the last); the run goes on to the budget
    assert res.restarts.tolist() == [4, 4] and res.iterations == 13
    assert not res.free.any()  # a rejected trajectory is never reported collision-free
    assert res.history["objective"].shape == (14, 2)


def test_solved_problems_stop_at_the_common_budget(objective):
    start, goal = _ends()
    cfg = ChompConfig(iterations=5, max_iterations=50, restart_every=3, step=1e-9)
    always = lambda traj: torch.ones(traj.shape[0], dtype=torch.bool)  # noqa: E731
    # with free_margin = -inf every iterate counts as free: nothing restarts and the run ends at `iterations`
    res = Chomp(objective, ChompConfig(**{**cfg.__dict__, "free_margin": -np.inf})).plan(
        start, goal, verify=always
    )
    assert res.iterations == 5 and res.restarts.tolist() == [0, 0] and res.free.all()


def test_descent_restarts_from_smooth_noise_with_covariance_tp_inverse_metric(objective):
    B, n, m = 300, objective.waypoints, 7
    start = torch.tensor(START[:1], dtype=torch.float64).expand(B, m).contiguous()
    goal = torch.tensor(GOAL[:1], dtype=torch.float64).expand(B, m).contiguous()
    # a huge perturbation would hit the limits; a small one keeps the projection a no-op
    cfg = ChompConfig(
        iterations=1, max_iterations=2, restart_every=1, step=1e-12, perturbation=1e-4, keep_best=False
    )
    never = lambda traj: torch.zeros(traj.shape[0], dtype=torch.bool)  # noqa: E731
    res = Chomp(objective, cfg).plan(start, goal, seeds=torch.arange(B), verify=never)
    delta = res.trajectory[:, 1:-1] - straight_line(start, goal, n)  # (B, n, m)
    cov = torch.einsum("bim,bjm->ij", delta, delta) / (B * m)
    expect = 1e-4 * torch.linalg.inv(objective.prior.metric.A)
    assert torch.allclose(cov, expect, atol=0.1 * float(expect.diagonal().max()))


def test_chains_return_the_best_of_separate_runs(objective):
    start, goal = _ends()
    seeds = torch.tensor([5, 9])
    cfg = ChompConfig(method="hmc", iterations=20, step=0.05, temperature=0.5, restart_every=0)
    batch = Chomp(objective, ChompConfig(**{**cfg.__dict__, "chains": 3})).plan(start, goal, seeds=seeds)
    assert batch.chains == 3
    for i in range(2):
        runs = [
            Chomp(objective, cfg).plan(start[i : i + 1], goal[i : i + 1], seeds=seeds[i : i + 1] * 3 + c)
            for c in range(3)
        ]
        free = [bool(r.free[0]) for r in runs]
        if any(free):
            best = min((float(r.objective[0]), c) for c, r in enumerate(runs) if free[c])[1]
        else:
            best = int(batch.chain[i])
        assert int(batch.chain[i]) == best
        assert torch.allclose(batch.trajectory[i], runs[best].trajectory[0], atol=1e-9)
        assert bool(batch.free[i]) == any(free)


def test_restart_base_is_asked_once_per_problem_and_used_unperturbed(objective):
    start, goal = _ends()
    n = objective.waypoints
    asked = []
    detour = straight_line(start, goal, n) + 0.05

    def base(idx):  # finds nothing for problem 1 the first time it is asked
        asked.append(idx.tolist())
        return detour[idx], (idx == 0) | (len(asked) > 1)

    cfg = ChompConfig(iterations=2, max_iterations=9, restart_every=2, step=1e-12, keep_best=False)
    never = lambda traj: torch.zeros(traj.shape[0], dtype=torch.bool)  # noqa: E731
    res = Chomp(objective, cfg).plan(start, goal, verify=never, restart_base=base)
    assert asked == [[0, 1], [1]] and res.rebased.all()  # asked again at problem 1's next restart
    h = res.history["objective"]
    ev = objective.evaluate(detour, start, goal, objective.prior.linear_term(start, goal), need_grad=False)
    # a restart onto a new base starts exactly there; later restarts perturb it
    assert torch.allclose(h[2, 0], ev.value[0], rtol=1e-9) and torch.allclose(h[4, 1], ev.value[1], rtol=1e-9)
    assert not torch.isclose(h[4, 0], ev.value[0], rtol=1e-6)


def test_bad_settings():
    with pytest.raises(ValueError, match="max_iterations must be an integer >= iterations"):
        ChompConfig(iterations=10, max_iterations=5)
    with pytest.raises(ValueError, match="chains must be a positive integer"):
        ChompConfig(chains=0)
    with pytest.raises(ValueError, match="perturbation"):
        ChompConfig(perturbation=-1.0)
