"""Leapfrog with the metric as mass (10.2.3) and per-problem noise streams."""

import pytest
import torch
from chomp_problems import BLOCK, distance_field

from learch_torch.chomp import (
    ArmRobot,
    ChompObjective,
    Scene,
    SmoothnessPrior,
    counter_normal,
    leapfrog,
    straight_line,
)

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


class SphereField(torch.nn.Module):
    """A smooth distance field (one ball), so that the energy is smooth and leapfrog's error is O(step^2)."""

    def __init__(self, center, radius):
        super().__init__()
        self.center, self.radius = torch.tensor(center, dtype=torch.float64), radius

    def sample(self, points):
        rel = points - self.center.to(points).view(3, *([1] * (points.ndim - 1)))
        r = torch.linalg.vector_norm(rel, dim=0)
        return r - self.radius, rel / r


def _problem(smooth=True):
    robot = ArmRobot.from_urdf()
    if smooth:
        field = SphereField((0.5, 0.0, 0.6), 0.25)
    else:
        field = distance_field(Scene((BLOCK,)), 40)
    prior = SmoothnessPrior(10, (1.0, 0.2))
    obj = ChompObjective(
        robot, field, prior, obstacle_weight=5.0, epsilon=0.3, gradient="discrete", heuristic=False
    )
    start = torch.tensor(
        [[0.3, 0.6, 0.2, 1.6, -0.4, 0.2, 0.0], [0.0, 0.3, 0.0, 1.0, 0.0, 0.0, 0.0]], dtype=torch.float64
    )
    goal = torch.tensor(
        [[-0.8, 1.0, -0.3, 1.2, 0.5, -0.3, 0.4], [0.6, 0.9, 0.2, 1.4, 0.3, 0.2, 0.1]], dtype=torch.float64
    )
    return obj, start, goal


def test_leapfrog_nearly_conserves_the_hamiltonian():
    obj, start, goal = _problem(smooth=True)
    metric = obj.prior.metric
    b = obj.prior.linear_term(start, goal)
    x0 = straight_line(start, goal, obj.waypoints)
    u0 = 0.5 * metric.sample(
        torch.randn(x0.shape, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    )

    def energy(x):
        return obj.evaluate(x, start, goal, b, need_grad=False).value

    def grad(x):
        return metric.solve(obj.evaluate(x, start, goal, b).grad)

    def hamiltonian(x, u):
        return energy(x) + metric.energy(u)

    h0 = hamiltonian(x0, u0)
    errors = []
    for step, steps in ((0.02, 20), (0.01, 40)):
        x, u = leapfrog(x0, u0, grad, step, steps)
        errors.append((hamiltonian(x, u) - h0).abs())
        assert (x - x0).abs().max() > 1e-3  # it moved
    assert (errors[1] < 1e-3 * h0).all()
    assert (errors[1] < 0.5 * errors[0] + 1e-12).all()  # second order: about 4x smaller at half the step
    # with the voxel field (kinks at voxel faces) energy is still kept to a small fraction
    obj, start, goal = _problem(smooth=False)
    b = obj.prior.linear_term(start, goal)
    x, u = leapfrog(x0, u0, grad, 0.01, 40)
    assert ((hamiltonian(x, u) - hamiltonian(x0, u0)).abs() < 1e-4 * hamiltonian(x0, u0)).all()
    # time reversibility: back with the velocity negated returns to the start
    x, u = leapfrog(x0, u0, grad, 0.02, 10)
    xb, ub = leapfrog(x, -u, grad, 0.02, 10)
    assert torch.allclose(xb, x0, atol=1e-9) and torch.allclose(-ub, u0, atol=1e-9)


def test_counter_noise_is_per_problem_and_standard_normal():
    seeds = torch.tensor([3, 17, 99, 5])
    z = counter_normal(seeds, 7, (40, 7), torch.float64)
    for i in range(4):
        assert torch.equal(counter_normal(seeds[i : i + 1], 7, (40, 7), torch.float64)[0], z[i])
    assert not torch.equal(counter_normal(seeds, 8, (40, 7), torch.float64), z)
    big = counter_normal(torch.arange(200), 0, (50, 10), torch.float64)
    assert abs(float(big.mean())) < 0.01 and abs(float(big.std()) - 1) < 0.01
    assert counter_normal(seeds, 0, (3,), torch.float32).dtype == torch.float32
