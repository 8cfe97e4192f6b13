"""Pictures of navigation results (thesis Fig. 5.4): the image and the learned cost map side by side, with the
demonstration (red), the loss-augmented plan (blue) and the learned plan (green)."""

from __future__ import annotations

import cv2
import numpy as np

RED, BLUE, GREEN = (230, 30, 30), (40, 90, 255), (30, 220, 60)


def costmap_image(costs: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of a positive cost map, log-scaled (dark = cheap, bright = dear)."""
    logc = np.log(np.maximum(costs, 1e-12))
    lo, hi = np.percentile(logc, [1, 99])
    scaled = np.clip((logc - lo) / max(hi - lo, 1e-9), 0, 1)
    bgr = cv2.applyColorMap((255 * scaled).astype(np.uint8), cv2.COLORMAP_INFERNO)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def draw_path(img: np.ndarray, path: np.ndarray | None, color: tuple[int, int, int], scale: int) -> None:
    if path is None or len(path) == 0:
        return
    pts = (np.asarray(path)[:, ::-1] * scale + scale // 2).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(img, [pts], False, color, thickness=max(1, scale // 2), lineType=cv2.LINE_AA)


def overlay(
    image: np.ndarray,
    costs: np.ndarray,
    demo: np.ndarray | None = None,
    aug: np.ndarray | None = None,
    plan: np.ndarray | None = None,
    target: int = 384,
) -> np.ndarray:
    """(h, 2w, 3) uint8 RGB: ``image`` | cost map, each with the given paths drawn."""
    scale = max(1, target // max(image.shape[:2]))
    panels = []
    for base in (image, costmap_image(costs)):
        big = cv2.resize(base, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        big = np.ascontiguousarray(big)
        draw_path(big, demo, RED, scale)
        draw_path(big, aug, BLUE, scale)
        draw_path(big, plan, GREEN, scale)
        panels.append(big)
    return np.concatenate(panels, axis=1)
