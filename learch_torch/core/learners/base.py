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


class ShardContext(Protocol):
    """What a learner's step sees when the examples live on shards (the Ray backend's workers): the gathered
    answers of this iteration and the questions it may ask the shards. Knows no backend.

    Attributes:
        t: iteration number (1-based).
        generator: the run's only source of randomness.
        dim: feature dimension d.
        num_points: training elements in all (every example's rows; the bundle's rho = 1 / N).
        results: the shards' answers to this iteration (``ids``, ``objective``, ``bundle`` parts, ...).
        data: the :class:`IterationInput` of a linear learner's step (plans: the model's, on the shards).
        design: the linear learners' design over the shards (a
            :class:`~learch_torch.core.learners.linear_mmp.LinearDesign` whose questions go to the shards), or
            None when the learner asked for none.
    """

    t: int
    generator: torch.Generator
    dim: int
    num_points: int
    results: Sequence[dict[str, Any]]
    data: IterationInput
    design: Any

    def impulses(self) -> ImpulseSet:
        """The shards' impulses gathered in global example order, standardised as the local learner's."""
        ...

    def add_column(self, fn: torch.nn.Module) -> list[dict[str, Any]]:
        """Every shard evaluates ``fn`` on its elements once and keeps the column; their partial sums."""
        ...

    def rows_of(self, points: Any) -> torch.Tensor:
        """(n, d) raw float32 feature rows at global training ``points`` (n,), from the shards holding them."""
        ...


@runtime_checkable
class ShardedLearner(Protocol):
    """A learner that trains on sharded examples: it says what every shard computes per iteration
    (:meth:`shard_settings`) and takes its step from the gathered answers (:meth:`sharded_step`), the same
    arithmetic in the same order as its local ``update``. A backend knows learners only through this."""

    def shard_settings(self, block_rows: Any) -> dict[str, Any]:
        """What every worker loads: ``normalize``, ``l2`` (0 where the learner's l2 is not the impulses'),
        ``impulses`` (whether shards build impulses), ``design`` (None, or the linear design's ``loss_floor``,
        ``positivity``, ``min_cost``, ``columns``), ``bundle`` (None, or the bundle's shard settings; with
        ``block_rows`` (B + 1,) the global first row of each training block, and the cuts so far)."""
        ...

    def sharded_step(self, model: CostFunction, ctx: ShardContext) -> IterationOutput:
        """The step of iteration ``ctx.t`` from the shards' answers (may ask them further questions)."""
        ...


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
