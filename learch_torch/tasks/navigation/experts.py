"""Hidden ground-truth costs of the experts, and their demonstrations (optimal paths under those costs).

Two experts on the same images (thesis Fig. 5.3): ``road`` follows roads and avoids vegetation; ``stealthy``
keeps to cover, preferring trees and the grass next to them and avoiding roads and open ground.
"""

from __future__ import annotations

import cv2
import numpy as np

from learch_torch.planning import astar
from learch_torch.tasks.navigation.world import BUILDING, GRASS, ROAD, TREES, WATER

EXPERTS = ("road", "stealthy")


def expert_costs(classes: np.ndarray, expert: str) -> np.ndarray:
    """(H, W) float64 hidden costs of ``expert`` on a class map."""
    if expert == "road":
        table = {GRASS: 4.0, ROAD: 1.0, TREES: 12.0, BUILDING: 60.0, WATER: 40.0}
        costs = np.zeros(classes.shape)
        for cls, c in table.items():
            costs[classes == cls] = c
        return costs
    if expert == "stealthy":
        trees = (classes == TREES).astype(np.uint8)
        dist = cv2.distanceTransform(1 - trees, cv2.DIST_L2, 5).astype(np.float64)
        costs = 2.0 + 8.0 * np.minimum(1.0, dist / 8.0)  # grass: cheap near cover, dear in the open
        costs[classes == TREES] = 1.5
        costs[classes == ROAD] = 14.0
        costs[classes == BUILDING] = 60.0
        costs[classes == WATER] = 40.0
        return costs
    raise ValueError(f"expert must be one of {EXPERTS}, got {expert!r}")


def sample_endpoints(
    classes: np.ndarray, rng: np.random.Generator, min_distance: float, tries: int = 200
) -> tuple[tuple[int, int], tuple[int, int]]:
    """Two random cells on passable terrain (not building or water) at least ``min_distance`` apart."""
    ok = np.argwhere((classes != BUILDING) & (classes != WATER))
    if len(ok) < 2:
        raise ValueError("world has fewer than two passable cells")
    best = None
    for _ in range(tries):
        a, b = ok[rng.integers(len(ok))], ok[rng.integers(len(ok))]
        d = float(np.hypot(*(a - b)))
        if best is None or d > best[0]:
            best = (d, a, b)
        if d >= min_distance:
            break
    _, a, b = best
    return (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))


def demonstrate(costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """The expert's demonstration: its optimal path (K, 2) under its hidden costs."""
    return astar(costs, start, goal).path
