"""Quadruped footstep prediction (thesis 6.5.1): terrain boards, a LittleDog-sized robot in a crawl gait, 961
candidate footholds per decision, action and terrain features, a hidden expert, rollouts and pictures."""

from learch_torch.tasks.footstep.expert import ExpertParams
from learch_torch.tasks.footstep.folder import FootstepFolder, FootstepRecord, Step, read_split, write_split
from learch_torch.tasks.footstep.geometry import Robot
from learch_torch.tasks.footstep.task import FootstepTask, GeneratedData, generate_split

__all__ = [
    "ExpertParams",
    "FootstepFolder",
    "FootstepRecord",
    "FootstepTask",
    "GeneratedData",
    "Robot",
    "Step",
    "generate_split",
    "read_split",
    "write_split",
]
