"""Pictures of pedestrian prediction over the floor plan: learned cost maps with tracks, occupancy heatmaps and
sampled futures. Each cell becomes a ``scale`` x ``scale`` block; obstacles are dark grey."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.tasks.common.render import costmap_image

OBSTACLE = (60, 60, 60)
OBSERVED, TRUE_FUTURE, PLAN, GOAL = (0, 200, 255), (255, 255, 255), (60, 255, 60), (255, 40, 40)


def _up(img: np.ndarray, scale: int) -> np.ndarray:
    return np.ascontiguousarray(np.kron(img, np.ones((scale, scale, 1), dtype=img.dtype)))


def _line(img: np.ndarray, cells: np.ndarray | None, colour, scale: int, width: int) -> None:
    if cells is None or len(cells) < 1:
        return
    pts = (np.asarray(cells)[:, ::-1] * scale + scale // 2).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(img, [pts], False, (0, 0, 0), width + 2, cv2.LINE_AA)
    cv2.polylines(img, [pts], False, colour, width, cv2.LINE_AA)


def _goal(img: np.ndarray, goal, scale: int) -> None:
    if goal is None:
        return
    c = (int(goal[1] * scale + scale // 2), int(goal[0] * scale + scale // 2))
    cv2.drawMarker(img, c, (0, 0, 0), cv2.MARKER_STAR, 4 * scale, 4)
    cv2.drawMarker(img, c, GOAL, cv2.MARKER_STAR, 4 * scale, 2)


def costmap_picture(
    free: np.ndarray,
    costs: np.ndarray,
    tracks: Sequence[np.ndarray] = (),
    plan: np.ndarray | None = None,
    goal=None,
    scale: int = 5,
) -> np.ndarray:
    """(H s, W s, 3) uint8: log cost map (dark cheap, bright dear) with tracks (cyan) and a plan (green)."""
    img = costmap_image(np.where(free, costs, np.nan))
    img[~free] = OBSTACLE
    img = _up(img, scale)
    for t in tracks:
        _line(img, t, OBSERVED, scale, 1)
    _line(img, plan, PLAN, scale, 2)
    _goal(img, goal, scale)
    return img


def occupancy_picture(
    free: np.ndarray,
    occ: np.ndarray,
    observed: np.ndarray,
    goal,
    true_future: np.ndarray | None = None,
    futures: Sequence[np.ndarray] = (),
    scale: int = 5,
) -> np.ndarray:
    """(H s, W s, 3) uint8: occupancy probabilities as a heatmap over the floor plan, the observed track (cyan),
    sampled futures (thin green), the true future (white) and the goal (red star)."""
    heat = cv2.applyColorMap((255 * np.clip(occ, 0, 1)).astype(np.uint8), cv2.COLORMAP_JET)
    heat = cv2.cvtColor(heat, cv2.COLOR_BGR2RGB).astype(np.float64)
    base = np.full(free.shape + (3,), 255.0)
    a = np.clip(occ, 0, 1)[..., None] ** 0.5
    img = (a * heat + (1 - a) * base).astype(np.uint8)
    img[~free] = OBSTACLE
    img = _up(img, scale)
    for f in futures:
        _line(img, f, PLAN, scale, 1)
    _line(img, observed, OBSERVED, scale, 2)
    _line(img, true_future, TRUE_FUTURE, scale, 2)
    _goal(img, goal, scale)
    return img
