"""An independent dense collision check: body spheres against the exact boxes (10.3.2's success test).

It shares nothing with the optimiser but the robot's body model: forward kinematics by pytorch-kinematics or
the compiled kernel equal to it (not the optimiser's kernel), exact box distances (not the distance field),
capsules tested as capsules (not as the optimiser's covering spheres), and the trajectory linearly
interpolated in configuration space at ``upsample`` times the waypoint resolution. A configuration is collision-free when every sphere and capsule
clears every box by more than ``margin``. On the CPU the clearance is computed by the compiled kernel
(:mod:`learch_torch.chomp.fast_clearance`); the torch path (``backend="torch"``) is its oracle and runs on CUDA.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from learch_torch.chomp.fast_clearance import FastClearance
from learch_torch.chomp.robot import ArmRobot
from learch_torch.chomp.scene import Scene

__all__ = ["CollisionReport", "DenseCollisionChecker", "upsample_trajectory"]


@dataclass
class CollisionReport:
    """Result of a dense check, per problem.

    Attributes:
        collision_free: ``(B,)`` every sphere clear of every box at every checked configuration.
        within_limits: ``(B,)`` every waypoint within the joint limits (with tolerance).
        success: ``(B,)`` both.
        min_clearance: ``(B,)`` smallest body-to-box clearance (m), negative in collision.
        worst_index: ``(B,)`` index of the dense configuration with the smallest clearance.
    """

    collision_free: Tensor
    within_limits: Tensor
    success: Tensor
    min_clearance: Tensor
    worst_index: Tensor


def upsample_trajectory(trajectory: Tensor, factor: int) -> Tensor:
    """Linear interpolation between waypoints: ``(B, T, m) -> (B, factor (T - 1) + 1, m)``."""
    if factor < 1:
        raise ValueError(f"factor must be >= 1, got {factor}")
    B, T, m = trajectory.shape
    s = torch.arange(factor, dtype=trajectory.dtype, device=trajectory.device) / factor  # (factor,)
    a, b = trajectory[:, :-1], trajectory[:, 1:]
    dense = a.unsqueeze(2) + s.view(1, 1, -1, 1) * (b - a).unsqueeze(2)  # (B, T-1, factor, m)
    return torch.cat([dense.reshape(B, (T - 1) * factor, m), trajectory[:, -1:]], dim=1)


class DenseCollisionChecker:
    """Check trajectories against a scene's exact geometry.

    Args:
        scene: the boxes.
        robot: the arm (its pytorch-kinematics chain and body spheres are used).
        upsample: configurations checked per waypoint interval (4 in the benchmark).
        limit_tolerance: slack on the joint limits (rad).
        margin: safety margin (m): a trajectory is collision-free only when its clearance exceeds it.
        threads: threads of the compiled clearance (None: torch's intra-op thread count at each call, which the
            planner sets from its budget).
    """

    def __init__(
        self,
        scene: Scene,
        robot: ArmRobot,
        upsample: int = 4,
        limit_tolerance: float = 1e-6,
        margin: float = 0.0,
        threads: int | None = None,
    ):
        if upsample < 1:
            raise ValueError(f"upsample must be >= 1, got {upsample}")
        if not margin >= 0:
            raise ValueError(f"margin must be >= 0, got {margin}")
        self.scene, self.robot, self.upsample = scene, robot, int(upsample)
        self.limit_tolerance = float(limit_tolerance)
        self.margin = float(margin)
        self.threads = threads
        self._fast: tuple[Scene, ArmRobot, FastClearance] | None = None

    def fast(self) -> FastClearance:
        """The compiled clearance of this scene and robot (built at the first call, again if either changed)."""
        if self._fast is None or self._fast[0] is not self.scene or self._fast[1] is not self.robot:
            self._fast = (self.scene, self.robot, FastClearance(self.scene, self.robot))
        return self._fast[2]

    def clearance(self, q: Tensor, chunk: int = 4096, backend: str = "auto") -> Tensor:
        """Smallest clearance (m) of the body to the boxes at configurations ``(N, m) -> (N,)``.

        Args:
            q: joint angles.
            chunk: configurations per forward-kinematics block (torch path).
            backend: ``"kernel"`` (compiled, float64 on the CPU), ``"torch"`` (pytorch-kinematics and
                :meth:`Scene.segment_distance <learch_torch.chomp.scene.Scene.segment_distance>`, in the dtype
                and device of ``q``: the oracle) or ``"auto"`` (the kernel for CPU tensors, else torch).
        """
        if backend == "auto":
            backend = "kernel" if q.device.type == "cpu" else "torch"
        if backend == "kernel":
            threads = torch.get_num_threads() if self.threads is None else self.threads
            return self.fast()(q, threads=threads)
        if backend != "torch":
            raise ValueError(f"backend must be 'auto', 'kernel' or 'torch', got {backend!r}")
        out = []
        with torch.no_grad():
            for i in range(0, q.shape[0], chunk):
                centers, radii, a, b, r = self.robot.collision_bodies(q[i : i + chunk], backend="pk")
                c = (self.scene.signed_distance(centers) - radii).amin(dim=-1) if radii.numel() else None
                if r.numel():
                    cap = (self.scene.segment_distance(a, b) - r).amin(dim=-1)
                    c = cap if c is None else torch.minimum(c, cap)
                out.append(c)
        return torch.cat(out)

    def check(self, trajectory: Tensor, chunk: int = 4096) -> CollisionReport:
        """Check ``(B, T, m)`` trajectories (ends included).

        Args:
            trajectory: joint-space waypoints.
            chunk: configurations per forward-kinematics block.
        """
        if trajectory.ndim != 3 or trajectory.shape[-1] != self.robot.dof or trajectory.shape[1] < 2:
            raise ValueError(
                f"trajectory must be (B, T >= 2, {self.robot.dof}), got {tuple(trajectory.shape)}"
            )
        lo, hi = self.robot.limits(trajectory)
        tol = self.limit_tolerance
        within = ((trajectory >= lo - tol) & (trajectory <= hi + tol)).all(dim=-1).all(dim=-1)
        dense = upsample_trajectory(trajectory, self.upsample)  # (B, T', m)
        B, Td, m = dense.shape
        per_config = self.clearance(dense.reshape(-1, m), chunk).reshape(B, Td)
        min_clearance, worst = per_config.min(dim=1)
        free = min_clearance > self.margin
        return CollisionReport(free, within, free & within, min_clearance, worst)
