"""The smoothness prior and its metric: K_d (Eq. 10.2), A against finite differences, Fig. 10.2, the solves."""

import numpy as np
import pytest
import torch

from learch_torch.chomp import Metric, SmoothnessPrior, difference_matrices

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def prior_value_numpy(xi: np.ndarray, q0: np.ndarray, q1: np.ndarray, weights) -> float:
    """f_prior written out from its definition: sum_d w_d dt / 2 sum ||d-th difference / dt^d||^2."""
    n = xi.shape[0]
    dt = 1.0 / (n + 1)
    q = np.vstack([q0, xi, q1])
    return sum(
        0.5 * w * dt * np.sum((np.diff(q, n=d, axis=0) / dt**d) ** 2) for d, w in enumerate(weights, 1)
    )


def test_k1_and_e1_are_eq_10_2():
    K, E = difference_matrices(4, 1)
    expect = np.array([[1, 0, 0, 0], [-1, 1, 0, 0], [0, -1, 1, 0], [0, 0, -1, 1], [0, 0, 0, -1]], float)
    np.testing.assert_array_equal(K, expect)
    np.testing.assert_array_equal(
        E, [[-1, 0], [0, 0], [0, 0], [0, 0], [0, 1]]
    )  # e_1 = (-q0, 0, .., 0, q_{n+1})
    K2, _ = difference_matrices(4, 2)
    np.testing.assert_array_equal(K2[1], [1, -2, 1, 0])


@pytest.mark.parametrize("weights", [(1.0, 0.0), (0.0, 1.0), (0.5, 2.0)])
def test_metric_equals_finite_difference_hessian(weights):
    n, m = 7, 1
    prior = SmoothnessPrior(n, weights)
    rng = np.random.default_rng(0)
    q0, q1 = rng.normal(size=m), rng.normal(size=m)
    base = rng.normal(size=(n, m))
    h = 1e-3
    H = np.zeros((n, n))

    def f(x):
        return prior_value_numpy(x, q0, q1, weights)

    for i in range(n):
        for j in range(n):
            ei, ej = np.zeros((n, m)), np.zeros((n, m))
            ei[i], ej[j] = h, h
            H[i, j] = (f(base + ei + ej) - f(base + ei - ej) - f(base - ei + ej) + f(base - ei - ej)) / (
                4 * h * h
            )
    np.testing.assert_allclose(prior.metric.A.numpy(), H, rtol=1e-6, atol=1e-6 * np.abs(H).max())
    # value and gradient A xi + b agree with the definition and with autograd
    xi = torch.tensor(base).unsqueeze(0)
    s, g = torch.tensor(q0).unsqueeze(0), torch.tensor(q1).unsqueeze(0)
    assert abs(float(prior.value(xi, s, g)) - f(base)) < 1e-9 * max(1.0, f(base))
    x = xi.clone().requires_grad_(True)
    (auto,) = torch.autograd.grad(prior.value(x, s, g).sum(), x)
    assert torch.allclose(prior.gradient(xi, prior.linear_term(s, g)), auto, atol=1e-9)


def test_rows_of_inverse_have_zero_acceleration_except_at_their_index():
    """Fig. 10.2: with d = 1, row i of A^-1 has zero acceleration everywhere but at i."""
    n = 12
    prior = SmoothnessPrior(n, (1.0,))
    Ainv = torch.linalg.inv(prior.metric.A).numpy()
    for i in range(n):
        row = np.concatenate([[0.0], Ainv[i], [0.0]])  # the fixed ends do not move
        acc = row[2:] - 2 * row[1:-1] + row[:-2]
        others = np.delete(acc, i)
        np.testing.assert_allclose(others, 0.0, atol=1e-12)
        assert acc[i] < -1e-3  # a kink, pointing down, at its own index
        assert (Ainv[i] > 0).all()  # a tent: the update spreads over the whole trajectory


@pytest.mark.parametrize("weights", [(1.0,), (1.0, 0.3), (0.0, 1.0)])
def test_banded_and_cholesky_solves_equal_dense_inverse(weights):
    n, m, B = 30, 7, 5
    metric = SmoothnessPrior(n, weights).metric
    assert metric.bandwidth == len(weights)
    g = torch.randn(B, n, m, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    dense = torch.linalg.inv(metric.A) @ g
    for method in ("cholesky", "banded", "dense"):
        x = metric.solve(g, method=method)
        assert x.shape == g.shape and x.dtype == g.dtype
        assert torch.allclose(x, dense, rtol=1e-9, atol=1e-12 * float(dense.abs().max()))
    x32 = metric.solve(g.float())
    assert x32.dtype == torch.float32 and torch.allclose(
        x32.double(), dense, rtol=1e-3, atol=1e-4 * float(dense.abs().max())
    )
    # more leading dimensions
    assert torch.allclose(metric.solve(g.view(5, 1, n, m)).view(B, n, m), dense)


def test_samples_have_covariance_inverse_metric():
    metric = SmoothnessPrior(9, (1.0, 0.5)).metric
    S = metric.sample(torch.eye(9, dtype=torch.float64))  # columns are L^-T e_i
    assert torch.allclose(S @ S.T, torch.linalg.inv(metric.A), atol=1e-12)
    u = torch.randn(3, 9, 2, dtype=torch.float64)
    assert torch.allclose(metric.energy(u), 0.5 * torch.einsum("bij,ik,bkj->b", u, metric.A, u))


def test_bad_input():
    with pytest.raises(ValueError, match="symmetric"):
        Metric(np.array([[2.0, 1.0], [0.0, 2.0]]))
    with pytest.raises(ValueError, match="positive definite"):
        Metric(np.array([[1.0, 2.0], [2.0, 1.0]]))
    with pytest.raises(ValueError, match="weights"):
        SmoothnessPrior(5, (0.0, 0.0))
    with pytest.raises(ValueError, match="waypoints"):
        SmoothnessPrior(1)
    metric = SmoothnessPrior(5).metric
    with pytest.raises(ValueError, match="method"):
        metric.solve(torch.zeros(1, 5, 2), method="magic")
    with pytest.raises(ValueError, match="waypoint tensor"):
        metric.solve(torch.zeros(1, 4, 2))
