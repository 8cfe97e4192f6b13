"""Grasp prediction with a Barrett hand (thesis 6.5.2): the BH8-280 on pytorch-kinematics, generated and user
objects with signed distance grids, a batched GraspIt!-like controller over 2,496 preshape cells, ray features
with PCA, the Eq. 6.3 permutation fingertip loss, a force-closure expert and the :class:`GraspTask`."""

from learch_torch.tasks.grasp.controller import GraspSet, PreshapeGrid, simulate_grasps
from learch_torch.tasks.grasp.features import PCAProjection, cast_rays, ray_features, ray_set
from learch_torch.tasks.grasp.folder import Demonstration, GraspFolder, GraspRecord
from learch_torch.tasks.grasp.hand import BarrettHand, default_hand_urdf_path
from learch_torch.tasks.grasp.loss import fingertip_loss
from learch_torch.tasks.grasp.objects import KINDS, GraspObject, ObjectField, generate_object, load_mesh
from learch_torch.tasks.grasp.quality import expert_choice, ferrari_canny
from learch_torch.tasks.grasp.task import GeneratedData, GraspTask

__all__ = [
    "KINDS",
    "BarrettHand",
    "Demonstration",
    "GeneratedData",
    "GraspFolder",
    "GraspObject",
    "GraspRecord",
    "GraspSet",
    "GraspTask",
    "ObjectField",
    "PCAProjection",
    "PreshapeGrid",
    "cast_rays",
    "default_hand_urdf_path",
    "expert_choice",
    "ferrari_canny",
    "fingertip_loss",
    "generate_object",
    "load_mesh",
    "ray_features",
    "ray_set",
    "simulate_grasps",
]
