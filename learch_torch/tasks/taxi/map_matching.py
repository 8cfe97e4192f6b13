"""Map matching of GPS traces onto a road network: the hidden Markov model of Newson and Krumm (2009).

The hidden state at fix i is a point on a directed road segment (segment e, ``offset`` metres along it); the
fix is observed with Gaussian noise, and consecutive states are joined by the shortest drive between them:

    log p(z_i | x)           = -0.5 (|z_i - x| / sigma)^2                     (emission)
    log p(x_{i+1} | x_i)     = -| route(x_i, x_{i+1}) - |z_{i+1} - z_i| | / beta   (transition)

``route`` is the driving distance (the rest of the first segment, the shortest path between them, the start of
the second; along one segment just the difference of offsets when it drives forward). Candidates of a fix are
the segments within ``radius`` (at most ``candidates`` of them, nearest first); fixes with none are dropped,
fixes closer than 2 sigma to the last kept one are thinned (Newson and Krumm's rule against noise running
backwards), and where no candidate of a fix can be driven to from any of the last one's, or consecutive fixes
lie more than ``max_gap`` apart, the trace is split there. The most likely state sequence (:func:`viterbi`) becomes a node sequence (:meth:`Matcher.nodes`): the
first segment's intersections, then each shortest drive to the next matched segment and that segment's head.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from learch_torch.tasks.taxi.osm import OsmNetwork, need_osmnx
from learch_torch.tasks.taxi.traces import Trace


@dataclass(frozen=True)
class MatchSettings:
    """The matcher's parameters (``task.data.matching``), in metres but for ``candidates``."""

    sigma: float = 10.0
    """The GPS noise's standard deviation."""
    radius: float = 50.0
    """How far from a fix a segment may be to be a candidate."""
    beta: float = 30.0
    """The scale of the difference between driving distance and straight-line distance."""
    candidates: int = 8
    """At most this many segments per fix (nearest first)."""
    max_gap: float = 500.0
    """Consecutive fixes (after dropping those near no street) farther apart than this are not joined by a
    drive: the trace is split there (a GPS outage, a stretch off the map)."""

    def __post_init__(self) -> None:
        for key in ("sigma", "radius", "beta", "max_gap"):
            value = getattr(self, key)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise ValueError(f"task.data.matching.{key} must be a number of metres > 0, got {value!r}")
        if not (isinstance(self.candidates, int) and self.candidates >= 1):
            raise ValueError(
                f"task.data.matching.candidates must be an integer >= 1, got {self.candidates!r}"
            )


@dataclass
class MatchResult:
    """Trips of one trace and what the matcher left out."""

    trips: list[np.ndarray] = field(default_factory=list)
    unmatched: int = 0  # fixes with no segment within the radius
    thinned: int = 0  # fixes within 2 sigma of the previous one
    splits: int = 0  # places where no drive joins consecutive fixes
    short: int = 0  # runs that stayed on one segment (no move between intersections)


def viterbi(log_emission: list[np.ndarray], log_transition: list[np.ndarray]) -> list[tuple[int, list[int]]]:
    """The most likely state sequences of a chain (max-product), split where the chain breaks.

    Args:
        log_emission: per step i a (C_i,) array of log p(z_i | state).
        log_transition: per step i a (C_i, C_{i+1}) array of log p(state_{i+1} | state_i) (``-inf``: impossible).

    Returns:
        ``(first step, states)`` per unbroken run: where no state of step i + 1 can follow any state of step i
        that its run's best sequences reach, step i + 1 starts a new run. One run when nothing breaks.
    """
    runs: list[tuple[int, list[int]]] = []
    start, delta = 0, np.asarray(log_emission[0], dtype=np.float64)
    back: list[np.ndarray] = []

    def close(end_delta: np.ndarray) -> None:
        states = [int(end_delta.argmax())]
        for b in reversed(back):
            states.append(int(b[states[-1]]))
        runs.append((start, states[::-1]))

    for i, (trans, emit) in enumerate(zip(log_transition, log_emission[1:], strict=True)):
        scores = delta[:, None] + trans
        best = scores.max(axis=0)
        if not np.isfinite(best).any():  # nothing reaches step i + 1: a new run starts there
            close(delta)
            start, delta, back = i + 1, np.asarray(emit, dtype=np.float64), []
            continue
        back.append(scores.argmax(axis=0))
        delta = best + emit
    close(delta)
    return runs


