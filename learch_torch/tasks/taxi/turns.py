"""Turn costs (``task.turn_features=true``): the taxi models plan on the road network's line graph.

A turn angle belongs to a transition (segment a -> segment b at their shared intersection), not to one segment,
so with turn costs the planning graph is the *line graph* of the road network:

- line nodes ``[0, E)``: the directed segments (being on segment a, at its head), ``[E, E + n)``: the start
  nodes ``S_v`` (at intersection v with no segment driven yet), ``E + n``: one goal node G;
- elements (line edges), ``M = T + 2E`` of them: the turns ``a -> b`` (``head(a) == tail(b)``; every
  out-segment of head(a), U-turns included and flagged), ``T`` of them, ordered by a then by b (element
  ``turn_ptr[a] + slot``, slot the rank of b among head(a)'s out-segments); the start edges ``S_tail(b) -> b``
  (element ``T + b``); the exit edges ``a -> G`` (element ``T + E + a``).

For a destination g the planning graph (:meth:`LineGraph.toward`) keeps the start edges, the turns out of every
segment that does not enter g and, for the segments that enter g, only their exit edge: arriving at g ends the
trip, as the absorbing goal of the node graph. A trip ``v_0 .. v_K`` (segments ``e_1 .. e_K``) is the line path
``S_v0 -> e_1 -> ... -> e_K -> G``; its decision at ``v_t`` (which out-segment) is the choice among the line
edges out of ``S_v0`` (t = 0) or ``e_t``, the same choices in the same order as on the node graph, so the turn
metrics of both graphs score the same decisions.

Features of an element (:meth:`LineGraph.features`): the entered segment's own features (so the segment costs
are still learned) with the turn features :data:`TURN_FEATURES` after the 6 basic ones: the absolute turn angle
``|theta|`` in radians and one-hot bins left / straight / right / U-turn; start edges have no turn (zeros),
exit edges are all zeros. The signed angle ``theta`` in ``(-pi, pi]`` turns the end bearing of a into the start
bearing of b, counter-clockwise positive in x-east / y-north coordinates (projected UTM metres for OSM, the
grid city's km): a left turn is ``+pi/2``, a right turn ``-pi/2``, straight on 0. Bins: U-turn where b leads
back to a's tail or ``|theta| >= 3 pi / 4``; else straight ``|theta| < pi / 4``; else left (``theta > 0``) or
right. With every turn weight zero each turn costs its entered segment's cost, the soft values are the node
graph's (plus the exit cost) and the policies are equal.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from learch_torch.iohc.graph_models import CSRGraph, GraphDemos, optimal_path_features, trip_value_features
from learch_torch.iohc.objectives import StepBatch
from learch_torch.iohc.optimize import GibbsModel
from learch_torch.planning.elements import ElementPlan, Visitation
from learch_torch.planning.errors import SoftPlanDivergedError
from learch_torch.planning.graph import graph_astar
from learch_torch.planning.soft import graph_gibbs_policy, graph_soft_cost_to_go, graph_soft_plan

TURN_FEATURES = ("turn_angle", "left", "straight", "right", "u_turn")
LEFT, STRAIGHT, RIGHT, U_TURN = range(4)
STRAIGHT_BELOW = np.pi / 4  # |theta| < pi/4: straight on
U_TURN_FROM = 3 * np.pi / 4  # |theta| >= 3 pi/4: a U-turn


def signed_turn_angles(d_in: np.ndarray, d_out: np.ndarray) -> np.ndarray:
    """(K,) signed angle in ``(-pi, pi]`` from (K, 2) directions ``d_in`` to ``d_out``, counter-clockwise
    (left, in x-east / y-north coordinates) positive: ``atan2(d_in x d_out, d_in . d_out)``."""
    cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
    return np.arctan2(cross, np.einsum("ij,ij->i", d_in, d_out))


def turn_bins(theta: np.ndarray, u_turn: np.ndarray) -> np.ndarray:
    """(K,) bin of each turn: ``U_TURN`` where flagged or ``|theta| >= 3 pi/4``, ``STRAIGHT`` below ``pi/4``,
    else ``LEFT`` (theta > 0) or ``RIGHT``."""
    side = np.where(theta > 0, LEFT, RIGHT)
    out = np.where(np.abs(theta) < STRAIGHT_BELOW, STRAIGHT, side)
    return np.where(u_turn | (np.abs(theta) >= U_TURN_FROM), U_TURN, out)


def segment_directions(
    xy: np.ndarray,
    tail: np.ndarray,
    head: np.ndarray,
    pieces: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(E, 2, 2) unit directions of every segment at its start ``[:, 0]`` and at its end ``[:, 1]``.

    Args:
        xy: (n, 2) intersection positions; a segment without geometry is the straight line tail -> head.
        tail, head: (E,) intersections of each segment.
        pieces: the OSM geometry ``(start (P, 2), end (P, 2), segment (P,), offset (P,))``
            (:class:`~learch_torch.tasks.taxi.osm.OsmNetwork`): the first and last non-empty piece of a segment
            give its bearings.
    """
    line = xy[head] - xy[tail]
    out = np.stack([line, line], axis=1).astype(np.float64)
    if pieces is not None:
        start, end, edge, offset = (np.asarray(p) for p in pieces)
        vec = end - start
        keep = np.linalg.norm(vec, axis=1) > 1e-9
        vec, edge, offset = vec[keep], edge[keep], offset[keep]
        order = np.lexsort((offset, edge))
        vec, edge = vec[order], edge[order]
        first = np.r_[True, edge[1:] != edge[:-1]]
        last = np.r_[edge[1:] != edge[:-1], True]
        out[edge[first], 0] = vec[first]
        out[edge[last], 1] = vec[last]
    norm = np.linalg.norm(out, axis=2, keepdims=True)
    return out / np.where(norm > 0, norm, 1.0)


