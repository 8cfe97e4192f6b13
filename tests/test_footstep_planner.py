"""The footstep planner (thesis 6.6.2) against independent oracles: closed-form terrain terms on planes and
steps, a loop-by-loop successor generator with a heapq Dijkstra on tiny boards, scipy's Dijkstra on the same
lattice, admissibility of the Euclidean heuristic against exact cost-to-go, and one-line errors."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Biped,
    GoalUnreachableError,
    InfeasibleStartError,
    Quadruped,
    build_lattice,
    euclidean_heuristic,
    goal_region,
    grid_heuristic,
    plan_footsteps,
    start_state,
)
from learch_torch.planning.footstep.costs import NO_REACH, OK, TOO_STEEP, TOO_UNEVEN

CS = 0.01  # height-map cell (m)


def plane(shape: tuple[int, int], b: float, c: float, a: float = 0.1) -> np.ndarray:
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]]
    return (a + b * cols * CS + c * rows * CS).astype(np.float64)


def bumpy(shape: tuple[int, int], seed: int) -> np.ndarray:
    """Random smooth bumps, a few steep ones, on flat ground: some placements infeasible, most not."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    z = ndimage.gaussian_filter(rng.normal(0, 1, shape), 4) * 0.15
    z[rng.random(shape) < 0.004] += 0.3
    return ndimage.gaussian_filter(z, 1.5)


# ---------------------------------------------------------------------------------------------- terrain terms
def test_biped_on_a_tilted_plane_pays_exactly_its_slope_and_is_infeasible_beyond_the_limit():
    robot = Biped()
    for b, c in ((0.1, -0.05), (0.3, 0.25)):
        lat = build_lattice(robot, plane((60, 80), b, c), CS, cell=0.05, headings=8)
        inner = lat.placement.reason[:, 2:-2, 2:-2]  # footprints well inside the board
        slope = np.hypot(b, c)
        expect = OK if slope <= robot.max_slope else TOO_STEEP
        assert np.all(inner == expect)
        if expect == OK:
            np.testing.assert_allclose(
                lat.placement.cost[:, 2:-2, 2:-2], robot.costs.slope * slope, atol=1e-9
            )
            rows, cols = np.mgrid[2 : lat.shape[0] - 2, 2 : lat.shape[1] - 2]
            np.testing.assert_allclose(
                lat.placement.height[:, 2:-2, 2:-2],
                np.broadcast_to(0.1 + b * cols * 0.05 + c * rows * 0.05, (8, *rows.shape)),
                atol=1e-9,
            )
    assert np.all(lat.placement.reason[:, 0, :] != OK), "a foot centred on the border hangs off the board"


def test_biped_foot_across_a_step_is_too_uneven_and_beside_it_pays_edge_proximity():
    z = np.zeros((60, 100))
    z[:, 47:] = 0.05  # a 5 cm step at x = 0.47 m
    robot = Biped()
    lat = build_lattice(robot, z, CS, cell=0.05, headings=4)  # heading 0: foot along x
    r = 6
    assert lat.placement.reason[0, r, 9] in (TOO_STEEP, TOO_UNEVEN)  # foot from 0.39 to 0.51 m: across it
    far = lat.placement.cost[0, r, 4]  # foot up to 0.26 m, band to 0.28 m: flat, nothing near
    near = lat.placement.cost[0, r, 8]  # toe at 0.46 m, the band reaches 2 cm further, onto the step
    assert far == pytest.approx(0.0, abs=1e-9)
    # the plane is flat (z = 0 inside), and the band reaches 2 cm past the toe onto the 5 cm step
    assert near == pytest.approx(robot.costs.edge * 100 * 0.05, rel=1e-6)


def test_quadruped_on_a_plane_pays_four_slopes_and_loses_reach_when_steep():
    robot = Quadruped()
    b, c = 0.2, 0.1
    lat = build_lattice(robot, plane((80, 100), b, c), CS, cell=0.05, headings=8)
    ok = lat.placement.reason == OK
    assert ok[:, 4:-4, 4:-4].all()
    np.testing.assert_allclose(
        lat.placement.cost[:, 4:-4, 4:-4], 4 * robot.costs.slope * np.hypot(b, c), atol=1e-6
    )  # near the border the filters replicate edge heights
    ny, nx = lat.shape
    rows, cols = np.mgrid[0:ny, 0:nx]
    centre = 0.1 + b * cols * 0.05 + c * rows * 0.05
    np.testing.assert_allclose(
        lat.placement.height[:, 4:-4, 4:-4], np.broadcast_to(centre, (8, ny, nx))[:, 4:-4, 4:-4], atol=1e-6
    )
    # a 0.55 grade puts the feet 5.5 cm above/below the mean along x: beyond the 5 cm leg offset at heading 0
    steep = build_lattice(robot, plane((80, 100), 0.55, 0.0), CS, cell=0.05, headings=4)
    assert np.all(steep.placement.reason[0, 4:-4, 4:-4] == NO_REACH)
    assert np.all(steep.placement.reason[1, 4:-4, 4:-4] == OK), "turned across the slope the feet are level"


