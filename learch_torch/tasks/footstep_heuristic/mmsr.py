"""Maximum margin structured regression (MMSR, thesis chapter 8) of the footstep heuristic.

Regressed MMP (6.6.2) first trains the 2-D planner to reproduce the footstep planner's body paths, then scales
its cost-to-go to the true remaining cost: its first stage optimises the wrong risk (8.1). MMSR trains the 2-D
costs directly so that the planned cost-to-go matches given values. The data are pairs i = (start cell s_i, goal
cell, target v_i) with an example path mu_i from s_i to the goal: every state of a training board's optimal
footstep plan gives one, v_i its true remaining footstep cost and mu_i the rest of the plan's rasterised body
path, continued to the goal's cell. With ``F_i mu`` the cost of a 2-D path mu (:func:`visitation` weights times
the cell costs, the grid planner's geometric edge model) and value features phi_i (thesis 8.5, optional), the
objective is Eq. 8.1 less its constant ``2 eps`` (so it is 0 when every pair is within its margins):

    r = 1/N sum_i [max(0, v_i - eps - (min_mu F_i mu + u . phi_i)) + max(0, F_i mu_i + u . phi_i - v_i - eps)]
        + lambda/2 |u|^2 (+ lambda/2 |w|^2 in the linear form)

Its subgradients (8.20-8.21, functional form 8.26-8.27): a pair whose planned cost-to-go lies more than eps below
v_i contributes ``-F_i mu*_i`` (raise the costs along the 2-D planner's optimal path mu*_i from s_i), one whose
example path costs more than eps above v_i contributes ``+F_i mu_i`` (lower the costs along it), and ``-phi_i`` /
``+phi_i`` to the value weights u. :func:`linear_objective` is the linear form (costs ``F w``);
:func:`functional_step` the exponentiated functional-gradient form (Algorithm 11 with the task's regression
trees: ``log c += alpha_t h_t``, h_t the tree fitted to the impulses).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch
from scipy import sparse

from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.regressors import TreeRegressor
from learch_torch.core.task import FitReport, FitRun
from learch_torch.planning import cost_to_go
from learch_torch.planning.footstep import body_cells, grid_shape
from learch_torch.tasks.footstep_heuristic.evaluation import rms_error
from learch_torch.tasks.footstep_heuristic.features import map_features
from learch_torch.tasks.footstep_heuristic.learning import (
    VALUE_FEATURES,
    Demonstration,
    NavigationHeuristic,
    goal_cell,
    value_fields,
)

_OFFSETS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.int64)


@dataclass(frozen=True)
class MmsrBoard:
    """The MMSR pairs of one board (one per state of its optimal footstep plan).

    Attributes:
        features: (n, d) float32 2-D map features, n = ny * nx.
        shape: (ny, nx) of the 2-D grid.
        goal: flat index of the goal's cell.
        starts: (K,) int64 flat cells of the plan states' bodies.
        targets: (K,) float64 true remaining footstep cost v_i.
        demo: (K, n) sparse visitation of each pair's example path (its cost under costs c: ``demo @ c``).
        values: (K, q) float64 value features phi_i at the starts (q = 0: none).
    """

    features: torch.Tensor
    shape: tuple[int, int]
    goal: int
    starts: np.ndarray
    targets: np.ndarray
    demo: sparse.csr_matrix
    values: np.ndarray


def _line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 2) the 8-connected rasterised segment from cell a (excluded) to cell b (included)."""
    n = int(np.abs(b - a).max())
    t = np.arange(1, n + 1)[:, None] / max(n, 1)
    return np.rint(a + t * (b - a)).astype(np.int64)[:n]


