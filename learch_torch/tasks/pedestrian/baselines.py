"""Pedestrian baselines a user tries before a learned cost (docs/results/pedestrian_baselines.md): a uniform
guess over the free neighbours, the shortest path to the goal, and a Markov model of transitions.

Each baseline is a next-step policy over the 8 moves of :data:`~learch_torch.iohc.grid.NEIGHBOURS` that depends on
the current cell only (and the track's goal), so it is an (H W, 8) table of log-probabilities per floor plan and
goal (``-inf`` on moves off the map or onto blocked cells), fitted on the training tracks only (the Markov
smoothing chosen on the validation tracks):

* ``random``: ``p(a | s) = 1 / |A_s|`` over the moves onto free cells (no model at all; not evaluate's
  ``baseline_uniform``, the MaxEnt policy of equal cell costs).
* ``shortest_path``: goal-directed. The moves on a shortest 8-connected path to the goal (step lengths 1 and
  sqrt 2), ``S_s = argmin_a |a| + J(s + a)`` (``J``: Dijkstra cost-to-go), share ``1 - eps``; the other free moves
  share ``eps``. ``eps`` is the maximum-likelihood off-path rate on train: the share of the training steps that
  leave ``S_s``, among those where some free move is off it.
* ``markov``: next move given the current cell of the same floor plan, training counts plus ``alpha`` per free
  move, ``p(a | s) = (n(s, a) + alpha) / (n(s) + alpha |A_s|)``, ``alpha`` of the best validation
  log-probability in :data:`MARKOV_ALPHAS` (a floor plan no training track walked gets the uniform guess). It
  knows no goal.

:class:`TablePolicy` is a :class:`~learch_torch.iohc.rollout.GridPolicy` whose ``log_probs`` reads the table, so
the task scores each baseline exactly as the learned models (``nll_per_step``, ``next_step_accuracy`` and the
sampled ``coverage`` of :func:`~learch_torch.iohc.rollout.track_metrics`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from learch_torch.iohc.grid import action_index, neighbours, step_energies
from learch_torch.iohc.rollout import GridPolicy
from learch_torch.planning import cost_to_go
from learch_torch.tasks.pedestrian.folder import PedestrianRecord

MARKOV_ALPHAS = (0.01, 0.1, 0.5, 1.0, 2.0)  # the Markov smoothing grid (as the taxi baseline)
EPS_CLIP = 1e-6  # the off-path rate is kept in [EPS_CLIP, 1 - EPS_CLIP] (no log 0 on a new step)
NAMES = ("random", "shortest_path", "markov")


@dataclass(frozen=True)
class TablePolicy(GridPolicy):
    """A policy of the current cell only: ``log_probs`` of (N, L + 1, 2) histories is ``table[s]`` of the last
    cell ``s`` (flat index), ``table`` (H W, 8) log-probabilities."""

    table: np.ndarray = field(kw_only=True)

    def log_probs(self, histories: np.ndarray) -> np.ndarray:
        """(N, 8) log p(a | s) of the current cells of (N, L + 1, 2) ``histories``."""
        cur = np.asarray(histories)[:, -1]
        return self.table[cur[:, 0] * self.costs.shape[1] + cur[:, 1]]


@dataclass(frozen=True)
class Steps:
    """The demonstrated steps of a set of tracks: (N, 2) current ``cells``, (N,) ``chosen`` moves and (N,)
    ``track`` index of each."""

    cells: np.ndarray
    chosen: np.ndarray
    track: np.ndarray

    @staticmethod
    def of(tracks: Sequence[np.ndarray]) -> Steps:
        """The steps of (K_i, 2) track cells, track after track."""
        tracks = [np.asarray(c, dtype=np.int64) for c in tracks]
        cells = np.concatenate([c[:-1] for c in tracks]).reshape(-1, 2)
        chosen = np.concatenate([action_index(np.diff(c, axis=0)) for c in tracks]).astype(np.int64)
        track = np.repeat(np.arange(len(tracks)), [len(c) - 1 for c in tracks])
        return Steps(cells, chosen, track)


def free_moves(free: np.ndarray) -> np.ndarray:
    """(H W, 8) bool: the moves from every cell onto a free cell inside the (H, W) ``free`` map."""
    H, W = free.shape
    cells = np.stack(np.unravel_index(np.arange(H * W), (H, W)), axis=1)
    nbr, inside = neighbours(cells, (H, W))
    return inside & free.ravel()[nbr]


def _log(p: np.ndarray, valid: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.where(valid, np.log(np.where(valid, p, 1.0)), -np.inf)


def uniform_table(free: np.ndarray) -> np.ndarray:
    """(H W, 8) log p of the uniform guess: ``-log |A_s|`` on the free moves (cells with none: all ``-inf``)."""
    valid = free_moves(free)
    return _log(1.0 / np.maximum(valid.sum(axis=1, keepdims=True), 1), valid)


def shortest_path_moves(free: np.ndarray, goal: Sequence[int]) -> np.ndarray:
    """(H W, 8) bool: the free moves ``a`` of every cell with ``|a| + J(s + a)`` minimal (ties within 1e-9
    relative), ``J`` the 8-connected cost-to-go to ``goal`` with unit cell costs (step lengths 1 and sqrt 2)."""
    H, W = free.shape
    costs = np.where(free, 1.0, np.inf)
    J = cost_to_go(costs, tuple(int(g) for g in goal))
    cells = np.stack(np.unravel_index(np.arange(H * W), (H, W)), axis=1)
    q = step_energies(costs, J, 1.0, cells)  # (H W, 8): |a| (1 + 1) / 2 + J(s + a), inf where not allowed
    best = q.min(axis=1, keepdims=True)
    with np.errstate(invalid="ignore"):
        return free_moves(free) & np.isfinite(q) & (q <= best + 1e-9 * np.maximum(np.abs(best), 1.0))


def fit_off_path_rate(records: Sequence[PedestrianRecord]) -> float:
    """The maximum-likelihood ``eps`` of :func:`shortest_path_table` on the tracks of ``records``: off-path
    steps over the steps with an off-path free move, clipped to ``[1e-6, 1 - 1e-6]``; 0.5 when none has one."""
    off, informative = [], []
    for rec in records:
        valid = free_moves(rec.free)
        for tr in rec.tracks:
            on = shortest_path_moves(rec.free, tr.goal)
            st = Steps.of([tr.cells])
            s = st.cells[:, 0] * rec.free.shape[1] + st.cells[:, 1]
            informative.append(on[s].sum(axis=1) < valid[s].sum(axis=1))
            off.append(~on[s, st.chosen])
    inf, o = np.concatenate(informative), np.concatenate(off)
    if not inf.any():
        return 0.5
    return float(np.clip(o[inf].mean(), EPS_CLIP, 1 - EPS_CLIP))


def shortest_path_table(free: np.ndarray, goal: Sequence[int], eps: float) -> np.ndarray:
    """(H W, 8) log p of the goal-directed guess: ``(1 - eps) / |S_s|`` on the shortest-path moves ``S_s``,
    ``eps / (|A_s| - |S_s|)`` on the other free ones (uniform where every free move is on a shortest path or
    none is)."""
    valid = free_moves(free)
    on = shortest_path_moves(free, goal)
    n_on, n_off = (
        on.sum(axis=1, keepdims=True),
        valid.sum(axis=1, keepdims=True) - on.sum(axis=1, keepdims=True),
    )
    split = (n_on > 0) & (n_off > 0)
    p_on = np.where(split, (1 - eps) / np.maximum(n_on, 1), 1.0 / np.maximum(n_on + n_off, 1))
    p_off = np.where(split, eps / np.maximum(n_off, 1), 1.0 / np.maximum(n_on + n_off, 1))
    return _log(np.where(on, p_on, p_off), valid)


def plan_key(free: np.ndarray) -> str:
    """A floor plan's identity: the hash of its (H, W) free cells (the Markov model's counts are per plan)."""
    return hashlib.sha1(np.asarray(free, dtype=bool).tobytes() + str(free.shape).encode()).hexdigest()


def transition_counts(records: Sequence[PedestrianRecord]) -> dict[str, np.ndarray]:
    """Per floor plan (:func:`plan_key`), the (H W, 8) counts ``n(s, a)`` of the tracks' moves."""
    out: dict[str, np.ndarray] = {}
    for rec in records:
        H, W = rec.free.shape
        n = out.setdefault(plan_key(rec.free), np.zeros((H * W, 8)))
        if rec.tracks:
            st = Steps.of([tr.cells for tr in rec.tracks])
            np.add.at(n, (st.cells[:, 0] * W + st.cells[:, 1], st.chosen), 1.0)
    return out


