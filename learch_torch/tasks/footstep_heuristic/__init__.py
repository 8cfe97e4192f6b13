"""Learning a footstep planner's heuristic (thesis 6.6.2): a 2-D navigation planner trained by MmpBoost to
reproduce the footstep planner's body trajectories, whose cost-to-go guides the footstep search."""

from learch_torch.tasks.footstep_heuristic.boards import BOARD_FAMILIES, draw_board
from learch_torch.tasks.footstep_heuristic.features import (
    CLEARANCE_NAMES,
    FEATURE_NAMES,
    engineered_costs,
    feature_names,
    map_features,
)
from learch_torch.tasks.footstep_heuristic.learning import (
    Demonstration,
    NavigationHeuristic,
    Query,
    body_path,
    demonstrate,
    engineered_heuristic,
    fit_scale,
    goal_cell,
    loss_field,
    make_examples,
    sample_query,
    train_heuristic,
)

__all__ = [
    "BOARD_FAMILIES",
    "CLEARANCE_NAMES",
    "FEATURE_NAMES",
    "Demonstration",
    "NavigationHeuristic",
    "Query",
    "body_path",
    "demonstrate",
    "draw_board",
    "engineered_costs",
    "engineered_heuristic",
    "feature_names",
    "fit_scale",
    "goal_cell",
    "loss_field",
    "make_examples",
    "map_features",
    "sample_query",
    "train_heuristic",
]