def suffix_path(cells: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The body path through ``cells`` (K, 2) continued to the ``goal`` cell, and where each state lies on it.

    Returns:
        (path, at): (P, 2) int64 8-connected path without repeated consecutive cells (the rasterisation of
        :func:`~learch_torch.tasks.footstep_heuristic.body_path`, then a straight segment to the goal), and (K,)
        int64 the index in ``path`` of each state's cell.
    """
    pieces = [cells[:1]] + [_line(a, b) for a, b in zip(cells[:-1], cells[1:], strict=True)]
    pieces.append(_line(cells[-1], goal))
    raw = np.concatenate(pieces)
    marks = np.cumsum([len(p) for p in pieces[:-1]]) - 1  # the raw index of each state's cell
    keep = np.ones(len(raw), dtype=bool)
    keep[1:] = np.any(raw[1:] != raw[:-1], axis=1)
    return raw[keep], (np.cumsum(keep) - 1)[marks]


def suffix_visitations(path: np.ndarray, at: np.ndarray, width: int, n: int) -> sparse.csr_matrix:
    """(K, n) the visitation of each path suffix ``path[at[k]:]``: every cell weighted by half the length of the
    suffix's steps touching it (the geometric edge model), so ``out @ costs`` is each suffix's cost."""
    flat = path[:, 0] * width + path[:, 1]
    length = np.hypot(*np.diff(path, axis=0).T)  # (P - 1,) step lengths in cells
    k, j = np.nonzero(np.arange(len(length))[None, :] >= at[:, None])
    rows = np.concatenate([k, k])
    cols = np.concatenate([flat[j], flat[j + 1]])
    vals = np.concatenate([length[j], length[j]]) / 2
    return sparse.csr_matrix((vals, (rows, cols)), shape=(len(at), n))


def mmsr_board(
    demo: Demonstration, grid_cell: float | None = None, clearance: bool = False, values: bool = False
) -> MmsrBoard:
    """The MMSR pairs of a demonstration: every state of its plan, its true remaining cost, its example path."""
    lat = demo.lattice
    shape = grid_shape(lat, grid_cell)
    feats = map_features(demo.heights, demo.cell_size, grid_cell or lat.cell, shape, clearance=clearance)
    cells = body_cells(lat, demo.plan.states, grid_cell)
    goal = np.array(goal_cell(lat, demo.query.goal, grid_cell), dtype=np.int64)
    path, at = suffix_path(cells, goal)
    n = shape[0] * shape[1]
    starts = cells[:, 0] * shape[1] + cells[:, 1]
    phi = np.zeros((len(starts), 0))
    if values:
        fields = value_fields(demo.heights, demo.cell_size, lat, demo.query.goal, grid_cell)
        phi = fields.reshape(len(VALUE_FEATURES), -1)[:, starts].T
    return MmsrBoard(
        torch.from_numpy(feats),
        shape,
        int(goal[0] * shape[1] + goal[1]),
        starts.astype(np.int64),
        demo.remaining.astype(np.float64),
        suffix_visitations(path, at, shape[1], n),
        phi,
    )


def optimal_visitations(
    costs: np.ndarray, field: np.ndarray, starts: np.ndarray, goal: int
) -> sparse.csr_matrix:
    """(K, n) the visitation of the 2-D planner's optimal path from each start to the goal (mu*_i of 8.20).

    Every cell's successor is its neighbour minimising ``step cost + cost-to-go`` (the shortest-path tree of the
    8-connected grid, read off the cost-to-go ``field``); all starts follow it together, one step per pass.

    Args:
        costs: (ny, nx) positive cell costs.
        field: (ny, nx) their cost-to-go to ``goal`` (:func:`~learch_torch.planning.cost_to_go`).
        starts: (K,) flat start cells (each reaching the goal).
        goal: flat goal cell.

    Raises:
        ValueError: a start that does not reach the goal.
    """
    ny, nx = costs.shape
    c, g = np.pad(costs, 1, constant_values=np.inf), np.pad(field, 1, constant_values=np.inf)
    rows, cols = np.indices((ny, nx))
    step = np.hypot(_OFFSETS[:, 0], _OFFSETS[:, 1])[:, None, None]
    nr, nc = rows[None] + 1 + _OFFSETS[:, 0, None, None], cols[None] + 1 + _OFFSETS[:, 1, None, None]
    total = step * 0.5 * (costs[None] + c[nr, nc]) + g[nr, nc]  # (8, ny, nx)
    best = np.argmin(total, axis=0)
    succ = ((rows + _OFFSETS[best, 0]) * nx + cols + _OFFSETS[best, 1]).reshape(-1)
    length = step.reshape(-1)[best].reshape(-1)
    if not np.isfinite(field.reshape(-1)[starts]).all():
        raise ValueError("a start cell does not reach the goal on the 2-D grid")
    cur, out_r, out_c, out_v = starts.copy(), [], [], []
    idx = np.arange(len(starts))
    for _ in range(ny * nx):  # at most one pass per cell of the longest path
        live = cur != goal
        if not live.any():
            break
        k, a = idx[live], cur[live]
        b = succ[a]
        out_r += [k, k]
        out_c += [a, b]
        out_v += [length[a] / 2, length[a] / 2]
        cur[live] = b
    if not out_r:
        return sparse.csr_matrix((len(starts), ny * nx))
    vals = np.concatenate(out_v)
    return sparse.csr_matrix(
        (vals, (np.concatenate(out_r), np.concatenate(out_c))), shape=(len(starts), ny * nx)
    )


@dataclass(frozen=True)
class PairTerms:
    """The MMSR terms of one board's pairs under given costs.

    Attributes:
        lower: (K,) planned cost-to-go plus value term, ``min_mu F_i mu + u . phi_i``.
        upper: (K,) example path cost plus value term, ``F_i mu_i + u . phi_i``.
        low_viol, up_viol: (K,) bool, ``lower < v - eps`` and ``upper > v + eps``.
        field: (ny, nx) the 2-D cost-to-go.
    """

    lower: np.ndarray
    upper: np.ndarray
    low_viol: np.ndarray
    up_viol: np.ndarray
    field: np.ndarray

    def loss(self, targets: np.ndarray, epsilon: float) -> np.ndarray:
        """(K,) ``max(0, v - eps - lower) + max(0, upper - v - eps)``."""
        return np.maximum(targets - epsilon - self.lower, 0) + np.maximum(self.upper - targets - epsilon, 0)


def pair_terms(board: MmsrBoard, costs: np.ndarray, u: np.ndarray, epsilon: float) -> PairTerms:
    """The terms of ``board``'s pairs under (n,) positive ``costs`` and value weights (q,) ``u``."""
    field = cost_to_go(
        np.asarray(costs, dtype=np.float64).reshape(board.shape), divmod(board.goal, board.shape[1])
    )
    value = board.values @ u if len(u) else np.zeros(len(board.starts))
    lower = field.reshape(-1)[board.starts] + value
    upper = board.demo @ costs + value
    return PairTerms(lower, upper, lower < board.targets - epsilon, upper > board.targets + epsilon, field)


