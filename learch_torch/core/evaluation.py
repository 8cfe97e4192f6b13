"""Evaluate a cost function on an example set: costs, plans, the objective and the task's metrics."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.objective import MMPObjective
from learch_torch.core.policy import path_policy, policy_evaluation, rollout_examples
from learch_torch.planning.elements import ElementPlan, plan_many


def example_costs(
    examples: ExampleSet | Sequence[Example],
    score_of: Callable[..., torch.Tensor],
    link: Callable[[torch.Tensor], torch.Tensor],
) -> list[np.ndarray]:
    """Per example (M_i,) float64 costs ``link(score_of(block))``, each feature block evaluated once; a
    ``score_of`` that takes ``shape`` (a cost function's ``score``) gets the block's grid shape (convolutional
    terms need it)."""
    es = ExampleSet.of(examples)
    if "shape" in inspect.signature(score_of).parameters:
        return es.costs(lambda b, block: score_of(block, shape=es.shapes[b]), link)
    return es.costs(lambda _b, block: score_of(block), link)


def plan_examples(
    examples: Sequence[Example], costs: Sequence[np.ndarray], threads: int | None = None
) -> list[ElementPlan]:
    """Optimal plans of every example under its costs (one batched call per planner type)."""
    return plan_many([ex.planner for ex in examples], costs, threads=threads)


def model_plans(
    model: Any, examples: ExampleSet, costs: Sequence[np.ndarray], threads: int | None = None
) -> list[ElementPlan]:
    """The model's plans: the rollouts of a :class:`~learch_torch.core.policy.PathPolicy` (behavioural
    cloning), else the optimal plans under ``costs``."""
    if path_policy(model) is not None:
        return list(rollout_examples(model, examples, costs))
    return plan_examples(examples, costs, threads)


def _objective(objective: MMPObjective | float) -> MMPObjective:
    return objective if isinstance(objective, MMPObjective) else MMPObjective(loss_floor=float(objective))


def loss_augmented(
    examples: Sequence[Example],
    costs: Sequence[np.ndarray],
    objective: MMPObjective | float,
    threads: int | None = None,
) -> tuple[list[ElementPlan], list[float]]:
    """Plans under the objective's augmented costs and each example's unnormalised term (Eq. 6.1 / 9.3).

    Args:
        examples: the examples.
        costs: per example (M_i,) costs.
        objective: the objective, or a loss floor for the MMP objective.
        threads: planner threads.
    """
    obj = _objective(objective)
    aug = [obj.augment(c, ex.loss) for ex, c in zip(examples, costs, strict=True)]
    plans = plan_examples(examples, aug, threads)
    terms = [obj.term(c, ex.demo, p) for ex, c, p in zip(examples, costs, plans, strict=True)]
    return plans, terms


def evaluate(
    examples: ExampleSet | Sequence[Example],
    costs: Sequence[np.ndarray],
    objective: MMPObjective | float,
    hooks: Any = None,
    threads: int | None = None,
    prefix: str = "",
    model: Any = None,
) -> tuple[dict[str, float], list[ElementPlan], list[ElementPlan] | None]:
    """Objective (mean of the examples' terms) and, with task ``hooks``, the task's metrics on unaugmented plans.

    A ``model`` that holds a :class:`~learch_torch.core.policy.PathPolicy` is rolled out instead
    (:func:`~learch_torch.core.policy.policy_evaluation`: its objective is the demonstrated moves' negative
    log-likelihood, with ``move_accuracy`` and ``rollout_failures``; no augmented plans).

    Returns:
        (metrics keyed ``prefix + name``, augmented plans, plans or None).
    """
    examples = ExampleSet.of(examples)
    if path_policy(model) is not None:
        metrics, rollouts = policy_evaluation(model, examples, costs, hooks, prefix)
        return metrics, [], list(rollouts)
    aug_plans, obj = loss_augmented(examples, costs, objective, threads)
    out = {f"{prefix}objective": float(np.mean(obj))}
    plans = None
    if hooks is not None:
        plans = plan_examples(examples, costs, threads)
        out.update({f"{prefix}{k}": v for k, v in hooks.metrics(examples, costs, plans).items()})
    return out, aug_plans, plans
