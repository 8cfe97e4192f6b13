"""Pictures of grasps (thesis Figs. 6.6-6.7): the hand's body spheres on the object's mesh, several orthographic
views side by side, drawn with OpenCV back to front (painter's order)."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.chomp.render import View

__all__ = ["RED", "GREEN", "BLUE", "VIEWS", "grasp_views", "stack_rows"]

RED, GREEN, BLUE = (220, 40, 40), (40, 190, 70), (50, 90, 240)
OBJECT = (185, 175, 160)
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


def grasp_views(
    vertices: np.ndarray,
    faces: np.ndarray,
    center: np.ndarray,
    hands: Sequence[tuple[np.ndarray, np.ndarray, tuple]],
    views: Sequence[tuple[float, float]] = VIEWS,
    size: int = 240,
    label: str | None = None,
) -> np.ndarray:
    """(size, len(views) * size, 3) uint8 RGB: the object with hands drawn as spheres from each view.

    Args:
        vertices, faces: the object's mesh.
        center: (3,) view centre (the object centre).
        hands: (points (P, 3), radii (P,), RGB colour) of each hand to draw.
        views: (azimuth, elevation) pairs in degrees.
        size: pixels per view.
        label: text written in the top-left corner.
    """
    extent = max(
        [float(np.abs(vertices - center).max())] + [float(np.abs(p - center).max()) for p, _, _ in hands]
    )
    scale = 0.45 * size / max(extent, 1e-3)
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