def split_pieces(osm: OsmNetwork, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The network's street pieces cut to at most ``2 radius`` long (starts, ends (P, 2), segment, offset (P,)),
    so that a fix's neighbourhood query reaches ``radius`` plus one short piece, whatever the longest street."""
    length = np.linalg.norm(osm.piece_end - osm.piece_start, axis=1)
    parts = np.maximum(1, np.ceil(length / (2 * radius))).astype(np.int64)
    piece = np.repeat(np.arange(len(length)), parts)
    k = np.arange(len(piece)) - np.repeat(np.cumsum(parts) - parts, parts)  # index of the part in its piece
    t0, t1 = k / parts[piece], (k + 1) / parts[piece]
    a, d = osm.piece_start[piece], osm.piece_end[piece] - osm.piece_start[piece]
    starts, ends = a + t0[:, None] * d, a + t1[:, None] * d
    return starts, ends, osm.piece_edge[piece], osm.piece_offset[piece] + t0 * length[piece]


class Matcher:
    """Map matching on one :class:`~learch_torch.tasks.taxi.osm.OsmNetwork` (its segment index is built once).

    Args:
        osm: the road network with its street geometry.
        settings: the HMM's parameters.
    """

    def __init__(self, osm: OsmNetwork, settings: MatchSettings | None = None) -> None:
        self.osm, self.settings = osm, settings or MatchSettings()
        net = osm.network
        self.tail, self.head = net.tail, net.head
        self.length = np.maximum(osm.length_m, 1e-3)
        self.graph = csr_matrix((self.length, (self.tail, self.head)), shape=(net.num_nodes, net.num_nodes))
        self.pieces = split_pieces(osm, self.settings.radius)
        start, end = self.pieces[0], self.pieces[1]
        self.tree = cKDTree((start + end) / 2)
        self.reach = self.settings.radius + float(np.linalg.norm(end - start, axis=1).max()) / 2
        self.stop = (
            2 * self.settings.sigma
        )  # a fix this far behind the last one on its street: standing still

    def project(self, trace: Trace) -> np.ndarray:
        """(T, 2) metres of the trace's fixes in the network's CRS, from its origin."""
        _, pyproj = need_osmnx()
        to = pyproj.Transformer.from_crs("EPSG:4326", self.osm.crs, always_xy=True)
        x, y = to.transform(trace.lon, trace.lat)
        return np.column_stack([x, y]) - self.osm.origin

    def candidates(self, xy: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per fix (segments, offsets in metres, distances in metres) of its candidates, nearest first."""
        starts, ends, edges, offsets = self.pieces
        k_max, out = self.settings.candidates, []
        for p, near in zip(xy, self.tree.query_ball_point(xy, r=self.reach), strict=True):
            idx = np.asarray(near, dtype=np.int64)
            a, b = starts[idx], ends[idx]
            ab = b - a
            t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0.0, 1.0)
            dist = np.linalg.norm(a + t[:, None] * ab - p, axis=1)
            offset = offsets[idx] + t * np.linalg.norm(ab, axis=1)
            edge = edges[idx]
            order = np.lexsort((dist, edge))  # per segment its nearest piece first
            first = np.r_[True, edge[order][1:] != edge[order][:-1]] if len(order) else np.zeros(0, bool)
            best = order[first]
            best = best[dist[best] <= self.settings.radius]
            best = best[np.argsort(dist[best], kind="stable")][:k_max]
            out.append((edge[best], offset[best], dist[best]))
        return out

    def routes(
        self, a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray], gap: float
    ) -> np.ndarray:
        """(C_a, C_b) driving metres from each candidate (segment, offset) ``a`` to each of ``b``, for fixes
        ``gap`` metres apart: ``inf`` beyond ``gap + 20 beta`` (a transition weight below e^-20). Along one
        segment it is the distance between the offsets, forwards or backwards: a fix behind the last one on its
        street is noise around a car standing still, not a loop round the block; turning back onto the other
        direction of the same street costs its drive plus ``2 radius`` (cars rarely turn on the spot, and a
        car waiting at a corner would otherwise turn back and forth with the noise)."""
        (ea, oa), (eb, ob) = a, b
        sources, src = np.unique(self.head[ea], return_inverse=True)
        between = dijkstra(self.graph, indices=sources, limit=gap + 20 * self.settings.beta)  # (S, n)
        through = (self.length[ea] - oa)[:, None] + between[src][:, self.tail[eb]] + ob[None, :]
        road = self.osm.network.road
        back = (road[ea][:, None] == road[eb][None, :]) & (ea[:, None] != eb[None, :])
        through = through + np.where(back, 2 * self.settings.radius, 0.0)
        same = ea[:, None] == eb[None, :]
        return np.where(same, np.abs(ob[None, :] - oa[:, None]), through)

    def _transition(self, a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...], gap: float) -> np.ndarray:
        """(C_a, C_b) log transition probabilities for fixes ``gap`` metres apart (``-inf`` beyond max_gap)."""
        if gap > self.settings.max_gap:
            return np.full((len(a[0]), len(b[0])), -np.inf)
        return -np.abs(self.routes((a[0], a[1]), (b[0], b[1]), gap) - gap) / self.settings.beta

    def drive(self, start: int, goal: int) -> list[int]:
        """Nodes of the shortest drive from ``start`` to ``goal`` after ``start`` (ending with ``goal``)."""
        if start == goal:
            return []
        limit = self.settings.max_gap + 20 * self.settings.beta  # no drive between two fixes is longer
        _, pred = dijkstra(self.graph, indices=start, return_predecessors=True, limit=limit)
        path = [goal]
        while path[-1] != start:
            path.append(int(pred[path[-1]]))
        return path[-2::-1]

    def nodes(self, edges: list[int], offsets: list[float]) -> np.ndarray:
        """The node sequence of a matched sequence of (segment, offset) states.

        The trip starts at the first segment's tail when the first fix lies on its first half (else at its head:
        the turn onto it came before the trace) and ends at the last segment's head when the last fix lies on
        its second half (else at its tail)."""
        first = [int(self.tail[edges[0]])] if offsets[0] < self.length[edges[0]] / 2 else []
        seq = [*first, int(self.head[edges[0]])]
        cur, cur_off = edges[0], offsets[0]
        for e, off in zip(edges[1:], offsets[1:], strict=True):
            if e == cur:  # on along the same segment, or standing still on it
                cur_off = max(cur_off, off)
                continue
            seq += self.drive(seq[-1], int(self.tail[e]))
            seq.append(int(self.head[e]))
            cur, cur_off = e, off
        if cur_off < self.length[cur] / 2 and len(seq) > 1 and seq[-2] == self.tail[cur]:
            seq.pop()
        return np.asarray(seq, dtype=np.int64)

    def match(self, trace: Trace) -> MatchResult:
        """The trips of one trace (several where it had to be split; none where nothing matched)."""
        s, result = self.settings, MatchResult()
        xy = self.project(trace)
        keep, last = [], None
        for i, p in enumerate(xy):  # Newson and Krumm's thinning (per fix, not per cell)
            if last is not None and np.linalg.norm(p - xy[last]) < 2 * s.sigma:
                result.thinned += 1
                continue
            keep.append(i)
            last = i
        cands = self.candidates(xy[keep])
        has = [k for k, c in enumerate(cands) if len(c[0])]
        result.unmatched = len(keep) - len(has)
        if not has:
            return result
        pts, cands = xy[keep][has], [cands[k] for k in has]
        emit = [-0.5 * (c[2] / s.sigma) ** 2 for c in cands]
        trans = [
            self._transition(a, b, float(np.linalg.norm(q - p)))
            for a, b, p, q in zip(cands[:-1], cands[1:], pts[:-1], pts[1:], strict=True)
        ]
        runs = viterbi(emit, trans)
        result.splits = len(runs) - 1
        for first, states in runs:
            edges = [int(cands[first + k][0][j]) for k, j in enumerate(states)]
            offsets = [float(cands[first + k][1][j]) for k, j in enumerate(states)]
            nodes = self.nodes(edges, offsets)
            if len(nodes) >= 2:
                result.trips.append(nodes)
            else:
                result.short += 1
        return result
