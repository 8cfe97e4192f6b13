"""Footstep planning over explicit lattices (thesis 6.6.2): a biped with a discrete footstep set and a
quadruped on a body-pose lattice with a fixed crawl gait, searched by the compiled graph A* with a per-state
heuristic and a weight. Terrain comes in as a numpy height map; nothing here knows of learners or tasks."""

from learch_torch.planning.footstep.costs import REASONS, PlacementCosts
from learch_torch.planning.footstep.lattice import FootstepLattice, build_lattice
from learch_torch.planning.footstep.planner import (
    BEST_FIRST_WEIGHT,
    FootstepPlan,
    GoalUnreachableError,
    InfeasibleStartError,
    body_cells,
    euclidean_heuristic,
    goal_region,
    grid_heuristic,
    grid_shape,
    nearest_cells,
    perfect_speedup,
    plan_footsteps,
    start_state,
)
from learch_torch.planning.footstep.robots import BIPED_STEPS, QUADRUPED_MOVES, Biped, Quadruped, StepCosts

__all__ = [
    "BEST_FIRST_WEIGHT",
    "BIPED_STEPS",
    "Biped",
    "FootstepLattice",
    "FootstepPlan",
    "GoalUnreachableError",
    "InfeasibleStartError",
    "PlacementCosts",
    "QUADRUPED_MOVES",
    "Quadruped",
    "REASONS",
    "StepCosts",
    "body_cells",
    "build_lattice",
    "euclidean_heuristic",
    "goal_region",
    "grid_heuristic",
    "grid_shape",
    "nearest_cells",
    "perfect_speedup",
    "plan_footsteps",
    "start_state",
]
