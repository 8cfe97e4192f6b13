"""Pictures of grasps (thesis Figs. 6.6-6.7): the hand's body spheres on the object's mesh, several orthographic
views side by side, drawn with OpenCV back to front (painter's order).

:func:`grasp_figure` draws one row of views per hand (the demonstrated grasp red, the learned one green) at one
common scale, a strip of the learned cost of every preshape cell with the hands' cells ringed, and frames them
with a title, the legend, the colour bar of the costs and a scale bar in centimetres."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.chomp.render import View
from learch_torch.tasks.common.render import (
    BACKGROUND,
    ColourBar,
    Mark,
    Scale,
    frame,
    log_range,
    scale_colours,
)

__all__ = ["RED", "GREEN", "BLUE", "VIEWS", "grasp_figure", "grasp_views", "stack_rows"]

RED, GREEN, BLUE = (220, 40, 40), (40, 190, 70), (50, 90, 240)
OBJECT = (185, 175, 160)
HANDS = {RED: "demonstrated grasp", GREEN: "learned grasp", BLUE: "other grasp"}
CELL = 20  # pixels per preshape cell in the cost strip
VIEWS = ((30.0, 25.0), (120.0, 25.0), (210.0, 60.0))  # (azimuth, elevation) in degrees


def _draw(
    view: View, vertices: np.ndarray, faces: np.ndarray, hands: Sequence[tuple[np.ndarray, np.ndarray, tuple]]
) -> np.ndarray:
    w, h = view.size
    img = np.full((h, w, 3), 255, np.uint8)
    tri = vertices[faces]  # (F, 3, 3)
    px, depth = view.project(tri)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    facing = np.abs(normal @ view.R[2])
    items = [(float(depth[i].mean()), 0, i) for i in range(len(faces))]
    for k, (pts, _radii, _color) in enumerate(hands):
        _, d = view.project(pts)
        items += [(float(d[j]), k + 1, j) for j in range(len(pts))]
    items.sort(key=lambda t: t[0])
    for _, kind, i in items:
        if kind == 0:
            shade = 0.45 + 0.55 * facing[i]
            cv2.fillConvexPoly(
                img, np.round(px[i]).astype(np.int32), tuple(int(c * shade) for c in OBJECT), cv2.LINE_AA
            )
        else:
            pts, radii, color = hands[kind - 1]
            c, _ = view.project(pts[i])
            r = max(1, int(round(radii[i] * view.scale)))
            cv2.circle(img, (int(round(c[0])), int(round(c[1]))), r, color, -1, cv2.LINE_AA)
            cv2.circle(
                img,
                (int(round(c[0])), int(round(c[1]))),
                r,
                tuple(int(v * 0.6) for v in color),
                1,
                cv2.LINE_AA,
            )
    return img


def views_scale(
    vertices: np.ndarray, center: np.ndarray, hands: Sequence[tuple[np.ndarray, np.ndarray, tuple]], size: int
) -> float:
    """Pixels per metre at which the object and all ``hands`` fit a view of ``size`` pixels."""
    extent = max(
        [float(np.abs(vertices - center).max())] + [float(np.abs(p - center).max()) for p, _, _ in hands]
    )
    return 0.45 * size / max(extent, 1e-3)


def grasp_views(
    vertices: np.ndarray,
    faces: np.ndarray,
    center: np.ndarray,
    hands: Sequence[tuple[np.ndarray, np.ndarray, tuple]],
    views: Sequence[tuple[float, float]] = VIEWS,
    size: int = 240,
    label: str | None = None,
    scale: float | None = None,
) -> np.ndarray:
    """(size, len(views) * size, 3) uint8 RGB: the object with hands drawn as spheres from each view.

    Args:
        vertices, faces: the object's mesh.
        center: (3,) view centre (the object centre).
        hands: (points (P, 3), radii (P,), RGB colour) of each hand to draw.
        views: (azimuth, elevation) pairs in degrees.
        size: pixels per view.
        label: text written in the top-left corner.
        scale: pixels per metre (default: the object and the hands fill the views, :func:`views_scale`).
    """
    scale = views_scale(vertices, center, hands, size) if scale is None else scale
    panels = [_draw(View(az, el, center, scale, (size, size)), vertices, faces, hands) for az, el in views]
    img = np.concatenate(panels, axis=1)
    if label:
        cv2.putText(img, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def stack_rows(rows: Sequence[np.ndarray]) -> np.ndarray:
    """Rows of equal width stacked top to bottom with a thin grey rule between them."""
    out = []
    for r in rows:
        out += [r, np.full((2, r.shape[1], 3), 180, np.uint8)]
    return np.concatenate(out[:-1], axis=0)


def cell_pixels(count: int, width: int, height: int = 120) -> int:
    """Pixels a side of a preshape cell's square: at most ``CELL``, small enough that ``count`` squares fit in
    about ``width`` x ``height`` pixels, at least 3."""
    return int(np.clip(np.floor(np.sqrt(max(width - 16, 1) * height / max(count, 1))), 3, CELL))


def cost_strip(costs: np.ndarray, rings: Sequence[tuple[int, tuple]], width: int) -> np.ndarray:
    """(h, width, 3): the preshape cells in order, each a square coloured by its log learned cost (inferno),
    the ``rings`` (cell, RGB) outlined."""
    logc = np.log(np.maximum(np.asarray(costs, np.float64), 1e-12))
    colours = scale_colours(logc, *log_range(logc))
    side = cell_pixels(len(logc), width)
    gap = 1 if side < 8 else 3
    per_row = max(1, (width - 16) // side)
    rows = -(-len(logc) // per_row)
    strip = np.full((rows * side + 16, width, 3), BACKGROUND, np.uint8)
    k = np.arange(len(logc))
    xs, ys = 8 + (k % per_row) * side, 8 + (k // per_row) * side
    for x, y, colour in zip(xs, ys, colours, strict=True):
        strip[y : y + side - gap, x : x + side - gap] = colour
    for j, (cell, colour) in enumerate(rings):
        x, y, grow = int(xs[cell]), int(ys[cell]), 4 - 2 * j  # two rings on one cell stay visible
        cv2.rectangle(
            strip, (x - grow, y - grow), (x + side - gap + grow - 1, y + side - gap + grow - 1), colour, 2
        )
    return strip


def grasp_figure(
    vertices: np.ndarray,
    faces: np.ndarray,
    center: np.ndarray,
    hands: Sequence[tuple[np.ndarray, np.ndarray, tuple]],
    cells: Sequence[int],
    title: str,
    costs: np.ndarray | None = None,
    size: int = 240,
) -> np.ndarray:
    """One row of three views per hand (``(points, radii, RGB)``, its preshape cell in ``cells``) at one scale,
    the strip of learned costs per preshape cell (with ``costs``), framed with title, legend, colour bar and
    scale bar; (h, w, 3) uint8 RGB."""
    scale = views_scale(vertices, center, hands, size)
    rows = [grasp_views(vertices, faces, center, [hand], size=size, scale=scale) for hand in hands]
    body = stack_rows(rows)
    marks = [Mark(HANDS.get(tuple(col), "grasp"), tuple(col), "dot") for _, _, col in hands]
    marks.append(Mark("object", OBJECT, "square"))
    bar = None
    if costs is not None:
        rings = [(int(c), tuple(col)) for c, (_, _, col) in zip(cells, hands, strict=True)]
        body = np.concatenate([body, cost_strip(costs, rings, body.shape[1])], axis=0)
        logc = np.log(np.maximum(np.asarray(costs, np.float64), 1e-12))
        bar = ColourBar(*log_range(logc), "learned cost of a preshape cell (squares below; log scale)")
        marks.append(Mark("hand's cell (ringed square)", BACKGROUND, "square"))
    return frame(body, title, marks, bar, Scale(scale, "m"))
