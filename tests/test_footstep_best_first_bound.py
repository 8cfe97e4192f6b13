"""scripts/footstep_best_first_bound.py (learch_torch.experiments.footstep_best_first_bound): the grown board families and the bound it prints, against an independent
best-first and Dijkstra run of the planner on the same board."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import run_script

from learch_torch.experiments.footstep_best_first_bound import grown
from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Quadruped,
    build_lattice,
    euclidean_heuristic,
    perfect_speedup,
    plan_footsteps,
)
from learch_torch.tasks.footstep.terrain import generate_obstacle_board
from learch_torch.tasks.footstep_heuristic import BOARD_FAMILIES, sample_query


def test_grown_families_scale_the_board_span_and_count_and_keep_the_walls():
    big, cfg = grown("walls-large", 2.0), BOARD_FAMILIES["walls-large"]
    assert big == BOARD_FAMILIES["walls-xl"]
    assert (big.base.length, big.base.width, big.count) == (9.0, 4.5, (4, 12))
    assert big.base.length - big.span[1] == pytest.approx(
        cfg.base.length - cfg.span[1]
    )  # the goal's flat end
    assert (big.opening, big.wall_height, big.wall_thickness) == (
        cfg.opening,
        cfg.wall_height,
        cfg.wall_thickness,
    )
    assert grown("walls", 1.0) == BOARD_FAMILIES["walls"]
    with pytest.raises(ValueError, match="only the wall families grow"):
        grown("rough", 2.0)


def test_the_printed_bound_is_best_first_expansions_over_optimal_steps_plus_two():
    proc = run_script(
        "footstep_best_first_bound.py",
        "--family",
        "walls",
        "--grow",
        "1",
        "--boards",
        "1",
        "--cell",
        "0.05",
        "--headings",
        "16",
    )
    rng = np.random.default_rng([0, 3, 0])
    cfg = BOARD_FAMILIES["walls"]
    board = generate_obstacle_board(rng, cfg)
    q = sample_query((cfg.base.length, cfg.base.width), rng)
    lat = build_lattice(Quadruped(), board.heights, board.cell_size, cell=0.05, headings=16)
    h = euclidean_heuristic(lat, q.goal, q.radius)
    greedy = plan_footsteps(lat, q.start, q.goal, radius=q.radius, heuristic=h, weight=BEST_FIRST_WEIGHT)
    best = plan_footsteps(lat, q.start, q.goal, radius=q.radius)  # no heuristic: Dijkstra, optimal
    line = re.search(
        r"best-first Euclidean (\d+) expanded, optimal plan (\d+) steps -> bound (\d+)x", proc.stdout
    )
    assert line, proc.stdout
    assert (int(line[1]), int(line[2])) == (greedy.expanded, best.num_steps)
    assert int(line[3]) == round(greedy.expanded / (best.num_steps + 2))
    bad = run_script("footstep_best_first_bound.py", "--family", "rough", check=False)
    assert bad.returncode == 2 and bad.stderr.strip() == (
        "error: --family rough: only the wall families grow (choose walls, walls-large or walls-xl)"
    )


def test_perfect_speedup_is_expansions_over_the_optimal_plan_and_goal_node():
    assert perfect_speedup(100, 8) == 10.0
    np.testing.assert_array_equal(perfect_speedup(np.array([12, 30]), np.array([4, 13])), [2.0, 2.0])
