"""Sampled futures and occupancy of Gibbs / IOHC / MaxEnt action models on grids, all particles at once.

Every particle carries its position history (for the momentum value features); each step computes the energies
of the 8 moves of all particles in one array operation (:func:`~learch_torch.iohc.grid.step_energies`) and
samples a move by the Gumbel-max trick. A particle that reaches the goal stays there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from learch_torch.iohc.grid import (
    DEFAULT_LAGS,
    NEIGHBOURS,
    action_index,
    log_policy,
    momentum_features,
    step_energies,
    track_histories,
)


@dataclass(frozen=True)
class GridPolicy:
    """A goal-directed action model on one map: ``E = w_v . f_v + (q + J(next)) / T``.

    Attributes:
        costs: (H, W) per-cell costs (``inf`` blocked).
        J: (H, W) cost-to-go to ``goal`` (hard for Gibbs / IOHC, soft for MaxEnt).
        goal: (row, col).
        temperature: T (1 for the linear models).
        value_weights: (L,) w_v of the momentum features, or None.
        lags: their lags.
    """

    costs: np.ndarray
    J: np.ndarray
    goal: tuple[int, int]
    temperature: float = 1.0
    value_weights: np.ndarray | None = None
    lags: tuple[int, ...] = DEFAULT_LAGS

    def log_probs(self, histories: np.ndarray) -> np.ndarray:
        """(N, 8) log p(a | o) for (N, max_lag + 1, 2) histories (current cell last)."""
        vf = None if self.value_weights is None else momentum_features(histories, self.lags)
        e = step_energies(self.costs, self.J, self.temperature, histories[:, -1], self.value_weights, vf)
        return log_policy(e)


def history_of(observed: np.ndarray, max_lag: int) -> np.ndarray:
    """(max_lag + 1, 2) the last cells of an observed (K, 2) track, the first repeated if K is short."""
    obs = np.asarray(observed, dtype=np.int64)
    idx = np.clip(np.arange(len(obs) - max_lag - 1, len(obs)), 0, None)
    return obs[idx]


def sample_futures(
    policy: GridPolicy, observed: np.ndarray, horizon: int, n: int, rng: np.random.Generator
) -> np.ndarray:
    """(n, horizon + 1, 2) sampled futures from the last observed cell (column 0), ``horizon`` moves each."""
    hist = np.repeat(history_of(observed, max(policy.lags))[None], n, axis=0)  # (n, L + 1, 2)
    return sample_from_histories(policy, hist, horizon, rng)


def sample_from_histories(
    policy: GridPolicy, histories: np.ndarray, horizon: int, rng: np.random.Generator
) -> np.ndarray:
    """(N, horizon + 1, 2) one sampled future per (N, L + 1, 2) history (each particle its own history)."""
    hist = np.asarray(histories, dtype=np.int64)
    n = hist.shape[0]
    out = np.empty((n, horizon + 1, 2), dtype=np.int64)
    out[:, 0] = hist[:, -1]
    goal = np.asarray(policy.goal)
    for t in range(1, horizon + 1):
        cur = hist[:, -1]
        done = (cur == goal).all(axis=1)
        logp = policy.log_probs(hist)
        dead = ~np.isfinite(logp).any(axis=1)  # no move possible (should not happen on a connected map)
        g = rng.gumbel(size=logp.shape)
        a = np.argmax(np.where(np.isfinite(logp), logp + g, -np.inf), axis=1)
        nxt = np.where((done | dead)[:, None], cur, cur + NEIGHBOURS[a])
        hist = np.concatenate([hist[:, 1:], nxt[:, None]], axis=1)
        out[:, t] = nxt
    return out


def occupancy(futures: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) fraction of sampled futures that visit each cell in moves 1..horizon."""
    n = futures.shape[0]
    flat = futures[:, 1:, 0] * shape[1] + futures[:, 1:, 1]  # (n, horizon)
    rows = np.repeat(np.arange(n), flat.shape[1])
    visited = np.zeros((n, shape[0] * shape[1]), dtype=bool)
    visited[rows, flat.ravel()] = True
    return visited.mean(axis=0).reshape(shape)


def mass_region(occ: np.ndarray, mass: float = 0.9) -> np.ndarray:
    """(H, W) bool: the fewest cells holding ``mass`` of the normalised occupancy (largest first)."""
    flat = occ.ravel()
    total = flat.sum()
    if total <= 0:
        return np.zeros(occ.shape, dtype=bool)
    order = np.argsort(-flat, kind="stable")
    csum = np.cumsum(flat[order]) / total
    k = int(np.searchsorted(csum, mass - 1e-12)) + 1
    region = np.zeros(flat.shape, dtype=bool)
    region[order[:k]] = True
    return region.reshape(occ.shape)


def track_metrics(
    policy: GridPolicy,
    cells: np.ndarray,
    *,
    horizon: int = 20,
    cut_every: int = 10,
    samples: int = 100,
    mass: float = 0.9,
    rng: np.random.Generator,
) -> dict[str, float]:
    """Per-track sums: NLL of every demonstrated step, correct most-likely next steps, and the coverage of the
    true future cells by the ``mass`` region of the predicted occupancy at every ``cut_every``-th step.

    Returns:
        ``nll`` (sum over steps), ``correct`` (count), ``steps``, ``covered`` and ``future`` (cell counts).
    """
    cells = np.asarray(cells, dtype=np.int64)
    hist = track_histories(cells, max(policy.lags))
    logp = policy.log_probs(hist)
    chosen = action_index(np.diff(cells, axis=0))
    lp = logp[np.arange(len(chosen)), chosen]
    out = {
        "nll": float(-lp.sum()),
        "correct": float((np.argmax(logp, axis=1) == chosen).sum()),
        "steps": float(len(chosen)),
        "covered": 0.0,
        "future": 0.0,
    }
    cuts = np.arange(0, len(cells) - 1, cut_every)
    hist_all = np.repeat(hist[cuts], samples, axis=0)  # every cut's particles in one batch
    futures = sample_from_histories(policy, hist_all, horizon, rng).reshape(
        len(cuts), samples, horizon + 1, 2
    )
    for k, t in enumerate(cuts):
        region = mass_region(occupancy(futures[k], policy.costs.shape), mass)
        true = np.unique(cells[t + 1 : t + 1 + horizon], axis=0)
        out["covered"] += float(region[true[:, 0], true[:, 1]].sum())
        out["future"] += float(len(true))
    return out


def summarize(per_track: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """``nll_per_step``, ``next_step_accuracy`` and ``coverage`` (fraction of true future cells inside the mass
    region) over tracks."""
    tot = {k: sum(d[k] for d in per_track) for k in ("nll", "correct", "steps", "covered", "future")}
    return {
        "nll_per_step": tot["nll"] / max(tot["steps"], 1.0),
        "next_step_accuracy": tot["correct"] / max(tot["steps"], 1.0),
        "coverage": tot["covered"] / max(tot["future"], 1.0),
    }
