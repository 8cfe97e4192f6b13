"""Simulated taxi drivers (thesis 9.5.2): hidden preferences and habits that depend on their own trip so far.

Every driver d has hidden weights ``w_d`` on the basic segment features (a population mean times a log-normal
factor per driver) and the world has hidden per-segment extra costs ``b`` (congestion, traffic lights) on a
fraction of the segments, so the driver's segment cost is ``c_d = f w_d + b`` and ``J_d`` its cost-to-go to the
destination. At intersection ``v_t`` the driver takes out-segment a with probability ``∝ exp(-E_d(a))``,

    E_d(a) = beta (c_d(a) + J_d(head(a))) + u [a's road driven before on this trip] + r [head(a) visited],

so drivers are noisy near-optimal planners who, having taken a detour, carry on rather than turn back (the
habit the IOHC value features can express and a Markov decision process over intersections cannot).

With ``left_turn > 0`` a left turn (:mod:`~learch_torch.tasks.taxi.turns`) costs the driver that much more: the
cost of taking segment a after segment p is ``c_d(a) + left_turn [p -> a is a left turn]`` and ``J_d`` is the
cost-to-go over the line graph (a driver averse to turning left plans around it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from learch_torch.iohc.graph_models import trip_value_features
from learch_torch.tasks.taxi.network import RoadNetwork

POPULATION_WEIGHTS = np.array([1.0, 0.6, 0.6, 0.1, 0.0, 0.4])  # on BASE_FEATURES


@dataclass(frozen=True)
class DriverConfig:
    """Driver population and trip settings.

    Args:
        drivers: number of drivers.
        preference_spread: sigma of each driver's log-normal factor on the population weights.
        congested: fraction of segments with a hidden extra cost.
        congestion: (low, high) extra cost per km of a congested segment.
        beta: rationality (inverse temperature) on cost + cost-to-go.
        revisit_road: u, aversion to a road already driven on this trip (includes U-turns).
        revisit_node: r, aversion to an intersection already visited.
        min_hops: minimum graph distance between origin and destination (in segments).
        max_factor: a trip longer than ``max_factor x hops + 10`` decisions is dropped.
        left_turn: extra cost of a left turn (>= 0; 0: turns cost nothing and the trips are planned on the
            intersections).
    """

    def __post_init__(self) -> None:
        if not (np.isfinite(self.left_turn) and self.left_turn >= 0):
            raise ValueError(f"task.data.generated.drivers.left_turn must be >= 0, got {self.left_turn!r}")

    drivers: int = 10
    preference_spread: float = 0.4
    congested: float = 0.25
    congestion: tuple[float, float] = (1.0, 4.0)
    beta: float = 2.5
    revisit_road: float = 6.0
    revisit_node: float = 3.0
    min_hops: int = 4
    max_factor: float = 4.0
    left_turn: float = 0.0


@dataclass(frozen=True)
class World:
    """The hidden truth behind the trips: driver weights (D, 6) and per-segment extra costs (E,)."""

    driver_weights: np.ndarray
    extra: np.ndarray

    def costs(self, net: RoadNetwork, driver: int) -> np.ndarray:
        return net.features() @ self.driver_weights[driver] + self.extra


def make_world(net: RoadNetwork, cfg: DriverConfig, rng: np.random.Generator) -> World:
    w = POPULATION_WEIGHTS[None] * np.exp(rng.normal(0.0, cfg.preference_spread, (cfg.drivers, 6)))
    lo, hi = cfg.congestion
    congested = rng.random(net.num_edges) < cfg.congested
    extra = np.where(congested, rng.uniform(lo, hi, net.num_edges) * net.length, 0.0)
    return World(w, extra)


def simulate_trips(
    net: RoadNetwork, world: World, cfg: DriverConfig, count: int, rng: np.random.Generator
) -> list[tuple[int, np.ndarray]]:
    """``count`` trips ``(driver, (K + 1,) nodes)`` between random origins and destinations ``min_hops`` apart."""
    g = net.graph
    line = None
    if cfg.left_turn > 0:
        from learch_torch.tasks.taxi.turns import LEFT, line_graph, segment_directions

        line = line_graph(g, segment_directions(net.xy, net.tail, net.head))
        left = cfg.left_turn * (line.bins == LEFT)
    hops_all = {}
    out: list[tuple[int, np.ndarray]] = []
    unit = np.ones(net.num_edges)
    while len(out) < count:
        d = int(rng.integers(cfg.drivers))
        dest = int(rng.integers(net.num_nodes))
        if dest not in hops_all:
            hops_all[dest] = g.cost_to_go(unit, dest)
        hops = hops_all[dest]
        far = np.flatnonzero(hops >= cfg.min_hops)
        if far.size == 0:
            continue
        origin = int(rng.choice(far))
        c = world.costs(net, d)
        J = g.cost_to_go(c, dest)
        if line is not None:  # the element costs of the line graph and the cost-to-go over it
            c_line = np.r_[c[line.turn_to] + left, c, np.zeros(net.num_edges)]
            sub = line.toward(dest)
            J = sub.csr.cost_to_go(c_line[sub.elements], line.goal)
        limit = int(cfg.max_factor * hops[origin]) + 10
        nodes = [origin]
        while nodes[-1] != dest and len(nodes) <= limit:
            arr = np.asarray(nodes + [nodes[-1]])  # a dummy last step so the features of decision t exist
            acts, valid, phi_v = trip_value_features(g, _pad(g, arr))
            a, ok, fv = acts[-1], valid[-1], phi_v[-1]
            if line is None:
                q = c[a] + J[g.head[a]]
            else:
                prev = np.array([g.edge_between(arr[-3:-2], arr[-2:-1])[0] if len(nodes) > 1 else -1])
                q = c_line[line.action_elements(prev, a[None], ok[None])[0]] + J[a]
            e = cfg.beta * q + cfg.revisit_road * fv[:, 0] + cfg.revisit_node * fv[:, 1]
            e = np.where(ok, e, np.inf)
            p = np.exp(-(e - e.min()))
            nodes.append(int(g.head[a[rng.choice(len(a), p=p / p.sum())]]))
        if nodes[-1] == dest:
            out.append((d, np.asarray(nodes, dtype=np.int64)))
    return out


def _pad(g, arr: np.ndarray) -> np.ndarray:
    """The trip so far with any out-neighbour of its last node appended (features of the next decision)."""
    arr = arr.copy()
    arr[-1] = g.head[g.indptr[arr[-2]]]
    return arr
