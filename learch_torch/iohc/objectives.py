"""The negative log-likelihood of Gibbs / IOHC action models (Eq. 9.3) and its three convex approximations
(9.4): the perceptron objective (Eq. 9.6), expert augmentation (9.4.2) and the soft backup (Algorithm 16,
Theorem 9.4.1), as pure torch functions of the weights over a batch of demonstrated steps.

A :class:`StepBatch` holds, for N demonstrated steps (tracks contiguous, in time order), the per-action
features: ``phi_c`` (N, A, d) with ``w_c . phi_c[t, a] = q(o_t, a) + J(T^a o_t)`` (the cost features F* of
Eq. 9.2, for the current optimal paths) and ``phi_v`` (N, A, L) value features, so the energy is
``E = phi_v @ w_v + phi_c @ w_c``. F* is piecewise constant in w_c, so autograd through these functions gives the
(sub)gradients of 9.2.3: ``sum_t phi(o_t, a_t) - E_p[phi(o_t, a)]`` for the NLL.

With value features off (w_v = 0) and J the exact cost-to-go, for every w (Eq. 9.9, the soft backup between the
perceptron and the NLL; expert augmentation above it)::

    perceptron <= soft_backup <= nll <= perceptron + sum_t log |A_t|,      nll <= expert_augmentation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class StepBatch:
    """Demonstrated steps with their per-action features.

    Attributes:
        phi_c: (N, A, d) float64 cost features F*(o_t, a) (0 for invalid actions).
        phi_v: (N, A, L) float64 value features (L may be 0).
        valid: (N, A) bool actions that may be taken.
        chosen: (N,) int64 the demonstrated action.
        step_c: (N, d) float64 features of the demonstrated step alone (its cost is ``step_c @ w_c``).
        track: (N,) int64 track of each step; tracks contiguous, steps in time order, each ending at its goal.
    """

    phi_c: torch.Tensor
    phi_v: torch.Tensor
    valid: torch.Tensor
    chosen: torch.Tensor
    step_c: torch.Tensor
    track: torch.Tensor

    @property
    def num_steps(self) -> int:
        return int(self.chosen.shape[0])

    @classmethod
    def cat(cls, parts: list[StepBatch]) -> StepBatch:
        offset, tracks = 0, []
        for p in parts:
            tracks.append(p.track + offset)
            offset += int(p.track.max()) + 1 if p.num_steps else 0
        return cls(
            torch.cat([p.phi_c for p in parts]),
            torch.cat([p.phi_v for p in parts]),
            torch.cat([p.valid for p in parts]),
            torch.cat([p.chosen for p in parts]),
            torch.cat([p.step_c for p in parts]),
            torch.cat(tracks),
        )


def energies(batch: StepBatch, w_v: torch.Tensor, w_c: torch.Tensor) -> torch.Tensor:
    """(N, A) ``phi_v @ w_v + phi_c @ w_c``, ``+inf`` on invalid actions."""
    e = batch.phi_c @ w_c
    if batch.phi_v.shape[-1]:
        e = e + batch.phi_v @ w_v
    return torch.where(batch.valid, e, torch.full_like(e, float("inf")))


def _chosen(e: torch.Tensor, batch: StepBatch) -> torch.Tensor:
    return e.gather(1, batch.chosen[:, None])[:, 0]


def nll(batch: StepBatch, w_v: torch.Tensor, w_c: torch.Tensor) -> torch.Tensor:
    """Eq. 9.3 (without the L2 term): ``sum_t E(o_t, a_t) + log sum_a exp(-E(o_t, a))``."""
    e = energies(batch, w_v, w_c)
    return (_chosen(e, batch) + torch.logsumexp(-e, dim=1)).sum()


def step_log_probs(batch: StepBatch, w_v: torch.Tensor, w_c: torch.Tensor) -> torch.Tensor:
    """(N, A) log p(a | o_t) of the Gibbs / IOHC policy (Eq. 9.2), ``-inf`` on invalid actions."""
    e = energies(batch, w_v, w_c)
    return -e - torch.logsumexp(-e, dim=1, keepdim=True)


def perceptron(batch: StepBatch, w_v: torch.Tensor, w_c: torch.Tensor) -> torch.Tensor:
    """Eq. 9.6 generalised to value features: ``sum_t E(o_t, a_t) - min_a E(o_t, a)``; with w_v = 0 it
    telescopes to ``sum_i C(xi_i) - min_xi C(xi)``."""
    e = energies(batch, w_v, w_c)
    return (_chosen(e, batch) - e.min(dim=1).values).sum()


def _remaining(batch: StepBatch, w_c: torch.Tensor) -> torch.Tensor:
    """(N,) the demonstration's own cost from o_t to its goal, ``sum_{tau >= t} c(o_tau, a_tau)``."""
    step = batch.step_c @ w_c
    csum = torch.cumsum(step, 0)
    n_tracks = int(batch.track.max()) + 1
    last = torch.zeros(n_tracks, dtype=torch.int64).scatter_reduce(
        0, batch.track, torch.arange(batch.num_steps), reduce="amax", include_self=False
    )
    return csum[last[batch.track]] - csum + step