def test_quadruped_feet_are_the_footstep_tasks_littledog_stance():
    from learch_torch.tasks.footstep.geometry import NOMINAL_FEET

    assert Quadruped().feet == NOMINAL_FEET


# ---------------------------------------------------------------------------------------------- oracles
def brute_force_successors(lat, s):
    """The lattice's steps from state s, one action at a time, from the robot's definition."""
    robot, T, (ny, nx) = lat.robot, lat.headings, lat.shape
    foot, t, r, c = (int(v[0]) for v in lat.decompose(np.array([s])))
    if lat.placement.reason[t, r, c] != OK:
        return []
    out = []
    theta = 2 * np.pi * t / T
    for dx, dy, dk in robot.displacements:
        if isinstance(robot, Biped):
            side = 1.0 if foot == 1 else -1.0
            lx, ly = dx, side * dy
            t2, f2 = (t + int(side) * dk) % T, 1 - foot
            act = (
                robot.costs.constant
                + robot.costs.backward * (dx < 0)
                + robot.costs.sideways * max(dy - robot.separation, 0)
                + robot.costs.turn * abs(dk)
            )
        else:
            lx, ly, t2, f2 = dx, dy, (t + dk) % T, 0
            act = (
                robot.costs.constant
                + robot.costs.backward * (dx < 0)
                + robot.costs.sideways * abs(dy)
                + robot.costs.turn * abs(dk)
            )
        mx = np.cos(theta) * lx - np.sin(theta) * ly
        my = np.sin(theta) * lx + np.cos(theta) * ly
        r2, c2 = r + int(np.rint(my / lat.cell)), c + int(np.rint(mx / lat.cell))
        if not (0 <= r2 < ny and 0 <= c2 < nx) or lat.placement.reason[t2, r2, c2] != OK:
            continue
        dz = abs(lat.placement.height[t2, r2, c2] - lat.placement.height[t, r, c])
        if dz > robot.max_height_change:
            continue
        w = act + lat.placement.cost[t2, r2, c2] + robot.costs.height_change * dz
        out.append((lat.index(f2, t2, r2, c2), w))
    return out


def heapq_dijkstra(lat, source, goal_mask):
    dist = {source: 0.0}
    heap = [(0.0, source)]
    done = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if goal_mask[u]:
            return d
        for v, w in brute_force_successors(lat, u):
            if d + w < dist.get(v, np.inf):
                dist[v] = d + w
                heapq.heappush(heap, (d + w, v))
    return np.inf


@pytest.mark.parametrize("robot", [Biped(), Quadruped()], ids=["biped", "quadruped"])
def test_optimal_cost_equals_brute_force_search_and_scipy_on_tiny_boards(robot):
    for seed in range(2):
        z = bumpy((45, 70), seed)
        lat = build_lattice(robot, z, CS, cell=0.05, headings=8)
        start, goal, radius = (0.2, 0.22, 0.0), (0.5, 0.22), 0.08
        s = start_state(lat, start)
        region = goal_region(lat, goal, radius)
        oracle = heapq_dijkstra(lat, s, region)
        assert np.isfinite(oracle)
        dij = plan_footsteps(lat, start, goal, radius=radius)
        euc = plan_footsteps(
            lat, start, goal, radius=radius, heuristic=euclidean_heuristic(lat, goal, radius)
        )
        indptr, indices, weights = lat.csr(region)
        n = lat.num_states + 1
        sp = dijkstra(csr_matrix((weights + 1e-300, indices, indptr), shape=(n, n)), indices=s)[n - 1]
        assert dij.cost == pytest.approx(oracle, rel=1e-12)
        assert euc.cost == pytest.approx(oracle, rel=1e-12)
        assert sp == pytest.approx(oracle, rel=1e-9)
        assert euc.expanded <= dij.expanded
        # every step of the plan is one of the brute-force successors, at its cost
        for u, v, w in zip(dij.states[:-1], dij.states[1:], dij.step_costs, strict=True):
            assert any(v == t and w == pytest.approx(c, rel=1e-12) for t, c in brute_force_successors(lat, u))
        assert dij.step_costs.sum() == pytest.approx(dij.cost, rel=1e-12)


