"""Arm baselines a user tries before a learned workspace cost (docs/results/arm_baselines.md).

* ``default_planner``: CHOMP as it comes, with no workspace cost at all (prior, obstacle term, restarts and the
  RRT fallback of the task's planner settings): what ``learch-plan-arm`` plans without demonstrations. A zero
  cost field adds nothing to CHOMP's objective or its gradient, so planning with zero voxel costs is that
  planner; ``tests/test_arm_baselines.py`` checks it against CHOMP without a cost field.

The uniform cost (1 per metre of body-point motion, the initial model of every learner) is ``learch-evaluate``'s
``baseline_uniform`` for every task.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from learch_torch.core.example import Example


def default_planner_costs(examples: Sequence[Example]) -> list[np.ndarray]:
    """Per example (M,) zero voxel costs: its plan is CHOMP without a workspace cost (the default planner)."""
    return [np.zeros(ex.num_elements) for ex in examples]


__all__ = ["default_planner_costs"]
