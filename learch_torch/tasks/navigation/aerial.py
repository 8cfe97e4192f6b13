"""A generated aerial-imagery world: rendered ground textures in which pixels matter (``world: aerial``).

The hidden class map uses the classes of :mod:`~learch_torch.tasks.navigation.world` (grass, road, trees,
building, water), so the experts' cost tables apply unchanged; the image is rendered so that no single colour
band tells the costly classes from the cheap ones:

- roads: a network of curved roads (smooth random curves across the map and branches between them), each with
  a lighter edge band, an asphalt surface and a dashed centre line;
- forest: patches of tree crowns (a Voronoi texture of round crowns, bright tops and dark gaps), plus single
  trees on the grass;
- water: a meandering river and ponds, with ripples;
- buildings: rectangles near the roads with roofs of several colours (terracotta, grey, dark, light, brown;
  grey roofs look like asphalt) and a ridge line;
- shadows: buildings and trees cast shadows in one sun direction per map onto whatever lies beside them
  (grass, road, water, other roofs); a shadow darkens the image but not the cost of the ground under it;
- colour and illumination: per-map season (grass from green to dry yellow-brown), water tint, white balance
  and exposure, a brightness gradient across the map, soft cloud shadows and sensor noise.

Everything is drawn with whole-array NumPy and OpenCV operations (loops run over objects and shadow steps,
never over pixels); a 512^2 world takes about 0.1-0.2 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from learch_torch.tasks.navigation.world import BUILDING, GRASS, ROAD, TREES, WATER

# Roof colours (RGB): terracotta, grey (like asphalt), dark grey, light concrete, brown.
ROOF_COLORS = np.array(
    [(150, 70, 55), (125, 125, 128), (70, 72, 78), (190, 188, 180), (115, 90, 70)], np.float32
)
# Grass by season (lush, green, dry, brown) and forest by type (conifer, deciduous, autumn), RGB.
GRASS_TONES = np.array([(60, 115, 50), (90, 140, 70), (150, 140, 85), (120, 100, 70)], np.float32)
FOREST_TONES = np.array([(35, 68, 35), (75, 118, 52), (135, 105, 55)], np.float32)


@dataclass(frozen=True)
class AerialWorld:
    """A generated aerial image.

    Attributes:
        image: (H, W, 3) uint8 RGB image.
        classes: (H, W) uint8 terrain class per cell (hidden from the learner).
        shadow: (H, W) bool cells in the shadow of a building or a tree (image only: costs ignore it).
        height: (H, W) float32 height of the objects above the ground in cells (buildings, tree crowns).
    """

    image: np.ndarray
    classes: np.ndarray
    shadow: np.ndarray
    height: np.ndarray


def _noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> np.ndarray:
    """(H, W) float32 Gaussian-smoothed white noise, normalised to zero mean and unit deviation."""
    n = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), max(sigma, 0.3))
    return (n - n.mean()) / (n.std() + 1e-9)


def _curve(rng: np.random.Generator, size: int, a: np.ndarray, b: np.ndarray, bend: float) -> np.ndarray:
    """(N, 1, 2) int32 (x, y) points of a smooth random curve from ``a`` to ``b`` (a cubic Bezier whose two
    control points are pushed sideways by up to ``bend`` times the chord's length)."""
    d = b - a
    normal = np.array([-d[1], d[0]]) / (np.hypot(*d) + 1e-9)
    chord = np.hypot(*d)
    c1 = a + d / 3 + normal * rng.uniform(-bend, bend) * chord
    c2 = a + 2 * d / 3 + normal * rng.uniform(-bend, bend) * chord
    t = np.linspace(0.0, 1.0, max(8, int(chord / 2)))[:, None]
    pts = (1 - t) ** 3 * a + 3 * (1 - t) ** 2 * t * c1 + 3 * (1 - t) * t**2 * c2 + t**3 * b
    return np.round(pts).astype(np.int32).reshape(-1, 1, 2)


def _border_point(rng: np.random.Generator, size: int, side: int) -> np.ndarray:
    """A random (x, y) point on one side (0 top, 1 right, 2 bottom, 3 left) of the map."""
    u = rng.uniform(0.1, 0.9) * (size - 1)
    return np.array([(u, 0.0), (size - 1.0, u), (u, size - 1.0), (0.0, u)][side])


def _roads(rng: np.random.Generator, size: int) -> tuple[list[np.ndarray], list[int]]:
    """The road network: curves from border to border, and branches from a point of one road to a border or to
    another road; each with its width in cells."""
    curves: list[np.ndarray] = []
    widths: list[int] = []
    base = max(3, size // 40)
    for _ in range(int(rng.integers(2, 4))):
        s = int(rng.integers(4))
        e = (s + int(rng.integers(1, 4))) % 4
        curves.append(_curve(rng, size, _border_point(rng, size, s), _border_point(rng, size, e), 0.3))
        widths.append(base + int(rng.integers(0, 2)))
    for _ in range(int(rng.integers(1, 4))):
        src = curves[int(rng.integers(len(curves)))]
        a = src[int(rng.integers(len(src))), 0].astype(np.float64)
        if rng.random() < 0.5 and len(curves) > 1:
            dst = curves[int(rng.integers(len(curves)))]
            b = dst[int(rng.integers(len(dst))), 0].astype(np.float64)
        else:
            b = _border_point(rng, size, int(rng.integers(4)))
        if np.hypot(*(b - a)) > size / 8:
            curves.append(_curve(rng, size, a, b, 0.25))
            widths.append(max(2, base - 1))
    return curves, widths


def _draw_roads(
    rng: np.random.Generator, size: int, classes: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw the roads into ``classes``; their (H, W) uint8 masks: the whole road, its asphalt surface and
    its dashed centre line."""
    shape = (size, size)
    road, surface, lanes = (np.zeros(shape, np.uint8) for _ in range(3))
    curves, widths = _roads(rng, size)
    for pts, w in zip(curves, widths, strict=True):
        cv2.polylines(road, [pts], False, 1, thickness=w + 2, lineType=cv2.LINE_8)
        cv2.polylines(surface, [pts], False, 1, thickness=w, lineType=cv2.LINE_8)
        if w >= 4:
            dashes = pts[(np.arange(len(pts)) // 3) % 2 == 0]
            for k in range(0, len(dashes) - 1, 2):  # short dashes: one segment per dash (objects, not pixels)
                cv2.line(lanes, tuple(dashes[k, 0]), tuple(dashes[k + 1, 0]), 1, 1)
    classes[road > 0] = ROAD
    return road, surface, lanes & surface


def _draw_water(rng: np.random.Generator, size: int, classes: np.ndarray) -> None:
    """A meandering river (in most maps) and ponds where smooth noise is high, into ``classes``."""
    shape = (size, size)
    water = (_noise(rng, shape, size / 12) > 1.9).astype(np.uint8)
    if rng.random() < 0.75:
        s = int(rng.integers(4))
        pts = _curve(rng, size, _border_point(rng, size, s), _border_point(rng, size, (s + 2) % 4), 0.4)
        width = max(3, int(size * rng.uniform(0.02, 0.045)))
        cv2.polylines(water, [pts], False, 1, thickness=width)
    # ragged banks
    wobble = _noise(rng, shape, 2.0)
    near = cv2.dilate(water, np.ones((3, 3), np.uint8)) > 0
    water = (water > 0) & ~((wobble > 1.2) & near & (cv2.erode(water, np.ones((3, 3), np.uint8)) == 0))
    classes[water] = WATER


def _draw_forest(rng: np.random.Generator, size: int, classes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forest patches and single trees on the grass, into ``classes``; (H, W) float32 crown shading in [0, 1]
    (1 at a crown's top, 0 in the gaps) and crown height in cells."""
    shape = (size, size)
    forest = (_noise(rng, shape, size / 14) > 0.7) & (classes == GRASS)
    radius = rng.uniform(2.0, 3.5) * size / 256 + 1.5
    # crown centres: a jittered sample of the forest, plus a few single trees on open grass
    dens = rng.random(shape)
    centres = forest & (dens < 1.0 / (radius * radius * 1.6))
    singles = (classes == GRASS) & ~forest & (dens > 1 - 0.6 / (size * 4))
    centres |= singles
    dist, labels = cv2.distanceTransformWithLabels(
        (~centres).astype(np.uint8), cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_CCOMP
    )
    crown_r = radius * (0.75 + 0.5 * rng.random(int(labels.max()) + 1)).astype(np.float32)
    r = crown_r[labels]
    inside = dist < r
    single_reach = cv2.dilate(singles.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9)))
    trees = inside & (forest | ((single_reach > 0) & (classes == GRASS)))
    trees |= forest & cv2.erode(forest.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    shade = np.where(inside, 1.0 - (dist / np.maximum(r, 1e-6)) ** 2, 0.0).astype(np.float32)
    classes[trees] = TREES
    height = np.where(trees, (2.0 + 2.0 * shade) * size / 256 + 1.0, 0.0).astype(np.float32)
    return shade, height


def _draw_buildings(
    rng: np.random.Generator, size: int, classes: np.ndarray, road: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rectangular buildings on grass or trees near the roads, into ``classes``; (H, W, 3) float32 roof colour,
    (H, W) float32 ridge shading and (H, W) float32 height in cells."""
    shape = (size, size)
    roof = np.zeros((*shape, 3), np.float32)
    ridge = np.zeros(shape, np.float32)
    height = np.zeros(shape, np.float32)
    near = cv2.dilate(road, np.ones((size // 7, size // 7), np.uint8)) > 0
    keep_off = cv2.dilate(road, np.ones((3, 3), np.uint8)) > 0
    lo, hi = max(4, size // 36), max(7, size // 12)
    for _ in range(size // 2):
        r, c = (int(v) for v in rng.integers(0, size, 2))
        h, w = (int(v) for v in rng.integers(lo, hi, 2))
        r1, c1 = min(size, r + h), min(size, c + w)
        patch = classes[r:r1, c:c1]
        if r1 - r < 3 or c1 - c < 3 or not near[r, c] or keep_off[r:r1, c:c1].any():
            continue
        if not np.all((patch == GRASS) | (patch == TREES)):
            continue
        colour = ROOF_COLORS[int(rng.integers(len(ROOF_COLORS)))] * rng.uniform(0.85, 1.15)
        classes[r:r1, c:c1] = BUILDING
        roof[r:r1, c:c1] = colour
        height[r:r1, c:c1] = rng.uniform(2.0, 6.0) * size / 256 + 2.0
        if h >= w:  # the ridge runs along the longer side: one half lit, the other in its own shade
            ridge[r:r1, c + (c1 - c) // 2 : c1] = -0.18
        else:
            ridge[r + (r1 - r) // 2 : r1, c:c1] = -0.18
    return roof, ridge, height


def cast_shadow(height: np.ndarray, sun: tuple[float, float], elevation: float) -> np.ndarray:
    """(H, W) bool cells in the shadow of the objects of ``height`` (cells above the ground) for a sun in
    direction ``sun`` (unit (dx, dy) towards the sun in image coordinates) at ``elevation`` (the height lost per
    cell of horizontal travel, tan of the sun's elevation angle).

    A cell p is in shadow when some object at p + k * sun (k = 1, 2, ...) is higher than k * elevation, and it
    is not itself on top of that object; one whole-array shift per step k.
    """
    h, w = height.shape
    shadow = np.zeros((h, w), bool)
    steps = int(np.ceil(float(height.max(initial=0.0)) / elevation)) + 1
    for k in range(1, steps + 1):
        m = np.float32([[1, 0, -sun[0] * k], [0, 1, -sun[1] * k]])  # out(p) = height(p + k * sun)
        shifted = cv2.warpAffine(height, m, (w, h), flags=cv2.INTER_NEAREST, borderValue=0.0)
        shadow |= shifted > height + k * elevation
    return shadow


def _ground_colours(rng: np.random.Generator) -> dict[int, np.ndarray]:
    """Per-map base colours (RGB float32): grass of a season (lush, green, dry or brown), a forest type
    (conifer, deciduous or autumn), a water tint and an asphalt grey."""
    grass = GRASS_TONES[int(rng.integers(len(GRASS_TONES)))] * rng.uniform(0.85, 1.15)
    trees = FOREST_TONES[int(rng.integers(len(FOREST_TONES)))] * rng.uniform(0.85, 1.15)
    water = np.array([45, 70, 90]) * rng.uniform(0.7, 1.4) + rng.uniform(-15, 15, 3)
    road = np.full(3, rng.uniform(95, 135)) + rng.uniform(-6, 6, 3)
    return {
        GRASS: (grass + rng.uniform(-8, 8, 3)).astype(np.float32),
        TREES: (trees + rng.uniform(-8, 8, 3)).astype(np.float32),
        WATER: water.astype(np.float32),
        ROAD: road.astype(np.float32),
    }


def _render(
    rng: np.random.Generator,
    classes: np.ndarray,
    layers: dict[str, np.ndarray],
) -> np.ndarray:
    """(H, W, 3) float32 RGB of the ground, the crowns and the roofs before shadows and illumination."""
    h, w = classes.shape
    cols = _ground_colours(rng)
    fine = rng.standard_normal((h, w)).astype(np.float32)
    blotch = _noise(rng, (h, w), 3.0)
    patches = _noise(rng, (h, w), h / 20)
    img = np.zeros((h, w, 3), np.float32)
    for cls, col in cols.items():
        img[classes == cls] = col
    tex = np.zeros((h, w), np.float32)
    tex = np.where(classes == GRASS, 10 * fine + 14 * blotch + 16 * patches, tex)
    tex = np.where(classes == TREES, 40 * (layers["crown"] - 0.5) + 8 * fine, tex)
    tex = np.where(classes == WATER, 6 * fine + 5 * np.sin(layers["ripple"]), tex)
    tex = np.where(classes == ROAD, 6 * fine + 4 * blotch, tex)
    bld = classes == BUILDING
    img[bld] = layers["roof"][bld]
    tex = np.where(bld, 5 * fine, tex)
    img += tex[..., None]
    img *= (1.0 + np.where(bld, layers["ridge"], 0.0))[..., None]
    edge = (layers["road"] > 0) & (layers["surface"] == 0) & (classes == ROAD)
    img[edge] = 0.5 * img[edge] + 0.5 * np.float32([170, 165, 150])
    lanes = layers["lanes"] > 0
    img[lanes] = 0.4 * img[lanes] + 0.6 * np.float32([225, 225, 210])
    return img


def _illuminate(rng: np.random.Generator, img: np.ndarray, shadow: np.ndarray) -> np.ndarray:
    """Shadows, cloud shadows, a brightness gradient, white balance, exposure and sensor noise; uint8 RGB."""
    h, w = shadow.shape
    soft = cv2.GaussianBlur(shadow.astype(np.float32), (0, 0), 0.8)
    img = img * (1.0 - 0.55 * soft)[..., None] + (soft * 12.0)[..., None] * np.float32([0.2, 0.4, 1.0])
    clouds = np.clip(_noise(rng, (h, w), h / 8) - rng.uniform(0.0, 1.0), 0.0, 1.0)
    img *= (1.0 - rng.uniform(0.3, 0.55) * clouds)[..., None]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32) / max(h, w)
    angle = rng.uniform(0, 2 * np.pi)
    grad = (np.cos(angle) * (xx - 0.5) + np.sin(angle) * (yy - 0.5)) * rng.uniform(0.2, 0.5)
    img *= (1.0 + grad)[..., None]
    img *= (rng.uniform(0.85, 1.15, 3) * rng.uniform(0.65, 1.35)).astype(np.float32)
    img += rng.normal(0.0, 3.0, img.shape).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), 0.6)
    return np.clip(img, 0, 255).astype(np.uint8)


def generate_aerial_world(size: int, rng: np.random.Generator) -> AerialWorld:
    """Generate one (size, size) aerial world (module docstring); deterministic in ``rng``'s state.

    Args:
        size: side in cells (at least 16).
        rng: the random stream (advanced).

    Returns:
        The image, the hidden class map, the shadow mask and the object heights, all (size, size).
    """
    if size < 16:
        raise ValueError(f"world size must be >= 16 cells, got {size}")
    classes = np.full((size, size), GRASS, np.uint8)
    _draw_water(rng, size, classes)
    crown, tree_height = _draw_forest(rng, size, classes)
    road, surface, lanes = _draw_roads(rng, size, classes)
    tree_height[classes != TREES] = 0.0
    crown[classes != TREES] = 0.0
    roof, ridge, bld_height = _draw_buildings(rng, size, classes, road)
    height = np.where(classes == BUILDING, bld_height, tree_height).astype(np.float32)
    angle = rng.uniform(0, 2 * np.pi)
    elevation = float(np.tan(np.deg2rad(rng.uniform(25, 50))))
    shadow = cast_shadow(height, (float(np.cos(angle)), float(np.sin(angle))), elevation)
    ripple = (
        np.mgrid[0:size, 0:size].sum(0) * rng.uniform(0.3, 0.8) + 3 * _noise(rng, (size, size), 4.0)
    ).astype(np.float32)
    layers = {
        "crown": crown,
        "road": road,
        "surface": surface,
        "lanes": lanes,
        "roof": roof,
        "ridge": ridge,
        "ripple": ripple,
    }
    image = _illuminate(rng, _render(rng, classes, layers), shadow)
    return AerialWorld(image=image, classes=classes, shadow=shadow, height=height)
