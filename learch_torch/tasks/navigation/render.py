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

from learch_torch.tasks.common.render import cost_colours, log_range

DEMO, AUG, PLAN = (0, 225, 255), (255, 255, 255), (255, 40, 220)  # RGB: cyan, white, magenta
OUTLINE, BACKGROUND, TEXT = (0, 0, 0), (250, 250, 250), (20, 20, 20)
LABELS = {"demo": "demonstration", "aug": "loss-augmented plan", "plan": "learned plan"}
_FONT, _FS = cv2.FONT_HERSHEY_SIMPLEX, 0.45
_LINE = 20  # pixels per text line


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


def _marker(img: np.ndarray, xy: tuple[int, int], kind: str, r: int) -> None:
    x, y = xy
    if kind == "start":
        cv2.circle(img, (x, y), r + 1, OUTLINE, -1, cv2.LINE_AA)
        cv2.circle(img, (x, y), r, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.circle(img, (x, y), max(1, r // 2), (40, 200, 40), -1, cv2.LINE_AA)
    else:
        cv2.rectangle(img, (x - r - 1, y - r - 1), (x + r + 1, y + r + 1), OUTLINE, -1)
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), (255, 255, 255), -1)
        q = max(1, r // 2)
        cv2.rectangle(img, (x - q, y - q), (x + q, y + q), (220, 30, 30), -1)


def _draw_ends(img: np.ndarray, start, goal, s: float, lw: int) -> None:
    r = lw + 3
    for cell, kind in ((start, "start"), (goal, "goal")):
        if cell is not None:
            pt = _points(np.asarray([cell]), s)[0, 0]
            _marker(img, (int(pt[0]), int(pt[1])), kind, r)


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour=TEXT, fs: float = _FS) -> None:
    cv2.putText(img, text, org, _FONT, fs, colour, 1, cv2.LINE_AA)


def _wrap(text: str, width: int) -> list[str]:
    lines: list[str] = []
    for para in text.split("\n"):
        cur = ""
        for word in para.split(" "):
            trial = f"{cur} {word}".strip()
            if cur and cv2.getTextSize(trial, _FONT, _FS, 1)[0][0] > width:
                lines.append(cur)
                cur = word
            else:
                cur = trial
        lines.append(cur)
    return lines


def _colour_bar(height: int, lo: float, hi: float) -> np.ndarray:
    """(height, 78, 3) strip: the cost colour scale (bright = dear at the top) with cost labels (log scale)."""
    bar = np.full((height, 78, 3), BACKGROUND, np.uint8)
    top, bottom = 24, height - 8
    n = max(2, bottom - top)
    ramp = np.linspace(hi, lo, n)[:, None] * np.ones((1, 14))
    bar[top : top + n, 4:18] = cost_colours(ramp, lo, hi)
    cv2.rectangle(bar, (3, top - 1), (18, top + n), OUTLINE, 1)
    _text(bar, "cost", (2, 13))
    for frac in (0.0, 0.5, 1.0):
        y = int(top + frac * (n - 1))
        value = float(np.exp(hi + frac * (lo - hi)))
        cv2.line(bar, (18, y), (22, y), OUTLINE, 1)
        _text(bar, f"{value:.3g}", (24, min(height - 3, max(12, y + 4))), fs=0.4)
    return bar


def _legend(width: int, paths: dict[str, np.ndarray | None], ends: bool, lw: int) -> np.ndarray:
    row = np.full((_LINE + 8, width, 3), BACKGROUND, np.uint8)
    x, y = 8, _LINE // 2 + 4
    colours = {"demo": DEMO, "aug": AUG, "plan": PLAN}
    for key in ("demo", "aug", "plan"):
        if paths.get(key) is None:
            continue
        cv2.line(row, (x, y), (x + 26, y), OUTLINE, lw + 2, cv2.LINE_AA)
        cv2.line(row, (x, y), (x + 26, y), colours[key], lw, cv2.LINE_AA)
        _text(row, LABELS[key], (x + 32, y + 5))
        x += 40 + cv2.getTextSize(LABELS[key], _FONT, _FS, 1)[0][0]
    if ends:
        for kind in ("start", "goal"):
            _marker(row, (x + 6, y), kind, 6)
            _text(row, kind, (x + 16, y + 5))
            x += 26 + cv2.getTextSize(kind, _FONT, _FS, 1)[0][0]
    return row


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
    ph = panels[0].shape[0]
    gap = np.full((ph, 6, 3), BACKGROUND, np.uint8)
    row: list[np.ndarray] = [gap]
    for p in panels:
        row += [p, gap]
    row.append(_colour_bar(ph, lo, hi))
    body = np.concatenate(row, axis=1)
    width = body.shape[1]
    lines = _wrap(title, width - 16) if title else []
    head = np.full((len(lines) * _LINE + 8, width, 3), BACKGROUND, np.uint8)
    for i, line in enumerate(lines):
        _text(head, line, (8, (i + 1) * _LINE))
    lw = line_width(max(panels[0].shape[:2]))
    legend = _legend(width, paths, start is not None, min(lw, 5))
    return np.ascontiguousarray(np.concatenate([head, body, legend], axis=0))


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
