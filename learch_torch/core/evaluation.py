"""Evaluate a cost function on examples: costs, plans, the MMP objective and the task's metrics."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from learch_torch.core.example import Example
from learch_torch.core.objective import loss_augment, mmp_objective
from learch_torch.planning.elements import ElementPlan, plan_many


def example_costs(
    examples: Sequence[Example],
    score_of: Callable[[torch.Tensor], torch.Tensor],
    link: Callable[[torch.Tensor], torch.Tensor],
) -> list[np.ndarray]:
    """Per example (M_i,) float64 costs ``link(score_of(features))``; shared feature blocks computed once."""
    by_block: dict[int, np.ndarray] = {}
    out = []
    for ex in examples:
        key = id(ex.features)
        if key not in by_block:
            by_block[key] = link(score_of(ex.features)).cpu().numpy()
        out.append(by_block[key])
    return out


def plan_examples(
    examples: Sequence[Example], costs: Sequence[np.ndarray], threads: int | None = None
) -> list[ElementPlan]:
    """Optimal plans of every example under its costs (one batched call per planner type)."""
    return plan_many([ex.planner for ex in examples], costs, threads=threads)


def loss_augmented(
    examples: Sequence[Example], costs: Sequence[np.ndarray], floor: float, threads: int | None = None
) -> tuple[list[ElementPlan], list[float]]:
    """Loss-augmented plans and each example's MMP objective term (Eq. 6.1)."""
    aug = [loss_augment(c, ex.loss, floor) for ex, c in zip(examples, costs, strict=True)]
    plans = plan_examples(examples, aug, threads)
    objective = [mmp_objective(c, ex.demo, p) for ex, c, p in zip(examples, costs, plans, strict=True)]
    return plans, objective


def evaluate(
    examples: Sequence[Example],
    costs: Sequence[np.ndarray],
    floor: float,
    hooks: Any = None,
    threads: int | None = None,
    prefix: str = "",
) -> tuple[dict[str, float], list[ElementPlan], list[ElementPlan] | None]:
    """Objective (mean of Eq. 6.1 terms) and, with task ``hooks``, the task's metrics on unaugmented plans.

    Returns:
        (metrics keyed ``prefix + name``, loss-augmented plans, plans or None).
    """
    aug_plans, obj = loss_augmented(examples, costs, floor, threads)
    out = {f"{prefix}objective": float(np.mean(obj))}
    plans = None
    if hooks is not None:
        plans = plan_examples(examples, costs, threads)
        out.update({f"{prefix}{k}": v for k, v in hooks.metrics(examples, costs, plans).items()})
    return out, aug_plans, plans
