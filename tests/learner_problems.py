"""Small problems with known answers for the learner tests (grids with continuous features, argmin problems)."""

from __future__ import annotations

import numpy as np
import torch

from learch_torch.core import Example
from learch_torch.planning import ArgminPlanner, GridPathPlanner, astar, visitation_from_path
from learch_torch.planning.elements import Visitation
from learch_torch.tasks.navigation.loss import hamming_loss_field


def grid_example(
    features: np.ndarray,
    costs: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    name: str,
    /,
    **info: object,
) -> Example:
    """One demonstration on a square grid: ``features`` (size, size, d), the expert's A* path under ``costs``
    from ``start`` to ``goal``, the Hamming loss field (radius 1.5) scaled by 0.3, and ``info`` holding the path,
    the shape and the extra entries given."""
    size = costs.shape[0]
    path = astar(costs, start, goal).path
    return Example(
        features=torch.from_numpy(features.reshape(-1, features.shape[-1])),
        demo=visitation_from_path(path, size),
        loss=0.3 * hamming_loss_field((size, size), path, 1.5).ravel(),
        planner=GridPathPlanner((size, size), start, goal),
        name=name,
        info={"path": path, "shape": (size, size), **info},
    )


def band_terrain(rng: np.random.Generator, size: int) -> np.ndarray:
    """Terrain labels (size, size): 1 everywhere but a 3-row band of 0 at a random row (drawn from ``rng``) and
    the two outermost columns on each side."""
    terrain = np.ones((size, size), np.int64)
    r = int(rng.integers(3, size - 3))
    terrain[r - 1 : r + 2, :] = 0
    terrain[:, :2] = 0
    terrain[:, -2:] = 0
    return terrain


def noisy_grid_examples(n: int = 3, size: int = 10, seed: int = 0) -> list[Example]:
    """Grids whose cells carry a random texture, a smooth ramp and a constant (no ties between paths): the
    expert's cost is ``1 + 2 * texture``. Each example has its own world (its own feature tensor)."""
    rng = np.random.default_rng(seed)
    out = []
    rows, cols = np.mgrid[0:size, 0:size] / (size - 1)
    for i in range(n):
        texture = rng.random((size, size))
        ramp = 0.5 * rows + 0.3 * cols + 0.1 * rng.random((size, size))
        feats = np.stack([texture, ramp, np.ones_like(texture)], axis=-1).astype(np.float32)
        start, goal = (0, int(rng.integers(0, size))), (size - 1, int(rng.integers(0, size)))
        out.append(grid_example(feats, 1.0 + 2.0 * texture, start, goal, f"grid{i}"))
    return out


def argmin_examples(n: int = 8, candidates: int = 6, seed: int = 0) -> tuple[list[Example], np.ndarray]:
    """Multiclass problems (an argmin over candidates, like footstep prediction): random features [u, v, 1],
    the demonstrated candidate is the cheapest under ``w_true``; loss 1 on every other candidate."""
    rng = np.random.default_rng(seed)
    w_true = np.array([1.5, -1.0, 2.0])
    out = []
    for i in range(n):
        f = np.concatenate([rng.random((candidates, 2)), np.ones((candidates, 1))], axis=1).astype(np.float32)
        k = int(np.argmin(f @ w_true))
        loss = np.ones(candidates)
        loss[k] = 0.0
        out.append(
            Example(
                features=torch.from_numpy(f),
                demo=Visitation(np.array([k]), np.array([1.0])),
                loss=loss,
                planner=ArgminPlanner(candidates),
                name=f"argmin{i}",
            )
        )
    return out, w_true


def nonlinear_terrain_examples(n: int = 4, size: int = 16, seed: int = 0) -> list[Example]:
    """The two-terrain world (a cheap band of terrain A, cost 1, in terrain B, cost 5) seen through one feature
    whose relation to cost is not monotone: v = 0.5 on A, and v in {0, 1} in 2x2 patches on B. No linear cost of
    [v, 1] makes A cheaper than both kinds of B; a nonlinear one (a tree on v) can."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        terrain = band_terrain(rng, size)
        patches = rng.integers(0, 2, (size // 2 + 1, size // 2 + 1)).repeat(2, 0).repeat(2, 1)[:size, :size]
        v = np.where(terrain == 0, 0.5, patches.astype(np.float64))
        feats = np.stack([v, np.ones_like(v)], axis=-1).astype(np.float32)
        costs = np.where(terrain == 0, 1.0, 5.0)
        corners = (0, 0), (size - 1, size - 1)
        out.append(grid_example(feats, costs, *corners, f"nonlinear{i}", hidden_costs=costs, terrain=terrain))
    return out
