"""What every learner is to the trainer: the :class:`Learner` protocol and its per-iteration input and output."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.example import ExampleSet
from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.objective import OBJECTIVES, MMPObjective
from learch_torch.planning.elements import ElementPlan


@dataclass
class IterationInput:
    """What a learner sees at iteration t (1-based).

    Attributes:
        t: iteration number.
        examples: training examples with their feature blocks.
        scores: per example (M_i,) float64 current scores s_t(F_i) (cached; views into per-block scores).
        aug_plans: per example the optimal plan under the objective's augmented costs.
        generator: the only source of randomness.
    """

    t: int
    examples: ExampleSet
    scores: Sequence[torch.Tensor]
    aug_plans: Sequence[ElementPlan]
    generator: torch.Generator


@dataclass
class IterationOutput:
    """A learner's step: the new term of the cost function, statistics to log, and the impulses it fitted."""

    term: Term
    stats: dict[str, float] = field(default_factory=dict)
    impulses: ImpulseSet | None = None


@runtime_checkable
class Learner(Protocol):
    """Interface the trainer drives.

    Learners with state beyond the model (iterate averages, bundles) also offer ``state_dict() -> dict`` and
    ``load_state_dict(dict)``; the trainer saves it in checkpoints and restores it on resume, so resumed runs
    equal uninterrupted ones.
    """

    @property
    def objective(self) -> MMPObjective:
        """The objective (loss floor, normalisation, L2 term) this learner descends."""
        ...

    def init_model(self, standardizer: Standardizer) -> CostFunction: ...

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput: ...


@dataclass
class ObjectiveSettings:
    """The objective's settings as learner config keys (``learner.loss_floor`` etc.), read through
    :attr:`objective`.

    Args:
        loss_floor: positive minimum of the loss-augmented costs.
        normalize: per-example normalisation (see :class:`~learch_torch.core.objective.MMPObjective`).
        l2: lambda of the learner's regulariser.
        objective_kind: ``mmp`` (Eq. 6.1 with loss augmentation) or ``nll`` (Eq. 9.3, for soft planners).
    """

    loss_floor: float = 0.05
    normalize: str = "path_length"
    l2: float = 0.0
    objective_kind: str = "mmp"

    @property
    def objective(self) -> MMPObjective:
        if self.objective_kind not in OBJECTIVES:
            raise ValueError(
                f"learner.objective_kind must be one of {sorted(OBJECTIVES)}, got {self.objective_kind!r}"
            )
        return OBJECTIVES[self.objective_kind](self.loss_floor, self.normalize, self.l2)


def state_of(learner: Any) -> dict[str, Any] | None:
    """The learner's own state for checkpoints, or None when it has none."""
    return learner.state_dict() if hasattr(learner, "state_dict") else None
