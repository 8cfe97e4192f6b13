"""Boards with impassable walls (tasks/footstep/terrain.generate_obstacle_board) and greedy best-first footstep
search (weight=BEST_FIRST_WEIGHT): seeding, the passage every board keeps (distance transform + connected
components), a blocked straight line that the footstep search must go around, best-first against a heapq
greedy best-first written from the lattice arrays, and invariance of best-first to the heuristic's scale."""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Biped,
    Quadruped,
    build_lattice,
    euclidean_heuristic,
    goal_region,
    plan_footsteps,
    start_state,
)
from learch_torch.tasks.footstep.terrain import (
    ObstacleConfig,
    TerrainConfig,
    generate_board,
    generate_obstacle_board,
)
from learch_torch.tasks.footstep_heuristic import sample_query

FLAT = TerrainConfig(length=1.5, width=0.8, margin=0.3, weights=(0.0, 0.0, 0.0, 1.0))
# one wall from a long side, square across the board, leaving a 0.3 m opening at the other side
WALL = ObstacleConfig(
    base=FLAT,
    count=(1, 1),
    weights=(1.0, 0.0, 0.0, 0.0),
    span=(0.6, 0.9),
    opening=(0.3, 0.3),
    tilt=0.0,
)


def test_obstacle_boards_are_seeded_and_keep_the_base_terrain_outside_the_walls():
    a = generate_obstacle_board(np.random.default_rng(5))
    b = generate_obstacle_board(np.random.default_rng(5))
    np.testing.assert_array_equal(a.heights, b.heights)
    np.testing.assert_array_equal(a.walls, b.walls)
    assert a.sections == b.sections
    assert not np.array_equal(a.heights, generate_obstacle_board(np.random.default_rng(6)).heights)
    base = generate_board(np.random.default_rng(5))
    assert a.walls.any() and base.walls is None
    np.testing.assert_array_equal(a.heights[~a.walls], base.heights[~a.walls])
    cfg = ObstacleConfig()
    # walls stand higher above the ground than any step (6-8 cm) and lie inside the span
    assert np.all(a.heights[a.walls] >= cfg.wall_height[0] + np.minimum(base.heights[a.walls], 0) - 1e-6)
    cols = np.nonzero(a.walls.any(0))[0] * a.cell_size
    assert cols.min() >= cfg.span[0] - 1e-9 and cols.max() <= cfg.span[1] + 1e-9


def test_every_board_keeps_a_wide_passage_and_most_straight_lines_are_blocked():
    cfg = ObstacleConfig()
    need = cfg.opening[0] / 2 - 0.02  # half the promised opening, less the rounding of walls to cells
    blocked = 0
    for seed in range(16):
        rng = np.random.default_rng(seed)
        board = generate_obstacle_board(rng, cfg)
        q = sample_query((cfg.base.length, cfg.base.width), rng)
        # free cells at least `need` from every wall and from both long sides
        free = np.pad(~board.walls, ((1, 1), (0, 0)), constant_values=False)
        clear = ndimage.distance_transform_edt(free)[1:-1] * board.cell_size >= need
        labels, _ = ndimage.label(clear)
        left, right = set(labels[:, 0][clear[:, 0]]), set(labels[:, -1][clear[:, -1]])
        assert left & right, f"seed {seed}: no passage {2 * need:.2f} m wide from end to end"
        t = np.linspace(0, 1, 500)[:, None]
        pts = np.asarray(q.start[:2]) + t * (np.asarray(q.goal) - np.asarray(q.start[:2]))
        rc = np.rint(pts[:, ::-1] / board.cell_size).astype(int)
        blocked += bool(board.walls[rc[:, 0], rc[:, 1]].any())
    assert blocked >= 10, f"only {blocked} of 16 straight lines cross a wall"


