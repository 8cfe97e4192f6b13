"""The fit loop every task, learner family and backend trains through, and its selection rule.

The engine knows no learner and no task: it drives a :class:`~learch_torch.engine.loop.Fittable` (what the
trainer, the Ray backend and task-fitted models offer) and owns what happens around each iteration:
checkpoints, resume, selection, early stopping, logging and progress.
"""

from learch_torch.engine.loop import (
    RESUME_MUST_MATCH,
    Fittable,
    LoopResult,
    LoopSettings,
    config_leaves,
    fit_loop,
    resume_checkpoint,
    resume_conflicts,
)
from learch_torch.engine.selection import MODES, Selection, check_mode, improves, select

__all__ = [
    "MODES",
    "RESUME_MUST_MATCH",
    "Fittable",
    "LoopResult",
    "LoopSettings",
    "Selection",
    "check_mode",
    "config_leaves",
    "fit_loop",
    "improves",
    "resume_checkpoint",
    "resume_conflicts",
    "select",
]