def markov_table(counts: dict[str, np.ndarray], free: np.ndarray, alpha: float) -> np.ndarray:
    """(H W, 8) log p of the Markov model of ``counts`` (:func:`transition_counts`) on the floor plan ``free``:
    ``(n(s, a) + alpha) / (n(s) + alpha |A_s|)`` on the free moves (zero counts on a plan not in ``counts``)."""
    valid = free_moves(free)
    n = np.where(valid, counts.get(plan_key(free), np.zeros(valid.shape)), 0.0) + alpha * valid
    return _log(n / np.maximum(n.sum(axis=1, keepdims=True), 1e-300), valid)


def step_log_probs(table: np.ndarray, width: int, cells: np.ndarray) -> np.ndarray:
    """(K - 1,) log p of every demonstrated move of a (K, 2) track under an (H W, 8) ``table``."""
    st = Steps.of([cells])
    return table[st.cells[:, 0] * width + st.cells[:, 1], st.chosen]


def choose_alpha(
    counts: dict[str, np.ndarray],
    val: Sequence[PedestrianRecord] | None,
    alphas: Sequence[float] = MARKOV_ALPHAS,
) -> float:
    """The smoothing of ``alphas`` with the best mean log-probability of the ``val`` tracks' moves (the first on
    a tie); 1 without validation tracks."""
    if not val or not any(rec.tracks for rec in val):
        return 1.0

    def score(a: float) -> float:
        lp = [
            step_log_probs(markov_table(counts, rec.free, a), rec.free.shape[1], tr.cells)
            for rec in val
            for tr in rec.tracks
        ]
        return float(np.concatenate(lp).mean())

    return max(alphas, key=score)


