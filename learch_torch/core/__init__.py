"""Task-agnostic learning: examples, cost functions, impulses, regressors, learners and the training loop."""

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer, Term
from learch_torch.core.example import Example
from learch_torch.core.impulses import ImpulseSet, build_impulses, example_impulses
from learch_torch.core.learners import AdditiveLearch, ExponentiatedLearch, FunctionalGradientLearch
from learch_torch.core.objective import loss_augment, mmp_objective
from learch_torch.core.regressors import LinearFunction, MLPEnsemble, MLPEnsembleRegressor
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.trainer import Trainer, TrainResult

__all__ = [
    "AdditiveLearch",
    "CostFunction",
    "Example",
    "ExponentiatedLearch",
    "FunctionalGradientLearch",
    "ImpulseSet",
    "LinearFunction",
    "MLPEnsemble",
    "MLPEnsembleRegressor",
    "ScoreCache",
    "Standardizer",
    "StepSize",
    "Term",
    "TrainResult",
    "Trainer",
    "build_impulses",
    "example_impulses",
    "loss_augment",
    "mmp_objective",
]
