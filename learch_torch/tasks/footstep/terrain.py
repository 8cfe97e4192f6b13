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
    """

    heights: np.ndarray
    cell_size: float
    sections: tuple[tuple[str, float, float], ...]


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
