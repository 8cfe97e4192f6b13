"""The CHOMP objective U(xi) = f_prior(xi) + w_obs f_obs(xi) for a batch of problems (10.2.1).

Shapes: ``xi`` ``(B, n, m)`` free waypoints, ``start`` and ``goal`` ``(B, m)``; body points ``(B, n+2, P, 3)``.

An optional extra workspace potential ``c_e`` (one per problem, e.g. a learned cost field; see
:class:`WorkspaceCost`) adds ``f_e(xi) = sum_t sum_u 1/2 (c_e(x_u(q_{t+1})) + c_e(x_u(q_t))) ||x_u(q_{t+1}) -
x_u(q_t)||``, the same arc-length-weighted functional as the obstacle term (10.2.6) without the collision
heuristic, with the same functional (Eq. 10.9) or discrete gradient. Without it the objective is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import torch
from torch import Tensor, nn

from learch_torch.chomp.obstacle import first_collision_mask, functional_forces, obstacle_value
from learch_torch.chomp.potential import smooth_potential
from learch_torch.chomp.prior import SmoothnessPrior
from learch_torch.chomp.robot import ArmRobot

__all__ = ["Evaluation", "ChompObjective", "WorkspaceCost"]

GRADIENTS = ("functional", "discrete")


@runtime_checkable
class WorkspaceCost(Protocol):
    """An extra workspace potential, one per problem of a batch (a generic cost field; chomp knows no learner).

    Called with body points given coordinates first and the problem (field) index of every batch row, it
    returns the potential and its workspace gradient; ``c`` must be differentiable by autograd in ``points``
    for ``gradient="discrete"``.
    """

    def __call__(self, points: Tensor, rows: Tensor) -> tuple[Tensor, Tensor]:
        """``points (3, N, T, P)``, ``rows (N,)`` int64 -> ``(c (N, T, P), grad c (3, N, T, P))``."""
        ...


@dataclass
class Evaluation:
    """One evaluation of the objective.

    Attributes:
        value: ``(B,)`` U = prior + obstacle_weight * obstacle.
        prior: ``(B,)`` f_prior.
        obstacle: ``(B,)`` f_obs (discretised, heuristic applied).
        grad: ``(B, n, m)`` Euclidean gradient of U (None when not asked for).
        clearance: ``(B,)`` smallest clearance d(x) - r over the free waypoints' body points (distance field).
        extra: ``(B,)`` f_e of the extra workspace potential (included in ``value``), None without one.
    """

    value: Tensor
    prior: Tensor
    obstacle: Tensor
    grad: Tensor | None
    clearance: Tensor
    extra: Tensor | None = None


class ChompObjective(nn.Module):
    """Prior, obstacle term and their gradients.

    Args:
        robot: the arm and its body points.
        field: signed distance field with ``field.sample(points (3, ...)) -> (d (...), grad d (3, ...))``.
        prior: the smoothness prior (fixes the number of free waypoints n).
        obstacle_weight: w_obs.
        epsilon: potential width of Fig. 10.3 (m).
        gradient: ``"functional"`` (Eq. 10.9 with finite differences) or ``"discrete"`` (exact gradient of the
            10.2.6 discretisation).
        heuristic: apply the collision heuristic of 10.3.1.
        speed_floor: see :func:`learch_torch.chomp.obstacle.functional_forces`.
    """

    def __init__(
        self,
        robot: ArmRobot,
        field: nn.Module,
        prior: SmoothnessPrior,
        obstacle_weight: float = 30.0,
        epsilon: float = 0.2,
        gradient: str = "functional",
        heuristic: bool = True,
        speed_floor: float = 0.05,
    ):
        super().__init__()
        if gradient not in GRADIENTS:
            raise ValueError(f"gradient must be one of {GRADIENTS}, got {gradient!r}")
        if not obstacle_weight >= 0:
            raise ValueError(f"obstacle_weight must be >= 0, got {obstacle_weight}")
        if not epsilon > 0:
            raise ValueError(f"epsilon must be positive, got {epsilon}")
        self.robot, self.field, self.prior = robot, field, prior
        self.obstacle_weight = float(obstacle_weight)
        self.epsilon = float(epsilon)
        self.gradient = gradient
        self.heuristic = bool(heuristic)
        self.speed_floor = float(speed_floor)

    @property
    def waypoints(self) -> int:
        """Number of free waypoints n."""
        return self.prior.n

    def check_problem(self, start: Tensor, goal: Tensor) -> None:
        """Raise ValueError unless ``start`` and ``goal`` are finite ``(B, m)`` configurations within the limits."""
        m = self.robot.dof
        for name, q in (("start", start), ("goal", goal)):
            if not isinstance(q, Tensor) or not q.is_floating_point():
                raise ValueError(f"{name} must be a floating point tensor")
            if q.ndim != 2 or q.shape[1] != m:
                raise ValueError(f"{name} must have shape (B, {m}), got {tuple(q.shape)}")
            if not torch.isfinite(q).all():
                raise ValueError(f"{name} has non-finite values")
            lo, hi = self.robot.limits(q)
            bad = (q < lo) | (q > hi)
            if bad.any():
                b, j = (int(v) for v in torch.nonzero(bad)[0])
                raise ValueError(
                    f"{name}[{b}] joint {j} = {float(q[b, j]):.4f} is outside its limits "
                    f"[{float(lo[j]):.4f}, {float(hi[j]):.4f}]"
                )
        if start.shape != goal.shape:
            raise ValueError(f"start {tuple(start.shape)} and goal {tuple(goal.shape)} differ in shape")
        if start.dtype != goal.dtype or start.device != goal.device:
            raise ValueError("start and goal must share dtype and device")

    def costs(self, points: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Potential, its workspace gradient and the clearances at body points given coordinates first.

        Args:
            points: ``(3, ..., P)`` body points.

        Returns:
            ``(c, grad_c, clearance)`` of shapes ``(..., P)``, ``(3, ..., P)``, ``(..., P)``; the collision
            heuristic (if on) has zeroed the dropped terms of ``c`` and ``grad_c``.
        """
        d, grad_d = self.field.sample(points)
        clearance = d - self.robot.radii(d)
        c, dc = smooth_potential(clearance, self.epsilon)
        if self.heuristic:
            keep = first_collision_mask(clearance)
            c, dc = c * keep, dc * keep
        return c, dc * grad_d, clearance

    def extra_term(
        self, extra: WorkspaceCost, x: Tensor, rows: Tensor, need_grad: bool
    ) -> tuple[Tensor, Tensor | None]:
        """The extra potential's functional f_e ``(B,)`` and its workspace forces ``(3, B, n, P)`` (or None).

        Args:
            extra: the potential.
            x: ``(3, B, T, P)`` body points along the whole trajectories.
            rows: ``(B,)`` field index of every row.
            need_grad: also return the forces (Eq. 10.9, or the exact gradient of the discretisation).
        """
        if need_grad and self.gradient == "discrete":
            with torch.enable_grad():
                xg = x.detach().requires_grad_(True)
                ce, _ = extra(xg, rows)
                value = obstacle_value(xg, ce)
                (forces,) = torch.autograd.grad(value.sum(), xg)
            return value.detach(), forces[:, :, 1:-1]
        with torch.no_grad():
            ce, grad_ce = extra(x, rows)
            value = obstacle_value(x, ce)
            forces = functional_forces(x, ce, grad_ce, self.prior.dt, self.speed_floor) if need_grad else None
        return value, forces

    def evaluate(
        self,
        xi: Tensor,
        start: Tensor,
        goal: Tensor,
        b: Tensor,
        need_grad: bool = True,
        extra: WorkspaceCost | None = None,
        rows: Tensor | None = None,
    ) -> Evaluation:
        """Objective, gradient and clearance for a batch of trajectories.

        Args:
            xi: ``(B, n, m)`` free waypoints.
            start, goal: ``(B, m)`` fixed ends.
            b: ``(B, n, m)`` linear term of the prior for these ends (``prior.linear_term(start, goal)``).
            need_grad: compute the gradient.
            extra: an optional extra workspace potential (:class:`WorkspaceCost`), added to U.
            rows: ``(B,)`` int64 field index of every row for ``extra`` (default ``0..B-1``).

        Returns:
            An :class:`Evaluation`.
        """
        q = torch.cat([start.unsqueeze(1), xi, goal.unsqueeze(1)], dim=1)  # (B, n+2, m)
        prior = self.prior.value(xi, start, goal)
        grad = None
        with torch.no_grad():
            x, frames = self.robot.body_points_planar(q)  # (3, B, n+2, P), (B, n+2, F, 3, 4)
        if need_grad and self.gradient == "discrete":
            with torch.enable_grad():
                xg = x.detach().requires_grad_(True)
                c, _, clearance = self.costs(xg)
                obstacle = obstacle_value(xg, c)
                (forces,) = torch.autograd.grad(obstacle.sum(), xg)
            obstacle, clearance = obstacle.detach(), clearance.detach()
            forces = forces[:, :, 1:-1]
        else:
            with torch.no_grad():
                c, grad_c, clearance = self.costs(x)
                obstacle = obstacle_value(x, c)
                if need_grad:
                    forces = functional_forces(x, c, grad_c, self.prior.dt, self.speed_floor)
        if need_grad:
            with torch.no_grad():
                g_obs = self.robot.points_vjp_planar(frames[:, 1:-1], x[:, :, 1:-1], forces)  # (B, n, m)
                grad = self.prior.gradient(xi, b) + self.obstacle_weight * g_obs
        value = prior + self.obstacle_weight * obstacle
        extra_value = None
        if extra is not None:
            if rows is None:
                rows = torch.arange(xi.shape[0], device=xi.device)
            extra_value, extra_forces = self.extra_term(extra, x, rows, need_grad)
            value = value + extra_value
            if grad is not None and extra_forces is not None:
                with torch.no_grad():
                    grad = grad + self.robot.points_vjp_planar(frames[:, 1:-1], x[:, :, 1:-1], extra_forces)
        return Evaluation(value, prior, obstacle, grad, clearance[:, 1:-1].amin(dim=(-2, -1)), extra_value)
