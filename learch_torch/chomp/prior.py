"""The smoothness prior (Eq. 10.1-10.2) and its metric A, with banded and Cholesky solves (10.2.1).

A trajectory is ``n`` free waypoints ``xi`` (shape ``(B, n, m)``) between fixed ends ``q_0`` and ``q_{n+1}``,
evenly spaced in time over [0, 1] (dt = 1 / (n + 1)). With ``K_d`` the d-th finite-difference matrix on the
free waypoints and ``e_d`` the ends' contribution (Eq. 10.2, shown there for d = 1), the prior is

    f_prior(xi) = 1/2 sum_d w_d dt ||(K_d xi + e_d) / dt^d||^2,

a Riemann sum of the integral of squared d-th derivatives, so that weights mean the same at any resolution
(the thesis's unscaled K_d is recovered by folding dt^(1 - 2d) into w_d). It is quadratic,
``f_prior = 1/2 xi^T A xi + xi^T b + c`` per joint, with

    A = sum_d w_d dt^(1 - 2d) K_d^T K_d   (n x n, symmetric positive definite, bandwidth max d)
    b = sum_d w_d dt^(1 - 2d) K_d^T e_d,

the same A for every joint (the Kronecker factor I_m of Eq. 10.2). :class:`Metric` solves ``A^-1 g`` for all
problems and joints at once.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
import torch
from torch import Tensor, nn

__all__ = ["difference_matrices", "metric_matrix", "SmoothnessPrior", "Metric"]


def difference_matrices(n: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Unscaled finite-difference matrices of Eq. 10.2 for n free waypoints.

    The d-th differences of the padded trajectory ``(q_0, xi_1..xi_n, q_{n+1})`` have ``n + 2 - d`` rows;
    ``K`` holds the columns of the free waypoints and ``E`` those of the two ends, so that the differences are
    ``K xi + E [q_0; q_{n+1}]`` (``e_d = E [q_0; q_{n+1}]``). For d = 1, ``K`` is the (n+1) x n matrix of
    Eq. 10.2 and ``e_1 = (-q_0, 0, ..., 0, q_{n+1})``.

    Args:
        n: number of free waypoints, >= 1.
        order: derivative order d, 1 <= d <= n + 1.

    Returns:
        ``K`` of shape ``(n + 2 - d, n)`` and ``E`` of shape ``(n + 2 - d, 2)``, float64.
    """
    if n < 1 or order < 1 or order > n + 1:
        raise ValueError(f"need n >= 1 and 1 <= order <= n + 1, got n={n}, order={order}")
    D = np.eye(n + 2)
    for _ in range(order):
        D = D[1:] - D[:-1]
    return D[:, 1:-1].copy(), D[:, [0, -1]].copy()


def metric_matrix(n: int, weights: Sequence[float]) -> np.ndarray:
    """The metric ``A = sum_d w_d dt^(1-2d) K_d^T K_d`` (n x n, float64); ``weights[d-1]`` is w_d."""
    dt = 1.0 / (n + 1)
    A = np.zeros((n, n))
    for d, w in enumerate(weights, start=1):
        if w:
            K, _ = difference_matrices(n, d)
            A += w * dt ** (1 - 2 * d) * K.T @ K
    return A


def _check_weights(weights: Sequence[float]) -> tuple[float, ...]:
    weights = tuple(float(w) for w in weights)
    if not weights or any(not np.isfinite(w) or w < 0 for w in weights) or not any(w > 0 for w in weights):
        raise ValueError(f"prior weights must be finite, >= 0 and not all zero, got {weights}")
    return weights


