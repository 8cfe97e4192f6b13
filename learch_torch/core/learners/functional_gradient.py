"""Functional-gradient LEARCH, written once against the :class:`~learch_torch.core.example.Example` interface.

A learner turns one iteration's loss-augmented plans into a new :class:`Term` of the cost function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.impulses import ImpulseSet, build_impulses
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings, ShardContext
from learch_torch.core.learners.novelty import NoveltySettings
from learch_torch.core.regressors import MLPEnsembleRegressor, Regressor
from learch_torch.core.step_sizes import StepSize


@dataclass
class FunctionalGradientLearch(ObjectiveSettings, NoveltySettings):
    """LEARCH by functional gradient: fit a regressor to the impulses of Eq. 6.2, step along it.

    ``link="exp"`` is exponentiated LEARCH (Algorithm 11: log-cost s += alpha_t h_t, cost = exp(s));
    ``link="linear"`` is the additive variant (gradient boosting, 6.3) with costs truncated at ``min_cost``.

    Args:
        regressor: fits h_t to an :class:`ImpulseSet`.
        step_size: alpha_t schedule.
        link: ``exp`` or ``linear``.
        min_cost: truncation of the linear link.
        loss_floor, normalize, objective_kind: the objective (:class:`ObjectiveSettings`); impulse normalisation
            ``none`` | ``path_length`` | ``example``.
        l2: L2 functional regularisation lambda (4.3.1); 0 disables it (early stopping regularises instead).
        novelty, novelty_clusters, novelty_quantile, novelty_cap: the novelty prior
            (:class:`~learch_torch.core.learners.novelty.NoveltySettings`; 0 disables it).
    """

    regressor: Regressor = field(default_factory=MLPEnsembleRegressor)
    step_size: StepSize = field(default_factory=StepSize)
    link: str = "exp"
    min_cost: float = 1e-3

    def __post_init__(self) -> None:
        _ = self.objective  # validates loss_floor, normalize, l2 and objective_kind
        self._check_novelty()

    def init_model(self, standardizer: Standardizer) -> CostFunction:
        return CostFunction(standardizer, link=self.link, min_cost=self.min_cost)

    @property
    def receptive_field(self) -> int:
        """r of a convolutional regressor (its impulses are r x r patches), 0 for row-wise regressors."""
        return int(getattr(self.regressor, "receptive_field", 0) or 0)

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        scores = [s.cpu().numpy() for s in data.scores] if self.l2 > 0 else None
        if self.receptive_field and any(s is None for s in data.examples.shapes):
            raise ValueError(
                "regressor=cnn needs features on an image grid (examples with a grid shape, e.g. task=navigation); "
                "this task's feature blocks have none: use a row-wise regressor (regressor=mlp_ensemble)"
            )
        imp = build_impulses(
            data.examples,
            [p.visitation for p in data.aug_plans],
            normalize=self.normalize,
            scores=scores,
            l2=self.l2,
            transform=model.standardizer,
            patch=self.receptive_field,
        )
        return self.fit_impulses(imp, data.t, data.generator, data.examples.dim)

    def fit_impulses(self, imp: ImpulseSet, t: int, generator: torch.Generator, dim: int) -> IterationOutput:
        """The step of iteration t on gathered impulses (standardised rows): fit h_t, term ``alpha_t h_t``.

        Args:
            imp: the impulses of every training example (what the Ray workers send back).
            t: iteration number (the step size alpha_t).
            generator: the run's generator (the fit's bootstrap).
            dim: feature dimension d (for the zero function when there is no impulse).
        """
        alpha = self.step_size(t)
        if len(imp) == 0:  # every demonstration already optimal with margin: nothing to correct
            fn = self.regressor.zero(dim)
            return IterationOutput(Term(fn, 0.0), {"fit/loss": 0.0, "step_size": alpha, "impulses": 0.0}, imp)
        fn, fit_loss = self.regressor.fit(imp, generator)
        stats: dict[str, Any] = {"fit/loss": fit_loss, "step_size": alpha, "impulses": float(len(imp))}
        return IterationOutput(Term(fn, alpha), stats, imp)

    def shard_settings(self, block_rows: Any) -> dict[str, Any]:
        """Shards build the impulses (Eq. 6.2, with the l2 term's scores); no design, no bundle."""
        if self.receptive_field:  # shards gather feature rows, not the patches a convolutional regressor fits
            raise ValueError("regressor=cnn trains in one process only: use trainer.backend=local")
        return {"normalize": self.normalize, "l2": self.l2, "impulses": True, "design": None, "bundle": None}

    def sharded_step(self, model: CostFunction, ctx: ShardContext) -> IterationOutput:
        """Fit the regressor to the gathered impulses, as :meth:`update` does to its own."""
        return self.fit_impulses(ctx.impulses(), ctx.t, ctx.generator, ctx.dim)


def ExponentiatedLearch(*, novelty: float = 1.0, **kwargs: Any) -> FunctionalGradientLearch:  # noqa: N802
    """Exponentiated functional-gradient LEARCH (Algorithm 11): :class:`FunctionalGradientLearch` with
    ``link="exp"`` and the novelty prior on (``novelty`` 1.0, chosen by a scan on data seeds 3-4, disjoint from
    the reported ones; a task may switch it off: ``task.learner_defaults``)."""
    return FunctionalGradientLearch(link="exp", novelty=novelty, **kwargs)


ADDITIVE_STEP = StepSize("sqrt", 0.5)
"""Additive LEARCH's default step sizes (a frozen dataclass: one shared instance is safe)."""


def AdditiveLearch(  # noqa: N802 - a config target
    *, min_cost: float = 0.01, step_size: StepSize = ADDITIVE_STEP, **kwargs: Any
) -> FunctionalGradientLearch:
    """Additive functional-gradient LEARCH (gradient boosting, 6.3): :class:`FunctionalGradientLearch` with
    ``link="linear"``, costs truncated at ``min_cost`` and steps ``step_size``."""
    return FunctionalGradientLearch(link="linear", min_cost=min_cost, step_size=step_size, **kwargs)