def baseline_policies(
    train: Sequence[PedestrianRecord],
    val: Sequence[PedestrianRecord] | None,
    records: Sequence[PedestrianRecord],
    lags: tuple[int, ...],
) -> dict[str, list[TablePolicy]]:
    """Per baseline name (:data:`NAMES`), the policy of every track of ``records`` (record after record), fitted
    on ``train`` (the Markov smoothing on ``val``); ``lags`` only sets how long a history sampling keeps."""
    eps = fit_off_path_rate(train)
    counts = transition_counts(train)
    alpha = choose_alpha(counts, val)
    out: dict[str, list[TablePolicy]] = {name: [] for name in NAMES}
    for rec in records:
        free = rec.free
        costs = np.where(free, 1.0, np.inf)
        shared = {"random": uniform_table(free), "markov": markov_table(counts, free, alpha)}
        for tr in rec.tracks:
            goal = (int(tr.goal[0]), int(tr.goal[1]))
            tables = {**shared, "shortest_path": shortest_path_table(free, goal, eps)}
            for name in NAMES:
                out[name].append(
                    TablePolicy(costs, np.zeros(free.shape), goal, 1.0, None, lags, table=tables[name])
                )
    return out


__all__ = [
    "MARKOV_ALPHAS",
    "NAMES",
    "Steps",
    "TablePolicy",
    "baseline_policies",
    "choose_alpha",
    "fit_off_path_rate",
    "free_moves",
    "markov_table",
    "plan_key",
    "shortest_path_moves",
    "shortest_path_table",
    "step_log_probs",
    "transition_counts",
    "uniform_table",
]
