"""Gibbs and IOHC action models on 8-connected grids (thesis 9.2): the pieces as pure batched functions.

An observation is a person's cell s with the cells they came through; an action a is a move to one of the 8
neighbours n_a (``NEIGHBOURS``). The energy of Eq. 9.1 / 9.2 is

    E(o, a) = w_v . f_v(o, a) + (q(s, n_a) + J(n_a)) / T,      q(s, n) = |n - s| (c[s] + c[n]) / 2,

with per-cell costs c = F w_c (linear) or any positive map, J the cost-to-go to the goal (hard, Dijkstra, for the
Gibbs and IOHC models; soft for MaxEnt) and T = 1 for the linear models. ``p(a | o) ∝ exp(-E(o, a))`` over the
actions onto free cells that can reach the goal. With linear costs ``q + J(n_a) = w_c . F*(o, a)`` where
``F*(o, a) = |n_a - s| (f[s] + f[n_a]) / 2 + F*(n_a)`` sums the features along the step and the optimal path from
n_a (:func:`optimal_path_features`, by pointer doubling on the shortest-path tree).

Value features (:func:`momentum_features`): ``(1 - cos angle(d_a, s - s_{-k})) / 2`` for lags k, the history of
angles between the action's displacement and the previous displacements (9.5.3); 0 without enough history.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from learch_torch.planning import cost_to_go
from learch_torch.planning.soft import NEIGHBOURS

STEP_LENGTH = np.hypot(NEIGHBOURS[:, 0], NEIGHBOURS[:, 1])  # (8,)
DEFAULT_LAGS = (1, 2, 4, 8)


def action_index(moves: np.ndarray) -> np.ndarray:
    """(N,) index k of each (N, 2) unit move in ``NEIGHBOURS`` (-1 for a move that is not one)."""
    code = (np.asarray(moves)[:, 0] + 1) * 3 + (np.asarray(moves)[:, 1] + 1)
    table = np.full(9, -1, dtype=np.int64)
    table[(NEIGHBOURS[:, 0] + 1) * 3 + (NEIGHBOURS[:, 1] + 1)] = np.arange(8)
    return table[np.clip(code, 0, 8)]


def neighbours(cells: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The 8 neighbours of (N, 2) cells: (N, 8) flat indices (clipped) and (N, 8) bool inside the map."""
    H, W = shape
    n = np.asarray(cells)[:, None, :] + NEIGHBOURS[None]  # (N, 8, 2)
    inside = (n[..., 0] >= 0) & (n[..., 0] < H) & (n[..., 1] >= 0) & (n[..., 1] < W)
    n = np.clip(n, 0, [H - 1, W - 1])
    return n[..., 0] * W + n[..., 1], inside


@functools.lru_cache(maxsize=16)
def _grid_neighbours(H: int, W: int) -> tuple[np.ndarray, np.ndarray]:
    cells = np.stack(np.divmod(np.arange(H * W), W), axis=1)
    nbr, inside = neighbours(cells, (H, W))
    nbr.flags.writeable = inside.flags.writeable = False
    return nbr, inside


def parent_tree(costs: np.ndarray, J: np.ndarray) -> np.ndarray:
    """(H*W,) next cell of each cell on an optimal path to the goal (itself at the goal, blocked or unreachable).

    ``parent[s] = argmin_a q(s, n_a) + J(n_a)``, the successor in the shortest-path tree of ``J``.
    """
    H, W = costs.shape
    nbr, inside = _grid_neighbours(H, W)
    c = costs.ravel()
    with np.errstate(invalid="ignore"):
        q = STEP_LENGTH[None] * (c[:, None] + c[nbr]) / 2 + J.ravel()[nbr]  # (N, 8)
    q[~inside] = np.inf
    q[~np.isfinite(q)] = np.inf
    best = np.argmin(q, axis=1)
    parent = np.take_along_axis(nbr, best[:, None], 1)[:, 0]
    j = J.ravel()
    stay = ~np.isfinite(j) | (j == 0) | ~np.isfinite(np.take_along_axis(q, best[:, None], 1)[:, 0])
    parent[stay] = np.arange(H * W)[stay]
    return parent


