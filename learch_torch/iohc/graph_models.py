"""Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) action models on directed graphs in CSR form (thesis 9.5.2, route / turn
prediction), the graph counterpart of :mod:`learch_torch.iohc.grid` / :mod:`learch_torch.iohc.data`.

The low-dimensional MDP M has the graph's nodes as states and its out-edges as actions; a trip is a node
sequence ``v_0 .. v_K`` (``v_K`` its destination) along edges ``e_1 .. e_K``. At decision t (node ``v_t``) the
actions are the out-edges ``a`` of ``v_t`` and, with per-edge features ``f`` (E, d) >= 0 and costs
``c = f w_c``,

    E(o_t, a) = w_v . f_v(o_t, a) + w_c . F*(o_t, a),     F*(o_t, a) = f[a] + F*_M(head(a)),

where ``F*_M(v)`` sums the edge features along the optimal (hard, Dijkstra) path from v to the destination
(:func:`optimal_path_features`, pointer doubling on the shortest-path tree), so ``w_c . F*(o_t, a) = c(a) +
J(head(a))``. :class:`GraphDemos` turns trips into the :class:`~learch_torch.iohc.objectives.StepBatch` of the
shared objectives (NLL Eq. 9.3 and its convex approximations), so Algorithm 15
(:func:`~learch_torch.iohc.optimize.algorithm15`) runs on it unchanged; :func:`fit_graph_model` is the same
log-weight parametrisation with per-coordinate Adam steps, needed when some features are sparse (a cost per
edge: the "Full" models).

Value features of the trip so far (:func:`trip_value_features`): "has the driver driven this road segment (in
either direction) before on this trip" and "does this segment lead to an intersection already visited".
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import torch

from learch_torch.iohc.objectives import StepBatch, nll
from learch_torch.iohc.optimize import GibbsModel
from learch_torch.planning.graph import _as_csr, graph_dijkstra

VALUE_FEATURES = ("driven_before", "leads_to_visited")


@dataclass(frozen=True)
class CSRGraph:
    """A directed graph: node u's out-edges are ``indptr[u]:indptr[u+1]`` (sources sorted).

    Attributes:
        indptr: (n + 1,) int64.
        head: (E,) int64 target node of each edge.
        road: (E,) int64 undirected road segment of each edge (an edge and its reverse share one).
    """

    indptr: np.ndarray
    head: np.ndarray
    road: np.ndarray

    def __post_init__(self) -> None:
        ip, ix, _, _ = _as_csr(self.indptr, self.head, np.zeros(len(np.asarray(self.head))))
        object.__setattr__(self, "indptr", ip)
        object.__setattr__(self, "head", ix)
        rd = np.asarray(self.road, dtype=np.int64)
        if rd.shape != ix.shape:
            raise ValueError(f"road must have one entry per edge ({ix.size}), got shape {rd.shape}")
        object.__setattr__(self, "road", rd)
        tail = np.repeat(np.arange(self.num_nodes), np.diff(ip))
        order = np.argsort(ix, kind="stable")  # the transposed graph: edges grouped by head
        object.__setattr__(self, "tail", tail)
        object.__setattr__(self, "_t_order", order)
        object.__setattr__(self, "_t_indptr", np.r_[0, np.cumsum(np.bincount(ix, minlength=self.num_nodes))])

    @property
    def num_nodes(self) -> int:
        return int(self.indptr.size - 1)

    @property
    def num_edges(self) -> int:
        return int(self.head.size)

    @property
    def degree(self) -> np.ndarray:
        """(n,) out-degree."""
        return np.diff(self.indptr)

    def out_edges(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, A) out-edge indices of (N,) nodes, padded with 0, and the (N, A) bool mask of real ones
        (A = the graph's maximum out-degree)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        A = int(self.degree.max())
        slot = np.arange(A)[None]
        valid = slot < self.degree[nodes][:, None]
        return np.where(valid, self.indptr[nodes][:, None] + slot, 0), valid

    def edge_between(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(K,) index of the edge u -> v for each pair, -1 where there is none."""
        u, v = np.asarray(u, dtype=np.int64), np.asarray(v, dtype=np.int64)
        edges, valid = self.out_edges(u)
        hit = valid & (self.head[edges] == v[:, None])
        return np.where(hit.any(axis=1), edges[np.arange(len(u)), np.argmax(hit, axis=1)], -1)

    def cost_to_go(self, costs: np.ndarray, goal: int) -> np.ndarray:
        """(n,) hard cost-to-go J to ``goal`` along the directed edges (Dijkstra on the transposed graph)."""
        o = self._t_order  # type: ignore[attr-defined]
        return graph_dijkstra(self._t_indptr, self.tail[o], np.asarray(costs, float)[o], int(goal))  # type: ignore[attr-defined]


