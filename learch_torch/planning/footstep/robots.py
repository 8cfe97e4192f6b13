"""The two walkers the footstep planner knows: a biped with a discrete footstep set and a quadruped on a body
lattice with a fixed crawl gait (thesis 6.6.2).

Frames are those of :mod:`learch_torch.tasks.footstep.geometry`: the map frame has x along the height map's
columns and y along its rows (metres from the centre of cell (0, 0)); a body or foot frame has x forward (along
its heading) and y to the left.

*Biped* (HRP-2-like, Chestnutt et al. 2005): a state is the stance foot's pose and which foot it is; a step
places the swing foot at one of ``displacements`` (dx, dy, dtheta) in the stance foot's frame, with dy measured
to the swing foot's side (mirrored for the right foot), and the swing foot becomes the stance foot. The default
is HRP-2's footstep set at half scale (feet 12 x 7 cm instead of 24 x 14, steps up to 20 cm), so that one foot
covers about one rock of the footstep boards (rocks of 6-14 cm).

*Quadruped* (LittleDog): a state is the body pose; one lattice edge is one cycle of the crawl gait
(LH -> LF -> RH -> RF) that moves the body by one of ``displacements`` (forward, left, dtheta) and puts each foot
at its nominal position under the new pose (``NOMINAL_FEET`` of the footstep task, 20.2 x 14.8 cm).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# (dx, dy, dtheta in heading steps) of the swing foot in the stance foot's frame, dy to the swing side.
BIPED_STEPS: tuple[tuple[float, float, int], ...] = (
    *((dx, 0.10, 0) for dx in (-0.05, 0.0, 0.05, 0.10, 0.15, 0.20)),
    *((dx, 0.15, 0) for dx in (0.0, 0.05, 0.10, 0.15)),
    *((dx, 0.10, 1) for dx in (0.0, 0.05, 0.10, 0.15)),
    *((dx, 0.10, -1) for dx in (0.0, 0.05, 0.10, 0.15)),
    (0.05, 0.10, 2),
    (0.05, 0.10, -2),
)

# (forward, left, dtheta in heading steps) of the body per crawl cycle.
QUADRUPED_MOVES: tuple[tuple[float, float, int], ...] = (
    *(
        (f, lat, 0)
        for f in (-0.05, 0.0, 0.05, 0.10, 0.15)
        for lat in (-0.05, 0.0, 0.05)
        if (f, lat) != (0, 0)
    ),
    *((f, 0.0, dt) for f in (0.0, 0.05, 0.10) for dt in (-1, 1)),
)

LITTLEDOG_FEET: tuple[tuple[float, float], ...] = (
    (-0.101, 0.074),
    (0.101, 0.074),
    (-0.101, -0.074),
    (0.101, -0.074),
)


@dataclass(frozen=True)
class StepCosts:
    """The per-step cost: ``constant + action + terrain under the foot (or feet) + height_change * |dz|``.

    Args:
        constant: cost of every step (biped) or crawl cycle (quadruped): the planner's unit, about one step.
        backward: extra cost of a step with dx < 0.
        sideways: extra cost per metre of lateral body motion beyond the nominal stance.
        turn: extra cost per heading step turned.
        slope: weight of the terrain slope under a foot (rise over run).
        roughness: weight of the RMS residual of the plane under a foot, per centimetre.
        edge: weight of edge proximity: the largest deviation (cm) from the foot's plane within ``margin`` of
            the footprint (a drop or a wall beside the foot).
        height_change: cost per metre of height change between consecutive footholds (biped) or bodies.
    """

    constant: float = 1.0
    backward: float = 0.5
    sideways: float = 4.0
    turn: float = 0.2
    slope: float = 2.0
    roughness: float = 0.5
    edge: float = 0.3
    height_change: float = 8.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise ValueError(f"StepCosts.{name} must be a finite number >= 0, got {value!r}")
        if self.constant <= 0:
            raise ValueError(
                f"StepCosts.constant must be > 0 (it bounds the Euclidean heuristic), got {self.constant!r}"
            )


@dataclass(frozen=True)
class Biped:
    """A biped with a discrete footstep set (see the module docstring).

    Args:
        foot_length, foot_width: footprint (m).
        separation: lateral distance between the feet's centres in the nominal stance (m); the body position of
            a state is half of it from the stance foot, toward the other foot.
        displacements: (dx, dy, dtheta steps) of the swing foot in the stance foot's frame.
        max_slope: steepest plane a foot may stand on (rise over run).
        max_unevenness: largest deviation (m) of the terrain from the foot's plane inside the footprint.
        max_height_change: largest height difference (m) between the stance and the new foothold.
        margin: band (m) around the footprint read for edge proximity.
        costs: the step cost weights.
    """

    foot_length: float = 0.12
    foot_width: float = 0.07
    separation: float = 0.10
    displacements: tuple[tuple[float, float, int], ...] = BIPED_STEPS
    max_slope: float = 0.45
    max_unevenness: float = 0.02
    max_height_change: float = 0.08
    margin: float = 0.02
    costs: StepCosts = field(default_factory=StepCosts)

    name = "biped"
    layers_per_heading = 2  # stance foot: 0 left, 1 right


@dataclass(frozen=True)
class Quadruped:
    """A LittleDog-sized quadruped on a body-pose lattice with a fixed crawl gait (see the module docstring).

    Args:
        feet: (4, 2) nominal body-frame foot positions, ordered left-hind, left-front, right-hind, right-front.
        displacements: (forward, left, dtheta steps) of the body per crawl cycle.
        max_slope: steepest terrain a foot may stand on.
        max_unevenness: largest height range (m) within ``foot_window`` of a foothold (cracks, rock edges).
        foot_window: side (m) of the square read around a foothold for roughness and edges.
        max_leg_offset: largest height difference (m) between a foot and the mean of the four (leg reach).
        max_height_change: largest change of the mean foot height (m) per cycle.
        costs: the step cost weights.
    """

    feet: tuple[tuple[float, float], ...] = LITTLEDOG_FEET
    displacements: tuple[tuple[float, float, int], ...] = QUADRUPED_MOVES
    max_slope: float = 0.6
    max_unevenness: float = 0.04
    foot_window: float = 0.05
    max_leg_offset: float = 0.05
    max_height_change: float = 0.06
    costs: StepCosts = field(
        default_factory=lambda: StepCosts(sideways=2.0, edge=0.15, slope=1.0, roughness=0.3)
    )

    name = "quadruped"
    layers_per_heading = 1


Robot = Biped | Quadruped


def check_robot(robot: object) -> Biped | Quadruped:
    """The robot, or a TypeError naming what was passed."""
    if not isinstance(robot, (Biped, Quadruped)):
        raise TypeError(f"robot must be a Biped or a Quadruped, got {type(robot).__name__}")
    if len(robot.displacements) == 0:
        raise ValueError("the robot needs at least one displacement")
    return robot
