"""Log-linear LEARCH (thesis 6.4, Theorem 6.4.1): exponentiated LEARCH whose directions are linear functions.

Projecting the functional gradient (Eq. 6.2) onto linear functions by weighted least squares (4.1.1) gives the
whitened parametric step

    w_{t+1} = w_t - eta_t C_t^{-1} g_t,   C_t = 1/N sum_i F_i diag(mu_i + mu*_i) F_i^T / B_i + ridge,

with g_t the linear-MMP subgradient of Eq. 5.8 (``1/N sum_i F_i (mu_i - mu*_i) / B_i [+ lambda w]``), so the
cost stays log-linear: ``c(x) = exp(w . [x, 1])``, one linear function however many iterations ran. C_t is the
weighted Gram matrix of the impulse data set (each visit of the demonstration and of the loss-augmented plan a
data point with weight mu or mu*); it adapts to the features the two paths see, which removes linear MMP's
sensitivity to feature scaling (6.4.1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.core.example import ExampleSet
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings, ShardContext
from learch_torch.core.learners.linear_mmp import LinearDesign, design_shard_settings
from learch_torch.core.learners.novelty import NoveltySettings
from learch_torch.core.regressors import LinearCombination
from learch_torch.core.step_sizes import StepSize
from learch_torch.planning.elements import ElementPlan


def whitened_step(
    design: LinearDesign,
    plans: Sequence[ElementPlan],
    w: torch.Tensor,
    *,
    normalize: str = "path_length",
    ridge: float = 1e-3,
    l2: float = 0.0,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The direction ``C^{-1} g`` of Theorem 6.4.1.

    Args:
        design: the examples' design matrices [x, 1] (D columns).
        plans: per example the loss-augmented plan mu*_i.
        w: (D,) current weights (for the optional L2 term ``l2 * w`` of g).
        normalize: ``path_length`` (1/B_i, B_i the demonstration's length) or ``none``.
        ridge: added to C as ``ridge * trace(C) / D * I``.
        l2: parametric L2 regularisation lambda.

    Returns:
        (direction (D,), C (D, D), g (D,)), float64; the step is ``w - eta * direction``.
    """
    if normalize not in ("none", "path_length"):
        raise ValueError(f"learner.normalize must be 'none' or 'path_length', got {normalize!r}")
    dim = design.dim
    g = torch.zeros(dim, dtype=torch.float64, device=design.device)
    c = torch.zeros(dim, dim, dtype=torch.float64, device=design.device)
    for gi, ci in design.visit_terms(plans, normalize):
        g += gi
        c += ci
    n = max(design.num_examples, 1)
    g = g / n + l2 * w
    c = c / n
    c = c + ridge * (c.trace() / dim).clamp_min(1e-12) * torch.eye(dim, dtype=torch.float64, device=c.device)
    return torch.linalg.solve(c, g), c, g


@dataclass
class LogLinearLearch(ObjectiveSettings, NoveltySettings):
    """Log-linear LEARCH: ``w <- w - eta_t C_t^{-1} g_t`` (Theorem 6.4.1), cost ``exp(w . [x, 1])``.

    Args:
        step_size: eta_t schedule (constant, alpha0/sqrt(t), alpha0/t).
        ridge: relative Tikhonov term of C_t (see :func:`whitened_step`).
        l2: parametric L2 regularisation lambda (0: none; early stopping regularises).
        loss_floor: minimum of the loss-augmented costs.
        normalize: ``path_length`` or ``none``.
        regressor: accepted for the command line's uniform wiring; the direction is a closed-form linear fit.
        novelty, novelty_clusters, novelty_quantile, novelty_cap: the novelty prior
            (:class:`~learch_torch.core.learners.novelty.NoveltySettings`; 0 disables it).
    """

    step_size: StepSize = field(default_factory=lambda: StepSize("sqrt", 0.5))
    ridge: float = 1e-3
    regressor: Any = None

    def __post_init__(self) -> None:
        _ = self.objective  # validates loss_floor, normalize, l2 and objective_kind
        self._check_novelty()
        if not self.ridge >= 0:
            raise ValueError(f"learner.ridge must be >= 0, got {self.ridge!r}")
        if self.normalize not in ("none", "path_length"):
            raise ValueError(f"learner.normalize must be 'none' or 'path_length', got {self.normalize!r}")
        self._design: LinearDesign | None = None

    def init_model(self, standardizer: Standardizer) -> CostFunction:
        return CostFunction(standardizer, link="exp")

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        if self._design is None or not self._design.matches(data.examples):
            self._design = LinearDesign(
                model.standardizer,
                ExampleSet.of(data.examples),
                loss_floor=self.loss_floor,
                positivity="none",
            )
        return self.step(model, self._design, data)

    def step(self, model: CostFunction, design: LinearDesign, data: IterationInput) -> IterationOutput:
        """One whitened step on ``design`` (local, or the Ray backend's sharded one) with the trainer's plans."""
        w = design.initial_weights(model.init)
        if model.terms and isinstance(
            model.terms[-1].fn, LinearCombination
        ):  # the current log-linear weights
            fn = model.terms[-1].fn
            w = torch.cat([fn.w, fn.bias.reshape(1)]).to(design.device)
        direction, c, g = whitened_step(
            design, data.aug_plans, w, normalize=self.normalize, ridge=self.ridge, l2=self.l2
        )
        eta = self.step_size(data.t)
        stats = {
            "step_size": eta,
            "loglinear/grad_norm": float(g.norm()),
            "loglinear/step_norm": float(eta * direction.norm()),
            "loglinear/cond": float(torch.linalg.cond(c)),
        }
        return IterationOutput(design.term(w - eta * direction), stats)

    def shard_settings(self, block_rows: Any) -> dict[str, Any]:
        """Shards answer the linear design's questions (no positivity projection)."""
        return design_shard_settings(self, "none", 1e-3, columns=False)

    def sharded_step(self, model: CostFunction, ctx: ShardContext) -> IterationOutput:
        """:meth:`step` on the shards' design."""
        return self.step(model, ctx.design, ctx.data)