def best_edges(graph: CSRGraph, costs: np.ndarray, J: np.ndarray) -> np.ndarray:
    """(n,) the out-edge of each node on an optimal path to the goal (``argmin_a c(a) + J(head(a))``), -1 at the
    goal (``J == 0``), at nodes without out-edges and where the goal is unreachable."""
    q = np.asarray(costs, float) + J[graph.head]
    n = graph.num_nodes
    order = np.lexsort((q, graph.tail))  # edges by source, cheapest first
    first = np.full(n, -1, dtype=np.int64)
    has = graph.degree > 0
    first[has] = order[graph.indptr[:-1][has]]
    bad = ~np.isfinite(J) | (J == 0) | (first < 0)
    first[bad] = -1
    return first


def optimal_path_features(
    graph: CSRGraph, costs: np.ndarray, features: np.ndarray, goal: int
) -> tuple[np.ndarray, np.ndarray]:
    """Hard cost-to-go J and the features F*_M summed along the optimal path from every node to ``goal``.

    With ``costs = features @ w``, ``J == F*_M @ w`` wherever the goal is reachable.

    Args:
        graph: the graph.
        costs: (E,) positive edge costs.
        features: (E, d) edge features.
        goal: goal node.

    Returns:
        J (n,) float64 (inf where unreachable) and F*_M (n, d) float64 (0 at the goal and where unreachable).
    """
    J = graph.cost_to_go(costs, goal)
    best = best_edges(graph, costs, J)
    n = graph.num_nodes
    live = best >= 0
    f = np.asarray(features, dtype=np.float64)
    acc = np.zeros((n, f.shape[1]))
    acc[live] = f[best[live]]
    ptr = np.arange(n)
    ptr[live] = graph.head[best[live]]
    while True:  # pointer doubling: acc[v] = features from v to ptr[v]
        nxt = ptr[ptr]
        if np.array_equal(nxt, ptr):
            break
        acc = acc + acc[ptr]
        ptr = nxt
    return J, acc


def trip_value_features(graph: CSRGraph, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The decisions of one trip and their value features.

    Args:
        graph: the graph.
        nodes: (K + 1,) node sequence ``v_0 .. v_K`` (consecutive nodes joined by an edge).

    Returns:
        actions (K, A) out-edges of ``v_t`` (padded), valid (K, A) bool, and the (K, A, 2) float64 value
        features ``[road(a) driven at a decision < t, head(a) in {v_0 .. v_t}]``.
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    K = len(nodes) - 1
    taken = graph.edge_between(nodes[:-1], nodes[1:])
    actions, valid = graph.out_edges(nodes[:-1])
    t = np.arange(K)[:, None]
    first_node = np.full(graph.num_nodes, K + 1)
    first_node[nodes[::-1]] = np.arange(K, -1, -1)  # first visit time of each node
    first_road = np.full(int(graph.road.max()) + 1, K + 1)
    first_road[graph.road[taken[::-1]]] = np.arange(K - 1, -1, -1)  # first decision that drove each road
    driven = first_road[graph.road[actions]] < t
    visited = first_node[graph.head[actions]] <= t
    phi_v = np.stack([driven, visited], axis=-1).astype(np.float64) * valid[..., None]
    return actions, valid, phi_v


def check_trip(graph: CSRGraph, nodes: np.ndarray, what: str = "trip") -> np.ndarray:
    """(K + 1,) int64 nodes of a trip after checking them: at least one move, nodes in range, every consecutive
    pair joined by an edge; else ``ValueError`` naming the first bad step."""
    arr = np.asarray(nodes)
    if arr.ndim != 1 or arr.size < 2 or (arr.dtype.kind not in "iu"):
        raise ValueError(f"{what} must be a list of at least 2 integer node ids, got {nodes!r}")
    arr = arr.astype(np.int64)
    bad = (arr < 0) | (arr >= graph.num_nodes)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"{what}: node {k} ({arr[k]}) is not in [0, {graph.num_nodes})")
    e = graph.edge_between(arr[:-1], arr[1:])
    if (e < 0).any():
        k = int(np.argmax(e < 0))
        raise ValueError(f"{what}: no road segment from node {arr[k]} to node {arr[k + 1]} (step {k})")
    return arr


