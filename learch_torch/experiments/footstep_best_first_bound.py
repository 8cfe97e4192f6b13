"""How much any heuristic could gain over Euclidean distance in best-first footstep search, as boards grow.

A search that expands only the optimal plan's states and the goal node, as greedy best-first search under a perfect
heuristic (the exact cost-to-go) about does, beats best-first Euclidean search by (its expansions) / (optimal steps +
2) (`perfect_speedup`, bench_footstep_heuristic.py's "perfect heuristic" column): a reference for what any heuristic
can gain there, not a strict bound (a greedy plan of fewer, dearer steps can expand fewer states). This study
measures it on a board family whose length, width, obstacle span and obstacle count are multiplied by ``--grow``
(the flat ends, wall shapes, openings and the lattice stay as they are), to see how board size moves it, against the
thesis's about 1100x for the quadruped (docs/footstep_planner.md). It learns nothing and plans with Euclidean distance
only (best-first for the expansions, uninflated A* for the optimal plan).

    python scripts/footstep_best_first_bound.py --robot quadruped --family walls-large --grow 1 2 --boards 16

Boards are the bench's held-out draws (seeds ``[seed, 3, i]``) of the grown family; a board whose goal cannot be
reached is skipped and said. Prints one line per board and a summary per growth factor.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Sequence

import numpy as np

from learch_torch.planning.errors import NoPathError
from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Biped,
    Quadruped,
    build_lattice,
    euclidean_heuristic,
    perfect_speedup,
    plan_footsteps,
)
from learch_torch.tasks.footstep.terrain import ObstacleConfig, generate_obstacle_board
from learch_torch.tasks.footstep_heuristic import BOARD_FAMILIES, sample_query


def grown(family: str, grow: float) -> ObstacleConfig:
    """The obstacle family ``family`` with its board, obstacle span and obstacle count scaled by ``grow``."""
    cfg = BOARD_FAMILIES[family]
    if not isinstance(cfg, ObstacleConfig):
        raise ValueError(
            f"--family {family}: only the wall families grow (choose walls, walls-large or walls-xl)"
        )
    base = dataclasses.replace(cfg.base, length=cfg.base.length * grow, width=cfg.base.width * grow)
    # the flat end beyond the last obstacle keeps its length
    span = (cfg.span[0], base.length - (cfg.base.length - cfg.span[1]))
    count = (max(1, round(cfg.count[0] * grow)), max(1, round(cfg.count[1] * grow)))
    return dataclasses.replace(cfg, base=base, span=span, count=count)


def run(
    *,
    robot: str = "quadruped",
    family: str = "walls-large",
    grow: Sequence[float] = (1.0, 2.0),
    boards: int = 16,
    cell: float = 0.025,
    headings: int = 32,
    max_states: int = 4_000_000,
    seed: int = 0,
) -> int:
    """Print the perfect heuristic's best-first speed-up over Euclidean per board and per growth factor.

    Args:
        robot: ``biped`` or ``quadruped``.
        family: a wall family of ``BOARD_FAMILIES``.
        grow: the factors the board, obstacle span and obstacle count are multiplied by.
        boards: held-out boards per factor (seeds ``[seed, 3, i]``).
        cell: the lattice cell (m).
        headings: the lattice's heading count.
        max_states: the largest lattice built (memory guard).
        seed: the board seed.

    Returns:
        The exit status: 0, or 2 after a one-line ``error:`` on stderr.
    """
    try:
        configs = {g: grown(family, g) for g in grow}
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    name = robot
    robot_model = Biped() if robot == "biped" else Quadruped()
    for g, cfg in configs.items():
        bounds, floods = [], []
        for i in range(boards):
            rng = np.random.default_rng([seed, 3, i])
            board = generate_obstacle_board(rng, cfg)
            q = sample_query((cfg.base.length, cfg.base.width), rng)
            t0 = time.perf_counter()
            try:
                lat = build_lattice(
                    robot_model,
                    board.heights,
                    board.cell_size,
                    cell=cell,
                    headings=headings,
                    max_states=max_states,
                )
            except ValueError as exc:  # the lattice would exceed --max-states
                print(f"error: grow {g:g}: {exc} (or raise --max-states)", file=sys.stderr)
                return 2
            h = euclidean_heuristic(lat, q.goal, q.radius)
            try:
                greedy = plan_footsteps(
                    lat, q.start, q.goal, radius=q.radius, heuristic=h, weight=BEST_FIRST_WEIGHT
                )
                best = plan_footsteps(lat, q.start, q.goal, radius=q.radius, heuristic=h, weight=1.0)
            except NoPathError:
                print(f"grow {g:g} board {i}: goal unreachable, skipped", flush=True)
                continue
            bounds.append(float(perfect_speedup(greedy.expanded, best.num_steps)))
            floods.append(greedy.expanded)
            print(
                f"grow {g:g} board {i}: {lat.num_states} states, best-first Euclidean {greedy.expanded} expanded, "
                f"optimal plan {best.num_steps} steps -> bound {bounds[-1]:.0f}x ({time.perf_counter() - t0:.1f} s)",
                flush=True,
            )
        if bounds:
            b = np.array(bounds)
            print(
                f"[{name}, {family} x{g:g}: {cfg.base.length:g} x {cfg.base.width:g} m, {cfg.count[0]}-"
                f"{cfg.count[1]} obstacles] {len(b)} boards: perfect heuristic's best-first speed-up over Euclidean "
                f"mean {b.mean():.0f}x, median {np.median(b):.0f}x, max {b.max():.0f}x; Euclidean expands "
                f"{np.mean(floods):.0f} on average",
                flush=True,
            )
    return 0