def cost_gradients(board: MmsrBoard, costs: np.ndarray, terms: PairTerms) -> np.ndarray:
    """(n,) the board's summed subgradient of the objective with respect to its cell costs (8.20-8.21, not yet
    divided by N): ``- sum_{lower violated} mu*_i + sum_{upper violated} mu_i``."""
    out = np.asarray(board.demo[np.flatnonzero(terms.up_viol)].sum(axis=0)).reshape(-1)
    low = np.flatnonzero(terms.low_viol)
    if len(low):
        mu = optimal_visitations(costs.reshape(board.shape), terms.field, board.starts[low], board.goal)
        out = out - np.asarray(mu.sum(axis=0)).reshape(-1)
    return out


def value_gradient(board: MmsrBoard, terms: PairTerms) -> np.ndarray:
    """(q,) the board's summed subgradient with respect to the value weights: ``sum -phi_i + sum phi_i``."""
    return board.values[terms.up_viol].sum(0) - board.values[terms.low_viol].sum(0)


def linear_objective(
    theta: np.ndarray, boards: Sequence[MmsrBoard], epsilon: float, l2: float = 0.0
) -> tuple[float, np.ndarray]:
    """The linear MMSR objective (8.18, less ``2 eps``) and a subgradient (8.20-8.21), costs ``F_b w``.

    Args:
        theta: (d + q,) the cost weights w over the raw map features, then the value weights u.
        boards: the pairs' boards; ``F_b w`` must be positive on every cell.
        epsilon: the insensitivity margin.
        l2: lambda of ``lambda/2 |theta|^2``.

    Returns:
        (r, g): the objective and a (d + q,) subgradient.

    Raises:
        ValueError: a non-positive cost.
    """
    d = boards[0].features.shape[1]
    w, u = theta[:d], theta[d:]
    n_pairs = sum(len(b.starts) for b in boards)
    total, grad = 0.0, np.zeros_like(theta, dtype=np.float64)
    for b in boards:
        feats = b.features.double().numpy()
        costs = feats @ w
        if not (costs > 0).all():
            raise ValueError("linear MMSR needs positive costs F w on every cell")
        terms = pair_terms(b, costs, u, epsilon)
        total += float(terms.loss(b.targets, epsilon).sum())
        grad[:d] += cost_gradients(b, costs, terms) @ feats
        grad[d:] += value_gradient(b, terms)
    r = total / n_pairs + 0.5 * l2 * float(theta @ theta)
    return r, grad / n_pairs + l2 * theta