class Metric(nn.Module):
    """A constant symmetric positive definite metric on trajectories, shared by all joints.

    Args:
        matrix: ``(n, n)`` symmetric positive definite matrix (float64 kept).
        bandwidth: number of nonzero superdiagonals (for the banded solve); found from the matrix if None.

    Attributes:
        A: the matrix buffer; ``chol`` its lower Cholesky factor.
    """

    def __init__(self, matrix: np.ndarray | Tensor, bandwidth: int | None = None):
        super().__init__()
        A = torch.as_tensor(matrix, dtype=torch.float64)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"metric must be square, got shape {tuple(A.shape)}")
        if not torch.allclose(A, A.T, rtol=1e-12, atol=1e-12 * float(A.abs().max())):
            raise ValueError("metric must be symmetric")
        L, info = torch.linalg.cholesky_ex(A)
        if int(info) != 0:
            raise ValueError("metric must be positive definite")
        if bandwidth is None:
            nz = torch.nonzero(A.abs() > 0)
            bandwidth = int((nz[:, 1] - nz[:, 0]).max())
        self.bandwidth = int(bandwidth)
        self.register_buffer("A", A)
        self.register_buffer("chol", L)
        n = A.shape[0]
        ab = np.zeros((self.bandwidth + 1, n))  # upper banded form for scipy.linalg.solveh_banded
        An = A.numpy()
        for k in range(self.bandwidth + 1):
            ab[self.bandwidth - k, k:] = np.diagonal(An, k)
        self._banded = ab
        self._cache: dict = {}

    @classmethod
    def isotropic(cls, n: int, scale: float) -> Metric:
        """``scale * I``: Euclidean descent (A = I of 10.3.2) with a step scaled like the covariant one."""
        if not scale > 0:
            raise ValueError(f"scale must be positive, got {scale}")
        return cls(np.eye(n) * scale, bandwidth=0)

    @property
    def n(self) -> int:
        """Number of free waypoints."""
        return int(self.A.shape[0])

    def _get(self, name: str, like: Tensor) -> Tensor:
        key = (name, like.dtype, like.device)
        if key not in self._cache:
            self._cache[key] = getattr(self, name).to(dtype=like.dtype, device=like.device)
        return self._cache[key]

    def _check(self, g: Tensor) -> None:
        if g.ndim < 2 or g.shape[-2] != self.n:
            raise ValueError(f"expected (..., {self.n}, m) waypoint tensor, got shape {tuple(g.shape)}")

    def matvec(self, x: Tensor) -> Tensor:
        """``A x`` for ``x`` of shape ``(..., n, m)``."""
        self._check(x)
        return self._get("A", x) @ x

    def solve(self, g: Tensor, method: str = "cholesky") -> Tensor:
        """``A^-1 g`` for ``g`` of shape ``(..., n, m)``: the covariant direction of 10.2.1.

        Args:
            g: Euclidean gradients, any leading batch dimensions.
            method: ``"cholesky"`` (torch ``cholesky_solve`` with the stored factor; any device),
                ``"banded"`` (``scipy.linalg.solveh_banded``; CPU, O(n) per column) or ``"dense"`` (an explicit
                inverse, for checks).

        Returns:
            Tensor shaped like ``g``.
        """
        self._check(g)
        if method == "cholesky":
            L = self._get("chol", g)
            cols = g.movedim(-2, 0).reshape(self.n, -1)  # (n, B*m): one solve with many right-hand sides
            x = torch.cholesky_solve(cols, L)
            return x.reshape(self.n, *g.shape[:-2], g.shape[-1]).movedim(0, -2)
        if method == "banded":
            cols = g.detach().movedim(-2, 0).reshape(self.n, -1).cpu().double().numpy()
            x = scipy.linalg.solveh_banded(self._banded, cols, check_finite=False)
            x = torch.from_numpy(x).reshape(self.n, *g.shape[:-2], g.shape[-1]).movedim(0, -2)
            return x.to(dtype=g.dtype, device=g.device)
        if method == "dense":
            return torch.linalg.inv(self._get("A", g)) @ g
        raise ValueError(f"method must be 'cholesky', 'banded' or 'dense', got {method!r}")

    def sample(self, z: Tensor) -> Tensor:
        """Map standard normal ``z`` ``(..., n, m)`` to ``N(0, A^-1)`` samples: ``L^-T z`` with ``A = L L^T``."""
        self._check(z)
        L = self._get("chol", z)
        return torch.linalg.solve_triangular(L.mT, z, upper=True)

    def energy(self, u: Tensor) -> Tensor:
        """Kinetic energy ``1/2 <u, u>_A = 1/2 sum_j u_j^T A u_j`` per problem, ``(..., n, m) -> (...)``."""
        return 0.5 * (u * self.matvec(u)).sum(dim=(-2, -1))


class SmoothnessPrior(nn.Module):
    """The prior of Eq. 10.1 over n free waypoints.

    Args:
        waypoints: number of free waypoints n.
        weights: ``weights[d-1]`` is w_d, the weight of the squared d-th derivative (velocity, acceleration, ...).

    Attributes:
        metric: the :class:`Metric` of ``A``.
        dt: time step ``1 / (n + 1)``.
    """

    def __init__(self, waypoints: int, weights: Sequence[float] = (1.0, 0.0)):
        super().__init__()
        if int(waypoints) != waypoints or waypoints < 2:
            raise ValueError(f"waypoints must be an integer >= 2, got {waypoints}")
        self.n = int(waypoints)
        self.weights = _check_weights(weights)
        if len(self.weights) > self.n + 1:
            raise ValueError(f"{len(self.weights)} derivative orders need more than {self.n} waypoints")
        self.dt = 1.0 / (self.n + 1)
        self.metric = Metric(metric_matrix(self.n, self.weights), bandwidth=len(self.weights))
        BE = np.zeros((self.n, 2))
        for d, w in enumerate(self.weights, start=1):
            if w:
                K, E = difference_matrices(self.n, d)
                BE += w * self.dt ** (1 - 2 * d) * K.T @ E
        self.register_buffer("ends_matrix", torch.tensor(BE))  # (n, 2): b = ends_matrix @ [q_0; q_{n+1}]

    def linear_term(self, start: Tensor, goal: Tensor) -> Tensor:
        """``b`` of the quadratic form for ends ``(B, m)``: ``(B, n, m)``."""
        BE = self.ends_matrix.to(dtype=start.dtype, device=start.device)
        return BE[:, :1] * start.unsqueeze(-2) + BE[:, 1:] * goal.unsqueeze(-2)

    def value(self, xi: Tensor, start: Tensor, goal: Tensor) -> Tensor:
        """``f_prior`` per problem, from finite differences of the padded trajectory.

        Args:
            xi: ``(B, n, m)`` free waypoints; start, goal: ``(B, m)``.

        Returns:
            ``(B,)``.
        """
        q = torch.cat([start.unsqueeze(-2), xi, goal.unsqueeze(-2)], dim=-2)
        total = torch.zeros(xi.shape[:-2], dtype=xi.dtype, device=xi.device)
        for d, w in enumerate(self.weights, start=1):
            if w:
                diff = torch.diff(q, n=d, dim=-2) / self.dt**d
                total = total + 0.5 * w * self.dt * (diff**2).sum(dim=(-2, -1))
        return total

    def gradient(self, xi: Tensor, b: Tensor) -> Tensor:
        """``A xi + b``, the Euclidean gradient of the prior; ``b`` from :meth:`linear_term`."""
        return self.metric.matvec(xi) + b
