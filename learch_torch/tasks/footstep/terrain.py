"""Procedural terrain boards (thesis 6.5.1, the LittleDog boards): height maps in metres at 1 cm cells.

A board is about 3 m x 1.5 m: flat ground at both ends (where the robot starts and stops) and between them a
random sequence of sections: rocky fields (rocks of varied size and height as Voronoi cells with domed tops,
narrow V-shaped cracks where two rocks meet, and gaps where a rock is missing), slopes (a ramp up and down) and
steps (a raised plateau), on a gently undulating ground with millimetre roughness. Seeded by the generator
passed in; one board takes a few tens of milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

SECTIONS = ("rocky", "slope", "step", "flat")


@dataclass(frozen=True)
class TerrainConfig:
    """Board size and section mix.

    Args:
        length: board extent along x (m).
        width: board extent along y (m).
        cell_size: metres per cell.
        margin: flat ground at each end (m).
        section_length: (min, max) length of a section (m).
        weights: relative frequency of rocky, slope, step and flat sections.
        rock_height: (min, max) rock height above the ground (m).
        rock_size: (min, max) mean rock diameter of a rocky section (m).
        gap_fraction: fraction of rocks left out (gaps between rocks).
    """

    length: float = 3.0
    width: float = 1.5
    cell_size: float = 0.01
    margin: float = 0.45
    section_length: tuple[float, float] = (0.35, 0.8)
    weights: tuple[float, float, float, float] = (0.55, 0.15, 0.15, 0.15)
    rock_height: tuple[float, float] = (0.015, 0.07)
    rock_size: tuple[float, float] = (0.06, 0.14)
    gap_fraction: float = 0.12

    @property
    def shape(self) -> tuple[int, int]:
        return int(round(self.width / self.cell_size)), int(round(self.length / self.cell_size))


@dataclass(frozen=True)
class Board:
    """A generated board.

    Attributes:
        heights: (H, W) float32 heights (m).
        cell_size: metres per cell.
        sections: (kind, x0, x1) of each section along x (m).
        walls: (H, W) bool cells of impassable walls (:func:`generate_obstacle_board`), None on other boards.
    """

    heights: np.ndarray
    cell_size: float
    sections: tuple[tuple[str, float, float], ...]
    walls: np.ndarray | None = None


def _rocks(shape: tuple[int, int], cs: float, cfg: TerrainConfig, rng: np.random.Generator) -> np.ndarray:
    """(H, W) a field of rocks covering the whole array (the caller masks it to its section)."""
    h, w = shape
    size = rng.uniform(*cfg.rock_size)
    count = max(4, int(h * w * cs * cs / (0.8 * size * size)))
    seeds = np.column_stack([rng.uniform(0, h, count), rng.uniform(0, w, count)])
    rows, cols = np.mgrid[0:h, 0:w]
    cells = np.column_stack([rows.ravel(), cols.ravel()]).astype(np.float64)
    dist, idx = cKDTree(seeds).query(cells, k=2)
    edge = (dist[:, 1] - dist[:, 0]) / 2 * cs  # distance to the boundary between two rocks (m)
    height = rng.uniform(*cfg.rock_height, count)
    height[rng.random(count) < cfg.gap_fraction] = 0.0  # missing rocks: gaps
    tilt = rng.normal(0, 0.08, (count, 2))  # each rock's top leans a little
    own = idx[:, 0]
    local = (cells - seeds[own]) * cs
    rounding = rng.uniform(0.01, 0.025)  # how quickly a rock's flank rises from a crack (m)
    dome = 1.0 - np.exp(-edge / rounding)
    z = height[own] * dome + np.where(height[own] > 0, (tilt[own] * local).sum(1) * dome, 0.0)
    return np.maximum(z, 0.0).reshape(h, w)


def generate_board(rng: np.random.Generator, cfg: TerrainConfig = TerrainConfig()) -> Board:
    """One board: flat ends, a random sequence of rocky, slope, step and flat sections, and fine roughness.

    Args:
        rng: the random generator (the only randomness).
        cfg: sizes and the section mix.

    Returns:
        A :class:`Board` with (H, W) float32 heights in metres.
    """
    h, w = cfg.shape
    cs = cfg.cell_size
    z = ndimage.gaussian_filter(rng.normal(0, 1, (h, w)), 30, mode="nearest")
    z *= 0.01 / max(np.abs(z).max(), 1e-9)  # +-1 cm undulation
    x = np.arange(w) * cs
    sections = []
    x0 = cfg.margin
    p = np.asarray(cfg.weights, dtype=np.float64) / np.sum(cfg.weights)
    while x0 < cfg.length - cfg.margin - 0.1:
        x1 = min(x0 + rng.uniform(*cfg.section_length), cfg.length - cfg.margin)
        kind = SECTIONS[rng.choice(len(SECTIONS), p=p)]
        c0, c1 = int(x0 / cs), int(x1 / cs)
        if kind == "rocky":
            field = _rocks((h, c1 - c0), cs, cfg, rng)
            z[:, c0:c1] += field
        elif kind == "slope":
            grade = rng.uniform(0.1, 0.3) * rng.choice([-1, 1])
            mid = (x0 + x1) / 2
            ramp = grade * ((mid - x0) / 2 - np.abs(x[c0:c1] - mid) / 2) * 2
            z[:, c0:c1] += ramp[None, :]
        elif kind == "step":
            rise = rng.uniform(0.025, 0.06) * rng.choice([-1, 1], p=[0.3, 0.7])
            z[:, c0:c1] += rise
        sections.append((kind, float(x0), float(x1)))
        x0 = x1
    z += ndimage.gaussian_filter(rng.normal(0, 1, (h, w)), 1.0) * 0.002
    return Board(z.astype(np.float32), cs, tuple(sections))


# --- boards with obstacles the robot must go around (thesis 6.6.2's best-first setting) ---------------------

OBSTACLES = ("side_wall", "hook", "pocket", "bar")


@dataclass(frozen=True)
class ObstacleConfig:
    """Boards of the default family with impassable rock walls across the way (:func:`generate_obstacle_board`).

    Every wall is far higher than any robot can step up (``wall_height``, against step limits of 6-8 cm) and
    thicker than any step can clear (``wall_thickness``, against 8 cm between the biped's heel and toe at its
    longest step and 15 cm per crawl cycle), so the only way past it is around it.

    Args:
        base: the terrain under and between the walls (the default footstep boards).
        count: (min, max) number of obstacles along x.
        weights: relative frequency of ``OBSTACLES``: a wall from one long side that leaves one opening on the
            other (``side_wall``); the same with an arm back toward the start at its free end (``hook``: with the
            board's side it closes a cul-de-sac up to 1 m wide); a U-shaped pocket open toward the start
            (``pocket``); a free-standing wall with openings on both sides (``bar``). Pockets and hooks are traps
            for a search that heads straight at the goal.
        span: (min, max) x range (m) that obstacles occupy (inside the flat ends).
        gap: smallest free distance (m) along x between two obstacles, so the way between them is real.
        opening: (min, max) width (m) of the free passage beside a wall.
        wall_height: (min, max) height (m) of a wall above the ground.
        wall_thickness: (min, max) thickness (m) of a wall.
        tilt: largest turn (rad) of a wall away from square across the board.
        pocket_depth: (min, max) length (m) of a pocket's or a hook's arms toward the start.
        pocket_width: (min, max) inner width (m) of a pocket's mouth (narrowed where the openings beside the
            pocket would fall below ``opening[0]``).
        bar_length: (min, max) length (m) of a free-standing wall.
    """

    base: TerrainConfig = TerrainConfig()
    count: tuple[int, int] = (1, 3)
    weights: tuple[float, float, float, float] = (0.25, 0.3, 0.3, 0.15)
    span: tuple[float, float] = (0.75, 2.25)
    gap: float = 0.35
    opening: tuple[float, float] = (0.35, 0.55)
    wall_height: tuple[float, float] = (0.15, 0.3)
    wall_thickness: tuple[float, float] = (0.12, 0.18)
    tilt: float = 0.25
    pocket_depth: tuple[float, float] = (0.35, 0.7)
    pocket_width: tuple[float, float] = (0.35, 0.6)
    bar_length: tuple[float, float] = (0.3, 0.8)

    def __post_init__(self) -> None:
        lo, hi = self.count
        if not (isinstance(lo, int) and isinstance(hi, int) and 0 <= lo <= hi):
            raise ValueError(f"ObstacleConfig.count must be integers 0 <= min <= max, got {self.count!r}")
        if len(self.weights) != len(OBSTACLES) or min(self.weights) < 0 or sum(self.weights) <= 0:
            raise ValueError(
                f"ObstacleConfig.weights must be {len(OBSTACLES)} numbers >= 0 ({', '.join(OBSTACLES)}) with a "
                f"positive sum, got {self.weights!r}"
            )
        a, b = self.span
        if not (self.base.margin <= a < b <= self.base.length - self.base.margin):
            raise ValueError(
                f"ObstacleConfig.span must lie inside the flat ends [{self.base.margin}, "
                f"{self.base.length - self.base.margin}] m, got {self.span!r}"
            )


def _segment_mask(
    shape: tuple[int, int], cs: float, p0: np.ndarray, p1: np.ndarray, half_thickness: float
) -> np.ndarray:
    """(H, W) bool cells within ``half_thickness`` (m) of the segment p0-p1 (map-frame (x, y) metres)."""
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w] * cs
    d = p1 - p0
    t = np.clip(((xs - p0[0]) * d[0] + (ys - p0[1]) * d[1]) / max(float(d @ d), 1e-12), 0.0, 1.0)
    return np.hypot(xs - (p0[0] + t * d[0]), ys - (p0[1] + t * d[1])) <= half_thickness


def _obstacle(
    kind: str, cfg: ObstacleConfig, rng: np.random.Generator
) -> tuple[list[tuple[np.ndarray, np.ndarray]], float]:
    """Segments (p0, p1) of one obstacle relative to its anchor (x = 0, y = 0 at the board's lower side), and
    the wall's half thickness. The caller shifts it along x (and, for pockets and bars, along y)."""
    width = cfg.base.width
    half = rng.uniform(*cfg.wall_thickness) / 2
    angle = rng.uniform(-cfg.tilt, cfg.tilt)
    along = np.array([np.sin(angle), np.cos(angle)])  # unit vector along the wall (mostly +y)
    back = np.array([-np.cos(angle), np.sin(angle)])  # toward the start, square to the wall
    if kind in ("side_wall", "hook"):
        opening = rng.uniform(*cfg.opening)
        # the wall's ends: one beyond a long side, the other `opening` (plus the wall's rounded end) from the other
        lower = rng.random() < 0.5
        y0, y1 = (-0.1, width - opening - half) if lower else (opening + half, width + 0.1)
        p0 = np.array([np.tan(angle) * (y0 - width / 2), y0])
        p1 = np.array([np.tan(angle) * (y1 - width / 2), y1])
        segments = [(p0, p1)]
        if kind == "hook":  # an arm back toward the start from the free end, along the opening
            free = p1 if lower else p0
            segments.append((free, free + np.array([-rng.uniform(*cfg.pocket_depth), 0.0])))
        return segments, half
    inner = rng.uniform(*(cfg.pocket_width if kind == "pocket" else cfg.bar_length))
    depth = rng.uniform(*cfg.pocket_depth)
    room = width - 2 * cfg.opening[0]  # the y extent that leaves the opening on both sides
    while True:  # narrow the obstacle until it leaves the openings
        a0, a1 = -along * (inner / 2 + half), along * (inner / 2 + half)
        segments = [(a0, a1)]
        if kind == "pocket":
            segments += [(e, e + back * depth) for e in (-along * inner / 2, along * inner / 2)]
        ys = np.array([q[1] for seg in segments for q in seg])
        if ys.max() - ys.min() + 2 * half <= room or inner < 0.05:
            return segments, half
        inner *= 0.9


def generate_obstacle_board(rng: np.random.Generator, cfg: ObstacleConfig = ObstacleConfig()) -> Board:
    """A default footstep board (:func:`generate_board`) with impassable rock walls placed across the way.

    Between one and three obstacles (``cfg.count``; fewer when they do not fit) sit one after another along x
    inside ``cfg.span``, at least ``cfg.gap`` apart; each is one of ``OBSTACLES`` (see :class:`ObstacleConfig`),
    turned by up to ``cfg.tilt`` from square across the board, and always leaves a passage at least
    ``cfg.opening[0]`` wide beside it, so a board is crossable (unless its rocks close the passage) while the
    straight line from the left end to the right end is usually blocked. Wall tops are rough rock (up to 3 cm
    of relief on top of the wall's height). The base board is drawn first from ``rng``, so a seed gives the
    same terrain under the walls as :func:`generate_board` with ``cfg.base``.

    Returns:
        A :class:`Board` whose ``sections`` are the base board's followed by one ``(kind, x0, x1)`` per
        obstacle (its x extent, m), and whose ``walls`` marks the wall cells.
    """
    base = generate_board(rng, cfg.base)
    bc = cfg.base
    shape, cs, width = base.heights.shape, bc.cell_size, bc.width
    n = int(rng.integers(cfg.count[0], cfg.count[1] + 1))
    p = np.asarray(cfg.weights, dtype=np.float64) / np.sum(cfg.weights)
    drawn = []
    for _ in range(n):
        kind = OBSTACLES[rng.choice(len(OBSTACLES), p=p)]
        segs, half = _obstacle(kind, cfg, rng)
        pts = np.array([q for s in segs for q in s])
        if kind in ("pocket", "bar"):  # place across the board, keeping the opening on both sides
            y_lo, y_hi = pts[:, 1].min() - half, pts[:, 1].max() + half
            low, high = cfg.opening[0] - y_lo, width - cfg.opening[0] - y_hi
            dy = rng.uniform(low, high) if high > low else (low + high) / 2
            segs = [(a + [0.0, dy], b + [0.0, dy]) for a, b in segs]
        x_lo = min(min(a[0], b[0]) for a, b in segs) - half
        x_hi = max(max(a[0], b[0]) for a, b in segs) + half
        drawn.append((kind, segs, half, x_lo, x_hi, rng.uniform(*cfg.wall_height)))
    lo, hi = cfg.span
    while drawn and sum(d[4] - d[3] for d in drawn) + cfg.gap * (len(drawn) - 1) > hi - lo:
        drawn.pop()  # the last obstacle does not fit
    slack = hi - lo - sum(d[4] - d[3] for d in drawn) - cfg.gap * max(len(drawn) - 1, 0)
    offsets = np.sort(rng.uniform(0.0, max(slack, 0.0), len(drawn)))  # free x before each obstacle
    texture = ndimage.gaussian_filter(rng.normal(0, 1, shape), 3.0)
    texture *= 0.03 / max(np.abs(texture).max(), 1e-9)
    walls = np.zeros(shape)
    extra = []
    x = lo
    for (kind, segs, half, x_lo, x_hi, height), off in zip(drawn, np.diff(offsets, prepend=0.0), strict=True):
        shift = x + off - x_lo
        mask = np.zeros(shape, dtype=bool)
        for a, b in segs:
            mask |= _segment_mask(shape, cs, a + [shift, 0.0], b + [shift, 0.0], half)
        walls = np.where(mask, np.maximum(walls, height), walls)
        extra.append((kind, float(x_lo + shift), float(x_hi + shift)))
        x = x_hi + shift + cfg.gap
    z = base.heights.astype(np.float64)
    z = np.where(walls > 0, np.maximum(z, 0.0) + walls + np.abs(texture), z)
    return Board(z.astype(np.float32), cs, base.sections + tuple(extra), walls > 0)
