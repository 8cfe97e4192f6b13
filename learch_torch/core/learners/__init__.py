"""The LEARCH learner family, each written once against :class:`~learch_torch.core.example.ExampleSet`:
functional-gradient LEARCH (exponentiated, Algorithm 11, and additive), linear MMP (5.3), log-linear LEARCH
(6.4), MmpBoost (Algorithm 12), the functional bundle method (4.3), and the parametric deep learners (one network
trained by Adam: maximum-entropy deep IRL, direct MMP, blackbox differentiation of the planner), and behavioural cloning (a next-move classifier, no cost function)."""

from learch_torch.core.learners.base import (
    IterationInput,
    IterationOutput,
    Learner,
    ObjectiveSettings,
)
from learch_torch.core.learners.bc import BehaviouralCloning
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
from learch_torch.core.learners.parametric import Blackbox, DirectMMP, MaxEntDeep, ParametricLearner

__all__ = [
    "AdditiveLearch",
    "BehaviouralCloning",
    "Blackbox",
    "DirectMMP",
    "ExponentiatedLearch",
    "FunctionalBundle",
    "FunctionalGradientLearch",
    "IterationInput",
    "IterationOutput",
    "Learner",
    "LinearDesign",
    "LinearMMP",
    "LogLinearLearch",
    "MaxEntDeep",
    "MmpBoost",
    "NoveltySettings",
    "ObjectiveSettings",
    "ParametricLearner",
    "SubgradientStep",
    "approximate_projection",
]
