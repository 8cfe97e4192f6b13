"""Per-voxel workspace features of a scene of boxes, and the hidden preferences of the generated experts.

Every voxel centre x of the task's :class:`~learch_torch.tasks.arm.field.CostGrid` gets (all from the exact
box geometry, so a scene file of any layout has them):

- ``constant``;
- ``near_005 .. near_040``: ``exp(-d+(x) / s)`` for s = 5, 10, 20, 40 cm, d+ the distance to the nearest box
  surface (0 inside);
- ``inside``: the centre lies inside a box;
- ``height``: z above the robot's base plate (m);
- ``above_010``, ``above_030``: ``exp(-h(x) / s)``, h the height above the highest box top directly below x
  (the floor if none; "over a surface");
- ``beside_010``, ``beside_025``: ``exp(-e(x) / s)``, e the horizontal distance to the nearest box whose
  vertical extent holds x's height and whose footprint does not hold x ("beside a piece of furniture").

A hidden preference (:data:`PREFERENCES`) is a positive function of these features, 1 far from everything (the
learner's initial uniform cost) and up to 11.5 where the preference bites; the generated experts plan with it as
their cost field (so it is representable by the learner, up to its regressor).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch

from learch_torch.chomp.scene import Scene

__all__ = ["FEATURE_NAMES", "PREFERENCES", "PREFERENCE_TEXT", "voxel_features", "preference_costs"]

FEATURE_NAMES = (
    "constant",
    "near_005",
    "near_010",
    "near_020",
    "near_040",
    "inside",
    "height",
    "above_010",
    "above_030",
    "beside_010",
    "beside_025",
)
_F = {n: i for i, n in enumerate(FEATURE_NAMES)}
FLOOR = -0.75  # the floor's top in the household scenes (m); "height above what is below" is capped by it


def voxel_features(scene: Scene, centers: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """``(M, 3)`` voxel centres -> ``(M, len(FEATURE_NAMES))`` float32 features.

    Args:
        scene: the boxes (yaw turns the footprints).
        centers: world coordinates (m).
        chunk: centres per block (bounds memory at ``chunk x boxes``).
    """
    c = np.asarray(centers, dtype=np.float64)
    d = scene.signed_distance(torch.from_numpy(c)).numpy()
    bc = np.array([b.center for b in scene.boxes])  # (K, 3)
    half = np.array([b.size for b in scene.boxes]) / 2
    cos = np.cos([b.yaw for b in scene.boxes])
    sin = np.sin([b.yaw for b in scene.boxes])
    top, bottom = bc[:, 2] + half[:, 2], bc[:, 2] - half[:, 2]
    h_below = np.empty(len(c))
    beside = np.empty(len(c))
    for i in range(0, len(c), chunk):
        p = c[i : i + chunk, None, :] - bc[None]  # (n, K, 3)
        lx = cos * p[..., 0] + sin * p[..., 1]
        ly = -sin * p[..., 0] + cos * p[..., 1]
        qx, qy = np.abs(lx) - half[:, 0], np.abs(ly) - half[:, 1]
        horiz = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0))  # (n, K) distance to each footprint
        z = c[i : i + chunk, 2:3]
        over = (horiz == 0) & (top[None] <= z + 1e-9)
        support = np.where(over, top[None], -np.inf).max(1)
        h_below[i : i + chunk] = z[:, 0] - np.maximum(support, FLOOR)
        level = (bottom[None] <= z) & (z <= top[None] + 0.05) & (horiz > 0)
        beside[i : i + chunk] = np.where(level, horiz, np.inf).min(1)
    dpos = np.maximum(d, 0.0)
    h_below = np.maximum(h_below, 0.0)
    cols = [
        np.ones(len(c)),
        np.exp(-dpos / 0.05),
        np.exp(-dpos / 0.10),
        np.exp(-dpos / 0.20),
        np.exp(-dpos / 0.40),
        (d < 0).astype(np.float64),
        c[:, 2],
        np.exp(-h_below / 0.10),
        np.exp(-h_below / 0.30),
        np.exp(-beside / 0.10),
        np.exp(-beside / 0.25),
    ]
    return np.stack(cols, 1).astype(np.float32)


def _above(f: np.ndarray) -> np.ndarray:
    """Pass above the furniture, not beside it: cheap high over surfaces, dear beside them."""
    return 1.0 + 7.5 * f[:, _F["beside_010"]] + 3.0 * f[:, _F["above_010"]]


def _clear(f: np.ndarray) -> np.ndarray:
    """Keep the whole arm well away from every surface."""
    return 1.0 + 7.5 * f[:, _F["near_010"]]


def _high(f: np.ndarray) -> np.ndarray:
    """Stay high: the lower over what lies beneath, the dearer."""
    return 1.0 + 6.0 * f[:, _F["above_030"]]


PREFERENCES: dict[str, Callable[[np.ndarray], np.ndarray]] = {"above": _above, "clear": _clear, "high": _high}
PREFERENCE_TEXT = {
    "above": "1 + 7.5 exp(-beside/0.10 m) + 3 exp(-height over the surface below/0.10 m)",
    "clear": "1 + 7.5 exp(-distance to the nearest surface/0.10 m)",
    "high": "1 + 6 exp(-height over the surface below/0.30 m)",
}


def preference_costs(name: str, features: np.ndarray) -> np.ndarray:
    """``(M,)`` float64 hidden cost per voxel of preference ``name`` (ValueError naming the known ones)."""
    if name not in PREFERENCES:
        raise ValueError(f"task.preference must be one of {sorted(PREFERENCES)}, got {name!r}")
    out = PREFERENCES[name](np.asarray(features, dtype=np.float64))
    assert np.all(out > 0) and math.isfinite(float(out.max()))
    return out
