"""CHOMP for a 7-DOF arm (thesis chapter 10): robot model on pytorch-kinematics, a scene of boxes, its signed
distance field, the covariant and Hamiltonian optimisers with restarts and chains, the Euclidean baseline, an RRT-Connect
initialiser and a dense collision check.

This package knows nothing of the learners (``learch_torch.core``), tasks or planners.
"""

from learch_torch.chomp.body import SHAPES, WAM_BODY, BodySegment, sample_segments, segments_from_config
from learch_torch.chomp.collision import CollisionReport, DenseCollisionChecker, upsample_trajectory
from learch_torch.chomp.hmc import drift, kick, leapfrog
from learch_torch.chomp.limits import smooth_project
from learch_torch.chomp.objective import ChompObjective, Evaluation, WorkspaceCost
from learch_torch.chomp.obstacle import first_collision_mask, functional_forces, obstacle_value
from learch_torch.chomp.optimize import (
    METHODS,
    Chomp,
    ChompConfig,
    ChompResult,
    covariant_step,
    straight_line,
)
from learch_torch.chomp.planner import INITS, ArmPlanner, resolve_device, torch_threads
from learch_torch.chomp.potential import smooth_potential
from learch_torch.chomp.prior import Metric, SmoothnessPrior, difference_matrices, metric_matrix
from learch_torch.chomp.render import View, joint_traces, pose_picture
from learch_torch.chomp.rng import counter_normal, counter_uniform
from learch_torch.chomp.robot import ArmRobot, default_urdf_path
from learch_torch.chomp.rrt import RRTConfig, RRTResult, resample_path, rrt_connect, shortcut
from learch_torch.chomp.scene import Box, Scene, household_scene
from learch_torch.chomp.scene_files import load_scene, scene_from_config
from learch_torch.chomp.sdf import SignedDistanceField, VoxelGrid, occupancy_grid, signed_distance_grid

__all__ = [
    "SHAPES",
    "WAM_BODY",
    "BodySegment",
    "sample_segments",
    "segments_from_config",
    "CollisionReport",
    "DenseCollisionChecker",
    "upsample_trajectory",
    "drift",
    "kick",
    "leapfrog",
    "smooth_project",
    "ChompObjective",
    "Evaluation",
    "WorkspaceCost",
    "first_collision_mask",
    "functional_forces",
    "obstacle_value",
    "METHODS",
    "Chomp",
    "ChompConfig",
    "ChompResult",
    "covariant_step",
    "straight_line",
    "ArmPlanner",
    "INITS",
    "resolve_device",
    "torch_threads",
    "smooth_potential",
    "Metric",
    "SmoothnessPrior",
    "difference_matrices",
    "metric_matrix",
    "counter_normal",
    "counter_uniform",
    "RRTConfig",
    "RRTResult",
    "resample_path",
    "rrt_connect",
    "shortcut",
    "ArmRobot",
    "default_urdf_path",
    "View",
    "joint_traces",
    "pose_picture",
    "Box",
    "Scene",
    "household_scene",
    "scene_from_config",
    "load_scene",
    "SignedDistanceField",
    "VoxelGrid",
    "occupancy_grid",
    "signed_distance_grid",
]
