"""Hamiltonian Monte Carlo pieces with a constant metric (thesis 10.2.3).

With the metric A as mass, and u the velocity, the Hamiltonian is ``H(x, u) = E(x) + 1/2 u^T A u`` and its
dynamics are ``dx/dt = u``, ``du/dt = -A^-1 grad E(x)``: the covariant gradient drives the velocity
(``g_c = A^-1 g_e``), and the kinetic energy is the one of the thesis, ``K(u) = 1/2 <u, u>_A``. Velocities
are drawn from ``p(u) ~ exp(-K(u) / T)``, i.e. ``u ~ N(0, T A^-1)``. Leapfrog (Eq. 10.8) in these
variables::

    u_{t+e/2} = u_t - e/2 A^-1 grad E(x_t)
    x_{t+e}   = x_t + e u_{t+e/2}
    u_{t+e}   = u_{t+e/2} - e/2 A^-1 grad E(x_{t+e})
"""

from __future__ import annotations

from collections.abc import Callable

from torch import Tensor

__all__ = ["kick", "drift", "leapfrog"]


def kick(u: Tensor, covariant_grad: Tensor, step: float) -> Tensor:
    """Velocity half step: ``u - step/2 * A^-1 grad E`` (``covariant_grad`` is ``A^-1 grad E``)."""
    return u - 0.5 * step * covariant_grad


def drift(x: Tensor, u: Tensor, step: float) -> Tensor:
    """Position step: ``x + step * u``."""
    return x + step * u


def leapfrog(
    x: Tensor, u: Tensor, covariant_grad: Callable[[Tensor], Tensor], step: float, steps: int
) -> tuple[Tensor, Tensor]:
    """``steps`` leapfrog steps of Eq. 10.8, merging the adjacent half kicks (one gradient per step).

    Args:
        x: positions ``(B, n, m)``.
        u: velocities ``(B, n, m)``.
        covariant_grad: ``x -> A^-1 grad E(x)``.
        step: step size e.
        steps: number of steps.

    Returns:
        ``(x, u)`` after the steps.
    """
    g = covariant_grad(x)
    for _ in range(steps):
        u = kick(u, g, step)
        x = drift(x, u, step)
        g = covariant_grad(x)
        u = kick(u, g, step)
    return x, u
