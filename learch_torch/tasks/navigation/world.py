"""Procedural overhead imagery: terrain classes (grass, road, trees, building, water) with texture (OpenCV).

The class map is the world's hidden truth; experts attach costs to it and the learner only ever sees the image.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

GRASS, ROAD, TREES, BUILDING, WATER = range(5)
CLASS_NAMES = ("grass", "road", "trees", "building", "water")

# Base colours (BGR) and texture amplitude per class.
_COLORS = {
    GRASS: (60, 150, 95),
    ROAD: (120, 125, 130),
    TREES: (35, 80, 30),
    BUILDING: (95, 110, 160),
    WATER: (150, 90, 40),
}
_TEXTURE = {GRASS: 18, ROAD: 8, TREES: 22, BUILDING: 10, WATER: 10}
# The generated worlds (task.data.generated.world): classic (this module) and aerial (navigation.aerial).
WORLDS = ("classic", "aerial")


@dataclass(frozen=True)
class World:
    """A generated overhead image.

    Attributes:
        image: (H, W, 3) uint8 RGB image.
        classes: (H, W) uint8 terrain class per cell (hidden from the learner).
    """

    image: np.ndarray
    classes: np.ndarray


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> np.ndarray:
    n = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sigma)
    return (n - n.mean()) / (n.std() + 1e-9)


def generate_world(size: int, rng: np.random.Generator) -> World:
    """Generate one (size, size) world: water bodies, forest patches, a road network and buildings."""
    if size < 16:
        raise ValueError(f"world size must be >= 16 cells, got {size}")
    shape = (size, size)
    classes = np.full(shape, GRASS, np.uint8)
    classes[_smooth_noise(rng, shape, size / 10) > 1.6] = WATER
    forest = _smooth_noise(rng, shape, size / 16) > 0.8
    classes[forest & (classes == GRASS)] = TREES
    # Scattered single trees.
    for _ in range(size // 4):
        r, c = rng.integers(0, size, 2)
        if classes[r, c] == GRASS:
            cv2.circle(classes, (int(c), int(r)), int(rng.integers(1, 3)), TREES, -1)
    # Roads: polylines between points on opposite borders through a random middle point.
    road = np.zeros(shape, np.uint8)
    for k in range(int(rng.integers(2, 4))):
        if k % 2 == 0:
            pts = [(0, int(rng.integers(0, size))), (size - 1, int(rng.integers(0, size)))]
        else:
            pts = [(int(rng.integers(0, size)), 0), (int(rng.integers(0, size)), size - 1)]
        mid = (int(rng.integers(size // 4, 3 * size // 4)), int(rng.integers(size // 4, 3 * size // 4)))
        poly = np.array([pts[0], mid, pts[1]], np.int32)[:, ::-1]  # (x, y) for OpenCV
        cv2.polylines(road, [poly.reshape(-1, 1, 2)], False, 1, thickness=max(2, size // 48))
    classes[road > 0] = ROAD
    # Buildings: rectangles on grass near the roads.
    near_road = cv2.dilate(road, np.ones((size // 8, size // 8), np.uint8)) > 0
    for _ in range(size // 2):  # ~2% of the cells: enough for the learner to see buildings in most maps
        r, c = rng.integers(0, size, 2)
        h, w = rng.integers(max(3, size // 40), max(5, size // 14), 2)
        r1, c1 = min(size, r + h), min(size, c + w)
        patch = classes[r:r1, c:c1]
        if near_road[r, c] and np.all((patch == GRASS) | (patch == TREES)):
            classes[r:r1, c:c1] = BUILDING
    return World(image=render_classes(classes, rng), classes=classes)


def render_classes(classes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Colour a class map with per-class base colours, texture noise and soft borders; (H, W, 3) uint8 RGB."""
    h, w = classes.shape
    img = np.zeros((h, w, 3), np.float32)
    fine = rng.standard_normal((h, w)).astype(np.float32)
    blotch = _smooth_noise(rng, (h, w), 2.0)
    for cls, color in _COLORS.items():
        mask = classes == cls
        tex = _TEXTURE[cls] * (0.6 * fine + 0.8 * blotch)
        for ch in range(3):
            img[..., ch][mask] = color[ch] + tex[mask]
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    bgr = np.clip(img, 0, 255).astype(np.uint8)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def check_world(world: object, key: str = "task.data.generated.world") -> str:
    """``world`` if it names a generated world (:data:`WORLDS`), else a one-line ValueError naming ``key``."""
    if world not in WORLDS:
        raise ValueError(f"{key} must be one of {WORLDS}, got {world!r}")
    return str(world)


def make_world(world: str, size: int, rng: np.random.Generator) -> Any:
    """One (size, size) world of the kind ``world`` names: ``classic`` (:func:`generate_world`, today's benchmark)
    or ``aerial`` (:func:`~learch_torch.tasks.navigation.aerial.generate_aerial_world`); either has ``image``
    (H, W, 3) uint8 RGB and ``classes`` (H, W) uint8."""
    if check_world(world) == "classic":
        return generate_world(size, rng)
    from learch_torch.tasks.navigation.aerial import generate_aerial_world

    return generate_aerial_world(size, rng)
