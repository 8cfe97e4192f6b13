"""Smooth joint-limit projection (Algorithm 17)."""

import pytest
import torch

from learch_torch.chomp import SmoothnessPrior, smooth_project

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_projection_removes_violations_along_smooth_directions():
    n, m = 40, 3
    prior = SmoothnessPrior(n, (1.0,))
    metric = prior.metric
    t = torch.linspace(0, 1, n + 2, dtype=torch.float64)[1:-1]
    xi = torch.stack(
        [1.4 * torch.sin(torch.pi * t), 0.5 * t, -1.3 * torch.sin(2 * torch.pi * t)], -1
    ).unsqueeze(0)
    lower = torch.tensor([-1.0, -1.0, -1.0], dtype=torch.float64)
    upper = torch.tensor([1.0, 1.0, 1.0], dtype=torch.float64)
    out = smooth_project(xi, lower, upper, metric.solve)
    assert (out >= lower - 1e-12).all() and (out <= upper + 1e-12).all()
    assert torch.equal(out[..., 1], xi[..., 1])  # a joint within its limits is left alone
    clamped = torch.minimum(torch.maximum(xi, lower), upper)
    ends = torch.zeros(1, 1, m, dtype=torch.float64)

    def acc(x):
        q = torch.cat([ends, x, ends], 1)
        return (q[:, 2:] - 2 * q[:, 1:-1] + q[:, :-2]).abs().amax(1)

    # the L1 projection makes kinks at the limit; the smooth projection keeps the curve as smooth as it was
    for j in (0, 2):
        assert acc(out)[0, j] < 0.5 * acc(clamped)[0, j]
        assert acc(out)[0, j] < 1.5 * acc(xi)[0, j]
        # Algorithm 17: the change is the L1 update v smoothed by A^-1 and scaled, so A (out - xi) = alpha v,
        # zero wherever the clamp would not have moved the trajectory
        v = (clamped - xi)[0, :, j]
        a_delta = metric.matvec(out - xi)[0, :, j]
        alpha = float((a_delta * v).sum() / (v * v).sum())
        assert alpha > 0
        assert torch.allclose(a_delta, alpha * v, atol=1e-10)
    # the trajectory touches the limit rather than staying on it (Fig. 10.5)
    on_limit = (out[0, :, 0] - upper[0]).abs() < 1e-6
    assert 1 <= int(on_limit.sum()) <= 2


def test_without_metric_it_is_the_clamp_and_it_handles_batches():
    xi = torch.randn(4, 10, 7, generator=torch.Generator().manual_seed(0)) * 3
    lo, hi = -torch.ones(7), torch.ones(7)
    assert torch.equal(smooth_project(xi, lo, hi, None), xi.clamp(-1, 1))
    metric = SmoothnessPrior(10, (1.0, 0.5)).metric
    batch = smooth_project(xi, lo, hi, metric.solve)
    for b in range(4):
        assert torch.allclose(
            smooth_project(xi[b : b + 1], lo, hi, metric.solve), batch[b : b + 1], atol=1e-6
        )
    assert ((batch >= -1) & (batch <= 1)).all()
