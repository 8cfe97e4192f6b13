"""Held-out navigation metrics: cost ratio under the hidden costs and path match."""

from __future__ import annotations

import numpy as np

from learch_torch.planning import path_weights
from learch_torch.tasks.navigation.loss import path_distance


def path_cost(costs: np.ndarray, path: np.ndarray) -> float:
    """Cost of a grid path (K, 2) under the geometric edge model."""
    return float(np.dot(path_weights(path), costs[path[:, 0], path[:, 1]]))


def cost_ratio(hidden_costs: np.ndarray, learned_path: np.ndarray, expert_path: np.ndarray) -> float:
    """Hidden cost of the learned path / hidden cost of the expert's path (1 is perfect, >= 1 when the expert is
    optimal under its costs)."""
    return path_cost(hidden_costs, learned_path) / path_cost(hidden_costs, expert_path)


def path_match(
    learned_path: np.ndarray, expert_path: np.ndarray, shape: tuple[int, int], radius: float = 3.0
) -> float:
    """Fraction of learned-path cells within ``radius`` cells of the expert path."""
    d = path_distance(shape, expert_path)
    return float(np.mean(d[learned_path[:, 0], learned_path[:, 1]] <= radius))