class GraphDemos:
    """Trips on one graph for the linear Gibbs / IOHC models, with the interface of
    :class:`~learch_torch.iohc.data.GridDemos` that :func:`~learch_torch.iohc.optimize.algorithm15` uses
    (``dims``, ``lags``, ``num_steps``, ``batch``).

    Args:
        graph: the road graph.
        features: (E, d) edge cost features >= 0 (basic, or with per-edge indicators for the Full models).
        trips: (K + 1,) node sequences, each ending at its destination.
    """

    lags: tuple[int, ...] = ()

    def __init__(self, graph: CSRGraph, features: np.ndarray, trips: Sequence[np.ndarray]) -> None:
        self.graph = graph
        self.features = np.ascontiguousarray(features, dtype=np.float64)
        if self.features.ndim != 2 or self.features.shape[0] != graph.num_edges:
            raise ValueError(f"features must be ({graph.num_edges}, d), got {self.features.shape}")
        self.trips = [check_trip(graph, t, f"trip {i}") for i, t in enumerate(trips)]
        parts = [trip_value_features(graph, t) for t in self.trips]
        self.actions = np.concatenate([p[0] for p in parts])
        self.valid = np.concatenate([p[1] for p in parts])
        self.phi_v = np.concatenate([p[2] for p in parts])
        taken = np.concatenate([graph.edge_between(t[:-1], t[1:]) for t in self.trips])
        self.taken = taken
        self.chosen = np.argmax(self.actions == taken[:, None], axis=1)
        dests = np.array([t[-1] for t in self.trips])
        self.goals, inv = np.unique(dests, return_inverse=True)
        lengths = np.array([len(t) - 1 for t in self.trips])
        self.track = np.repeat(np.arange(len(self.trips)), lengths)
        self.goal_index = np.repeat(inv, lengths)
        self.node = np.concatenate([t[:-1] for t in self.trips])
        self.last_edge = np.concatenate([np.r_[-1, graph.edge_between(t[:-2], t[1:-1])] for t in self.trips])

    @property
    def num_steps(self) -> int:
        return int(self.chosen.size)

    @property
    def dims(self) -> tuple[int, int]:
        """(L value features, d cost features)."""
        return len(VALUE_FEATURES), int(self.features.shape[1])

    def batch(self, w_c: np.ndarray, value: bool = True) -> StepBatch:
        """The step batch for cost weights ``w_c``: one Dijkstra and F*_M per destination."""
        costs = self.features @ np.asarray(w_c, dtype=np.float64)
        fstar = np.stack(
            [optimal_path_features(self.graph, costs, self.features, int(g))[1] for g in self.goals]
        )
        heads = self.graph.head[self.actions]  # (N, A)
        phi_c = self.features[self.actions] + fstar[self.goal_index[:, None], heads]  # (N, A, d)
        return self.step_batch(phi_c, self.features[self.taken], value)

    def step_batch(self, phi_c: np.ndarray, taken_features: np.ndarray, value: bool) -> StepBatch:
        """The :class:`~learch_torch.iohc.objectives.StepBatch` of (N, A, d) ``phi_c`` (zeroed on padding), the
        (N, d) features of the actions taken and, with ``value``, the trips' value features."""
        phi_c = np.where(self.valid[..., None], phi_c, 0.0)
        phi_v = self.phi_v if value else np.zeros((self.num_steps, self.actions.shape[1], 0))
        return StepBatch(
            torch.from_numpy(phi_c),
            torch.from_numpy(np.ascontiguousarray(phi_v)),
            torch.from_numpy(self.valid),
            torch.from_numpy(self.chosen),
            torch.from_numpy(taken_features),
            torch.from_numpy(self.track),
        )


