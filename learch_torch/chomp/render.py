"""Pictures with OpenCV: arm poses along trajectories among the scene's boxes, and joint traces (Fig. 10.5).

Views are orthographic, set by an azimuth and an elevation; faces are drawn back to front (painter's order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from learch_torch.chomp.scene import Scene

__all__ = ["View", "draw_scene", "draw_poses", "joint_traces", "pose_picture"]

_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


class View:
    """An orthographic camera.

    Args:
        azimuth: turn about z of the viewing direction (deg); 0 looks along -x (from the front of the robot).
        elevation: angle above the horizontal (deg).
        center: world point at the image centre.
        scale: pixels per metre.
        size: image ``(width, height)``.
    """

    def __init__(
        self,
        azimuth: float,
        elevation: float,
        center: Sequence[float] = (0.3, 0.0, 0.3),
        scale: float = 200.0,
        size: tuple[int, int] = (560, 520),
    ):
        a, e = math.radians(azimuth), math.radians(elevation)
        # camera axes: right, up, and towards the viewer
        toward = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        right = np.array([-math.sin(a), math.cos(a), 0.0])
        up = np.cross(toward, right)
        self.R = np.stack([right, up, toward])
        self.center = np.asarray(center, float)
        self.scale, self.size = float(scale), size

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points ``(..., 3)`` to pixels ``(..., 2)`` and depth ``(...)`` (larger is nearer)."""
        c = (np.asarray(points, float) - self.center) @ self.R.T
        w, h = self.size
        px = np.stack([w / 2 + self.scale * c[..., 0], h / 2 - self.scale * c[..., 1]], axis=-1)
        return px, c[..., 2]


def _shade(color: tuple[int, int, int], normal_z: float) -> tuple[int, int, int]:
    k = 0.55 + 0.45 * abs(normal_z)
    return tuple(int(v * k) for v in color)


def _scene_primitives(scene: Scene, view: View, color: tuple[int, int, int]) -> list:
    prims = []
    for box in scene.boxes:
        corners = np.asarray(box.corners())
        px, depth = view.project(corners)
        cam = (corners - view.center) @ view.R.T
        for f in _FACES:
            quad = cam[list(f)]
            normal = np.cross(quad[1] - quad[0], quad[3] - quad[0])
            nrm = np.linalg.norm(normal)
            nz = normal[2] / nrm if nrm > 0 else 0.0
            prims.append((float(depth[list(f)].mean()), "face", (px[list(f)], _shade(color, nz))))
    return prims


def _pose_primitives(points: np.ndarray, radii: np.ndarray, view: View, colors) -> list:
    K = points.shape[0]
    if colors is None:
        colors = [(int(255 * (1 - s)), 60, int(255 * s)) for s in np.linspace(0, 1, max(K, 1))]
    px, depth = view.project(points)  # (K, P, 2), (K, P)
    prims = []
    for k in range(K):
        for p in range(points.shape[1]):
            prims.append((float(depth[k, p]), "ball", (px[k, p], view.scale * float(radii[p]), colors[k])))
    return prims


def _draw(img: np.ndarray, prims: list) -> None:
    for _, kind, data in sorted(prims, key=lambda p: p[0]):
        if kind == "face":
            quad, col = data
            pts = np.round(quad).astype(np.int32)
            cv2.fillConvexPoly(img, pts, col, lineType=cv2.LINE_AA)
            cv2.polylines(img, [pts], True, (90, 100, 110), 1, lineType=cv2.LINE_AA)
        else:
            c, r, col = data
            centre = (int(round(c[0])), int(round(c[1])))
            cv2.circle(img, centre, max(1, int(round(r))), col, -1, lineType=cv2.LINE_AA)
            cv2.circle(img, centre, max(1, int(round(r))), tuple(int(v * 0.6) for v in col), 1, cv2.LINE_AA)