@dataclass(frozen=True)
class MmsrState:
    """The MMSR model between iterations: the log-cost function and the value weights.

    Attributes:
        model: the 2-D cost function (exp link: costs ``exp(s)``).
        u: (q,) value weights over the value features divided by ``phi_scale``.
        phi_scale: (q,) the training pairs' mean of each value feature (the weights' units).
    """

    model: CostFunction
    u: np.ndarray
    phi_scale: np.ndarray

    def heuristic(self, grid_cell: float | None, clearance: bool) -> NavigationHeuristic:
        """The footstep heuristic: the 2-D cost-to-go in footstep-cost units (scale 1) plus the value term."""
        weights = tuple(float(x) for x in self.u / self.phi_scale) if len(self.u) else ()
        return NavigationHeuristic(
            self.model, 1.0, grid_cell=grid_cell, clearance=clearance, value_weights=weights
        )


def init_state(boards: Sequence[MmsrBoard], values: bool) -> MmsrState:
    """Uniform costs, the least-squares fit of the unit-cost cost-to-go to the targets (``s_0 = log c0``), and
    value weights 0 over value features in units of their training mean."""
    g = np.concatenate(
        [cost_to_go(np.ones(b.shape), divmod(b.goal, b.shape[1])).reshape(-1)[b.starts] for b in boards]
    )
    v = np.concatenate([b.targets for b in boards])
    c0 = float((g * v).sum() / max(float((g * g).sum()), 1e-12))
    model = CostFunction(
        Standardizer.fit([b.features for b in boards]), link="exp", init=float(np.log(max(c0, 1e-6)))
    )
    q = len(VALUE_FEATURES) if values else 0
    phi = np.concatenate([b.values for b in boards]) if values else np.zeros((1, 0))
    return MmsrState(model, np.zeros(q), np.maximum(phi.mean(0), 1e-12) if q else np.zeros(0))


METHODS = ("regressed_mmp", "mmsr", "mmsr_value")


