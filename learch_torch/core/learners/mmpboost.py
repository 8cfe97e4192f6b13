"""MmpBoost (thesis 6.6, Algorithm 12): a stage-wise LEARCH that turns each fitted regressor into a feature.

Stage t runs linear MMP (the subgradient method of 5.3 with Algorithm 10's projection) on the current feature
set ``[x, 1, h_1(x), ..., h_{t-1}(x)]``, plans the loss-augmented problems under the resulting weights, fits a
regressor h_t to the impulses of Eq. 6.2 on the *base* features x, and appends ``h_t(x)`` as a new feature. The
cost is ``max(w . [x, 1, h_1(x), ..., h_T(x)], min_cost)``: one :class:`LinearCombination`, whose components
the score cache evaluates once each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.core.example import ExampleSet
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings, ShardContext
from learch_torch.core.learners.linear_mmp import (
    LinearDesign,
    SubgradientStep,
    _check_common,
    design_shard_settings,
)
from learch_torch.core.objective import NORMALIZATIONS
from learch_torch.core.regressors import LinearCombination, TreeRegressor


@dataclass
class MmpBoost(ObjectiveSettings):
    """Algorithm 12: per stage, linear MMP on the extended features, then one new learned feature.

    Args:
        regressor: fits h_t to the impulses (trees with 10 leaves as in 6.6.1, or the MLP ensemble).
        inner_iterations: subgradient steps of the inner linear MMP per stage (warm-started, step schedule
            restarted each stage; the first step reuses the trainer's plans).
        step_size: inner steps (:class:`SubgradientStep`).
        l2: lambda of the inner linear MMP (Eq. 5.7).
        inner_average: the stage's weights are the average of its inner iterates (else the last one).
        positivity: Algorithm 10's constraints (see :mod:`learch_torch.core.linear_mmp`).
        loss_floor: minimum of the loss-augmented costs.
        normalize: ``path_length`` or ``none``, for the inner MMP and for the impulses.
        min_cost: truncation of the linear link.
        projection_steps: cap on Algorithm 10's plane projections per call.
    """

    regressor: Any = field(default_factory=TreeRegressor)
    inner_iterations: int = 10
    step_size: SubgradientStep = field(default_factory=SubgradientStep)
    l2: float = 1e-3
    inner_average: bool = True
    positivity: str = "augmented"
    min_cost: float = 1e-3
    projection_steps: int = 10000

    def __post_init__(self) -> None:
        _check_common(self)
        if self.normalize not in NORMALIZATIONS:
            raise ValueError(f"learner.normalize must be one of {NORMALIZATIONS}, got {self.normalize!r}")
        if not isinstance(self.inner_iterations, int) or self.inner_iterations < 1:
            raise ValueError(
                f"learner.inner_iterations must be a positive integer, got {self.inner_iterations!r}"
            )
        if self.regressor is None:
            raise ValueError("MmpBoost needs a regressor (regressor=tree or regressor=mlp_ensemble)")
        self._design: LinearDesign | None = None
        self._components: list[torch.nn.Module] = []

    def init_model(self, standardizer: Standardizer) -> CostFunction:
        return CostFunction(standardizer, link="linear", init=1.0, min_cost=self.min_cost)

    def _prepare(self, model: CostFunction, data: IterationInput) -> tuple[LinearDesign, torch.Tensor]:
        """The design with one column per learned feature, and the current weights (from the model)."""
        current = model.terms[-1].fn if model.terms else None
        comps = list(current.components) if isinstance(current, LinearCombination) else []
        fresh = self._design is None or not self._design.matches(data.examples)
        if (
            fresh
            or len(comps) != len(self._components)
            or any(a is not b for a, b in zip(comps, self._components, strict=True))
        ):  # first call, or resumed from a checkpoint: rebuild the learned columns from the model's components
            self._design = LinearDesign(
                model.standardizer,
                ExampleSet.of(data.examples),
                loss_floor=self.loss_floor,
                positivity=self.positivity,
                min_cost=self.min_cost,
            )
            for comp in comps:
                self._design.add_learned(model, comp)
            self._components = comps
        return self._design, self._weights(model, self._design)

    def _weights(self, model: CostFunction, design: LinearDesign) -> torch.Tensor:
        """The current weights [w, bias, gamma] (from the model's combination, else the initial ones)."""
        current = model.terms[-1].fn if model.terms else None
        if isinstance(current, LinearCombination):
            w = torch.cat([current.w, current.bias.reshape(1), current.gamma]).to(design.device)
        else:
            w = design.initial_weights(model.init)
        return w

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        design, w = self._prepare(model, data)
        return self.step(model, design, w, data)

    def step(
        self, model: CostFunction, design: LinearDesign, w: torch.Tensor, data: IterationInput
    ) -> IterationOutput:
        """One stage on ``design`` (local, or the Ray backend's sharded one) from weights ``w``."""
        # Line 6 of Algorithm 12: linear MMP on the current features, warm-started at the current weights.
        total, n, risk, proj = torch.zeros_like(w), 0, 0.0, 0
        plans = data.aug_plans
        for k in range(1, self.inner_iterations + 1):
            if k > 1:
                plans = design.aug_plans(w)
            risk, grad = design.risk_and_subgradient(w, self.l2, self.normalize, plans)
            w, info = design.project(w - self.step_size(k, self.l2) * grad, self.projection_steps)
            total, n, proj = total + w, n + 1, proj + info.steps
        w = total / n if self.inner_average else w
        # Lines 7-13: impulses under the stage's weights, a regressor on the base features, a new feature.
        imp = design.impulses(design.aug_plans(w), self.normalize, model.standardizer)
        stats = {"mmp/risk": risk, "mmp/projection_steps": float(proj), "impulses": float(len(imp))}
        if len(imp) == 0:  # the demonstrations are optimal with margin: nothing left to learn
            return IterationOutput(design.term(w, self._components), {**stats, "fit/loss": 0.0}, imp)
        h, fit_loss = self.regressor.fit(imp, data.generator)
        h.requires_grad_(False)
        design.add_learned(model, h)
        self._components = [*self._components, h]
        w = torch.cat(
            [w, torch.zeros(1, dtype=w.dtype, device=w.device)]
        )  # the new feature enters with weight 0
        stats.update({"fit/loss": fit_loss, "mmpboost/features": float(len(self._components))})
        return IterationOutput(design.term(w, self._components), stats, imp)

    def shard_settings(self, block_rows: Any) -> dict[str, Any]:
        """Shards answer the linear design's questions with one column per learned feature."""
        return design_shard_settings(self, self.positivity, self.min_cost, columns=True)

    def sharded_step(self, model: CostFunction, ctx: ShardContext) -> IterationOutput:
        """:meth:`step` on the shards' design, whose learned columns are the model's components."""
        current = model.terms[-1].fn if model.terms else None
        self._components = list(current.components) if isinstance(current, LinearCombination) else []
        ctx.design.columns = len(self._components)
        return self.step(model, ctx.design, self._weights(model, ctx.design), ctx.data)
