"""An arm planning setup in one object: robot, scene, distance field, CHOMP and the dense check.

This is what the Hydra config ``task=arm`` builds (``conf/task/arm.yaml``); the planning script and the
benchmark use it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import torch
from torch import Tensor

from learch_torch.chomp.collision import CollisionReport, DenseCollisionChecker
from learch_torch.chomp.objective import ChompObjective
from learch_torch.chomp.optimize import Chomp, ChompConfig, ChompResult
from learch_torch.chomp.prior import SmoothnessPrior
from learch_torch.chomp.robot import ArmRobot
from learch_torch.chomp.scene import Scene
from learch_torch.chomp.sdf import SignedDistanceField, VoxelGrid

__all__ = ["ArmPlanner", "resolve_device"]


def resolve_device(device: str) -> torch.device:
    """``"auto"`` is CUDA where present, else CPU; anything else is passed to ``torch.device``."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


class ArmPlanner:
    """Robot, scene, field, optimiser and checker, with named end configurations.

    Args:
        robot: the arm.
        scene: the boxes.
        grid: voxel grid of the distance field.
        prior: smoothness prior (fixes the number of free waypoints).
        objective: keyword arguments of :class:`ChompObjective` besides robot, field and prior.
        config: optimiser settings.
        configurations: named joint configurations (name -> m angles).
        upsample: interpolation factor of the dense check.
        dtype: ``"float32"`` or ``"float64"``.
        device: ``"auto"``, ``"cpu"``, ``"cuda"``, ...
    """

    def __init__(
        self,
        robot: ArmRobot,
        scene: Scene,
        grid: VoxelGrid,
        prior: SmoothnessPrior,
        objective: Mapping | None = None,
        config: ChompConfig | None = None,
        configurations: Mapping[str, Sequence[float]] | None = None,
        upsample: int = 4,
        dtype: str = "float32",
        device: str = "auto",
    ):
        if dtype not in ("float32", "float64"):
            raise ValueError(f"dtype must be 'float32' or 'float64', got {dtype!r}")
        self.dtype = getattr(torch, dtype)
        self.device = resolve_device(device)
        self.robot = robot.to(self.device)
        self.scene = scene
        self.grid = grid
        self.field = SignedDistanceField.from_scene(scene, grid).to(self.device)
        self.objective = ChompObjective(
            self.robot, self.field, prior.to(self.device), **dict(objective or {})
        )
        self.config = ChompConfig() if config is None else config
        self.checker = DenseCollisionChecker(scene, self.robot, upsample=upsample)
        self.configurations = {str(k): [float(v) for v in vals] for k, vals in (configurations or {}).items()}
        for name, q in self.configurations.items():
            if len(q) != self.robot.dof:
                raise ValueError(
                    f"configuration {name!r} has {len(q)} values, the robot {self.robot.dof} joints"
                )

    def configuration(self, spec: str | Sequence[float]) -> Tensor:
        """A named configuration or explicit joint values, as an ``(m,)`` tensor of the planner's dtype."""
        if isinstance(spec, str):
            if spec not in self.configurations:
                raise ValueError(f"unknown configuration {spec!r}; known: {sorted(self.configurations)}")
            spec = self.configurations[spec]
        q = torch.tensor([float(v) for v in spec], dtype=self.dtype, device=self.device)
        if q.shape != (self.robot.dof,):
            raise ValueError(f"a configuration needs {self.robot.dof} values, got {q.numel()}")
        return q

    def optimizer(self, **overrides) -> Chomp:
        """A :class:`Chomp` with this planner's settings, some replaced (e.g. ``method="hmc"``)."""
        return Chomp(self.objective, dataclasses.replace(self.config, **overrides))

    def plan(
        self, start: Tensor, goal: Tensor, seeds: Tensor | None = None, **overrides
    ) -> tuple[ChompResult, CollisionReport]:
        """Plan B problems at once and check the results densely.

        Args:
            start, goal: ``(B, m)`` or ``(m,)`` configurations.
            seeds: ``(B,)`` HMC seeds.
            **overrides: :class:`ChompConfig` fields to replace.

        Returns:
            The optimiser's result and the dense check of its trajectories.
        """
        start = torch.as_tensor(start, dtype=self.dtype, device=self.device)
        goal = torch.as_tensor(goal, dtype=self.dtype, device=self.device)
        if start.ndim == 1:
            start, goal = start.unsqueeze(0), goal.unsqueeze(0)
        result = self.optimizer(**overrides).plan(start, goal, seeds=seeds)
        return result, self.checker.check(result.trajectory)
