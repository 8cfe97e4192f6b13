"""The potential (Fig. 10.3), the discretised functional (10.2.6), Eq. 10.9 and the heuristic (10.3.1)."""

import numpy as np
import pytest
import torch
from chomp_problems import BLOCK, SLAB, distance_field

from learch_torch.chomp import ArmRobot, ChompObjective, Scene, SmoothnessPrior, straight_line
from learch_torch.chomp.obstacle import first_collision_mask, functional_forces
from learch_torch.chomp.potential import smooth_potential

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def world():
    robot = ArmRobot.from_urdf()
    field = distance_field(Scene((BLOCK, SLAB)), 48)
    start = torch.tensor([[0.3, 0.6, 0.2, 1.6, -0.4, 0.2, 0.0]], dtype=torch.float64)
    goal = torch.tensor([[-0.8, 1.0, -0.3, 1.2, 0.5, -0.3, 0.4]], dtype=torch.float64)
    return robot, field, start, goal


def test_potential_matches_fig_10_3():
    eps = 0.2
    d = torch.linspace(-0.5, 0.5, 2001, dtype=torch.float64)
    c, dc = smooth_potential(d, eps)
    expect = np.where(d < 0, -d + eps / 2, np.where(d <= eps, (d - eps) ** 2 / (2 * eps), 0.0))
    np.testing.assert_allclose(c.numpy(), expect, atol=1e-15)
    fd = (smooth_potential(d + 1e-7, eps)[0] - smooth_potential(d - 1e-7, eps)[0]) / 2e-7
    np.testing.assert_allclose(dc.numpy(), fd.numpy(), atol=1e-6)  # continuously differentiable
    assert float(smooth_potential(torch.tensor(0.0), eps)[0]) == pytest.approx(eps / 2)
    with pytest.raises(ValueError):
        smooth_potential(d, 0.0)


def test_heuristic_drops_terms_after_the_first_collision():
    clearance = torch.tensor([[0.3, 0.1, -0.2, 0.5, -0.1, 0.2], [0.3, 0.2, 0.1, 0.4, 0.5, 0.6]])
    mask = first_collision_mask(clearance)
    assert mask.tolist() == [[1, 1, 1, 0, 0, 0], [1, 1, 1, 1, 1, 1]]


@pytest.mark.parametrize("heuristic", [False, True])
def test_discrete_gradient_matches_finite_differences(world, heuristic):
    robot, field, start, goal = world
    n = 12
    prior = SmoothnessPrior(n, (1.0, 0.1))
    obj = ChompObjective(
        robot, field, prior, obstacle_weight=3.0, epsilon=0.2, gradient="discrete", heuristic=heuristic
    )
    xi = straight_line(start, goal, n) + 0.05 * torch.sin(torch.arange(n * 7, dtype=torch.float64)).view(
        1, n, 7
    )
    b = prior.linear_term(start, goal)
    ev = obj.evaluate(xi, start, goal, b)
    assert float(ev.obstacle) > 0.05 and float(ev.clearance) < 0  # the straight line passes through the block
    h = 1e-6
    rng = np.random.default_rng(0)
    for t, j in zip(rng.integers(0, n, 12), rng.integers(0, 7, 12), strict=True):
        e = torch.zeros_like(xi)
        e[0, t, j] = h
        up = obj.evaluate(xi + e, start, goal, b, need_grad=False).value
        down = obj.evaluate(xi - e, start, goal, b, need_grad=False).value
        fd = float((up - down) / (2 * h))
        assert float(ev.grad[0, t, j]) == pytest.approx(fd, rel=1e-5, abs=1e-7)


def test_functional_gradient_converges_to_the_discrete_gradient(world):
    """Fig. 10.4: Eq. 10.9 with finite differences approaches the gradient of the discretisation."""
    robot, field, start, goal = world
    cos = []
    for n in (20, 80, 320):
        prior = SmoothnessPrior(n, (1.0,))
        xi = straight_line(start, goal, n)
        b = prior.linear_term(start, goal)
        grads = []
        for kind in ("discrete", "functional"):
            obj = ChompObjective(robot, field, prior, gradient=kind, heuristic=False, speed_floor=1e-6)
            grads.append(obj.evaluate(xi, start, goal, b).grad - prior.gradient(xi, b))
        g1, g2 = grads
        cos.append(float((g1 * g2).sum() / (g1.norm() * g2.norm())))
    assert cos[-1] > 0.995
    assert cos[0] < cos[-1]


def test_functional_forces_are_orthogonal_to_motion_and_exact_on_a_straight_path():
    T, P, dt = 7, 3, 0.1
    t = torch.arange(T, dtype=torch.float64) * dt
    direction = torch.tensor([0.6, 0.0, 0.8], dtype=torch.float64)
    pts = (t.view(T, 1, 1) * direction.view(1, 1, 3) * 2.0).expand(T, P, 3)  # constant speed 2, no curvature
    pts = pts + torch.tensor([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], dtype=torch.float64)
    x = pts.permute(2, 0, 1).unsqueeze(1)  # (3, 1, T, P)
    cost = torch.rand(1, T, P, dtype=torch.float64)
    grad = torch.randn(3, 1, T, P, dtype=torch.float64)
    f = functional_forces(x, cost, grad, dt)
    assert f.shape == (3, 1, T - 2, P)
    perp = grad[:, :, 1:-1] - direction.view(3, 1, 1, 1) * (
        direction.view(3, 1, 1, 1) * grad[:, :, 1:-1]
    ).sum(0)
    assert torch.allclose(f, dt * 2.0 * perp, atol=1e-12)  # ||x'|| (I - xh xh^T) grad c, kappa = 0
    # on a curved path the vectors stay orthogonal to the direction of motion
    curved = x + 0.3 * torch.sin(3 * t).view(1, 1, T, 1) * torch.tensor([0.0, 1.0, 0.0]).view(3, 1, 1, 1)
    f = functional_forces(curved, cost, grad, dt)
    vel = curved[:, :, 2:] - curved[:, :, :-2]
    assert (f * vel).sum(0).abs().max() < 1e-12
