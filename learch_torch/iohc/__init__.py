"""Gibbs models and inverse optimal heuristic control (thesis chapter 9): energies, the NLL of Eq. 9.3 and its
convex approximations, Algorithm 15 and the three-step strategy, sampled futures."""

from learch_torch.iohc.data import GridDemos
from learch_torch.iohc.grid import momentum_features, optimal_path_features, step_energies
from learch_torch.iohc.objectives import (
    OBJECTIVES,
    StepBatch,
    expert_augmentation,
    nll,
    perceptron,
    soft_backup,
    step_log_probs,
)
from learch_torch.iohc.optimize import FitResult, GibbsModel, algorithm15, per_step_nll, three_step
from learch_torch.iohc.rollout import (
    GridPolicy,
    mass_region,
    occupancy,
    sample_futures,
    summarize,
    track_metrics,
)

__all__ = [
    "GridDemos",
    "momentum_features",
    "optimal_path_features",
    "step_energies",
    "OBJECTIVES",
    "StepBatch",
    "expert_augmentation",
    "nll",
    "perceptron",
    "soft_backup",
    "step_log_probs",
    "FitResult",
    "GibbsModel",
    "algorithm15",
    "per_step_nll",
    "three_step",
    "GridPolicy",
    "mass_region",
    "occupancy",
    "sample_futures",
    "summarize",
    "track_metrics",
]