def draw_scene(
    img: np.ndarray, scene: Scene, view: View, color: tuple[int, int, int] = (150, 170, 190)
) -> None:
    """Draw the boxes' faces in place, farthest first."""
    _draw(img, _scene_primitives(scene, view, color))


def draw_poses(
    img: np.ndarray,
    points: np.ndarray,
    radii: np.ndarray,
    view: View,
    colors: Sequence[tuple[int, int, int]] | None = None,
) -> None:
    """Draw arm poses as chains of spheres, in place.

    Args:
        img: BGR image.
        points: ``(K, P, 3)`` body points of K poses.
        radii: ``(P,)`` sphere radii.
        view: the camera.
        colors: one BGR colour per pose (default: blue to red along the poses).
    """
    _draw(img, _pose_primitives(points, radii, view, colors))


def pose_picture(
    scene: Scene,
    points: np.ndarray,
    radii: np.ndarray,
    views: Sequence[View] | None = None,
    title: str = "",
    colors: Sequence[tuple[int, int, int]] | None = None,
) -> np.ndarray:
    """Scene and poses from several viewpoints side by side (default: oblique front-right and top), with the
    boxes and the arm's spheres drawn together back to front.

    Args:
        scene: the boxes.
        points: ``(K, P, 3)`` body points of K poses.
        radii: ``(P,)`` sphere radii.
        views: cameras (default two).
        title: text in the top left corner.
        colors: one BGR colour per pose.

    Returns:
        BGR image.
    """
    views = views or [View(-35.0, 25.0), View(180.0, 89.0)]
    tiles = []
    for v in views:
        img = np.full((v.size[1], v.size[0], 3), 255, np.uint8)
        _draw(img, _scene_primitives(scene, v, (150, 170, 190)) + _pose_primitives(points, radii, v, colors))
        tiles.append(img)
    out = np.concatenate(tiles, axis=1)
    if title:
        cv2.putText(out, title, (10, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    return out


def joint_traces(
    trajectory: np.ndarray, lower: np.ndarray, upper: np.ndarray, names: Sequence[str] | None = None
) -> np.ndarray:
    """Joint angle traces over the trajectory with their limits (Fig. 10.5): one panel per joint.

    Args:
        trajectory: ``(T, m)`` joint angles.
        lower, upper: ``(m,)`` limits.
        names: joint names for the panel titles.

    Returns:
        BGR image.
    """
    T, m = trajectory.shape
    cols = 4
    rows = math.ceil(m / cols)
    pw, ph, pad = 260, 170, 28
    img = np.full((rows * ph, cols * pw, 3), 255, np.uint8)
    for j in range(m):
        ox, oy = (j % cols) * pw, (j // cols) * ph
        lo, hi = float(lower[j]), float(upper[j])
        span = hi - lo
        ylo, yhi = lo - 0.1 * span, hi + 0.1 * span

        def to_px(
            t: np.ndarray, y: np.ndarray, ox: int = ox, oy: int = oy, ylo: float = ylo, yhi: float = yhi
        ):
            x = ox + pad + (pw - 2 * pad) * t / max(T - 1, 1)
            yy = oy + ph - pad - (ph - 2 * pad) * (y - ylo) / (yhi - ylo)
            return np.stack([x, yy], -1)

        cv2.rectangle(img, (ox + pad, oy + pad), (ox + pw - pad, oy + ph - pad), (200, 200, 200), 1)
        for lim in (lo, hi):
            line = to_px(np.array([0, T - 1]), np.array([lim, lim]))
            cv2.line(
                img,
                tuple(np.round(line[0]).astype(int)),
                tuple(np.round(line[1]).astype(int)),
                (0, 0, 220),
                1,
            )
        trace = np.round(to_px(np.arange(T), trajectory[:, j])).astype(np.int32)
        cv2.polylines(img, [trace], False, (200, 90, 0), 2, lineType=cv2.LINE_AA)
        label = names[j] if names is not None else f"joint {j + 1}"
        cv2.putText(
            img, label, (ox + pad, oy + pad - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA
        )
    return img