def log_probs(demos: GraphDemos, model: GibbsModel) -> np.ndarray:
    """(N, A) log p(a | o_t) of every decision of ``demos`` under a Gibbs / IOHC model, ``-inf`` on padding."""
    from learch_torch.iohc.objectives import step_log_probs

    use_v = model.kind == "iohc"
    b = demos.batch(model.w_c, value=use_v)
    w_v = torch.from_numpy(np.asarray(model.w_v if use_v else np.zeros(0), float))
    with torch.no_grad():
        return step_log_probs(b, w_v, torch.from_numpy(np.asarray(model.w_c, float))).numpy()


def turn_metrics(logp: np.ndarray, chosen: np.ndarray) -> dict[str, float]:
    """``accuracy`` (the most likely action is the one taken) and ``log_prob`` (mean log p of the taken action)
    of (N, A) log-probabilities."""
    lp = logp[np.arange(len(chosen)), chosen]
    return {
        "accuracy": float((np.argmax(logp, axis=1) == chosen).mean()),
        "log_prob": float(lp.mean()),
    }


def random_guess_metrics(demos: GraphDemos) -> dict[str, float]:
    """The uniform policy: expected accuracy ``mean 1/|A_t|`` (a random tie-break) and ``mean -log |A_t|``."""
    k = demos.valid.sum(axis=1)
    return {"accuracy": float(np.mean(1.0 / k)), "log_prob": float(np.mean(-np.log(k)))}


@dataclass
class MarkovModel:
    """Next segment given the current segment (counts from training trips, additive smoothing ``alpha``); the
    first decision of a trip is conditioned on its start node. States: edge e (0..E-1) or E + start node.

    Attributes:
        counts: (E + n, A) action-slot counts per state.
        alpha: pseudo-count per valid action.
    """

    counts: np.ndarray
    alpha: float = 1.0

    @staticmethod
    def states(demos: GraphDemos) -> np.ndarray:
        return np.where(demos.last_edge >= 0, demos.last_edge, demos.graph.num_edges + demos.node)

    @classmethod
    def fit(cls, demos: GraphDemos, alpha: float = 1.0) -> MarkovModel:
        g = demos.graph
        counts = np.zeros((g.num_edges + g.num_nodes, demos.actions.shape[1]))
        np.add.at(counts, (cls.states(demos), demos.chosen), 1.0)
        return cls(counts, float(alpha))

    def log_probs(self, demos: GraphDemos) -> np.ndarray:
        c = self.counts[self.states(demos)][:, : demos.valid.shape[1]] + self.alpha
        c = np.where(demos.valid, c, 0.0)
        with np.errstate(divide="ignore"):
            return np.log(c / c.sum(axis=1, keepdims=True))


@dataclass
class GraphFit:
    """A fitted graph model, its best validation iteration and one record per iteration."""

    model: GibbsModel
    best_iteration: int
    history: list[dict[str, float]] = field(default_factory=list)


def per_step_nll(model: GibbsModel, demos: GraphDemos) -> float:
    """Mean NLL per decision of ``demos`` under ``model``."""
    use_v = model.kind == "iohc"
    b = demos.batch(model.w_c, value=use_v)
    w_v = torch.from_numpy(np.asarray(model.w_v if use_v else np.zeros(0), float))
    with torch.no_grad():
        return float(nll(b, w_v, torch.from_numpy(np.asarray(model.w_c, float)))) / max(b.num_steps, 1)


def fit_graph_model(
    train: GraphDemos,
    *,
    callback: Callable[[int, dict[str, float], GibbsModel], None] | None = None,
    on_state: Callable[[dict[str, Any]], None] | None = None,
    **settings: Any,
) -> GraphFit:
    """Fit a linear Gibbs (Eq. 9.1) or IOHC (Eq. 9.2) model by minimising the per-decision NLL (Eq. 9.3):
    :func:`graph_model_steps` with the keyword arguments ``settings`` run to the end.

    Args:
        train: training trips.
        callback: called with (iteration, record, model) after each step.
        on_state: called before ``callback`` with the optimiser state after that step (what ``resume`` takes).
        settings: :func:`graph_model_steps`' keyword arguments (``model``, ``iterations``, ``lr``, ...).
    """
    steps = graph_model_steps(train, states=on_state is not None, **settings)
    while True:
        try:
            step = next(steps)
        except StopIteration as done:
            return cast(GraphFit, done.value)
        if on_state is not None and step.state is not None:
            on_state(step.state)
        if callback is not None:
            callback(step.iteration, step.record, step.model)


