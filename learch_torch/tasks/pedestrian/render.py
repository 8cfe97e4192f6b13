"""Pictures of pedestrian prediction over the floor plan: learned cost maps with tracks, occupancy heatmaps and
sampled futures. Each cell becomes a ``scale`` x ``scale`` block; obstacles are dark grey. Every picture carries
a title, the legend of its marks, a colour bar (learned cost per cell, or visit probability) and a scale bar in
metres where the floor plan's cell size is known, else in cells."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.tasks.common.render import ColourBar, Mark, Scale, costmap_image, frame, log_range

OBSTACLE = (60, 60, 60)
OBSERVED, TRUE_FUTURE, PLAN, GOAL = (0, 200, 255), (255, 255, 255), (60, 255, 60), (255, 40, 40)


def _up(img: np.ndarray, scale: int) -> np.ndarray:
    return np.ascontiguousarray(np.kron(img, np.ones((scale, scale, 1), dtype=img.dtype)))


def _line(img: np.ndarray, cells: np.ndarray | None, colour, scale: int, width: int) -> None:
    if cells is None or len(cells) < 1:
        return
    pts = (np.asarray(cells)[:, ::-1] * scale + scale // 2).astype(np.int32).reshape(-1, 1, 2)
    width *= max(1, scale // 6)  # enlarged small floor plans: lines as wide as the cells allow
    cv2.polylines(img, [pts], False, (0, 0, 0), width + 2, cv2.LINE_AA)
    cv2.polylines(img, [pts], False, colour, width, cv2.LINE_AA)


def _goal(img: np.ndarray, goal, scale: int) -> None:
    if goal is None:
        return
    c = (int(goal[1] * scale + scale // 2), int(goal[0] * scale + scale // 2))
    size = max(12, min(4 * scale, 28))
    cv2.drawMarker(img, c, (0, 0, 0), cv2.MARKER_STAR, size, 4)
    cv2.drawMarker(img, c, GOAL, cv2.MARKER_STAR, size, 2)


def pixels_per_cell(shape: Sequence[int], scale: int | None = None) -> int:
    """``scale``, else 5 pixels per cell, more for a floor plan under 77 cells a side (towards 384 pixels)."""
    return int(scale) if scale is not None else max(5, 384 // max(shape[:2]))


def _scale(scale: int, cell_size: float | None) -> Scale:
    return Scale(scale, "cell") if cell_size is None else Scale(scale / cell_size, "m")


def _marks(track: str | None, *lines: tuple[str, tuple[int, int, int]]) -> list[Mark]:
    marks = [Mark(track, OBSERVED)] if track else []
    marks += [Mark(label, colour) for label, colour in lines]
    return marks + [Mark("goal", GOAL, "star"), Mark("obstacle", OBSTACLE, "square")]


def costmap_picture(
    free: np.ndarray,
    costs: np.ndarray,
    tracks: Sequence[np.ndarray] = (),
    plan: np.ndarray | None = None,
    goal=None,
    scale: int | None = None,
    *,
    cell_size: float | None = None,
    title: str = "learned costs",
    track_label: str = "demonstrated track",
) -> np.ndarray:
    """Log cost map (dark cheap, bright dear) with tracks (cyan) and a plan (green), framed with the title,
    legend, colour bar (learned cost per cell) and scale bar (metres with ``cell_size``, else cells)."""
    scale = pixels_per_cell(free.shape, scale)
    finite = np.log(np.maximum(np.asarray(costs, np.float64)[free], 1e-12))
    img = costmap_image(np.where(free, costs, np.nan))
    img[~free] = OBSTACLE
    img = _up(img, scale)
    for t in tracks:
        _line(img, t, OBSERVED, scale, 1)
    _line(img, plan, PLAN, scale, 2)
    _goal(img, goal, scale)
    marks = _marks(
        track_label if len(tracks) else None,
        *([("learned most likely path", PLAN)] if plan is not None else []),
    )
    bar = ColourBar(*log_range(finite), "learned cost per cell (log scale)")
    return frame(img, title, marks, bar, _scale(scale, cell_size))


def occupancy_picture(
    free: np.ndarray,
    occ: np.ndarray,
    observed: np.ndarray,
    goal,
    true_future: np.ndarray | None = None,
    futures: Sequence[np.ndarray] = (),
    scale: int | None = None,
    *,
    cell_size: float | None = None,
    title: str = "predicted occupancy",
) -> np.ndarray:
    """Occupancy probabilities as a heatmap over the floor plan, the observed track (cyan), sampled futures
    (thin green), the true future (white) and the goal (red star), framed with the title, legend, colour bar
    (probability a cell is visited) and scale bar."""
    scale = pixels_per_cell(free.shape, scale)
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
    lines = ([("sampled futures", PLAN)] if len(futures) else []) + (
        [("true future", TRUE_FUTURE)] if true_future is not None else []
    )
    bar = ColourBar(0.0, 1.0, "probability a cell is visited", cv2.COLORMAP_JET, log=False)
    return frame(img, title, _marks("observed track", *lines), bar, _scale(scale, cell_size))
