"""A batched RRT-Connect in joint space with randomized shortcutting: CHOMP's sampling-based initialiser (10.3.3).

The thesis initialises CHOMP from a bi-directional RRT whose path is shortened by the randomized shortcut
heuristic (Kuffner & LaValle, 2000). Here B problems grow their trees in lock step: every iteration samples one
configuration per problem, extends the problem's current tree one step towards it, and greedily connects the
other tree towards the new node, alternating the trees' roles. All collision tests of an iteration (the
extension edge and the connection segment of every problem, sampled at ``resolution``) are one call of the
batched test ``is_free((N, m)) -> (N,)``, so the hot path holds no per-configuration Python loop.

Shapes: ends ``(B, m)``; trees ``(2, B, N, m)`` (tree 0 grows from the start, tree 1 from the goal), parents
``(2, B, N)``; paths ``(B, S, m)`` resampled at equal joint-space arc length.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor

from learch_torch.chomp.rng import counter_uniform

__all__ = ["CHECKERS", "RRTConfig", "RRTResult", "rrt_connect", "resample_path", "shortcut"]

CHECKERS = ("exact", "model")


@dataclass(frozen=True)
class RRTConfig:
    """Settings of :func:`rrt_connect`.

    Attributes:
        max_iterations: extend-connect rounds per problem.
        step: longest extension (rad, Euclidean norm in joint space).
        resolution: largest joint change (rad, any one joint) between configurations tested along an edge.
        connect_steps: the connection segment is at most ``connect_steps * step`` long per round.
        shortcut_rounds: rounds of the randomized shortcut heuristic (each tries one shortcut per problem).
        samples: points of the resampled path the shortcuts work on.
        checker: the validity test :class:`~learch_torch.chomp.ArmPlanner` gives the search (:func:`rrt_connect`
            itself takes any test): ``exact`` (the dense check's compiled clearance of the body to the boxes above
            the larger of the dense check's margin and the optimiser's ``free_margin``, so a path's tested states pass the dense check) or ``model`` (the
            optimiser's body spheres against its distance field, :meth:`ArmPlanner.is_free
            <learch_torch.chomp.ArmPlanner.is_free>`).
    """

    max_iterations: int = 5000
    step: float = 0.5
    resolution: float = 0.04
    connect_steps: int = 8
    shortcut_rounds: int = 60
    samples: int = 121
    checker: str = "exact"

    def __post_init__(self) -> None:
        if self.checker not in CHECKERS:
            raise ValueError(f"rrt checker must be one of {CHECKERS}, got {self.checker!r}")
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 1:
            raise ValueError(f"max_iterations must be a positive integer, got {self.max_iterations}")
        if not self.step > 0 or not self.resolution > 0:
            raise ValueError("step and resolution must be positive")
        if self.connect_steps < 1 or self.shortcut_rounds < 0 or self.samples < 2:
            raise ValueError("connect_steps must be >= 1, shortcut_rounds >= 0 and samples >= 2")


@dataclass
class RRTResult:
    """What :func:`rrt_connect` returns.

    Attributes:
        path: ``(B, S, m)`` the (shortcut) path from start to goal at equal arc length; the straight line where
            no path was found.
        success: ``(B,)`` a path was found.
        iterations: ``(B,)`` rounds until the trees met (``max_iterations`` where they did not).
        nodes: ``(B,)`` nodes in both trees.
        length: ``(B,)`` joint-space length of ``path``.
        seconds: wall time.
        cpu_seconds: CPU time of this process.
    """

    path: Tensor
    success: Tensor
    iterations: Tensor
    nodes: Tensor
    length: Tensor
    seconds: float = 0.0
    cpu_seconds: float = 0.0


def _segment_points(a: Tensor, b: Tensor, count: int) -> Tensor:
    """``count`` points ``a + (l / count) (b - a)``, l = 1..count: ``(B, m), (B, m) -> (B, count, m)``."""
    s = torch.arange(1, count + 1, dtype=a.dtype, device=a.device) / count
    return a.unsqueeze(1) + s.view(1, -1, 1) * (b - a).unsqueeze(1)


def _test(is_free: Callable[[Tensor], Tensor], q: Tensor) -> Tensor:
    """``is_free`` over ``(B, L, m)`` configurations as one call: ``(B, L)`` bool."""
    B, L, m = q.shape
    return is_free(q.reshape(B * L, m)).reshape(B, L)


def resample_path(vertices: Tensor, lengths: Tensor, samples: int) -> Tensor:
    """Resample polylines at equal arc length.

    Args:
        vertices: ``(B, V, m)`` vertices, each polyline padded by repeating its last vertex.
        lengths: ``(B,)`` number of real vertices (>= 1).
        samples: points S of the result (>= 2), both ends included.

    Returns:
        ``(B, S, m)`` points on the polylines.
    """
    B, V, m = vertices.shape
    idx = torch.arange(V, device=vertices.device)
    last = vertices.gather(1, (lengths - 1).clamp(min=0).view(B, 1, 1).expand(B, 1, m))
    v = torch.where((idx.view(1, V, 1) < lengths.view(B, 1, 1)), vertices, last)
    seg = torch.linalg.vector_norm(v[:, 1:] - v[:, :-1], dim=-1)  # (B, V-1)
    cum = torch.cat([torch.zeros_like(seg[:, :1]), seg.cumsum(1)], 1)  # (B, V)
    total = cum[:, -1:]
    t = torch.linspace(0, 1, samples, dtype=v.dtype, device=v.device).view(1, -1) * total  # (B, S)
    j = torch.searchsorted(cum.contiguous(), t.contiguous(), right=True).clamp(1, V - 1) - 1  # segment index
    c0 = cum.gather(1, j)
    sl = seg.gather(1, j.clamp(max=V - 2)) if V > 1 else torch.zeros_like(t)
    frac = torch.where(sl > 0, (t - c0) / torch.where(sl > 0, sl, torch.ones_like(sl)), torch.zeros_like(t))
    a = v.gather(1, j.unsqueeze(-1).expand(B, samples, m))
    b = v.gather(1, (j + 1).clamp(max=V - 1).unsqueeze(-1).expand(B, samples, m))
    return a + frac.clamp(0, 1).unsqueeze(-1) * (b - a)


def shortcut(
    path: Tensor,
    is_free: Callable[[Tensor], Tensor],
    seeds: Tensor,
    rounds: int,
    resolution: float,
    active: Tensor | None = None,
) -> Tensor:
    """The randomized shortcut heuristic, one attempt per problem and round, all problems in one test per round.

    Each round picks two indices i < j of every path and, when the straight segment between ``path[i]`` and
    ``path[j]`` is collision-free at ``resolution``, replaces the points between them by that segment.

    Args:
        path: ``(B, S, m)`` collision-free paths.
        is_free: batched collision test ``(N, m) -> (N,)``.
        seeds: ``(B,)`` integer seeds.
        rounds: shortcut attempts per problem.
        resolution: largest joint change between tested configurations (rad).
        active: ``(B,)`` which paths to shorten (default all).

    Returns:
        ``(B, S, m)`` paths, each no longer than before.
    """
    B, S, m = path.shape
    active = torch.ones(B, dtype=torch.bool, device=path.device) if active is None else active
    pos = torch.arange(S, device=path.device).view(1, S)
    for r in range(rounds):
        u = counter_uniform(seeds, 1_000_000 + r, (2,), torch.float64).to(path.device)
        ij = (u * S).long().clamp(max=S - 1)
        i, j = ij.min(dim=1).values, ij.max(dim=1).values
        ok = active & (j - i >= 2)
        if not bool(ok.any()):
            continue
        a = path.gather(1, i.view(B, 1, 1).expand(B, 1, m)).squeeze(1)
        b = path.gather(1, j.view(B, 1, 1).expand(B, 1, m)).squeeze(1)
        span = float(((b - a).abs().amax(dim=1) * ok).max())
        count = max(1, math.ceil(span / resolution))
        free = _test(is_free, _segment_points(a, b, count)).all(dim=1) & ok
        frac = (
            (pos - i.view(B, 1)).to(path.dtype) / (j - i).clamp(min=1).view(B, 1).to(path.dtype)
        ).unsqueeze(-1)
        line = a.unsqueeze(1) + frac * (b - a).unsqueeze(1)
        inside = (pos > i.view(B, 1)) & (pos < j.view(B, 1)) & free.view(B, 1)
        path = torch.where(inside.unsqueeze(-1), line, path)
    return path


def _trace(tree: Tensor, parent: Tensor, node: Tensor) -> tuple[Tensor, Tensor]:
    """Vertices from ``node`` up to the root, ``(B, D, m)`` padded with the root, and their counts ``(B,)``.

    One gather per tree level for all problems at once (D is the deepest path).
    """
    B = tree.shape[0]
    rows = torch.arange(B, device=tree.device)
    out, count = [], torch.zeros(B, dtype=torch.int64, device=tree.device)
    cur = node.clone()
    while True:
        valid = cur >= 0
        if not bool(valid.any()):
            break
        out.append(tree[rows, cur.clamp(min=0)])
        count = count + valid.to(count.dtype)
        cur = torch.where(valid, parent[rows, cur.clamp(min=0)], cur)
    return torch.stack(out, 1), count


def rrt_connect(
    start: Tensor,
    goal: Tensor,
    is_free: Callable[[Tensor], Tensor],
    lower: Tensor,
    upper: Tensor,
    seeds: Tensor | None = None,
    config: RRTConfig | None = None,
    samples: int | None = None,
) -> RRTResult:
    """Bi-directional RRT (RRT-Connect) for B problems at once, then randomized shortcutting.

    Args:
        start, goal: ``(B, m)`` collision-free configurations.
        is_free: batched collision test ``(N, m) -> (N,)`` bool (True: collision-free), e.g. the dense check's
            exact clearance or the optimiser's body spheres against its distance field (``RRTConfig.checker``).
        lower, upper: ``(m,)`` joint limits; samples are drawn uniformly between them.
        seeds: ``(B,)`` integer seeds, one stream per problem (default ``0..B-1``).
        config: settings.
        samples: points of the returned path (default ``config.samples``).

    Returns:
        An :class:`RRTResult`.
    """
    cfg = RRTConfig() if config is None else config
    if start.ndim != 2 or start.shape != goal.shape:
        raise ValueError(
            f"start and goal must be (B, m) of one shape, got {tuple(start.shape)}, {tuple(goal.shape)}"
        )
    B, m = start.shape
    dev, dt = start.device, start.dtype
    seeds = torch.arange(B, device=dev) if seeds is None else seeds.to(device=dev, dtype=torch.int64)
    lower, upper = lower.to(start), upper.to(start)
    S = cfg.samples if samples is None else int(samples)
    t0, c0 = time.perf_counter(), time.process_time()

    cap = cfg.max_iterations + 1
    trees = torch.zeros(2, B, cap, m, dtype=dt, device=dev)
    parent = torch.full((2, B, cap), -1, dtype=torch.int64, device=dev)
    trees[0, :, 0], trees[1, :, 0] = start, goal
    count = torch.ones(2, B, dtype=torch.int64, device=dev)
    active = torch.ones(B, dtype=torch.bool, device=dev)
    meet = torch.full((2, B), -1, dtype=torch.int64, device=dev)  # meeting node in each tree
    iterations = torch.full((B,), cfg.max_iterations, dtype=torch.int64, device=dev)
    n_edge = max(1, math.ceil(cfg.step / cfg.resolution))
    reach = cfg.connect_steps * cfg.step
    n_conn = max(1, math.ceil(reach / cfg.resolution))

    # the trees may already see each other
    direct = _test(
        is_free,
        _segment_points(start, goal, max(1, math.ceil(float((goal - start).abs().max()) / cfg.resolution))),
    ).all(1)
    meet[0] = torch.where(direct, 0, meet[0])
    meet[1] = torch.where(direct, 0, meet[1])
    iterations = torch.where(direct, torch.zeros_like(iterations), iterations)
    active = active & ~direct

    def nearest(t: int, act: Tensor, q: Tensor) -> Tensor:
        """Index of the node of tree t nearest to q, for the problems ``act`` ``(A,)``."""
        cnt = count[t, act]
        top = int(cnt.max())
        d = ((trees[t, act, :top] - q.unsqueeze(1)) ** 2).sum(-1)  # (A, top)
        d = torch.where(torch.arange(top, device=dev).view(1, -1) < cnt.view(-1, 1), d, torch.inf)
        return d.argmin(dim=1)

    for it in range(cfg.max_iterations):
        act = torch.nonzero(active).squeeze(1)  # (A,) only the problems still searching do any work
        A = act.numel()
        if A == 0:
            break
        a, b = it % 2, 1 - it % 2
        q_rand = lower + (upper - lower) * counter_uniform(seeds[act], it, (m,), dt)
        near = nearest(a, act, q_rand)
        q_near = trees[a, act, near]
        d = q_rand - q_near
        dn = torch.linalg.vector_norm(d, dim=1, keepdim=True)
        q_new = q_near + d * torch.clamp(cfg.step / dn.clamp(min=1e-12), max=1.0)
        near_b = nearest(b, act, q_new)
        q_nb = trees[b, act, near_b]
        e = q_new - q_nb
        en = torch.linalg.vector_norm(e, dim=1)
        q_end = q_nb + e * torch.clamp(reach / en.clamp(min=1e-12), max=1.0).unsqueeze(1)
        # every test of this round in one call: the extension edge, then the connection segment
        pts = torch.cat([_segment_points(q_near, q_new, n_edge), _segment_points(q_nb, q_end, n_conn)], 1)
        free = _test(is_free, pts)
        extended = free[:, :n_edge].all(1)
        ext = act[extended]
        slot = count[a, ext]
        trees[a, ext, slot] = q_new[extended]
        parent[a, ext, slot] = near[extended]
        count[a, ext] += 1
        # connection: the longest collision-free prefix of the segment from the other tree towards q_new
        prefix = free[:, n_edge:].to(torch.int64).cumprod(1).sum(1)  # (A,) free samples before the first hit
        grow = extended & (prefix > 0)
        q_far = q_nb + (prefix.to(dt) / n_conn).unsqueeze(1) * (q_end - q_nb)
        reached = grow & (prefix == n_conn) & (en <= reach)
        q_put = torch.where(reached.unsqueeze(1), q_new, q_far)
        gr = act[grow]
        slot_b = count[b, gr]
        trees[b, gr, slot_b] = q_put[grow]
        parent[b, gr, slot_b] = near_b[grow]
        count[b, gr] += 1
        hit = act[reached]
        meet[a, hit] = count[a, hit] - 1  # q_new, the newest node of each tree
        meet[b, hit] = count[b, hit] - 1
        iterations[hit] = it + 1
        active[hit] = False

    success = meet[0] >= 0
    v0, n0 = _trace(trees[0], parent[0], meet[0].clamp(min=0))  # meeting node -> start
    v1, n1 = _trace(trees[1], parent[1], meet[1].clamp(min=0))  # meeting node -> goal
    # start ... meeting node (from tree 0, reversed), then the goal tree's path without its copy of the node
    d0, d1 = v0.shape[1], v1.shape[1]
    V = max(d0 + d1, 2)
    pos = torch.arange(V, device=dev).view(1, V)
    from0 = pos < n0.view(B, 1)
    i0 = (n0.view(B, 1) - 1 - pos).clamp(min=0, max=d0 - 1)
    i1 = (pos - n0.view(B, 1) + 1).clamp(min=0, max=d1 - 1)
    verts = torch.where(
        from0.unsqueeze(-1),
        v0.gather(1, i0.unsqueeze(-1).expand(B, V, m)),
        v1.gather(1, i1.unsqueeze(-1).expand(B, V, m)),
    )
    nverts = n0 + n1 - 1
    line = torch.cat([start.unsqueeze(1), goal.unsqueeze(1).expand(B, V - 1, m)], 1)  # no path, or no tree
    tree_path = success & ~direct
    verts = torch.where(tree_path.view(B, 1, 1), verts, line)
    nverts = torch.where(tree_path, nverts, torch.full_like(nverts, 2))
    path = resample_path(verts, nverts, max(S, 2))
    path = shortcut(path, is_free, seeds, cfg.shortcut_rounds, cfg.resolution, active=success)
    path = resample_path(path, torch.full((B,), path.shape[1], dtype=torch.int64, device=dev), S)
    length = torch.linalg.vector_norm(path[:, 1:] - path[:, :-1], dim=-1).sum(1)
    return RRTResult(
        path,
        success,
        iterations,
        count.sum(0),
        length,
        time.perf_counter() - t0,
        time.process_time() - c0,
    )
