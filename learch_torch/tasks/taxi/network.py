"""Generated road networks for taxi turn prediction (thesis 9.5.2): a jittered grid of intersections joined by
two-way road segments with a length, a speed limit, a category and a number of lanes, as a CSR graph.

Categories: 0 residential (30 km/h, 1 lane), 1 arterial (every third grid line, 50 km/h, 2 lanes), 2 highway
(one row and one column, 80 km/h, 3 lanes); speed limits vary by +-10 % per segment. A fraction of residential
segments is removed (the network stays strongly connected).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from learch_torch.iohc.graph_models import CSRGraph

CATEGORIES = ("residential", "arterial", "highway")
BASE_FEATURES = ("length_km", "time_min", "residential_km", "arterial_km", "highway_km", "km_per_lane")


@dataclass(frozen=True)
class RoadNetwork:
    """Intersections and directed road segments (each road has both directions).

    Attributes:
        xy: (n, 2) float64 intersection positions in km.
        indptr: (n + 1,) int64 CSR offsets (segments grouped by their source intersection).
        head: (E,) int64 intersection each segment leads to.
        length: (E,) float64 km.
        speed: (E,) float64 speed limit in km/h.
        category: (E,) int64 index into ``CATEGORIES``.
        lanes: (E,) int64.
        road: (E,) int64 undirected segment id (a segment and its reverse share one).
    """

    xy: np.ndarray
    indptr: np.ndarray
    head: np.ndarray
    length: np.ndarray
    speed: np.ndarray
    category: np.ndarray
    lanes: np.ndarray
    road: np.ndarray

    @property
    def graph(self) -> CSRGraph:
        g = self.__dict__.get("_graph")
        if g is None:
            g = CSRGraph(self.indptr, self.head, self.road)
            object.__setattr__(self, "_graph", g)
        return g

    @property
    def num_nodes(self) -> int:
        return int(self.xy.shape[0])

    @property
    def num_edges(self) -> int:
        return int(self.head.size)

    @property
    def tail(self) -> np.ndarray:
        return np.repeat(np.arange(self.num_nodes), np.diff(self.indptr))

    def features(self, full: bool = False) -> np.ndarray:
        """(E, 6) basic cost features (``BASE_FEATURES``, all >= 0), plus with ``full`` one column per segment
        (its length on its own column: a unique cost per segment, the thesis' Full models) -> (E, 6 + E)."""
        cat = np.eye(len(CATEGORIES))[self.category] * self.length[:, None]
        base = np.column_stack([self.length, 60.0 * self.length / self.speed, cat, self.length / self.lanes])
        if not full:
            return base
        return np.hstack([base, np.diag(self.length)])

    def to_dict(self) -> dict:
        return {
            k: getattr(self, k).tolist()
            for k in ("xy", "indptr", "head", "length", "speed", "category", "lanes", "road")
        }

    @classmethod
    def from_dict(cls, d: dict) -> RoadNetwork:
        ints = ("indptr", "head", "category", "lanes", "road")
        return cls(
            **{
                k: np.asarray(d[k], dtype=np.int64 if k in ints else np.float64)
                for k in cls.__dataclass_fields__
            }
        )


def generate_network(
    rng: np.random.Generator, rows: int = 9, cols: int = 9, spacing: float = 0.4, remove: float = 0.15
) -> RoadNetwork:
    """A jittered ``rows x cols`` grid city.

    Args:
        rng: random generator.
        rows, cols: intersections per column / row (>= 3).
        spacing: grid spacing in km.
        remove: fraction of residential roads removed (kept only if the network stays connected).
    """
    if rows < 3 or cols < 3:
        raise ValueError(f"rows and cols must be >= 3, got {rows} x {cols}")
    ii, jj = np.divmod(np.arange(rows * cols), cols)
    xy = (
        np.column_stack([jj, ii]).astype(float) * spacing
        + rng.uniform(-0.25, 0.25, (rows * cols, 2)) * spacing
    )
    hwy_r, hwy_c = int(rng.integers(1, rows - 1)), int(rng.integers(1, cols - 1))
    # horizontal roads (i, j) - (i, j+1) and vertical roads (i, j) - (i+1, j)
    h = np.flatnonzero(jj < cols - 1)
    v = np.flatnonzero(ii < rows - 1)
    a = np.r_[h, v]
    b = np.r_[h + 1, v + cols]
    line = np.r_[ii[h], jj[v]]  # the grid line a road lies on
    is_h = np.r_[np.ones(len(h), bool), np.zeros(len(v), bool)]
    cat = np.where(line % 3 == 1, 1, 0)
    cat = np.where((is_h & (line == hwy_r)) | (~is_h & (line == hwy_c)), 2, cat)
    keep = np.ones(len(a), bool)
    n = rows * cols
    for k in rng.permutation(np.flatnonzero(cat == 0))[: int(remove * int((cat == 0).sum()))]:
        keep[k] = False
        m = coo_matrix((np.ones(int(keep.sum())), (a[keep], b[keep])), shape=(n, n))
        if connected_components(m, directed=False)[0] > 1:
            keep[k] = True
    a, b, cat = a[keep], b[keep], cat[keep]
    R = len(a)
    src, dst = np.r_[a, b], np.r_[b, a]
    road = np.r_[np.arange(R), np.arange(R)]
    rcat = np.r_[cat, cat]
    order = np.lexsort((dst, src))
    src, dst, road, rcat = src[order], dst[order], road[order], rcat[order]
    length = np.linalg.norm(xy[src] - xy[dst], axis=1)
    speed = np.array([30.0, 50.0, 80.0])[rcat] * rng.uniform(0.9, 1.1, len(src))
    lanes = np.array([1, 2, 3])[rcat]
    indptr = np.r_[0, np.cumsum(np.bincount(src, minlength=n))]
    return RoadNetwork(xy, indptr, dst.astype(np.int64), length, speed, rcat.astype(np.int64), lanes, road)
