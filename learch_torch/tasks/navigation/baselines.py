"""Navigation baselines a user tries before a learned cost (docs/results/navigation_baselines.md).

* ``straight_line``: the straight segment from start to goal, rasterised to one cell per step along its longer
  axis (``round`` of evenly spaced points: an 8-connected path), whatever the terrain. As costs: 1 on the
  line's cells and :data:`OFF_LINE` elsewhere, so the task's A* plans exactly that line (a path that leaves it
  pays at least ``OFF_LINE`` for one cell, more than the whole line costs).

The uniform cost (1 per cell, the initial model of every exponentiated learner: the A* path of least length,
which on an 8-connected grid runs diagonally first and is not the straight line) is ``learch-evaluate``'s
``baseline_uniform`` for every task.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from learch_torch.core.example import Example

OFF_LINE = 1e6  # cost of a cell off the straight line


def straight_line(start: Sequence[int], goal: Sequence[int]) -> np.ndarray:
    """(K, 2) int64 cells (row, col) of the segment ``start`` -> ``goal``: ``K = max(|dr|, |dc|) + 1`` evenly
    spaced points rounded to cells (half away from zero along the segment), so consecutive cells are 8-neighbours."""
    a, b = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    k = int(np.abs(b - a).max()) + 1
    t = np.linspace(0.0, 1.0, k)[:, None]
    p = a + t * (b - a)
    return (np.sign(p) * np.floor(np.abs(p) + 0.5)).astype(np.int64)


def straight_line_costs(examples: Sequence[Example]) -> list[np.ndarray]:
    """Per example (H*W,) costs whose A* plan is the straight line from its start to its goal."""
    out = []
    for ex in examples:
        path = ex.info["path"]
        h, w = ex.info["shape"]
        line = straight_line(path[0], path[-1])
        c = np.full(h * w, OFF_LINE)
        c[line[:, 0] * w + line[:, 1]] = 1.0
        out.append(c)
    return out


__all__ = ["OFF_LINE", "straight_line", "straight_line_costs"]