def optimal_path_features(
    costs: np.ndarray, features: np.ndarray, goal: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Hard cost-to-go J and the cumulative features F* along the optimal path from every cell to the goal.

    With ``costs = features @ w`` (linear costs), ``J == F* @ w`` wherever the goal is reachable (the identity
    behind Eq. 9.2's ``F*_M``).

    Args:
        costs: (H, W) positive costs, ``inf`` on blocked cells.
        features: (H, W, d) cell features.
        goal: (row, col).

    Returns:
        J (H, W) float64 (``inf`` where unreachable) and F* (H, W, d) float64 (0 where unreachable).
    """
    H, W = costs.shape
    J = cost_to_go(costs, tuple(int(g) for g in goal))
    parent = parent_tree(costs, J)
    f = features.reshape(H * W, -1).astype(np.float64)
    flat = np.arange(H * W)
    dr, dc = parent // W - flat // W, parent % W - flat % W
    length = np.sqrt(dr * dr + dc * dc)
    acc = (length / 2)[:, None] * (f + f[parent])  # features of the step s -> parent(s)
    ptr = parent.copy()
    while True:  # pointer doubling: acc[s] = feature sum from s to ptr[s]; ceil(log2(depth)) rounds
        nxt = ptr[ptr]
        if np.array_equal(nxt, ptr):
            break
        acc = acc + acc[ptr]
        ptr = nxt
    acc[~np.isfinite(J.ravel())] = 0.0
    return J, acc.reshape(H, W, -1)


def momentum_features(history: np.ndarray, lags: Sequence[int] = DEFAULT_LAGS) -> np.ndarray:
    """Value features of every action from (N, L + 1, 2) position histories (oldest first, current last).

    Args:
        history: (N, max(lags) + 1, 2) cells; rows may repeat the oldest known cell where history is short (a
            zero displacement gives feature 0 for every action, which cancels in the Gibbs distribution).
        lags: k of each feature.

    Returns:
        (N, 8, len(lags)) float64 ``(1 - cos angle(NEIGHBOURS[a], s_t - s_{t-k})) / 2``.
    """
    hist = np.asarray(history, dtype=np.float64)
    cur = hist[:, -1]
    out = np.zeros((hist.shape[0], 8, len(lags)))
    unit = NEIGHBOURS / STEP_LENGTH[:, None]  # (8, 2)
    for j, k in enumerate(lags):
        d = cur - hist[:, -1 - k]  # (N, 2)
        norm = np.linalg.norm(d, axis=1)
        cos = (d @ unit.T) / np.where(norm > 0, norm, 1.0)[:, None]  # (N, 8)
        out[:, :, j] = np.where(norm[:, None] > 0, (1.0 - cos) / 2, 0.0)
    return out


def track_histories(cells: np.ndarray, max_lag: int) -> np.ndarray:
    """(K - 1, max_lag + 1, 2) history of each step t = 0..K-2 of a (K, 2) track: cells t - max_lag .. t, the
    first cell repeated before the start."""
    cells = np.asarray(cells)
    t = np.arange(len(cells) - 1)[:, None] + np.arange(-max_lag, 1)[None]
    return cells[np.clip(t, 0, None)]


def step_energies(
    costs: np.ndarray,
    J: np.ndarray,
    temperature: float,
    cells: np.ndarray,
    value_weights: np.ndarray | None = None,
    value_features: np.ndarray | None = None,
) -> np.ndarray:
    """(N, 8) energies ``w_v . f_v + (q(s, n_a) + J(n_a)) / T`` of the actions from (N, 2) cells, ``inf`` for
    moves off the map, onto blocked cells or onto cells that cannot reach the goal.

    Args:
        costs: (H, W) costs (``inf`` blocked).
        J: (H, W) cost-to-go (hard or soft).
        temperature: T.
        cells: (N, 2) current cells.
        value_weights: (L,) w_v, or None.
        value_features: (N, 8, L) f_v, with ``value_weights``.
    """
    nbr, inside = neighbours(cells, costs.shape)
    c, j = costs.ravel(), J.ravel()
    s = np.asarray(cells)[:, 0] * costs.shape[1] + np.asarray(cells)[:, 1]
    with np.errstate(invalid="ignore"):
        e = (STEP_LENGTH[None] * (c[s][:, None] + c[nbr]) / 2 + j[nbr]) / temperature
    if value_weights is not None:
        e = e + value_features @ np.asarray(value_weights, dtype=np.float64)
    return np.where(inside & np.isfinite(e), e, np.inf)


def log_policy(energies: np.ndarray) -> np.ndarray:
    """(N, 8) ``log p(a | o) = -E - log sum exp(-E)`` (``-inf`` for invalid actions)."""
    neg = -energies
    m = np.max(neg, axis=1, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        lse = m + np.log(np.exp(neg - m).sum(axis=1, keepdims=True))
    return neg - lse
