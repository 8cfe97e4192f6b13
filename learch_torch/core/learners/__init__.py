"""The LEARCH learner family, each written once against :class:`~learch_torch.core.example.ExampleSet`:
functional-gradient LEARCH (exponentiated, Algorithm 11, and additive), linear MMP (5.3), log-linear LEARCH
(6.4), MmpBoost (Algorithm 12) and the functional bundle method (4.3)."""

from learch_torch.core.learners.base import (
    IterationInput,
    IterationOutput,
    Learner,
    ObjectiveSettings,
)
from learch_torch.core.learners.bundle import FunctionalBundle
from learch_torch.core.learners.functional_gradient import (
    AdditiveLearch,
    ExponentiatedLearch,
    FunctionalGradientLearch,
)
from learch_torch.core.learners.linear_mmp import (
    LinearDesign,
    LinearMMP,
    SubgradientStep,
    approximate_projection,
)
from learch_torch.core.learners.loglinear import LogLinearLearch
from learch_torch.core.learners.mmpboost import MmpBoost
from learch_torch.core.learners.novelty import NoveltySettings

__all__ = [
    "AdditiveLearch",
    "ExponentiatedLearch",
    "FunctionalBundle",
    "FunctionalGradientLearch",
    "IterationInput",
    "IterationOutput",
    "Learner",
    "LinearDesign",
    "LinearMMP",
    "LogLinearLearch",
    "MmpBoost",
    "NoveltySettings",
    "ObjectiveSettings",
    "SubgradientStep",
    "approximate_projection",
]
