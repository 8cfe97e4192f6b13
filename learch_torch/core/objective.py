"""The MMP functional (Eq. 6.1) and loss augmentation (Algorithm 2)."""

from __future__ import annotations

import numpy as np

from learch_torch.planning.elements import ElementPlan, Visitation


def loss_augment(costs: np.ndarray, loss: np.ndarray, floor: float) -> np.ndarray:
    """Loss-augmented costs ``c - l``, floored so the planner still sees positive costs.

    The loss is subtracted, but no cost is pushed below ``floor``; a cost already below ``floor`` is left as
    it is (never raised). So ``0 < augmented <= costs`` everywhere, costs on the demonstration (where l = 0)
    are untouched, and the objective stays >= 0. A larger floor weakens the margin on cheap terrain.

    Args:
        costs: (M,) positive costs c.
        loss: (M,) loss field l >= 0.
        floor: positive minimum cost after augmentation.

    Returns:
        (M,) float64 ``max(c - l, min(c, floor))``.
    """
    if not floor > 0:
        raise ValueError(f"loss-augmentation floor must be > 0, got {floor!r}")
    return np.maximum(costs - loss, np.minimum(costs, floor))


def mmp_objective(costs: np.ndarray, demo: Visitation, aug_plan: ElementPlan) -> float:
    """One example's term of Eq. 6.1: demonstration cost minus the loss-augmented optimum, >= 0.

    Args:
        costs: (M,) current costs c(F_i).
        demo: demonstrated visitation mu_i.
        aug_plan: the optimal plan under the loss-augmented costs (its ``cost`` is min_mu (c - l) . mu).
    """
    return demo.dot(costs) - aug_plan.cost
