"""Choosing the footstep heuristic's scale (thesis 6.6.2, docs/footstep_planner.md): the quantile rule against a brute-force
search over scales, fit_scale's quantile option, select_scale's criterion, blocking the 2-D grid cells that
hold no feasible stance (open_cells against a loop over the states, the blocked field against cost_to_go), and
the 2-D planner over the lattice's body moves against a heapq Dijkstra (its moves against a loop over the
steps, read from a lattice that kept them after dropping its steps)."""

from __future__ import annotations

import dataclasses
import heapq

import numpy as np
import pytest

from learch_torch.planning import cost_to_go
from learch_torch.planning.footstep import Biped, Quadruped, body_cells, build_lattice, grid_shape
from learch_torch.tasks.footstep.terrain import ObstacleConfig, TerrainConfig, generate_obstacle_board
from learch_torch.tasks.footstep_heuristic import (
    NavigationHeuristic,
    Query,
    ScaleCandidate,
    blocked_cells,
    body_moves,
    demonstrate,
    fit_scale,
    goal_cell,
    lattice_cost_to_go,
    lsq_scale,
    open_cells,
    quantile_scale,
    scale_samples,
    select_scale,
)


def brute_force_quantile_scale(R: np.ndarray, g: np.ndarray, q: float) -> float:
    """The largest s, among every ratio R/g, with s g <= R (as R/g >= s) on at least q of the g > 0 samples."""
    pos = g > 0
    ratios = R[pos] / g[pos]
    ok = [s for s in ratios if np.mean(ratios >= s) >= q - 1e-12]
    return float(max(ok))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_quantile_scale_is_the_largest_scale_admissible_on_a_fraction_of_the_states(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 40))
    g = rng.uniform(0, 4, n)
    g[rng.random(n) < 0.2] = 0.0  # goal cells: h = 0 <= R whatever the scale; they are left out
    R = rng.uniform(0, 10, n)
    R[: n // 4] = R[n // 4]  # ties
    g[1] = 2.0 * g[2] if g[2] > 0 else 1.0
    for q in (0.1, 0.5, 0.75, 0.9, 0.95, 1.0):
        s = quantile_scale(R, g, q)
        assert s == pytest.approx(brute_force_quantile_scale(R, g, q), rel=1e-12)
        pos = g > 0
        assert np.mean(R[pos] / g[pos] >= s) >= q - 1e-12
    pos = g > 0
    assert quantile_scale(R, g, 1.0) == pytest.approx((R[pos] / g[pos]).min())  # admissible on every state


def test_quantile_scale_refuses_bad_input_in_one_line():
    with pytest.raises(ValueError, match=r"scale quantile must be in \(0, 1\], got 1.5"):
        quantile_scale(np.ones(3), np.ones(3), 1.5)
    with pytest.raises(ValueError, match=r"scale quantile must be in \(0, 1\], got 0"):
        quantile_scale(np.ones(3), np.ones(3), 0)
    with pytest.raises(ValueError, match="positive 2-D cost-to-go: got none"):
        quantile_scale(np.ones(3), np.zeros(3), 0.5)


def test_select_scale_takes_the_fastest_candidate_within_the_cost_bound():
    cands = [
        ScaleCandidate("a", 0.1, 5.0, 0.5),
        ScaleCandidate("b", 0.2, 20.0, 2.9),
        ScaleCandidate("c", 0.3, 60.0, 3.1),  # faster, but over 3 %
        ScaleCandidate("d", 0.25, 18.0, 1.0),
    ]
    assert select_scale(cands).name == "b"
    assert select_scale(cands, max_excess_pct=5.0).name == "c"
    assert select_scale(cands, max_excess_pct=0.1).name == "a"  # none within: the smallest excess
    ties = [ScaleCandidate("x", 0.3, 10.0, 1.0), ScaleCandidate("y", 0.2, 10.0, 1.0)]
    assert select_scale(ties).name == "y"
    with pytest.raises(ValueError, match="at least one candidate"):
        select_scale([])
    with pytest.raises(ValueError, match="max_excess_pct must be finite and >= 0, got -1"):
        select_scale(cands, -1)


@pytest.fixture(scope="module")
def walls_demo():
    cfg = ObstacleConfig(base=TerrainConfig(length=1.5, width=0.9, margin=0.3), count=(1, 1), span=(0.6, 0.9))
    for seed in range(20):
        board = generate_obstacle_board(np.random.default_rng(seed), cfg)
        lat = build_lattice(Quadruped(), board.heights, board.cell_size, cell=0.05, headings=8)
        try:
            return demonstrate(
                board.heights, board.cell_size, lat, Query((0.15, 0.45, 0.0), (1.35, 0.45), 0.1)
            )
        except (RuntimeError, ValueError):  # unreachable goal or infeasible start on this board
            continue
    raise AssertionError("no reachable board")


def test_fit_scale_quantile_reads_the_plan_states_like_the_least_squares_fit(walls_demo):
    h = NavigationHeuristic(None)  # the engineered map
    R, g = scale_samples(h, [walls_demo])
    assert len(R) == walls_demo.plan.num_steps + 1 and R[-1] == 0.0
    assert fit_scale(h, [walls_demo]) == pytest.approx(float((R * g).sum() / (g * g).sum()), rel=1e-12)
    assert lsq_scale(R, g) == fit_scale(h, [walls_demo]) and lsq_scale(R, 0 * g) == 1.0
    for q in (0.5, 0.9):
        assert fit_scale(h, [walls_demo], quantile=q) == quantile_scale(R, g, q)
    # a lower quantile gives a larger scale: fewer states need h <= R
    assert fit_scale(h, [walls_demo], quantile=0.5) >= fit_scale(h, [walls_demo], quantile=0.9)


def test_open_cells_are_the_cells_of_feasible_states_and_blocking_only_removes_2d_paths(walls_demo, tmp_path):
    d = walls_demo
    lat = d.lattice
    biped = build_lattice(Biped(), d.heights, d.cell_size, cell=0.05, headings=8)
    for lattice in (lat, biped):
        for by in ("stance", "body"):
            expected = np.zeros(lattice.shape, dtype=bool)
            for s in range(lattice.num_states):  # a loop over every state: the oracle
                if lattice.feasible[s]:
                    if by == "body":
                        r, c = body_cells(lattice, np.array([s]))[0]
                    else:
                        _, _, r, c = lattice.decompose(np.array([s]))
                    expected[np.asarray(r).item(), np.asarray(c).item()] = True
            np.testing.assert_array_equal(open_cells(lattice, by=by), expected)
    opened = open_cells(lat)
    np.testing.assert_array_equal(opened, open_cells(lat, by="body"))  # the quadruped's body is its cell
    assert (~opened).any() and opened.any()
    assert (open_cells(biped, by="stance") != open_cells(biped, by="body")).any()
    with pytest.raises(ValueError, match="open cells by 'feet': choose one of stance, body"):
        open_cells(lat, by="feet")

    plain, blocked = NavigationHeuristic(None), NavigationHeuristic(None, block_infeasible=True)
    fp = plain.field(d.heights, d.cell_size, lat, d.query.goal)
    fb = blocked.field(d.heights, d.cell_size, lat, d.query.goal)
    assert np.isfinite(fb).all()
    goal = goal_cell(lat, d.query.goal)
    costs = plain.cost_map(d.heights, d.cell_size, lat)
    mask = ~opened
    mask[goal] = False
    oracle = cost_to_go(np.where(mask, np.inf, costs), goal)
    reach = np.isfinite(oracle)
    np.testing.assert_allclose(fb[reach], oracle[reach], rtol=1e-12)
    assert (fb[reach] >= fp[reach] - 1e-9).all()  # blocking cells can only lengthen 2-D paths
    assert (fb[reach] > fp[reach] + 1e-6).any()  # and here it does: the cheap way crossed a closed cell
    r, c = np.argwhere(~reach)[0]  # a blocked cell reads the field of its nearest reachable cell
    near = np.argwhere(reach)
    k = np.argmin(((near - [r, c]) ** 2).sum(1))
    dist = np.sqrt(((near - [r, c]) ** 2).sum(1))
    assert np.isclose(dist[k], dist.min()) and fb[r, c] in set(fb[tuple(near[dist == dist.min()].T)])

    blocked.scale, blocked.block_by = 0.3, "body"
    blocked.save(tmp_path / "b.pt")
    back = NavigationHeuristic.load(tmp_path / "b.pt")
    assert back.block_infeasible and back.scale == 0.3 and back.block_by == "body"
    np.testing.assert_allclose(
        back(d.heights, d.cell_size, lat, d.query.goal), blocked(d.heights, d.cell_size, lat, d.query.goal)
    )


def test_blocked_cells_with_a_core_keep_only_closed_regions_thick_somewhere(walls_demo):
    lat = walls_demo.lattice
    closed = ~open_cells(lat)
    np.testing.assert_array_equal(blocked_cells(lat), closed)
    ny, nx = closed.shape
    padded = np.ones((ny + 2, nx + 2), dtype=bool)  # the map's outside counts as closed
    padded[1:-1, 1:-1] = closed
    # oracle: flood-fill each closed region by hand; keep it if a 3 x 3 window of the padded map centred in it
    # is all closed
    seen = np.zeros_like(closed)
    expected = np.zeros_like(closed)
    for r0, c0 in np.argwhere(closed):
        if seen[r0, c0]:
            continue
        stack, region = [(r0, c0)], []
        seen[r0, c0] = True
        while stack:
            r, c = stack.pop()
            region.append((r, c))
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < ny and 0 <= cc < nx and closed[rr, cc] and not seen[rr, cc]:
                        seen[rr, cc] = True
                        stack.append((rr, cc))
        thick = any(padded[r : r + 3, c : c + 3].all() for r, c in region)
        for r, c in region:
            expected[r, c] = thick
    got = blocked_cells(lat, core=1)
    np.testing.assert_array_equal(got, expected)
    assert got.sum() < closed.sum()  # some thin closed regions (rock gaps) are opened
    with pytest.raises(ValueError, match="block core must be >= 0 cells, got -1"):
        blocked_cells(lat, core=-1)


def test_lattice_cost_to_go_is_dijkstra_over_the_body_moves_of_feasible_steps(walls_demo, tmp_path):
    d = walls_demo
    lat = d.lattice
    rng = np.random.default_rng(3)
    costs = rng.uniform(1.0, 5.0, lat.shape)
    goal = goal_cell(lat, d.query.goal)
    ny, nx = lat.shape
    rc = body_cells(lat)
    moves: dict[tuple, list] = {}  # oracle: every feasible step by hand, reversed, then a heapq Dijkstra
    for s in range(lat.num_states):
        for t in lat.targets[s]:
            if t < 0:
                continue
            a, b = tuple(rc[s]), tuple(rc[t])
            if a != b:
                w = np.hypot(a[0] - b[0], a[1] - b[1]) * 0.5 * (costs[a] + costs[b])
                moves.setdefault(b, []).append((a, w))
    dist = np.full(lat.shape, np.inf)
    dist[goal] = 0.0
    heap = [(0.0, goal)]
    while heap:
        g, u = heapq.heappop(heap)
        if g > dist[u]:
            continue
        for v, w in moves.get(u, []):
            if g + w < dist[v]:
                dist[v] = g + w
                heapq.heappush(heap, (g + w, v))
    got = lattice_cost_to_go(lat, costs, goal)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(dist))
    np.testing.assert_allclose(got[np.isfinite(dist)], dist[np.isfinite(dist)], rtol=1e-12)
    assert np.isfinite(got).sum() > 0.5 * ny * nx and not np.isfinite(got).all()  # walls are not crossed
    with pytest.raises(ValueError, match="the lattice has no steps"):
        lattice_cost_to_go(lat.without_edges(), costs, goal)
    with pytest.raises(ValueError, match="costs must have the 2-D grid's shape"):
        lattice_cost_to_go(lat, costs[:-1], goal)
    h = NavigationHeuristic(None, block_infeasible=True, block_by="lattice")
    f = h.field(d.heights, d.cell_size, lat, d.query.goal)
    assert np.isfinite(f).all()  # unreachable cells read their nearest reachable one
    h.save(tmp_path / "l.pt")
    assert NavigationHeuristic.load(tmp_path / "l.pt").block_by == "lattice"


