"""The obstacle functional (10.2.5), its discretisation (10.2.6) and the collision heuristic (10.3.1).

Body points ``x_u(q_t)`` of a whole trajectory (ends included) are held coordinates first, ``(3, B, T, P)``
with ``T = n + 2`` (each coordinate a contiguous block, which keeps the many small vector operations fast);
``c`` ``(B, T, P)`` is the potential of each point's clearance ``d(x) - r_u``.

Discretised functional (10.2.6), workspace arc length weighting the cost::

    f_obs(xi) = sum_{t=0}^{n} sum_u 1/2 (c(x_u(q_{t+1})) + c(x_u(q_t))) ||x_u(q_{t+1}) - x_u(q_t)||

Functional gradient (Eq. 10.9), at each free waypoint, with x' and x'' by central differences::

    grad f_obs = sum_u J_u^T ||x'|| [ (I - xh' xh'^T) grad c - c kappa ],
    kappa = (I - xh' xh'^T) x'' / ||x'||^2,   xh' = x' / ||x'||

(times dt, so that it approximates the Euclidean gradient of the discretisation, Fig. 10.4).
The workspace vectors in brackets are formed here; ``J_u^T`` is applied by
:meth:`learch_torch.chomp.robot.ArmRobot.points_vjp_planar`.
"""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["first_collision_mask", "obstacle_value", "functional_forces"]


def first_collision_mask(clearance: Tensor) -> Tensor:
    """Collision heuristic of 10.3.1: keep the terms up to and including the first colliding point.

    Points are ordered from the base out along the last axis; every term after the first point in collision
    (clearance < 0) is dropped, the indicator ``I(min_{j<i} d(x_j) >= 0)`` of the thesis.

    Args:
        clearance: ``(..., P)`` clearances.

    Returns:
        ``(..., P)`` float mask (1 = keep) in the clearance's dtype.
    """
    hit = (clearance < 0).to(torch.int32)
    before = hit.cumsum(-1) - hit  # collisions strictly before each point
    return (before == 0).to(clearance.dtype)


def _norm(v: Tensor) -> Tensor:
    """Length over the leading coordinate axis; its gradient is 0, not NaN, at zero (a point at rest)."""
    s = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    pos = s > 0
    return torch.where(pos, torch.sqrt(torch.where(pos, s, torch.ones_like(s))), torch.zeros_like(s))


def obstacle_value(points: Tensor, cost: Tensor) -> Tensor:
    """The discretised functional of 10.2.6 per problem.

    Args:
        points: ``(3, B, T, P)`` body points along the whole trajectory.
        cost: ``(B, T, P)`` potential at those points (heuristic mask applied).

    Returns:
        ``(B,)``.
    """
    seg = _norm(points[:, :, 1:] - points[:, :, :-1])  # (B, T-1, P)
    return (0.5 * (cost[:, 1:] + cost[:, :-1]) * seg).sum(dim=(-2, -1))


def functional_forces(
    points: Tensor, cost: Tensor, cost_grad: Tensor, dt: float, speed_floor: float = 1e-3
) -> Tensor:
    """Workspace vectors of the functional gradient (Eq. 10.9) at the free waypoints, times dt.

    By linearity the bracket is one projection: ``(I - xh xh^T)(||x'|| grad c - c x'' / ||x'||)``.

    Args:
        points: ``(3, B, T, P)`` body points along the whole trajectory (ends included).
        cost: ``(B, T, P)`` potential c at the points.
        cost_grad: ``(3, B, T, P)`` workspace gradient of c.
        dt: time step between waypoints.
        speed_floor: workspace speed below which ``||x'||`` is floored in the divisions (a point at rest has no
            direction of motion and its curvature term would divide by zero).

    Returns:
        ``(3, B, T-2, P)``: ``dt ||x'|| [(I - xh xh^T) grad c - c kappa]`` at the free waypoints.
    """
    step = points[:, :, 1:] - points[:, :, :-1]  # (3, B, T-1, P)
    xp = (step[:, :, 1:] + step[:, :, :-1]) / (2.0 * dt)  # x'
    xpp = (step[:, :, 1:] - step[:, :, :-1]) / (dt * dt)  # x''
    speed = _norm(xp)  # (B, n, P)
    safe = speed.clamp(min=speed_floor)
    xh = xp / safe
    v = speed * cost_grad[:, :, 1:-1] - (cost[:, 1:-1] * speed / (safe * safe)) * xpp
    return dt * (v - xh * (xh * v).sum(0))
