"""Task-agnostic learning: examples, cost functions, impulses, regressors, learners and the training loop."""

from learch_torch.core.bundle import FunctionalBundle
from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer, Term
from learch_torch.core.distill import distill
from learch_torch.core.example import Example
from learch_torch.core.impulses import ImpulseSet, build_impulses, example_impulses
from learch_torch.core.learners import AdditiveLearch, ExponentiatedLearch, FunctionalGradientLearch
from learch_torch.core.linear_mmp import LinearMMP, SubgradientStep, approximate_projection
from learch_torch.core.loglinear import LogLinearLearch
from learch_torch.core.mmpboost import MmpBoost
from learch_torch.core.objective import loss_augment, mmp_objective
from learch_torch.core.regressors import (
    LinearCombination,
    LinearFunction,
    LinearRegressor,
    MLPEnsemble,
    MLPEnsembleRegressor,
    RegressionTree,
    TreeRegressor,
)
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.trainer import Trainer, TrainResult

__all__ = [
    "AdditiveLearch",
    "CostFunction",
    "Example",
    "ExponentiatedLearch",
    "FunctionalBundle",
    "FunctionalGradientLearch",
    "ImpulseSet",
    "LinearCombination",
    "LinearFunction",
    "LinearMMP",
    "LinearRegressor",
    "LogLinearLearch",
    "MLPEnsemble",
    "MLPEnsembleRegressor",
    "MmpBoost",
    "RegressionTree",
    "ScoreCache",
    "Standardizer",
    "StepSize",
    "SubgradientStep",
    "Term",
    "TrainResult",
    "Trainer",
    "TreeRegressor",
    "approximate_projection",
    "build_impulses",
    "distill",
    "example_impulses",
    "loss_augment",
    "mmp_objective",
]
