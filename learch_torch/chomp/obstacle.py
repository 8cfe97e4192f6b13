"""The obstacle functional (10.2.5), its discretisation (10.2.6) and the collision heuristic (10.3.1).

Body points ``x_u(q_t)`` of a whole trajectory (ends included) have shape ``(B, T, P, 3)`` with
``T = n + 2``; ``c`` is the potential of each point's clearance ``d(x) - r_u``.

Discretised functional (10.2.6), workspace arc length weighting the cost::

    f_obs(xi) = sum_{t=0}^{n} sum_u 1/2 (c(x_u(q_{t+1})) + c(x_u(q_t))) ||x_u(q_{t+1}) - x_u(q_t)||

Functional gradient (Eq. 10.9), at each free waypoint, with x' and x'' by central differences::

    grad f_obs = sum_u J_u^T ||x'|| [ (I - xh' xh'^T) grad c - c kappa ],
    kappa = (I - xh' xh'^T) x'' / ||x'||^2,   xh' = x' / ||x'||

(times dt, so that it approximates the Euclidean gradient of the discretisation, Fig. 10.4).
The workspace vectors in brackets are returned here; ``J_u^T`` is applied by
:meth:`learch_torch.chomp.robot.ArmRobot.points_vjp`.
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
        ``(...,  P)`` float mask (1 = keep) in the clearance's dtype.
    """
    hit = (clearance < 0).to(torch.int32)
    before = hit.cumsum(-1) - hit  # collisions strictly before each point
    return (before == 0).to(clearance.dtype)


def obstacle_value(points: Tensor, cost: Tensor) -> Tensor:
    """The discretised functional of 10.2.6 per problem.

    Args:
        points: ``(B, T, P, 3)`` body points along the whole trajectory.
        cost: ``(B, T, P)`` potential at those points (heuristic mask applied).

    Returns:
        ``(B,)``.
    """
    seg = torch.linalg.vector_norm(points[:, 1:] - points[:, :-1], dim=-1)  # (B, T-1, P)
    return (0.5 * (cost[:, 1:] + cost[:, :-1]) * seg).sum(dim=(-2, -1))


def functional_forces(
    points: Tensor, cost: Tensor, cost_grad: Tensor, dt: float, speed_floor: float = 1e-3
) -> Tensor:
    """Workspace vectors of the functional gradient (Eq. 10.9) at the free waypoints, times dt.

    Args:
        points: ``(B, T, P, 3)`` body points along the whole trajectory (ends included).
        cost: ``(B, T, P)`` potential c at the points.
        cost_grad: ``(B, T, P, 3)`` workspace gradient of c.
        dt: time step between waypoints.
        speed_floor: workspace speed below which ``||x'||`` is floored (a point at rest has no direction of
            motion; its curvature term would divide by zero).

    Returns:
        ``(B, T-2, P, 3)``: ``dt ||x'|| [(I - xh xh^T) grad c - c kappa]`` for the free waypoints.
    """
    xp = (points[:, 2:] - points[:, :-2]) / (2.0 * dt)  # x'
    xpp = (points[:, 2:] - 2.0 * points[:, 1:-1] + points[:, :-2]) / dt**2  # x''
    speed = torch.linalg.vector_norm(xp, dim=-1, keepdim=True)  # (B, n, P, 1)
    safe = speed.clamp(min=speed_floor)
    xh = xp / safe

    def perp(v: Tensor) -> Tensor:  # (I - xh xh^T) v
        return v - xh * (xh * v).sum(-1, keepdim=True)

    c = cost[:, 1:-1].unsqueeze(-1)
    # ||x'|| (perp grad c - c kappa) with kappa = perp(x'') / ||x'||^2
    return dt * (speed * perp(cost_grad[:, 1:-1]) - c * perp(xpp) * (speed / safe**2))
