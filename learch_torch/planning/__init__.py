"""Planners: a compiled A*/Dijkstra core for grids and graphs behind a small typed API."""

from learch_torch.planning.elements import (
    ArgminPlanner,
    BatchElementPlanner,
    ElementPlan,
    ElementPlanner,
    GraphPathPlanner,
    GridPathPlanner,
    Visitation,
    plan_many,
    visitation_from_path,
)
from learch_torch.planning.errors import NoPathError
from learch_torch.planning.graph import GraphPlanResult, graph_astar, graph_dijkstra
from learch_torch.planning.grid import PlanProblem, PlanResult, astar, astar_batch, cost_to_go, path_weights

__all__ = [
    "ArgminPlanner",
    "BatchElementPlanner",
    "ElementPlan",
    "ElementPlanner",
    "GraphPathPlanner",
    "GridPathPlanner",
    "Visitation",
    "plan_many",
    "visitation_from_path",
    "path_weights",
    "GraphPlanResult",
    "NoPathError",
    "PlanProblem",
    "PlanResult",
    "astar",
    "astar_batch",
    "cost_to_go",
    "graph_astar",
    "graph_dijkstra",
]
