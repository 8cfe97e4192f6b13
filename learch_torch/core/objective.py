"""The objective every learner descends, as one config object: the MMP functional (Eq. 6.1) with loss
augmentation (Algorithm 2), and its soft counterpart, the Gibbs / MaxEnt negative log-likelihood (Eq. 9.3).

Both are written against *plans by value and gradient*: an element plan's ``value`` is the optimal (hard
planner) or soft-optimal (soft planner, ``-T log sum_xi exp(-c(xi)/T)``) value of the planning problem under the
costs it was given, and its ``visitation`` is the gradient of that value with respect to the per-element costs.
So one example's term ``mu_i . c - value(aug(c))`` is the structured margin of Eq. 6.1 for a hard planner and
``T`` times the negative log-likelihood of the demonstration for a soft one, and ``mu_i - visitation`` is its
gradient in both cases: the impulses of Eq. 6.2 need no special case.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from learch_torch.planning.elements import ElementPlan, Visitation

NORMALIZATIONS = ("none", "path_length", "example")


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
        aug_plan: the optimal plan under the loss-augmented costs (its ``value`` is min_mu (c - l) . mu).
    """
    return demo.dot(costs) - aug_plan.value


@dataclass(frozen=True)
class MMPObjective:
    """The MMP functional of Eq. 6.1 with loss augmentation, per-example normalisation and an L2 term.

    Args:
        loss_floor: positive minimum of the loss-augmented costs (see :func:`loss_augment`).
        normalize: per-example normalisation of the terms and impulses: ``none``; ``path_length`` (1/B_i with
            B_i the demonstration's total visitation, Eq. 7.4); ``example`` (each example's impulses sum to 1 in
            magnitude; learners with a parametric risk treat it as ``none``).
        l2: lambda of the learner's regulariser: the functional L2 term of Eq. 4.20-4.21 for the
            functional-gradient learners and the bundle, the parametric ``lambda/2 ||w||^2`` of Eq. 5.7 for
            linear MMP and MmpBoost's inner MMP, and of the log-linear model.
    """

    kind: ClassVar[str] = "mmp"
    loss_floor: float = 0.05
    normalize: str = "path_length"
    l2: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.loss_floor, (int, float)) and self.loss_floor > 0):
            raise ValueError(f"objective.loss_floor must be > 0, got {self.loss_floor!r}")
        if self.normalize not in NORMALIZATIONS:
            raise ValueError(f"objective.normalize must be one of {NORMALIZATIONS}, got {self.normalize!r}")
        if not (isinstance(self.l2, (int, float)) and self.l2 >= 0):
            raise ValueError(f"objective.l2 must be >= 0, got {self.l2!r}")

    def augment(self, costs: np.ndarray, loss: np.ndarray) -> np.ndarray:
        """(M,) costs the loss-augmented planner sees."""
        return loss_augment(costs, loss, self.loss_floor)

    def term(self, costs: np.ndarray, demo: Visitation, aug_plan: ElementPlan) -> float:
        """One example's unnormalised term ``mu_i . c - value(aug(c))``."""
        return mmp_objective(costs, demo, aug_plan)

    def scale(self, demo: Visitation) -> float:
        """The per-example factor of the risk: 1/B_i for ``path_length``, else 1."""
        return 1.0 / max(demo.total, 1e-12) if self.normalize == "path_length" else 1.0

    def state_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, **asdict(self)}


@dataclass(frozen=True)
class NLLObjective(MMPObjective):
    """The negative log-likelihood of the demonstrations under a soft (Gibbs / MaxEnt) planner, Eq. 9.3.

    With a soft planner ``value = -T log sum_xi exp(-c . mu_xi / T)``, so the term ``mu_i . c - value`` is T
    times the demonstration's NLL and its gradient ``mu_i - E[mu]`` is what the impulses collect. The costs are
    not loss-augmented (``loss_floor`` is unused); ``normalize`` and ``l2`` act as in :class:`MMPObjective`.
    """

    kind: ClassVar[str] = "nll"

    def augment(self, costs: np.ndarray, loss: np.ndarray) -> np.ndarray:
        return costs


OBJECTIVES: dict[str, type[MMPObjective]] = {"mmp": MMPObjective, "nll": NLLObjective}


def objective_from_state(state: dict[str, Any]) -> MMPObjective:
    """Rebuild an objective saved by ``state_dict()``."""
    state = dict(state)
    kind = state.pop("kind", "mmp")
    if kind not in OBJECTIVES:
        raise ValueError(f"unknown objective kind {kind!r}; known: {sorted(OBJECTIVES)}")
    return OBJECTIVES[kind](**state)