@dataclass
class GraphStep:
    """One step of :func:`graph_model_steps`: its iteration, record, iterate and (when asked) optimiser state."""

    iteration: int
    record: dict[str, float]
    model: GibbsModel
    state: dict[str, Any] | None = None


def graph_model_steps(
    train: GraphDemos,
    *,
    model: str = "iohc",
    iterations: int = 100,
    lr: float = 0.1,
    l2: float = 0.0,
    l2_mask: np.ndarray | None = None,
    init_c: np.ndarray | None = None,
    init_v: np.ndarray | None = None,
    val: GraphDemos | None = None,
    resume: dict[str, Any] | None = None,
    states: bool = False,
) -> Generator[GraphStep, None, GraphFit]:
    """:func:`fit_graph_model` step by step: yields a :class:`GraphStep` after each Adam step and returns the
    :class:`GraphFit`.

    As Algorithm 15 the weights are ``w = exp(theta)`` (positive, so costs ``f w_c`` stay positive) and F* is
    recomputed for the current ``w_c`` every iteration; the step on ``theta`` is Adam's per-coordinate one
    (step ``lr``), so rarely-seen features (a cost per edge) move as fast as common ones.

    Args:
        train: training trips.
        model: ``gibbs`` (no value features) or ``iohc``.
        iterations: optimiser steps.
        lr: Adam step on the log-weights.
        l2: ``l2/2 |w_c[l2_mask]|^2`` added to the mean NLL.
        l2_mask: (d,) bool cost weights the penalty applies to (default all).
        init_c: (d,) starting cost weights (default 1).
        init_v: (2,) starting value weights (default 1).
        val: validation trips; the returned model is the iterate with the lowest validation NLL.
        resume: a :attr:`GraphStep.state`; the fit continues after its ``done`` iterations exactly as if never
            stopped (``init_c`` / ``init_v`` are then unused; the best-iterate search covers the resumed part
            only).
        states: give each step its optimiser state (``done``, the log-weights ``theta_c`` / ``theta_v`` and
            Adam's state, copied): what ``resume`` takes to continue.

    Returns:
        The :class:`GraphFit` (the last iterate without ``val``).
    """
    if model not in ("gibbs", "iohc"):
        raise ValueError(f"model must be gibbs or iohc, got {model!r}")
    L, d = train.dims
    use_v = model == "iohc"
    th_c = torch.tensor(np.log(init_c if init_c is not None else np.ones(d)), requires_grad=True)
    th_v = torch.tensor(np.log(init_v if init_v is not None else np.ones(L)), requires_grad=True)
    mask = torch.ones(d, dtype=torch.bool) if l2_mask is None else torch.from_numpy(np.asarray(l2_mask, bool))
    opt = torch.optim.Adam([th_c, th_v] if use_v else [th_c], lr=lr)
    done = 0
    if resume is not None:
        with torch.no_grad():
            th_c.copy_(torch.as_tensor(resume["theta_c"], dtype=torch.float64))
            th_v.copy_(torch.as_tensor(resume["theta_v"], dtype=torch.float64))
        opt.load_state_dict(resume["adam"])
        done = int(resume["done"])
    hist: list[dict[str, float]] = []

    def current() -> GibbsModel:
        return GibbsModel(model, np.exp(th_c.detach().numpy()), np.exp(th_v.detach().numpy()), ())

    best, best_it, best_val = current(), 0, np.inf
    for k in range(done, iterations):
        t0 = time.perf_counter()
        w_c, w_v = th_c.exp(), th_v.exp() if use_v else torch.zeros(0, dtype=torch.float64)
        b = train.batch(w_c.detach().numpy(), value=use_v)
        data = nll(b, w_v, w_c) / max(b.num_steps, 1)
        obj = data + 0.5 * l2 * (w_c[mask] ** 2).sum()
        opt.zero_grad()
        obj.backward()
        opt.step()
        rec = {"objective": float(obj.detach()), "train_nll_per_step": float(data.detach())}
        cur = current()
        if val is not None:
            rec["val_nll_per_step"] = per_step_nll(cur, val)
            if rec["val_nll_per_step"] < best_val:
                best, best_it, best_val = cur, k + 1, rec["val_nll_per_step"]
        else:
            best, best_it = cur, k + 1
        rec["seconds"] = time.perf_counter() - t0
        hist.append(rec)
        state = None
        if states:
            state = {
                "done": k + 1,
                "theta_c": th_c.detach().clone(),
                "theta_v": th_v.detach().clone(),
                "adam": copy.deepcopy(opt.state_dict()),
            }
        yield GraphStep(k + 1, rec, cur, state)
    return GraphFit(best, best_it, hist)