def expert_augmentation(batch: StepBatch, w_v: torch.Tensor, w_c: torch.Tensor) -> torch.Tensor:
    """9.4.2: the NLL with the expert action's energy replaced by the expert's own cost-to-go (convex upper
    bound): ``E'(o_t, a_t) = w_v . f_v(o_t, a_t) + sum_{tau >= t} c(o_tau, a_tau)``."""
    e = energies(batch, w_v, w_c)
    value = _chosen(batch.phi_v @ w_v, batch) if batch.phi_v.shape[-1] else torch.zeros_like(e[:, 0])
    expert = value + _remaining(batch, w_c)
    e = e.scatter(1, batch.chosen[:, None], expert[:, None])
    return (expert + torch.logsumexp(-e, dim=1)).sum()


def soft_backup(batch: StepBatch, w_v: torch.Tensor, w_c: torch.Tensor) -> torch.Tensor:
    """Algorithm 16 / Theorem 9.4.1: backward along each track, the expert action's cost-to-go is replaced by
    the backed-up soft value ``J~(o_{t+1})`` (``J~(goal) = 0``), ``J~(o_t) = -log sum_a exp(-E~(o_t, a))``; the
    objective ``sum_t -log p~(a_t | o_t) = sum_t (E_v + C)(o_t, a_t) - J~(o_1)`` is convex.

    All tracks run at once, one backward step per time index (padded to the longest track).
    """
    e = energies(batch, w_v, w_c)
    value = _chosen(batch.phi_v @ w_v, batch) if batch.phi_v.shape[-1] else torch.zeros_like(e[:, 0])
    own = value + batch.step_c @ w_c  # (N,) energy of the expert action without its cost-to-go
    track = batch.track.numpy()
    starts = np.flatnonzero(np.r_[True, track[1:] != track[:-1]])
    lengths = np.diff(np.r_[starts, len(track)])
    B, T = len(starts), int(lengths.max())
    j_next = torch.zeros(B, dtype=e.dtype)
    total = torch.zeros((), dtype=e.dtype)
    onehot = torch.nn.functional.one_hot(batch.chosen, e.shape[1]).bool()
    for t in range(T - 1, -1, -1):
        live = np.flatnonzero(lengths > t)
        rows = torch.from_numpy(starts[live] + t)
        live_t = torch.from_numpy(live)
        expert = own[rows] + j_next[live_t]
        et = torch.where(onehot[rows], expert[:, None], e[rows])
        j_t = -torch.logsumexp(-et, dim=1)
        total = total + (expert - j_t).sum()
        j_next = j_next.index_put((live_t,), j_t)
    return total


OBJECTIVES: dict[str, Callable[[StepBatch, torch.Tensor, torch.Tensor], torch.Tensor]] = {
    "nll": nll,
    "perceptron": perceptron,
    "expert_augmentation": expert_augmentation,
    "soft_backup": soft_backup,
}
