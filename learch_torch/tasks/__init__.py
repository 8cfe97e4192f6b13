"""Tasks: each owns its world generator, features, loss field, metrics, pictures, data format and inference,
and builds :class:`~learch_torch.core.example.ExampleSet` objects for the task-agnostic learners.

Every task class implements :class:`learch_torch.core.task.Task`; the type checker run by ``make test`` checks
each one against the protocol below (no import at run time).
"""

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover - static protocol check only
    from learch_torch.core.task import Task
    from learch_torch.tasks.arm.task import ArmTask
    from learch_torch.tasks.footstep.task import FootstepTask
    from learch_torch.tasks.footstep_heuristic.task import FootstepHeuristicTask
    from learch_torch.tasks.grasp.task import GraspTask
    from learch_torch.tasks.ladar import LadarTask
    from learch_torch.tasks.navigation import NavigationTask
    from learch_torch.tasks.ocr import OcrTask
    from learch_torch.tasks.pedestrian.task import PedestrianTask
    from learch_torch.tasks.taxi.task import TaxiTask

    TASKS: tuple[type[Task], ...] = (
        NavigationTask,
        FootstepTask,
        GraspTask,
        PedestrianTask,
        TaxiTask,
        ArmTask,
        FootstepHeuristicTask,
        OcrTask,
        LadarTask,
    )