@dataclass(frozen=True)
class TowardGoal:
    """The line graph's planning graph toward one destination: CSR ``indptr`` (N + 1,), ``head`` (M_g,) and the
    global element of each of its edges ``elements`` (M_g,)."""

    indptr: np.ndarray
    head: np.ndarray
    elements: np.ndarray

    @cached_property
    def csr(self) -> CSRGraph:
        """The planning graph as a :class:`~learch_torch.iohc.graph_models.CSRGraph` (its Dijkstra)."""
        return CSRGraph(self.indptr, self.head, np.zeros(self.head.size, dtype=np.int64))


@dataclass(frozen=True, eq=False)
class LineGraph:
    """The line graph of a road network (module docstring).

    Attributes:
        graph: the road network's graph (n intersections, E directed segments).
        turn_from, turn_to: (T,) segments a -> b of each turn; turn_ptr: (E + 1,) a's turns are
            ``turn_ptr[a]:turn_ptr[a + 1]``.
        angle: (T,) signed turn angle (radians, left positive); u_turn: (T,) b leads back to a's tail;
            bins: (T,) :func:`turn_bins`.
    """

    graph: CSRGraph
    turn_from: np.ndarray
    turn_to: np.ndarray
    turn_ptr: np.ndarray
    angle: np.ndarray
    u_turn: np.ndarray
    bins: np.ndarray
    _toward: dict[int, TowardGoal] = field(default_factory=dict, repr=False)

    @property
    def head(self) -> np.ndarray:
        """(E,) the segments' heads."""
        return self.graph.head

    @property
    def num_nodes(self) -> int:
        return self.graph.num_nodes

    @property
    def num_edges(self) -> int:
        return self.graph.num_edges

    @property
    def num_turns(self) -> int:
        return int(self.turn_from.size)

    @property
    def num_elements(self) -> int:
        """M = T + 2E line edges (turns, start edges, exit edges)."""
        return self.num_turns + 2 * self.num_edges

    @property
    def goal(self) -> int:
        """The line node G every destination's trips end at."""
        return self.num_edges + self.num_nodes

    def start(self, node: int) -> int:
        """The line node S_v of a trip starting at intersection ``node``."""
        return self.num_edges + int(node)

    def _ends(self) -> tuple[np.ndarray, np.ndarray]:
        """(M,) source and target line node of every element."""
        E, n = self.num_edges, self.num_nodes
        src = np.r_[self.turn_from, E + self.graph.tail, np.arange(E)]  # type: ignore[attr-defined]
        dst = np.r_[self.turn_to, np.arange(E), np.full(E, E + n)]
        return src, dst

    def toward(self, destination: int) -> TowardGoal:
        """The planning graph toward ``destination`` (cached): start edges, the turns out of segments that do
        not enter it, and the exit edges of those that do."""
        g = int(destination)
        hit = self._toward.get(g)
        if hit is not None:
            return hit
        T, E = self.num_turns, self.num_edges
        src, dst = self._ends()
        keep = np.ones(self.num_elements, bool)
        keep[:T] = self.head[self.turn_from] != g
        keep[T + E :] = self.head == g
        el = np.flatnonzero(keep)
        el = el[np.argsort(src[el], kind="stable")]
        ptr = np.r_[0, np.cumsum(np.bincount(src[el], minlength=self.goal + 1))]
        out = TowardGoal(ptr.astype(np.int64), dst[el].astype(np.int64), el.astype(np.int64))
        self._toward[g] = out
        return out

    def features(self, segment: np.ndarray, base: int) -> np.ndarray:
        """(M, d + 5) element features from (E, d) segment features: turns ``[seg[b, :base], |theta|, one-hot
        bin, seg[b, base:]]``, start edges the same with no turn (zeros), exit edges zeros."""
        seg = np.asarray(segment, dtype=np.float64)
        turn = np.column_stack([np.abs(self.angle), np.eye(4)[self.bins]])
        rows = np.zeros((self.num_elements, seg.shape[1] + len(TURN_FEATURES)))
        T, E = self.num_turns, self.num_edges
        for lo, seg_rows, turn_rows in (
            (0, seg[self.turn_to], turn),
            (T, seg, np.zeros((E, len(TURN_FEATURES)))),
        ):
            rows[lo : lo + seg_rows.shape[0]] = np.hstack([seg_rows[:, :base], turn_rows, seg_rows[:, base:]])
        return rows

    def action_elements(self, previous: np.ndarray, actions: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """(K, A) element of each (K, A) out-segment action taken after (K,) ``previous`` segments (-1: the
        trip's first decision, from its start node); 0 on padding."""
        prev = np.asarray(previous, dtype=np.int64)[:, None]
        tail = self.graph.tail[actions]  # type: ignore[attr-defined]
        slot = actions - self.graph.indptr[tail]
        turn = self.turn_ptr[np.maximum(prev, 0)] + slot
        return np.where(valid, np.where(prev < 0, self.num_turns + actions, turn), 0)

    def trip_elements(self, taken: np.ndarray) -> np.ndarray:
        """(K + 1,) elements of a trip along (K,) segments: its start edge, its K - 1 turns and its exit edge."""
        taken = np.asarray(taken, dtype=np.int64)
        turns = self.action_elements(taken[:-1], taken[1:, None], np.ones((len(taken) - 1, 1), bool))[:, 0]
        return np.r_[self.num_turns + taken[0], turns, self.num_turns + self.num_edges + taken[-1]]

    def road_path(self, line_nodes: np.ndarray) -> np.ndarray:
        """The intersections of a line-graph path (start node, segments; the goal node dropped)."""
        u = np.asarray(line_nodes, dtype=np.int64)
        u = u[u < self.goal]
        return np.where(u < self.num_edges, self.head[np.minimum(u, self.num_edges - 1)], u - self.num_edges)


def line_graph(graph: CSRGraph, directions: np.ndarray) -> LineGraph:
    """The line graph of a road network (vectorised; no loop over segments).

    Args:
        graph: the road network's graph.
        directions: (E, 2, 2) unit directions of each segment at its start and end (:func:`segment_directions`).
    """
    indptr, head, tail = graph.indptr, graph.head, graph.tail  # type: ignore[attr-defined]
    E = head.size
    per = graph.degree[head]
    turn_ptr = np.r_[0, np.cumsum(per)].astype(np.int64)
    a = np.repeat(np.arange(E), per)
    slot = np.arange(int(turn_ptr[-1])) - turn_ptr[a]
    b = indptr[head[a]] + slot
    u_turn = head[b] == tail[a]
    theta = signed_turn_angles(directions[a, 1], directions[b, 0])
    return LineGraph(graph, a, b, turn_ptr, theta, u_turn, turn_bins(theta, u_turn))


def line_policy(line: LineGraph, costs: np.ndarray, destination: int, temperature: float) -> np.ndarray:
    """(M,) MaxEnt policy toward ``destination``: the probability of each element from its line node (0 for the
    elements not in the planning graph)."""
    sub = line.toward(destination)
    field_ = graph_soft_cost_to_go(
        sub.indptr, sub.head, np.asarray(costs, float)[sub.elements], line.goal, temperature=temperature
    )
    if field_.diverged:
        raise SoftPlanDivergedError(f"the learned costs are too small for task.temperature={temperature}")
    out = np.zeros(line.num_elements)
    out[sub.elements] = graph_gibbs_policy(field_)
    return out


@dataclass(frozen=True, eq=False)
class LineGraphPlanner:
    """The MaxEnt path distribution of one trip on the line graph; the elements are the M line edges.

    ``plan(costs)``: the soft cost from the start node of ``origin`` to G over the planning graph toward
    ``destination``, its expected element traversals (zero outside that graph) and the most likely path as
    intersections.

    Raises:
        SoftPlanDivergedError: from ``plan``, when the path sum is infinite (costs too small for T).
    """

    line: LineGraph
    origin: int
    destination: int
    temperature: float

    @property
    def num_elements(self) -> int:
        return self.line.num_elements

    def plan(self, costs: np.ndarray) -> ElementPlan:
        line, sub = self.line, self.line.toward(self.destination)
        c = np.asarray(costs, dtype=np.float64)[sub.elements]
        s = line.start(self.origin)
        res = graph_soft_plan(sub.indptr, sub.head, c, s, line.goal, temperature=self.temperature)
        if res.field.diverged or not np.isfinite(res.soft_cost):
            raise SoftPlanDivergedError(
                f"the costs are too small for task.temperature={self.temperature}: no finite soft value"
            )
        visits = np.zeros(line.num_elements)
        visits[sub.elements] = res.edge_visits
        path = graph_astar(sub.indptr, sub.head, c, s, line.goal).path
        return ElementPlan(Visitation.from_dense(visits), float(res.soft_cost), line.road_path(path))


class LineDemos(GraphDemos):
    """:class:`~learch_torch.iohc.graph_models.GraphDemos` on the line graph: the same decisions, value features
    and chosen slots as on the node graph, with element features (M, d) and ``F*`` summed along the optimal line
    path (turn costs included) from the segment an action enters.

    Args:
        line: the line graph; graph: the road graph; segment: (E, d_s) segment features; features: (M, d)
            element features (:meth:`LineGraph.features`); trips: node sequences.
    """

    def __init__(
        self,
        line: LineGraph,
        graph: CSRGraph,
        segment: np.ndarray,
        features: np.ndarray,
        trips: Sequence[np.ndarray],
    ) -> None:
        super().__init__(graph, segment, trips)
        self.line = line
        self.features = np.ascontiguousarray(features, dtype=np.float64)
        self.line_actions = line.action_elements(self.last_edge, self.actions, self.valid)
        self.line_taken = self.line_actions[np.arange(self.num_steps), self.chosen]

    def batch(self, w_c: np.ndarray, value: bool = True) -> StepBatch:
        """The step batch for cost weights ``w_c``: one Dijkstra and F* per destination on its line graph."""
        costs = self.features @ np.asarray(w_c, dtype=np.float64)
        fstar = []
        for g in self.goals:
            sub = self.line.toward(int(g))
            f = self.features[sub.elements]
            fstar.append(optimal_path_features(sub.csr, costs[sub.elements], f, self.line.goal)[1])
        phi_c = self.features[self.line_actions] + np.stack(fstar)[self.goal_index[:, None], self.actions]
        return self.step_batch(phi_c, self.features[self.line_taken], value)


def line_next_turn_log_probs(
    line: LineGraph,
    graph: CSRGraph,
    features: np.ndarray,
    model: GibbsModel,
    trip: np.ndarray,
    destination: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The Gibbs / IOHC distribution over the out-segments of a trip's last node toward ``destination`` on the
    line graph: ``E(a) = w_v . f_v(a) + c(turn into a) + J_L(a)``, J_L the hard cost-to-go over the line graph.

    Returns:
        (A,) out-segments of ``trip[-1]`` and their (A,) log-probabilities (``-inf`` where unreachable).
    """
    trip = np.asarray(trip, dtype=np.int64)
    costs = np.asarray(features, float) @ np.asarray(model.w_c, float)
    sub = line.toward(int(destination))
    J = sub.csr.cost_to_go(costs[sub.elements], line.goal)
    acts = np.arange(graph.indptr[trip[-1]], graph.indptr[trip[-1] + 1])
    prev = graph.edge_between(trip[-2:-1], trip[-1:]) if len(trip) > 1 else np.array([-1])
    el = line.action_elements(prev, acts[None], np.ones((1, acts.size), bool))[0]
    e = costs[el] + J[acts]
    if model.kind == "iohc":
        padded = np.r_[
            trip, graph.head[acts[0]]
        ]  # a dummy next node: the features of the decision at trip[-1]
        phi_v = trip_value_features(graph, padded)[2][-1, : acts.size]
        e = e + phi_v @ np.asarray(model.w_v, float)
    neg = np.where(np.isfinite(e), -e, -np.inf)
    m = neg.max() if np.isfinite(neg).any() else 0.0
    with np.errstate(divide="ignore"):
        return acts, neg - m - np.log(np.exp(neg - m).sum())