@pytest.mark.parametrize("robot", [Biped(), Quadruped()], ids=["biped", "quadruped"])
def test_euclidean_heuristic_is_admissible_and_consistent(robot):
    lat = build_lattice(robot, bumpy((60, 90), 3), CS, cell=0.05, headings=8)
    goal, radius = (0.7, 0.3), 0.1
    region = goal_region(lat, goal, radius)
    indptr, indices, weights = lat.csr(region)
    n = lat.num_states + 1
    graph = csr_matrix((weights + 1e-300, indices, indptr), shape=(n, n))
    exact = dijkstra(graph.T.tocsr(), indices=n - 1)[:-1]  # cost-to-go to the virtual goal
    h = euclidean_heuristic(lat, goal, radius)
    reach = np.isfinite(exact)
    assert reach.sum() > 300
    assert np.all(h[reach] <= exact[reach] + 1e-9)
    src, act = np.nonzero(lat.targets >= 0)
    assert np.all(h[src] <= lat.weights[src, act] + h[lat.targets[src, act]] + 1e-9)


@pytest.mark.parametrize("robot", [Biped(), Quadruped()], ids=["biped", "quadruped"])
def test_inflated_and_best_first_plans_are_valid_and_no_cheaper_than_the_optimum(robot):
    lat = build_lattice(robot, bumpy((70, 120), 4), CS, cell=0.05, headings=16)
    start, goal = (0.15, 0.35, 0.0), (1.0, 0.35)
    h = euclidean_heuristic(lat, goal, 0.1)
    best = plan_footsteps(lat, start, goal, radius=0.1, heuristic=h)
    region = goal_region(lat, goal, 0.1)
    for w in (2.5, BEST_FIRST_WEIGHT):
        p = plan_footsteps(lat, start, goal, radius=0.1, heuristic=h, weight=w)
        assert p.cost >= best.cost - 1e-9
        assert region[p.states[-1]] and not region[p.states[:-1]].any()
        ok = lat.targets[p.states[:-1]] == p.states[1:, None]
        assert ok.any(1).all(), "every step is an edge of the lattice"
        assert p.step_costs.sum() == pytest.approx(p.cost)
    bf = plan_footsteps(lat, start, goal, radius=0.1, heuristic=h, weight=BEST_FIRST_WEIGHT)
    assert bf.expanded < best.expanded


def test_grid_heuristic_reads_the_field_bilinearly_at_each_body_position():
    lat = build_lattice(Biped(), bumpy((40, 60), 5), CS, cell=0.05, headings=4)
    rows, cols = np.mgrid[0 : lat.shape[0], 0 : lat.shape[1]]
    field = 3.0 + 2.0 * rows + 0.5 * cols  # affine: bilinear reading is exact
    h = grid_heuristic(lat, field, 0.5)
    row = np.clip(lat.body[:, 1] / lat.cell, 0, lat.shape[0] - 1)
    col = np.clip(lat.body[:, 0] / lat.cell, 0, lat.shape[1] - 1)
    np.testing.assert_allclose(h, 0.5 * (3.0 + 2.0 * row + 0.5 * col), rtol=1e-12)
    blocked = field.copy()
    blocked[:] = 1.0
    blocked[2, 2] = np.inf  # unreachable cells read as twice the largest finite value
    s = lat.index(
        1, 0, 2, 2
    )  # right stance at cell (2, 2), heading +x: the body sits 5 cm up, on cell (3, 2)
    s2 = lat.index(1, 2, 2, 2)  # heading -x: the body sits 5 cm down, on cell (1, 2)
    h2 = grid_heuristic(lat, blocked)
    assert h2[s] == pytest.approx(1.0) and h2[s2] == pytest.approx(1.0)
    lat_q = build_lattice(Quadruped(), bumpy((40, 60), 5), CS, cell=0.05, headings=4)
    assert grid_heuristic(lat_q, blocked)[lat_q.index(0, 0, 2, 2)] == pytest.approx(2.0)