@dataclass(frozen=True)
class MmsrSettings:
    """MMSR's settings (``task.mmsr``; its iterations: ``trainer.iterations``).

    Args:
        epsilon: the insensitivity margin eps of 8.1 (footstep-cost units).
        alpha0: the functional step ``alpha0 / sqrt(t)`` on the log-costs.
        leaves: leaves of each regression tree.
        value_alpha0: the subgradient step ``value_alpha0 / sqrt(t)`` of the value weights (``mmsr_value``).
        value_l2: lambda of ``lambda/2 |u|^2`` on the value weights.
    """

    epsilon: float = 0.1
    alpha0: float = 0.2
    leaves: int = 10
    value_alpha0: float = 1.0
    value_l2: float = 1e-3

    def __post_init__(self) -> None:
        for key in ("epsilon", "alpha0", "value_alpha0"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise ValueError(f"task.mmsr.{key} must be a number > 0, got {v!r}")
        if isinstance(self.leaves, bool) or not isinstance(self.leaves, int) or self.leaves < 2:
            raise ValueError(f"task.mmsr.leaves must be an integer >= 2, got {self.leaves!r}")
        l2 = self.value_l2
        if isinstance(l2, bool) or not isinstance(l2, (int, float)) or not np.isfinite(l2) or l2 < 0:
            raise ValueError(f"task.mmsr.value_l2 must be a number >= 0, got {l2!r}")


def objective(
    state: MmsrState, boards: Sequence[MmsrBoard], scores: Sequence[torch.Tensor], epsilon: float
) -> tuple[float, list[PairTerms]]:
    """The functional MMSR objective (8.22, less ``2 eps``; without the value weights' regulariser) of log-cost
    ``scores`` (one (n,) tensor per board), and each board's terms."""
    u = state.u / state.phi_scale if len(state.u) else state.u
    terms = [
        pair_terms(b, state.model.costs_from_score(s).numpy(), u, epsilon)
        for b, s in zip(boards, scores, strict=True)
    ]
    n = sum(len(b.starts) for b in boards)
    total = sum(float(t.loss(b.targets, epsilon).sum()) for b, t in zip(boards, terms, strict=True))
    return total / max(n, 1), terms


def functional_step(
    state: MmsrState,
    boards: Sequence[MmsrBoard],
    scores: list[torch.Tensor],
    t: int,
    settings: MmsrSettings,
    generator: torch.Generator,
) -> tuple[MmsrState, dict[str, float]]:
    """One exponentiated functional-gradient step of MMSR (8.26-8.27 with Algorithm 11) and one subgradient step
    of the value weights; ``scores`` (the boards' log-costs) advance in place.

    The impulses are the negative functional gradient, ``+mu*_i`` on the optimal paths of lower-violating pairs
    and ``-mu_i`` on the example paths of upper-violating ones, divided by N, netted per cell; a tree fitted to
    them by weighted least squares (targets sign, weights magnitude) is h_t, and ``s += alpha_t h_t``.
    """
    r, terms = objective(state, boards, scores, settings.epsilon)
    r += 0.5 * settings.value_l2 * float(state.u @ state.u)
    n = sum(len(b.starts) for b in boards)
    feats, coefs = [], []
    for b, s, tm in zip(boards, scores, terms, strict=True):
        g = -cost_gradients(b, state.model.costs_from_score(s).numpy(), tm) / n
        cells = np.flatnonzero(np.abs(g) > 0)
        feats.append(b.features[cells])
        coefs.append(g[cells])
    coef = torch.from_numpy(np.concatenate(coefs))
    stats = {
        "objective": r,
        "lower_violated": float(sum(tm.low_viol.sum() for tm in terms)) / n,
        "upper_violated": float(sum(tm.up_viol.sum() for tm in terms)) / n,
        "impulses": float(len(coef)),
    }
    alpha = settings.alpha0 / np.sqrt(t)
    if len(coef):
        x = state.model.standardizer(torch.cat(feats).float())
        imp = ImpulseSet(
            x, torch.sign(coef), coef.abs(), np.zeros(len(coef), np.int64), np.zeros(len(coef), np.int64)
        )
        h, fit_loss = TreeRegressor(max_leaf_nodes=settings.leaves).fit(imp, generator)
        h.requires_grad_(False)
        state.model.append(h, float(alpha))
        for i, b in enumerate(boards):
            scores[i] = scores[i] + alpha * state.model.evaluate(h, b.features)
        stats["fit/loss"] = fit_loss
    u = state.u
    if len(u):
        gu = sum(value_gradient(b, tm) for b, tm in zip(boards, terms, strict=True)) / state.phi_scale / n
        u = u - settings.value_alpha0 / np.sqrt(t) * (gu + settings.value_l2 * u)
        stats.update(
            {f"value/{k}": float(x) for k, x in zip(VALUE_FEATURES, u / state.phi_scale, strict=True)}
        )
    return MmsrState(state.model, u, state.phi_scale), stats


class MmsrTask(Protocol):
    """What :func:`fit_steps` reads of :class:`~learch_torch.tasks.footstep_heuristic.FootstepHeuristicTask`."""

    method: str
    mmsr_settings: MmsrSettings
    grid_cell: float | None
    clearance: bool

    def demonstrations(self, split: str) -> list[Demonstration]: ...

    def compare(self, heuristic: NavigationHeuristic, split: str) -> dict[str, float]: ...


def fit_steps(task: MmsrTask, run: FitRun) -> Iterator[FitReport]:
    """MMSR in the task's fit loop: one functional step per iteration (``mmsr``; ``mmsr_value`` adds the value
    features). Every iteration reports ``train/objective`` (before its step), ``val/objective``,
    ``val/rms_error`` (:func:`~learch_torch.tasks.footstep_heuristic.evaluation.rms_error`) and the validation
    expansion ratios and cost excesses, with what ``run.resume`` continues from."""
    settings, values = task.mmsr_settings, task.method == "mmsr_value"
    boards = {
        split: [mmsr_board(d, task.grid_cell, task.clearance, values) for d in task.demonstrations(split)]
        for split in ("train", "val")
    }
    generator = torch.Generator().manual_seed(int(run.seed))
    if run.resume is None:
        state = init_state(boards["train"], values)
    else:
        resumed, saved = run.resume.model, run.resume.state
        assert isinstance(resumed, NavigationHeuristic) and resumed.model is not None
        u, scale = (np.asarray(saved["mmsr"][k], dtype=np.float64) for k in ("u", "phi_scale"))
        state = MmsrState(resumed.model, u, scale)
        generator.set_state(saved["rng"]["torch"])
    scores = [state.model.score(b.features) for b in boards["train"]]
    val_scores = [state.model.score(b.features) for b in boards["val"]]

    def report(t: int, row: dict[str, float]) -> FitReport:
        heuristic = state.heuristic(task.grid_cell, task.clearance)
        demos = task.demonstrations("val")
        if demos:
            row["val/objective"] = objective(state, boards["val"], val_scores, settings.epsilon)[0]
            row["val/rms_error"] = rms_error(
                lambda d: heuristic(d.heights, d.cell_size, d.lattice, d.query.goal), demos
            )
            row.update({f"val/{k}": v for k, v in task.compare(heuristic, "val").items()})
        saved = {
            "rng": {"torch": generator.get_state()},
            "mmsr": {"u": state.u.tolist(), "phi_scale": state.phi_scale.tolist()},
        }
        return FitReport(t, row, heuristic, saved)

    if run.resume is None:
        yield report(0, {})
    for t in range((run.resume.iteration if run.resume else 0) + 1, run.iterations + 1):
        before = len(state.model.terms)
        state, stats = functional_step(state, boards["train"], scores, t, settings, generator)
        for term in state.model.terms[before:]:
            val_scores = [
                state.model.apply_term(term, s, b.features)
                for s, b in zip(val_scores, boards["val"], strict=True)
            ]
        yield report(t, {f"train/{k}": v for k, v in stats.items()})
