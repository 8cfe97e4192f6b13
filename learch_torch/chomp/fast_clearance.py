"""The dense check's clearance compiled: forward kinematics, body spheres and capsules, exact box distances.

:class:`FastClearance` computes what :meth:`DenseCollisionChecker.clearance
<learch_torch.chomp.collision.DenseCollisionChecker.clearance>` computes in torch, for a batch of configurations
``(N, m)`` on the CPU, in the private compiled module ``_clearance`` (GIL released, the batch split over
threads). For each configuration q (thesis 10.3.2's success test):

- forward kinematics of the serial chain, ``T_f = T_{f-1} O_f Rot(a_f, q_j)``, with the per-frame constant
  transforms ``O_f`` and joint axes ``a_f`` that :class:`~learch_torch.chomp.robot.ArmRobot` took from its
  pytorch-kinematics chain (the URDF stays the single source);
- the clearance ``min( min_s sd(c_s) - r_s, min_k min_{t in [0, 1]} sd(a_k + t (b_k - a_k)) - r_k )`` over the
  body's spheres (centres c_s, radii r_s) and capsules (ends a_k, b_k, radii r_k), ``sd`` the exact signed
  distance to the nearest box (negative inside), the capsule minimum in the closed form of
  :func:`~learch_torch.chomp.scene.segment_box_distance`.

The torch path stays the oracle (and the path on CUDA): the two agree to rounding (tests/test_fast_clearance.py).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from learch_torch.chomp import _clearance
from learch_torch.chomp.robot import ArmRobot
from learch_torch.chomp.scene import Scene
from learch_torch.planning._validate import as_threads

__all__ = ["FastClearance"]


def _f64(x: Tensor | np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(
        np.asarray(x.detach().cpu() if isinstance(x, Tensor) else x, dtype=np.float64)
    )


def _i64(x: Tensor | np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x.detach().cpu() if isinstance(x, Tensor) else x, dtype=np.int64))


class FastClearance:
    """The body's smallest clearance to a scene's boxes, compiled.

    Args:
        scene: the boxes (centre, half sides, yaw as :class:`~learch_torch.chomp.scene.Box` holds them).
        robot: the arm: its frames' transforms and joint axes, its ``spheres`` points and its capsules (the body
            :meth:`~learch_torch.chomp.robot.ArmRobot.collision_bodies` gives the dense check).
    """

    def __init__(self, scene: Scene, robot: ArmRobot) -> None:
        self.dof = robot.dof
        self.frames_count = len(robot.frame_names)
        mask = robot.point_is_sphere.cpu()
        boxes = scene.boxes
        self._model = _clearance.model(
            _f64(robot.offsets[:, :3, :]),  # (F, 3, 4)
            _f64(robot.axes),  # (F, 3) unit axes as pytorch-kinematics holds them (rotation by its formula)
            _i64(robot.joint_index),  # (F,)
            _i64(robot.point_frame.cpu()[mask]),  # (S,)
            _f64(robot.point_local.cpu()[mask]),  # (S, 3)
            _f64(robot.point_radius.cpu()[mask]),  # (S,)
            _i64(robot.capsule_frame),  # (C,)
            _f64(robot.capsule_start),  # (C, 3)
            _f64(robot.capsule_end),  # (C, 3)
            _f64(robot.capsule_radius),  # (C,)
            _f64([b.center for b in boxes]),  # (K, 3)
            _f64([b.size for b in boxes]) / 2,  # (K, 3)
            _f64([np.cos(b.yaw) for b in boxes]),  # (K,)
            _f64([np.sin(b.yaw) for b in boxes]),  # (K,)
        )

    def _configurations(self, q: Tensor) -> tuple[Tensor, np.ndarray]:
        if not isinstance(q, Tensor):
            raise TypeError(f"configurations must be a torch.Tensor, got {type(q).__name__}")
        if q.ndim != 2 or q.shape[1] != self.dof:
            raise ValueError(f"configurations must be (N, {self.dof}), got shape {tuple(q.shape)}")
        if not q.is_floating_point():
            raise ValueError(f"configurations must be floating point, got {q.dtype}")
        q64 = q.detach()
        if q64.dtype != torch.float64 or q64.device.type != "cpu" or not q64.is_contiguous():
            q64 = q64.to(device="cpu", dtype=torch.float64).contiguous()
        return q64, q64.numpy()

    def __call__(self, q: Tensor, threads: int | None = None) -> Tensor:
        """Smallest clearance (m) of the body to the boxes at each configuration.

        Args:
            q: ``(N, m)`` joint angles, finite (any float dtype and device; computed in float64 on the CPU).
            threads: worker threads (default: the CPUs this process may use).

        Returns:
            ``(N,)`` clearances, negative in collision, in the dtype and device of ``q``.
        """
        _, arr = self._configurations(q)
        result = torch.from_numpy(self.array(arr, threads))
        return (
            result
            if q.dtype == torch.float64 and q.device.type == "cpu"
            else result.to(device=q.device, dtype=q.dtype)
        )

    def array(self, q: np.ndarray, threads: int | None = 1) -> np.ndarray:
        """:meth:`__call__` for NumPy configurations ``(N, m) -> (N,)`` float64, with the least overhead (one
        state at a time, as a sampling planner's validity test calls it).

        Args:
            q: ``(N, m)`` joint angles, finite.
            threads: worker threads (None: the CPUs this process may use).
        """
        if not isinstance(q, np.ndarray) or q.ndim != 2 or q.shape[1] != self.dof:
            shape = tuple(q.shape) if isinstance(q, np.ndarray) else type(q).__name__
            raise ValueError(f"configurations must be (N, {self.dof}), got shape {shape}")
        if not np.issubdtype(q.dtype, np.floating):
            raise ValueError(f"configurations must be floating point, got {q.dtype}")
        out = np.empty(q.shape[0])
        _clearance.clearance(self._model, np.ascontiguousarray(q, dtype=np.float64), out, as_threads(threads))
        return out

    def frames(self, q: Tensor) -> Tensor:
        """The kernel's world frames ``T_world_frame`` ``(N, F, 4, 4)`` float64 at configurations ``(N, m)``, frames
        in :attr:`ArmRobot.frame_names <learch_torch.chomp.robot.ArmRobot.frame_names>` order."""
        q64, arr = self._configurations(q)
        top = torch.empty(q64.shape[0], self.frames_count, 3, 4, dtype=torch.float64)
        _clearance.frames(self._model, arr, top.numpy())
        bottom = torch.zeros(q64.shape[0], self.frames_count, 1, 4, dtype=torch.float64)
        bottom[..., 3] = 1.0
        return torch.cat([top, bottom], dim=2)
