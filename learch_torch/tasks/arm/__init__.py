"""LEARCH through CHOMP: a workspace cost for the WAM arm learned from demonstrated trajectories (docs/arm.md)."""

from learch_torch.tasks.arm.field import CostGrid, VoxelCostField, occupancy, trilinear
from learch_torch.tasks.arm.folder import ArmFolder, ArmRecord
from learch_torch.tasks.arm.task import ArmPlan, ArmTask, ChompElementPlanner, GeneratedData

__all__ = [
    "ArmFolder",
    "ArmPlan",
    "ArmRecord",
    "ArmTask",
    "ChompElementPlanner",
    "CostGrid",
    "GeneratedData",
    "VoxelCostField",
    "occupancy",
    "trilinear",
]
