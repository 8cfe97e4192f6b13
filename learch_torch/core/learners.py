"""LEARCH learners written once against the :class:`~learch_torch.core.example.Example` interface.

A learner turns one iteration's loss-augmented plans into a new :class:`Term` of the cost function.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.example import Example
from learch_torch.core.impulses import ImpulseSet, build_impulses
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.step_sizes import StepSize
from learch_torch.planning.elements import ElementPlan


@dataclass
class IterationInput:
    """What a learner sees at iteration t (1-based).

    Attributes:
        t: iteration number.
        examples: training examples.
        scores: per example (M_i,) float64 current scores s_t(F_i) (cached).
        aug_plans: per example the optimal loss-augmented plan.
        generator: the only source of randomness.
    """

    t: int
    examples: Sequence[Example]
    scores: Sequence[torch.Tensor]
    aug_plans: Sequence[ElementPlan]
    generator: torch.Generator


@dataclass
class IterationOutput:
    term: Term
    stats: dict[str, float] = field(default_factory=dict)
    impulses: ImpulseSet | None = None


class Learner(Protocol):
    """Interface the trainer drives."""

    loss_floor: float

    def init_model(self, standardizer: Standardizer) -> CostFunction: ...

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput: ...

    # Optional: ``state_dict() -> dict`` and ``load_state_dict(dict)`` for state beyond the model (saved in
    # checkpoints and restored on resume, so resumed runs equal uninterrupted ones).


@dataclass
class FunctionalGradientLearch:
    """LEARCH by functional gradient: fit a regressor to the impulses of Eq. 6.2, step along it.

    ``link="exp"`` is exponentiated LEARCH (Algorithm 11: log-cost s += alpha_t h_t, cost = exp(s));
    ``link="linear"`` is the additive variant (gradient boosting, 6.3) with costs truncated at ``min_cost``.

    Args:
        regressor: fits h_t to an :class:`ImpulseSet`.
        step_size: alpha_t schedule.
        link: ``exp`` or ``linear``.
        loss_floor: positive minimum of the loss-augmented costs (see ``loss_augment``).
        normalize: impulse normalisation, ``none`` | ``path_length`` | ``example``.
        l2: L2 functional regularisation lambda (4.3.1); 0 disables it (early stopping regularises instead).
        min_cost: truncation of the linear link.
    """

    regressor: MLPEnsembleRegressor = field(default_factory=MLPEnsembleRegressor)
    step_size: StepSize = field(default_factory=StepSize)
    link: str = "exp"
    loss_floor: float = 0.05
    normalize: str = "path_length"
    l2: float = 0.0
    min_cost: float = 1e-3

    def __post_init__(self) -> None:
        if not self.loss_floor > 0:
            raise ValueError(f"learner.loss_floor must be > 0, got {self.loss_floor!r}")
        if self.l2 < 0:
            raise ValueError(f"learner.l2 must be >= 0, got {self.l2!r}")

    def init_model(self, standardizer: Standardizer) -> CostFunction:
        return CostFunction(standardizer, link=self.link, min_cost=self.min_cost)

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        scores = [s.cpu().numpy() for s in data.scores] if self.l2 > 0 else None
        imp = build_impulses(
            [ex.features for ex in data.examples],
            [ex.demo for ex in data.examples],
            [p.visitation for p in data.aug_plans],
            normalize=self.normalize,
            scores=scores,
            l2=self.l2,
            transform=model.standardizer,
        )
        alpha = self.step_size(data.t)
        if len(imp) == 0:  # every demonstration already optimal with margin: nothing to correct
            fn = _zero_like_regressor(data.examples[0].features.shape[1], self.regressor)
            return IterationOutput(Term(fn, 0.0), {"fit/loss": 0.0, "step_size": alpha, "impulses": 0.0}, imp)
        fn, fit_loss = self.regressor.fit(imp, data.generator)
        stats: dict[str, Any] = {"fit/loss": fit_loss, "step_size": alpha, "impulses": float(len(imp))}
        return IterationOutput(Term(fn, alpha), stats, imp)


def _zero_like_regressor(dim: int, regressor: MLPEnsembleRegressor) -> torch.nn.Module:
    from learch_torch.core.regressors import MLPEnsemble

    return MLPEnsemble(dim, regressor.members, regressor.hidden, regressor.activation).to(regressor.device)


def ExponentiatedLearch(**kwargs: Any) -> FunctionalGradientLearch:  # noqa: N802 - a config target
    """Exponentiated functional-gradient LEARCH (Algorithm 11)."""
    return FunctionalGradientLearch(link="exp", **kwargs)


def AdditiveLearch(**kwargs: Any) -> FunctionalGradientLearch:  # noqa: N802 - a config target
    """Additive functional-gradient LEARCH (gradient boosting, 6.3), costs truncated at ``min_cost``."""
    return FunctionalGradientLearch(link="linear", **kwargs)