def next_turn_log_probs(
    graph: CSRGraph, features: np.ndarray, model: GibbsModel, trip: np.ndarray, destination: int
) -> tuple[np.ndarray, np.ndarray]:
    """The Gibbs / IOHC distribution over the out-edges of a trip's last node toward ``destination``.

    ``E(a) = w_v . f_v(a) + c(a) + J(head a)`` with ``c = f w_c``, J the hard cost-to-go to the destination and
    the value features of :func:`trip_value_features` for the trip so far (``trip`` checked by the caller:
    consecutive nodes joined by edges; one node: no history).

    Returns:
        (A,) out-edges of ``trip[-1]`` and their (A,) log-probabilities (``-inf`` where the destination cannot
        be reached).
    """
    trip = np.asarray(trip, dtype=np.int64)
    costs = np.asarray(features, float) @ np.asarray(model.w_c, float)
    J = graph.cost_to_go(costs, int(destination))
    acts = np.arange(graph.indptr[trip[-1]], graph.indptr[trip[-1] + 1])
    e = costs[acts] + J[graph.head[acts]]
    if model.kind == "iohc":
        taken = graph.edge_between(trip[:-1], trip[1:]) if len(trip) > 1 else np.zeros(0, np.int64)
        driven = np.isin(graph.road[acts], graph.road[taken])
        visited = np.isin(graph.head[acts], trip)
        e = e + np.stack([driven, visited], axis=-1).astype(float) @ np.asarray(model.w_v, float)
    neg = np.where(np.isfinite(e), -e, -np.inf)
    m = neg.max() if np.isfinite(neg).any() else 0.0
    with np.errstate(divide="ignore"):
        return acts, neg - m - np.log(np.exp(neg - m).sum())


def maxent_log_probs(demos: GraphDemos, w_c: np.ndarray, temperature: float = 1.0) -> np.ndarray:
    """(N, A) log p(a | v_t) of every decision under the MaxEnt path distribution (soft cost-to-go) of costs
    ``c = f w_c``: ``p(a | v) = exp(-(c(a) + V(head a) - V(v)) / T)``, ``-inf`` on padding.

    Raises:
        ValueError: the path sum is infinite for some destination (costs too small for ``temperature``).
    """
    from learch_torch.planning.soft import graph_gibbs_policy, graph_soft_cost_to_go

    g = demos.graph
    costs = demos.features @ np.asarray(w_c, dtype=np.float64)
    out = np.full(demos.actions.shape, -np.inf)
    for k, goal in enumerate(demos.goals):
        field = graph_soft_cost_to_go(g.indptr, g.head, costs, int(goal), temperature=temperature)
        if field.diverged:
            raise ValueError(f"the MaxEnt path sum to node {goal} is infinite at temperature {temperature}")
        pol = graph_gibbs_policy(field)
        rows = demos.goal_index == k
        with np.errstate(divide="ignore"):
            out[rows] = np.where(demos.valid[rows], np.log(pol[demos.actions[rows]]), -np.inf)
    return out


