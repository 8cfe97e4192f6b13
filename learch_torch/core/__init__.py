"""Task-agnostic learning: examples, cost functions, impulses, regressors, learners and the training loop."""

from typing import TYPE_CHECKING

from learch_torch.core.conv import CNNRegressor, ConvEnsemble
from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer, Term
from learch_torch.core.distill import distill
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.impulses import ImpulseSet, build_impulses, example_impulses
from learch_torch.core.learners import (
    AdditiveLearch,
    ExponentiatedLearch,
    FunctionalBundle,
    FunctionalGradientLearch,
    Learner,
    LinearMMP,
    LogLinearLearch,
    MmpBoost,
    SubgradientStep,
    approximate_projection,
)
from learch_torch.core.objective import MMPObjective, NLLObjective, loss_augment, mmp_objective
from learch_torch.core.regressors import (
    LinearCombination,
    LinearFunction,
    LinearRegressor,
    MLPEnsemble,
    MLPEnsembleRegressor,
    RegressionTree,
    Regressor,
    TreeRegressor,
)
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.task import DataFormat, Prediction, Task, TaskHooks
from learch_torch.core.trainer import Trainer, TrainResult

__all__ = [
    "AdditiveLearch",
    "CNNRegressor",
    "ConvEnsemble",
    "CostFunction",
    "DataFormat",
    "Example",
    "ExampleSet",
    "ExponentiatedLearch",
    "FunctionalBundle",
    "FunctionalGradientLearch",
    "ImpulseSet",
    "Learner",
    "LinearCombination",
    "LinearFunction",
    "LinearMMP",
    "LinearRegressor",
    "LogLinearLearch",
    "MLPEnsemble",
    "MLPEnsembleRegressor",
    "MMPObjective",
    "MmpBoost",
    "NLLObjective",
    "Prediction",
    "RegressionTree",
    "Regressor",
    "ScoreCache",
    "Standardizer",
    "StepSize",
    "SubgradientStep",
    "Task",
    "TaskHooks",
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

if TYPE_CHECKING:  # pragma: no cover - static protocol checks (mypy in `make test`), nothing at run time
    LEARNERS: tuple[type[Learner], ...] = (
        FunctionalGradientLearch,
        LinearMMP,
        LogLinearLearch,
        MmpBoost,
        FunctionalBundle,
    )
    REGRESSORS: tuple[type[Regressor], ...] = (
        MLPEnsembleRegressor,
        TreeRegressor,
        LinearRegressor,
        CNNRegressor,
    )
