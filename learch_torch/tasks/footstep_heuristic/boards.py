"""The board families of the heuristic-learning experiments (thesis 6.6.2): the footstep task's boards, rougher
ones, and boards with impassable walls across the way (default size, 4.5 x 2.25 m with up to six obstacles and
9 x 4.5 m with up to twelve, the larger two meant for the finer 2.5 cm / 32-heading lattice)."""

from __future__ import annotations

import numpy as np

from learch_torch.tasks.footstep.terrain import (
    Board,
    ObstacleConfig,
    TerrainConfig,
    generate_board,
    generate_obstacle_board,
)

BOARD_FAMILIES: dict[str, TerrainConfig | ObstacleConfig] = {
    "default": TerrainConfig(),
    "rough": TerrainConfig(rock_height=(0.03, 0.12), gap_fraction=0.3),
    "walls": ObstacleConfig(),
    "walls-large": ObstacleConfig(
        base=TerrainConfig(length=4.5, width=2.25), count=(2, 6), span=(0.75, 3.75)
    ),
    # walls-large with its board, obstacle span and obstacle count doubled (the flat ends, walls and openings as
    # they are): 9 x 4.5 m, about 2M quadruped states on the 2.5 cm / 32-heading lattice. Greedy Euclidean search
    # floods about 6.5x more states here (scripts/footstep_best_first_bound.py), so the speed-up a heuristic can
    # have in best-first search is about 3x larger.
    "walls-xl": ObstacleConfig(base=TerrainConfig(length=9.0, width=4.5), count=(4, 12), span=(0.75, 8.25)),
}


def draw_board(family: str, rng: np.random.Generator) -> tuple[Board, TerrainConfig]:
    """A board of a family and the terrain config of its base (its length and width).

    Raises:
        ValueError: an unknown family.
    """
    if family not in BOARD_FAMILIES:
        raise ValueError(f"unknown board family {family!r}: choose one of {', '.join(BOARD_FAMILIES)}")
    cfg = BOARD_FAMILIES[family]
    if isinstance(cfg, ObstacleConfig):
        return generate_obstacle_board(rng, cfg), cfg.base
    return generate_board(rng, cfg), cfg


# the random stream of each split of generated boards: board i of a split is drawn from
# default_rng([seed, STREAMS[split], i]) (the benchmark's streams; its --test-stream 4 is a second test set)
STREAMS = {"train": 1, "val": 2, "test": 3}


def generated_board(
    family: str, seed: int, stream: int, i: int
) -> tuple[Board, TerrainConfig, np.random.Generator]:
    """Board ``i`` of a family from the stream ``default_rng([seed, stream, i])``, its base terrain config and the
    generator, which then draws the board's query (:func:`~learch_torch.tasks.footstep_heuristic.sample_query`).

    Raises:
        ValueError: an unknown family.
    """
    rng = np.random.default_rng([seed, stream, i])
    board, cfg = draw_board(family, rng)
    return board, cfg, rng
