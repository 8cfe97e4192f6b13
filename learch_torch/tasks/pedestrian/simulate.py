"""Tracks of simulated people walking through a floor plan, from the jupedsim pedestrian simulator.

jupedsim (PyPI, maintained by Forschungszentrum Juelich) routes each person through its journey on a navigation
mesh and moves everyone at once with an operational model (the collision-free speed model): people avoid walls,
desks and each other. Each simulated person gets a random origin, one or two random intermediate waypoints and a
random destination, and a desired speed of 0.8-1.5 m/s; they enter at staggered times, so several walk at once.
Positions are sampled every ``sample_every`` simulator steps (0.01 s each) and discretised to the plan's cells
as 8-connected cell sequences (:func:`~learch_torch.tasks.pedestrian.tracks.discretize`).

jupedsim's declared dependencies include GUI toolkits (PySide6, VTK) that its simulation does not import, so it
is not part of the base install: ``pip install --no-deps jupedsim`` beside ``shapely`` and ``deprecated`` (the
``pedestrian`` extra) is all it needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from learch_torch.tasks.pedestrian.floorplan import FloorPlan
from learch_torch.tasks.pedestrian.tracks import Track, discretize

INSTALL_HINT = (
    "simulating new pedestrian tracks needs jupedsim, which is not installed: "
    "`pip install -e '.[pedestrian]' in the checkout && pip install --no-deps jupedsim` (its declared GUI dependencies "
    "are not needed); "
    "the shipped data set (task.data.source=example) needs nothing extra"
)


def import_jupedsim():  # noqa: ANN201 - the module
    """The jupedsim module, or an ImportError naming the extra that provides it."""
    try:
        import jupedsim
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    return jupedsim


@dataclass(frozen=True)
class CrowdConfig:
    """How people are simulated on one floor plan.

    Args:
        people: tracks to simulate.
        waypoints: (min, max) intermediate waypoints per person.
        speed: (min, max) desired speed in m/s.
        clearance: minimum distance in metres of origins, waypoints and destinations from walls.
        min_separation: minimum straight-line distance in metres between origin and destination.
        arrival_gap: mean seconds between two people entering.
        sample_every: simulator steps (0.01 s) between recorded positions.
        max_seconds: simulated time limit; people still walking then are dropped.
        min_cells: shortest track kept (cells).
    """

    people: int = 60
    waypoints: tuple[int, int] = (1, 2)
    speed: tuple[float, float] = (0.8, 1.5)
    clearance: float = 0.45
    min_separation: float = 3.0
    arrival_gap: float = 1.0
    sample_every: int = 5
    max_seconds: float = 600.0
    min_cells: int = 12


def _random_points(plan: FloorPlan, clearance: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) random (x, y) metres at cell centres at least ``clearance`` from any obstacle."""
    dist = ndimage.distance_transform_edt(plan.free) * plan.cell_size
    ok = np.flatnonzero((dist >= clearance).ravel())
    if len(ok) == 0:
        raise ValueError(f"no cell of the floor plan is {clearance} m from every obstacle")
    cells = rng.choice(ok, size=n)
    r, c = np.divmod(cells, plan.shape[1])
    return np.stack([(c + 0.5) * plan.cell_size, (r + 0.5) * plan.cell_size], axis=1)


def simulate_tracks(plan: FloorPlan, cfg: CrowdConfig, rng: np.random.Generator) -> list[Track]:
    """Simulate ``cfg.people`` people on ``plan`` with jupedsim and return their 8-connected cell tracks.

    Args:
        plan: a generated :class:`FloorPlan` (with its walkable polygon).
        cfg: the crowd settings.
        rng: randomness (origins, waypoints, destinations, speeds, entry times).

    Returns:
        Tracks in order of entry (people who do not arrive in time, or whose track is shorter than
        ``cfg.min_cells``, are left out).

    Raises:
        ImportError: jupedsim is not installed (the message names the extra).
    """
    jps = import_jupedsim()
    from shapely import Point, Polygon

    if plan.walkable is None:
        raise ValueError("simulating needs the floor plan's walkable polygon (a generated plan)")
    walkable = plan.walkable
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=walkable, dt=0.01)
    dt = sim.delta_time()
    people = []
    t_enter = 0.0
    for _ in range(cfg.people):
        for _attempt in range(50):
            pts = _random_points(
                plan, cfg.clearance, 2 + int(rng.integers(cfg.waypoints[0], cfg.waypoints[1] + 1)), rng
            )
            if np.hypot(*(pts[0] - pts[-1])) >= cfg.min_separation and all(
                walkable.contains(Point(*p)) for p in pts
            ):
                break
        gx, gy = pts[-1]
        h = 0.2
        exit_id = sim.add_exit_stage(
            Polygon([(gx - h, gy - h), (gx + h, gy - h), (gx + h, gy + h), (gx - h, gy + h)])
        )
        stages = [sim.add_waypoint_stage(tuple(map(float, p)), 0.4) for p in pts[1:-1]]
        journey = jps.JourneyDescription([*stages, exit_id])
        chain = [*stages, exit_id]
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            journey.set_transition_for_stage(a, jps.Transition.create_fixed_transition(b))
        people.append(
            {
                "journey": sim.add_journey(journey),
                "first": chain[0],
                "origin": tuple(map(float, pts[0])),
                "goal": (float(gx), float(gy)),
                "speed": float(rng.uniform(*cfg.speed)),
                "enter": t_enter,
            }
        )
        t_enter += float(rng.exponential(cfg.arrival_gap))
    positions: dict[int, list[tuple[float, float]]] = {}
    owner: dict[int, int] = {}
    pending = list(range(len(people)))
    steps = int(cfg.max_seconds / dt)
    for k in range(steps):
        now = k * dt
        while pending and people[pending[0]]["enter"] <= now:
            i = pending.pop(0)
            p = people[i]
            try:
                aid = sim.add_agent(
                    jps.CollisionFreeSpeedModelAgentParameters(
                        journey_id=p["journey"],
                        stage_id=p["first"],
                        position=p["origin"],
                        desired_speed=p["speed"],
                        radius=0.2,
                    )
                )
            except Exception:  # noqa: BLE001 - the origin is occupied by someone else: skip this person
                continue
            owner[aid] = i
            positions[i] = [p["origin"]]
        if not pending and sim.agent_count() == 0:
            break
        sim.iterate()
        if k % cfg.sample_every == 0:
            for agent in sim.agents():
                positions[owner[agent.id]].append(tuple(agent.position))
    still = {owner[a.id] for a in sim.agents()}
    tracks = []
    for i in sorted(positions):
        if i in still:
            continue
        xy = np.array([*positions[i], people[i]["goal"]])
        track = discretize(xy, plan.free, plan.cell_size)
        if track is not None and len(track.cells) >= cfg.min_cells:
            tracks.append(track)
    return tracks
