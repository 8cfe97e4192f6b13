"""CHOMP's optional extra workspace potential (the learned cost field of task=arm).

- the discrete gradient of the objective with an extra potential equals central finite differences of its
  value (float64), for a smooth analytic potential and for a trilinear voxel field, one field per problem;
- the functional gradient (Eq. 10.9) of the extra term points the same way as the exact one;
- without the extra field the optimiser is bit-identical to a run that never heard of it, and an all-zero
  field changes nothing but the (zero) extra value;
- the voxel field's analytic workspace gradient equals autograd's.
"""

import pytest
import torch

from learch_torch.chomp import (
    ArmRobot,
    Box,
    Chomp,
    ChompConfig,
    ChompObjective,
    Scene,
    SignedDistanceField,
    SmoothnessPrior,
    VoxelGrid,
    WorkspaceCost,
    straight_line,
)
from learch_torch.tasks.arm.field import CostGrid, VoxelCostField

pytestmark = pytest.mark.usefixtures("one_torch_thread")

SCENE = Scene((Box("block", (0.55, 0.0, 0.55), (0.3, 0.6, 0.3)),))
START = [[-0.46, 0.2, -0.71, 0.55, -2.22, -0.28, 0.44], [0.21, 0.58, -1.67, 0.86, -0.81, -0.87, -1.21]]
GOAL = [[1.1, 1.03, -0.43, 1.71, 0.19, -0.46, -1.42], [1.06, 0.93, 0.22, 1.84, -0.49, -0.3, 0.9]]


class Bumps:
    """An analytic potential per problem: ``a_k exp(-||x - c_k||^2 / s^2)``."""

    def __init__(self, centers, heights, width=0.3):
        self.c = torch.tensor(centers, dtype=torch.float64)  # (K, 3)
        self.a = torch.tensor(heights, dtype=torch.float64)
        self.s = width

    def __call__(self, points, rows):
        c = self.c[rows].T.reshape(3, -1, *([1] * (points.ndim - 2))).to(points.dtype)
        a = self.a[rows].reshape(-1, *([1] * (points.ndim - 2))).to(points.dtype)
        diff = points - c
        v = a * torch.exp(-(diff * diff).sum(0) / self.s**2)
        return v, -2.0 * diff / self.s**2 * v


@pytest.fixture(scope="module")
def world():
    robot = ArmRobot.from_urdf()
    field = SignedDistanceField.from_scene(
        SCENE, VoxelGrid(lower=(-1.2, -1.2, -0.9), size=2.4, resolution=30)
    )
    return robot, field


def _setup(world, gradient, n=6):
    robot, field = world
    obj = ChompObjective(robot, field, SmoothnessPrior(n), obstacle_weight=5.0, gradient=gradient).double()
    s, g = torch.tensor(START, dtype=torch.float64), torch.tensor(GOAL, dtype=torch.float64)
    gen = torch.Generator().manual_seed(0)
    xi = straight_line(s, g, n) + 0.1 * torch.randn(2, n, 7, generator=gen, dtype=torch.float64)
    return obj, s, g, xi, obj.prior.linear_term(s, g)


def _voxel_field():
    grid = CostGrid(lower=(-1.0, -1.0, -0.6), upper=(1.2, 1.0, 1.4), voxel=0.25)
    gen = torch.Generator().manual_seed(1)
    values = 0.2 + torch.rand(2, grid.size, generator=gen, dtype=torch.float64)
    return VoxelCostField(values, grid, weight=0.7)


@pytest.mark.parametrize("kind", ["bumps", "voxels"])
def test_discrete_gradient_matches_finite_differences(world, kind):
    obj, s, g, xi, b = _setup(world, "discrete")
    extra = Bumps([[0.4, 0.1, 0.6], [0.2, -0.3, 0.8]], [2.0, 3.0]) if kind == "bumps" else _voxel_field()
    assert isinstance(extra, WorkspaceCost)
    rows = torch.tensor([1, 0])  # the problems read each other's fields: the row index must be honoured
    ev = obj.evaluate(xi, s, g, b, extra=extra, rows=rows)
    base = obj.evaluate(xi, s, g, b)
    assert torch.allclose(ev.value - base.value, ev.extra)
    h = 1e-6
    fd = torch.zeros_like(xi)
    for i in range(xi.shape[1]):
        for j in range(7):
            e = torch.zeros_like(xi)
            e[:, i, j] = h
            up = obj.evaluate(xi + e, s, g, b, need_grad=False, extra=extra, rows=rows).value
            dn = obj.evaluate(xi - e, s, g, b, need_grad=False, extra=extra, rows=rows).value
            fd[:, i, j] = (up - dn) / (2 * h)
    assert torch.allclose(ev.grad, fd, rtol=1e-4, atol=1e-5), (ev.grad - fd).abs().max()


def test_functional_gradient_of_the_extra_term_converges_to_the_exact_one(world):
    """Fig. 10.4 for the extra term: Eq. 10.9 approaches the gradient of the discretisation as n grows."""
    robot, field = world
    s, g = torch.tensor(START, dtype=torch.float64), torch.tensor(GOAL, dtype=torch.float64)
    extra = Bumps([[0.4, 0.1, 0.6], [0.2, -0.3, 0.8]], [2.0, 3.0])
    cos = []
    for n in (20, 160):
        prior = SmoothnessPrior(n)
        xi, b = straight_line(s, g, n), prior.linear_term(s, g)
        grads = []
        for kind in ("discrete", "functional"):
            obj = ChompObjective(robot, field, prior, gradient=kind, speed_floor=1e-6).double()
            grads.append(obj.evaluate(xi, s, g, b, extra=extra).grad - obj.evaluate(xi, s, g, b).grad)
        g1, g2 = grads
        cos.append(float((g1 * g2).sum() / (g1.norm() * g2.norm())))
    assert cos[-1] > 0.99 and cos[0] < cos[-1], cos


def test_without_the_field_chomp_is_unchanged(world):
    robot, field = world
    obj = ChompObjective(robot, field, SmoothnessPrior(8), obstacle_weight=5.0)
    s, g = torch.tensor(START), torch.tensor(GOAL)
    cfg = ChompConfig(iterations=30, restart_every=0)
    a = Chomp(obj, cfg).plan(s, g)
    b = Chomp(obj, cfg).plan(s, g, extra=None)
    assert torch.equal(a.trajectory, b.trajectory) and torch.equal(a.objective, b.objective)
    zero = VoxelCostField(torch.zeros(2, _voxel_field().size), _voxel_field().grid)
    c = Chomp(obj, cfg).plan(s, g, extra=zero)
    assert torch.allclose(a.trajectory, c.trajectory, atol=1e-6)
    # a real field moves the trajectory
    d = Chomp(obj, cfg).plan(s, g, extra=Bumps([[0.4, 0.1, 0.6]] * 2, [30.0, 30.0]))
    assert (d.trajectory - a.trajectory).abs().max() > 1e-3


def test_voxel_field_gradient_equals_autograd():
    field = _voxel_field()
    gen = torch.Generator().manual_seed(2)
    pts = (torch.rand(3, 2, 5, 4, generator=gen, dtype=torch.float64) * 2.6 - 1.2).requires_grad_(True)
    rows = torch.tensor([0, 1])
    c, grad = field(pts, rows)
    (auto,) = torch.autograd.grad(c.sum(), pts)
    assert torch.allclose(grad, auto, atol=1e-12)