def test_biped_body_is_half_the_separation_from_the_stance_foot():
    lat = build_lattice(Biped(), np.zeros((40, 40)), CS, cell=0.05, headings=4)
    left = lat.index(0, 0, 3, 3)  # left stance, heading +x: the body is to its right (-y)
    right = lat.index(1, 1, 3, 3)  # right stance, heading +y: the body is to its left (-x)
    np.testing.assert_allclose(lat.body[left], [0.15, 0.10])
    np.testing.assert_allclose(lat.body[right], [0.10, 0.15])
    # the start pose of the body maps back to the same state
    assert start_state(lat, (0.15, 0.10, 0.0), foot="left") == left


# ---------------------------------------------------------------------------------------------- errors
def test_an_infeasible_start_stance_says_why():
    z = np.zeros((50, 80))
    z[:, :30] = plane((50, 30), 0.8, 0.0)  # steep ramp where the robot would start
    for robot in (Biped(), Quadruped()):
        lat = build_lattice(robot, z, CS, cell=0.05, headings=8)
        with pytest.raises(InfeasibleStartError, match=r"is infeasible: too steep"):
            plan_footsteps(lat, (0.12, 0.25, 0.0), (0.65, 0.25))
        with pytest.raises(ValueError, match="lies outside the board"):
            plan_footsteps(lat, (1.5, 0.25, 0.0), (0.65, 0.25))


def test_an_unreachable_goal_or_an_empty_goal_region_gets_a_one_line_error():
    z = np.zeros((50, 100))
    z[:, 35:65] = -0.3  # a 30 cm trench across the board
    for robot in (Biped(), Quadruped()):
        lat = build_lattice(robot, z, CS, cell=0.05, headings=8)
        with pytest.raises(GoalUnreachableError, match="no footstep sequence reaches the goal region"):
            plan_footsteps(lat, (0.2, 0.25, 0.0), (0.8, 0.25))
        steep = np.zeros((50, 140))
        steep[:, 50:90] = plane((50, 40), 0.8, 0.0)
        lat2 = build_lattice(robot, steep, CS, cell=0.05, headings=8)
        with pytest.raises(GoalUnreachableError, match="holds no feasible stance"):
            plan_footsteps(lat2, (0.2, 0.25, 0.0), (0.7, 0.25), radius=0.01)
        with pytest.raises(ValueError, match="goal .* lies outside the board"):
            plan_footsteps(lat, (0.2, 0.25, 0.0), (5.0, 0.25))


def test_bad_inputs_are_refused_with_messages():
    lat = build_lattice(Biped(), np.zeros((30, 30)), CS, cell=0.05, headings=4)
    with pytest.raises(ValueError, match="heuristic must have shape"):
        plan_footsteps(lat, (0.1, 0.1, 0.0), (0.2, 0.2), heuristic=np.zeros(3))
    with pytest.raises(ValueError, match="foot must be"):
        plan_footsteps(lat, (0.1, 0.1, 0.0), (0.2, 0.2), foot="middle")
    with pytest.raises(ValueError, match=r"start must be \(x, y, heading\)"):
        plan_footsteps(lat, (0.1, 0.1), (0.2, 0.2))
    with pytest.raises(ValueError, match="max_states"):
        build_lattice(Biped(), np.zeros((300, 300)), CS, cell=0.01, headings=16, max_states=10_000)
    with pytest.raises(ValueError, match=r"heights\[0, 1\] is nan"):
        build_lattice(Biped(), np.array([[0.0, np.nan], [0.0, 0.0]]), CS)
    with pytest.raises(TypeError, match="robot must be a Biped or a Quadruped"):
        build_lattice("hrp2", np.zeros((30, 30)), CS)  # type: ignore[arg-type]


def test_without_edges_keeps_the_states_and_drops_the_steps():
    lat = build_lattice(Biped(), bumpy((40, 60), 5), CS, cell=0.05, headings=4)
    slim = lat.without_edges()
    assert slim.num_states == lat.num_states and slim.targets.shape == (lat.num_states, 0)
    np.testing.assert_array_equal(slim.body, lat.body)
    np.testing.assert_array_equal(slim.feasible, lat.feasible)
    field = np.arange(np.prod(lat.shape), dtype=np.float64).reshape(lat.shape)
    np.testing.assert_array_equal(grid_heuristic(slim, field), grid_heuristic(lat, field))