def maxent_nll_and_gradient(
    demos: GraphDemos, w_c: np.ndarray, temperature: float = 1.0
) -> tuple[float, np.ndarray] | None:
    """Total NLL of the trips under the MaxEnt path distribution and its gradient with respect to ``w_c``.

    ``-log P(xi) = (c(xi) - V(v_0)) / T`` with V the soft cost-to-go to the trip's destination; ``d V(v_0) / d c``
    is the expected edge traversals, so ``d NLL / d c = (demo counts - expected counts) / T`` and ``d / d w_c =
    f^T`` of that. One soft plan per destination (its trips' origins as the start distribution).

    Returns:
        (NLL, (d,) gradient), or None when a path sum is infinite (costs too small for the temperature).
    """
    from learch_torch.planning.soft import graph_soft_plan

    g = demos.graph
    costs = demos.features @ np.asarray(w_c, dtype=np.float64)
    demo_counts = np.bincount(demos.taken, minlength=g.num_edges).astype(np.float64)
    expected = np.zeros(g.num_edges)
    origins = np.array([t[0] for t in demos.trips])
    dests = np.array([t[-1] for t in demos.trips])
    soft = 0.0
    for goal in demos.goals:
        d0 = np.bincount(origins[dests == goal], minlength=g.num_nodes).astype(np.float64)
        plan = graph_soft_plan(
            g.indptr, g.head, costs, None, int(goal), temperature=temperature, start_distribution=d0
        )
        if plan.field.diverged or not np.isfinite(plan.soft_cost):
            return None
        soft += plan.soft_cost
        expected += plan.edge_visits
    total = (float(demo_counts @ costs) - soft) / temperature
    grad_c = (demo_counts - expected) / temperature
    return total, demos.features.T @ grad_c


def fit_graph_maxent(
    train: GraphDemos,
    *,
    iterations: int = 100,
    lr: float = 0.1,
    temperature: float = 1.0,
    l2: float = 0.0,
    l2_mask: np.ndarray | None = None,
    init_c: np.ndarray | None = None,
    val: GraphDemos | None = None,
    callback: Callable[[int, dict[str, float], GibbsModel], None] | None = None,
) -> GraphFit:
    """Linear MaxEnt IOC (Ziebart et al.; the thesis' "MaxEnt IOC" row of Table 9.2) on a road graph: costs
    ``c = f w_c`` with ``w_c = exp(theta)``, the trips' NLL under the MaxEnt path distribution (soft cost-to-go,
    the compiled soft planner), per-coordinate Adam steps on theta as :func:`fit_graph_model`. A step that makes a
    path sum infinite is undone and the step size halved. The returned model (``kind="maxent"``) is the iterate
    with the lowest validation NLL per decision (the last without ``val``).
    """
    L, d = train.dims
    th = torch.tensor(np.log(init_c if init_c is not None else np.ones(d)), requires_grad=True)
    mask = np.ones(d, bool) if l2_mask is None else np.asarray(l2_mask, bool)
    opt = torch.optim.Adam([th], lr=lr)
    n = max(train.num_steps, 1)

    def model_of(theta: np.ndarray) -> GibbsModel:
        return GibbsModel("maxent", np.exp(theta), np.zeros(L), ())

    def val_nll(m: GibbsModel) -> float:
        assert val is not None
        lp = maxent_log_probs(val, m.w_c, temperature)
        return float(-lp[np.arange(val.num_steps), val.chosen].mean())

    hist: list[dict[str, float]] = []
    best, best_it, best_val = model_of(th.detach().numpy()), 0, np.inf
    k = 0
    while k < iterations:
        t0 = time.perf_counter()
        theta = th.detach().numpy().copy()
        w = np.exp(theta)
        res = maxent_nll_and_gradient(train, w, temperature)
        if res is None:
            raise ValueError(f"the initial MaxEnt costs are too small for temperature {temperature}")
        total, grad_w = res
        obj = total / n + 0.5 * l2 * float((w[mask] ** 2).sum())
        g = grad_w / n + l2 * np.where(mask, w, 0.0)
        opt.zero_grad()
        th.grad = torch.from_numpy(g * w)  # chain rule through w = exp(theta)
        opt.step()
        if maxent_nll_and_gradient(train, np.exp(th.detach().numpy()), temperature) is None:
            with torch.no_grad():  # the step made the path sum infinite: undo it, smaller steps from here
                th.copy_(torch.from_numpy(theta))
            for group in opt.param_groups:
                group["lr"] *= 0.5
            continue
        k += 1
        cur = model_of(th.detach().numpy())
        rec = {"objective": obj, "train_nll_per_step": total / n}
        if val is not None:
            rec["val_nll_per_step"] = val_nll(cur)
            if rec["val_nll_per_step"] < best_val:
                best, best_it, best_val = cur, k, rec["val_nll_per_step"]
        else:
            best, best_it = cur, k
        rec["seconds"] = time.perf_counter() - t0
        hist.append(rec)
        if callback is not None:
            callback(k, rec, cur)
    return GraphFit(best, best_it, hist)
