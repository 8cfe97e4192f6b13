"""Pictures of navigation results (after thesis Fig. 5.4): the image and the learned cost map side by side with
the demonstration, the loss-augmented plan and the learned plan, start and goal marked, a legend, a colour bar
of the cost map and a title stating the costs.

Paths are drawn with a dark outline in colours that stand out on every terrain of the imagery and on the cost
map's colour scale (cyan, white, magenta), the demonstration widest so a learned path on top of it stays
visible. Small maps are enlarged by an integer factor (each cell a block of pixels), large ones reduced so a
panel is at most ``max_side`` pixels; line widths follow the panel size.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.tasks.common.render import (
    BACKGROUND,
    ColourBar,
    Mark,
    Scale,
    cost_colours,
    frame,
    log_range,
    marker,
)

DEMO, AUG, PLAN = (0, 225, 255), (255, 255, 255), (255, 40, 220)  # RGB: cyan, white, magenta
OUTLINE = (0, 0, 0)
LABELS = {"demo": "demonstration", "aug": "loss-augmented plan", "plan": "learned plan"}


def _scale(shape: Sequence[int], target: int, max_side: int) -> float:
    side = max(shape[:2])
    if side < target:
        return float(max(1, target // side))
    return min(1.0, max_side / side)


def _resize(arr: np.ndarray, s: float, shape: Sequence[int]) -> np.ndarray:
    size = (max(1, round(shape[1] * s)), max(1, round(shape[0] * s)))
    if s == 1.0:
        return np.ascontiguousarray(arr)
    interp = cv2.INTER_NEAREST if s > 1 else cv2.INTER_AREA
    return np.ascontiguousarray(cv2.resize(arr, size, interpolation=interp))


def line_width(panel_side: int) -> int:
    """Path line width in pixels for a panel of this size (3 at 384 pixels)."""
    return max(3, round(panel_side / 128))


def _points(path: np.ndarray, s: float) -> np.ndarray:
    return np.round((np.asarray(path)[:, ::-1] + 0.5) * s - 0.5).astype(np.int32).reshape(-1, 1, 2)


def _draw_paths(img: np.ndarray, paths: dict[str, np.ndarray | None], s: float, lw: int) -> None:
    widths = {"demo": lw + 2, "aug": lw, "plan": max(2, lw - 1)}
    colours = {"demo": DEMO, "aug": AUG, "plan": PLAN}
    for key in ("demo", "aug", "plan"):
        path = paths.get(key)
        if path is None or len(path) == 0:
            continue
        pts = _points(path, s)
        cv2.polylines(img, [pts], False, OUTLINE, widths[key] + 2, cv2.LINE_AA)
        cv2.polylines(img, [pts], False, colours[key], widths[key], cv2.LINE_AA)


def _draw_ends(img: np.ndarray, start, goal, s: float, lw: int) -> None:
    r = lw + 3
    for cell, kind in ((start, "start"), (goal, "goal")):
        if cell is not None:
            pt = _points(np.asarray([cell]), s)[0, 0]
            marker(img, (int(pt[0]), int(pt[1])), kind, r)


def legend(paths: dict[str, np.ndarray | None], ends: bool) -> list[Mark]:
    """The legend of a picture with these paths (and start and goal when ``ends``)."""
    colours = {"demo": DEMO, "aug": AUG, "plan": PLAN}
    marks = [Mark(LABELS[k], colours[k]) for k in ("demo", "aug", "plan") if paths.get(k) is not None]
    if ends:
        marks += [Mark("start", (255, 255, 255), "start"), Mark("goal", (255, 255, 255), "goal")]
    return marks


def _picture(
    bases: list[np.ndarray],
    costs: np.ndarray,
    paths: dict[str, np.ndarray | None],
    start,
    goal,
    title: str | None,
    target: int,
    max_side: int,
) -> np.ndarray:
    """Panels (each an enlarged or reduced base picture with paths and markers) + colour bar, title, legend."""
    shape = costs.shape
    s = _scale(shape, target, max_side)
    if start is None or goal is None:
        for key in ("demo", "plan", "aug"):
            p = paths.get(key)
            if p is not None and len(p):
                start = tuple(p[0]) if start is None else start
                goal = tuple(p[-1]) if goal is None else goal
                break
    arr = np.asarray(costs, np.float64)
    logc = np.log(np.maximum(_resize(arr, s, shape) if s < 1 else arr, 1e-12))  # reduce first: bounded memory
    lo, hi = log_range(logc)
    cmap = cost_colours(logc, lo, hi)
    if s > 1:
        cmap = _resize(cmap, s, shape)
    panels = []
    for base in bases:
        big = cmap.copy() if base is None else _resize(base, s, shape).copy()
        lw = line_width(max(big.shape[:2]))
        _draw_paths(big, paths, s, lw)
        _draw_ends(big, start, goal, s, lw)
        panels.append(big)
    gap = np.full((panels[0].shape[0], 6, 3), BACKGROUND, np.uint8)
    body = np.concatenate([x for p in panels for x in (p, gap)][:-1], axis=1)
    bar = ColourBar(lo, hi, "learned cost per cell (log scale)")
    pixels = panels[0].shape[1] / shape[1]
    marks = legend(paths, start is not None)
    return frame(body, title or f"learned costs ({shape[0]}x{shape[1]} cells)", marks, bar, Scale(pixels))


def overlay(
    image: np.ndarray,
    costs: np.ndarray,
    demo: np.ndarray | None = None,
    aug: np.ndarray | None = None,
    plan: np.ndarray | None = None,
    target: int = 384,
    *,
    start: Sequence[int] | None = None,
    goal: Sequence[int] | None = None,
    title: str | None = None,
    max_side: int = 1024,
) -> np.ndarray:
    """(h, w, 3) uint8 RGB: title, ``image`` | cost map with the given paths, start and goal, colour bar, legend.

    Args:
        image: (H, W, 3) uint8 RGB.
        costs: (H, W) positive learned costs (drawn log-scaled; the colour bar is labelled in costs).
        demo, aug, plan: (K, 2) paths or None: demonstration, loss-augmented plan, learned plan.
        target: maps smaller than this many pixels are enlarged by an integer factor towards it.
        start, goal: cells to mark (default: the ends of the first given path).
        title: text above the panels (wrapped), e.g. the costs and the cost ratio.
        max_side: larger maps are reduced so a panel has at most this many pixels a side.
    """
    costs = np.asarray(costs)
    paths = {"demo": demo, "aug": aug, "plan": plan}
    return _picture([image, None], costs, paths, start, goal, title, target, max_side)


def costmap_picture(
    costs: np.ndarray,
    plan: np.ndarray | None = None,
    *,
    demo: np.ndarray | None = None,
    start: Sequence[int] | None = None,
    goal: Sequence[int] | None = None,
    title: str | None = None,
    target: int = 384,
    max_side: int = 1024,
) -> np.ndarray:
    """The learned cost map alone, with the path(s), start, goal, colour bar, title and legend."""
    paths = {"demo": demo, "aug": None, "plan": plan}
    return _picture([None], np.asarray(costs), paths, start, goal, title, target, max_side)