@pytest.mark.parametrize("cell", [None, 0.1])
def test_body_moves_are_the_distinct_cell_moves_of_the_feasible_steps(walls_demo, cell):
    lat = walls_demo.lattice
    nx = grid_shape(lat, cell)[1]
    rc = body_cells(lat, None, cell)
    expected = set()  # oracle: every feasible step by hand
    for s in range(lat.num_states):
        for t in lat.targets[s][lat.targets[s] >= 0]:
            a, b = int(rc[s, 0] * nx + rc[s, 1]), int(rc[t, 0] * nx + rc[t, 1])
            if a != b:
                expected.add((a, b))
    moves = body_moves(lat, cell)
    got = list(zip(moves.src.tolist(), moves.dst.tolist(), strict=True))
    assert len(got) == len(set(got)) and set(got) == expected
    assert moves.shape == grid_shape(lat, cell) and body_moves(lat, cell) is moves  # kept for the lattice
    with pytest.raises(ValueError, match="the lattice has no steps"):
        body_moves(lat.without_edges(), cell)


def test_the_lattice_move_planner_reads_body_moves_kept_from_a_lattice_without_its_steps(walls_demo):
    d = walls_demo
    h = NavigationHeuristic(None, block_infeasible=True, block_by="lattice", grid_cell=0.1)
    moves = body_moves(d.lattice, 0.1)
    bare = dataclasses.replace(d, lattice=d.lattice.without_edges(), moves=moves)
    full = h.field(d.heights, d.cell_size, d.lattice, d.query.goal)
    np.testing.assert_array_equal(h.field(d.heights, d.cell_size, bare.lattice, d.query.goal, moves), full)
    assert fit_scale(h, [bare]) == fit_scale(h, [d])
    assert fit_scale(h, [bare]) != fit_scale(dataclasses.replace(h, block_infeasible=False), [d])
    with pytest.raises(ValueError, match=r"body moves are of a \(\d+, \d+\) grid"):
        h.field(d.heights, d.cell_size, d.lattice, d.query.goal, body_moves(d.lattice))
