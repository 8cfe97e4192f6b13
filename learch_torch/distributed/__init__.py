"""Training past one process: the Ray backend (``trainer.backend=ray``).

The training and validation examples are sharded over Ray actors that build their shard from the task config
where they live; per iteration only the newest term of the cost function goes out and only the impulse rows,
objective terms, metrics and the linear learners' per-example vectors come back (see ``docs/scale.md``). Ray is an optional dependency (the ``ray``
extra), imported only when the backend is used.
"""

from __future__ import annotations

from learch_torch.core.example import assign_blocks
from learch_torch.distributed.ray_backend import (
    RAY_LEARNERS,
    RayPool,
    WorkerLostError,
    check_ray_learner,
    combine_metrics,
    fit_ray,
    require_ray,
)

__all__ = [
    "RAY_LEARNERS",
    "RayPool",
    "WorkerLostError",
    "assign_blocks",
    "check_ray_learner",
    "combine_metrics",
    "fit_ray",
    "require_ray",
]