@pytest.mark.parametrize("robot", [Biped(), Quadruped()], ids=["biped", "quadruped"])
def test_the_footstep_search_goes_around_a_wall_that_blocks_the_straight_line(robot):
    for seed in range(20):  # a board whose wall rises from the lower side (y = 0)
        board = generate_obstacle_board(np.random.default_rng(seed), WALL)
        if board.walls[0].any():
            break
    rows = np.nonzero(board.walls.any(1))[0]
    top = rows.max() * board.cell_size  # the wall covers y in [0, top]; the opening is above it
    y = 0.2
    start, goal = (0.12, y, 0.0), (1.38, y)
    cols = np.nonzero(board.walls[int(round(y / board.cell_size))])[0]
    assert len(cols), "the straight line y = 0.2 crosses the wall"
    lat = build_lattice(robot, board.heights, board.cell_size, cell=0.05, headings=8)
    h = euclidean_heuristic(lat, goal, 0.1)
    opt = plan_footsteps(lat, start, goal, radius=0.1, heuristic=h)
    feet = opt.footholds.reshape(-1, 2)
    rc = np.rint(feet[:, ::-1] / board.cell_size).astype(int)
    assert not board.walls[rc[:, 0], rc[:, 1]].any(), "no foothold on the wall"
    assert opt.body[:, 1].max() > top, "the body passes through the opening above the wall"
    flat = build_lattice(robot, generate_board(np.random.default_rng(0), FLAT).heights, 0.01, headings=8)
    assert opt.cost > plan_footsteps(flat, start, goal, radius=0.1).cost + 2.0
    # greedy search toward the goal is trapped in front of the wall; the exact cost-to-go leads around it
    region = goal_region(lat, goal, 0.1)
    indptr, indices, weights = lat.csr(region)
    n = lat.num_states + 1
    graph = csr_matrix((weights + 1e-300, indices, indptr), shape=(n, n))
    exact = dijkstra(graph.T.tocsr(), indices=n - 1)[:-1]
    exact = np.where(np.isfinite(exact), exact, 1e6)
    greedy = plan_footsteps(lat, start, goal, radius=0.1, heuristic=h, weight=BEST_FIRST_WEIGHT)
    oracle = plan_footsteps(lat, start, goal, radius=0.1, heuristic=exact, weight=BEST_FIRST_WEIGHT)
    assert oracle.expanded <= 3 * opt.num_steps
    assert oracle.cost <= 1.5 * opt.cost
    assert greedy.expanded > 2 * oracle.expanded and greedy.cost > 3 * opt.cost


def heapq_best_first(lat, start: int, region: np.ndarray, h: np.ndarray) -> tuple[int, list[int]]:
    """Greedy best-first search from the lattice arrays: pop the open state of least h, stop at the first goal
    state popped, closed list, a state's parent is the state that first generated it."""
    parent = {start: -1}
    heap, closed, expanded = [(h[start], start)], set(), 0
    while heap:
        _, u = heapq.heappop(heap)
        if u in closed:
            continue
        closed.add(u)
        expanded += 1
        if region[u]:
            path = [u]
            while parent[path[-1]] >= 0:
                path.append(parent[path[-1]])
            return expanded, path[::-1]
        for v in lat.targets[u]:
            if v >= 0 and v not in parent:
                parent[int(v)] = u
                heapq.heappush(heap, (h[v], int(v)))
    raise AssertionError("unreachable")


@pytest.mark.parametrize("robot", [Biped(), Quadruped()], ids=["biped", "quadruped"])
def test_best_first_matches_a_heapq_greedy_search_and_ignores_the_heuristics_scale(robot):
    board = generate_obstacle_board(np.random.default_rng(1), WALL)
    lat = build_lattice(robot, board.heights, board.cell_size, cell=0.05, headings=8)
    start, goal = (0.12, 0.4, 0.0), (1.38, 0.4)
    region = goal_region(lat, goal, 0.1)
    rng = np.random.default_rng(0)  # distinct values, so the order of expansion is unique
    h = euclidean_heuristic(lat, goal, 0.1) + rng.uniform(0, 1e-6, lat.num_states)
    bf = plan_footsteps(lat, start, goal, radius=0.1, heuristic=h, weight=BEST_FIRST_WEIGHT)
    expanded, path = heapq_best_first(lat, start_state(lat, start), region, np.where(region, 0.0, h))
    assert bf.expanded == expanded + 1  # + the virtual goal node
    # the same states up to the goal region; which of several goal states generated at once is entered is a tie
    np.testing.assert_array_equal(bf.states[:-1], path[:-1])
    assert region[bf.states[-1]] and bf.states[-1] in lat.targets[bf.states[-2]]
    assert bf.cost == pytest.approx(bf.step_costs.sum())
    scaled = plan_footsteps(lat, start, goal, radius=0.1, heuristic=7.3 * h, weight=BEST_FIRST_WEIGHT)
    assert scaled.expanded == bf.expanded
    np.testing.assert_array_equal(scaled.states, bf.states)


def test_best_first_needs_a_heuristic_and_weights_are_checked():
    lat = build_lattice(Quadruped(), generate_board(np.random.default_rng(0), FLAT).heights, 0.01, headings=4)
    with pytest.raises(ValueError, match="best-first search .* pass a heuristic"):
        plan_footsteps(lat, (0.2, 0.4, 0.0), (1.3, 0.4), weight=BEST_FIRST_WEIGHT)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="weight must be finite and >= 0"):
            plan_footsteps(lat, (0.2, 0.4, 0.0), (1.3, 0.4), weight=bad)
    with pytest.raises(TypeError, match="weight must be a real number"):
        plan_footsteps(lat, (0.2, 0.4, 0.0), (1.3, 0.4), weight="greedy")


def test_obstacle_config_errors_name_the_field():
    with pytest.raises(ValueError, match="ObstacleConfig.count"):
        ObstacleConfig(count=(3, 1))
    with pytest.raises(ValueError, match="ObstacleConfig.weights"):
        ObstacleConfig(weights=(1.0, 0.0))
    with pytest.raises(ValueError, match="ObstacleConfig.span"):
        ObstacleConfig(span=(0.1, 2.0))
