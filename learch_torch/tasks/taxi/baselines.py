"""Taxi baselines a user tries before a learned cost (docs/results/taxi_baselines.md): a uniform guess over the
out-segments, the shortest path to the destination, and a Markov model of transitions.

Each baseline is a policy over the out-segments of a decision, as (N, A) log-probabilities on the decisions of a
:class:`~learch_torch.iohc.graph_models.GraphDemos` (``-inf`` on the padding slots), fitted on the training
trips only (the Markov smoothing chosen on the validation trips):

* ``random``: ``p(a) = 1 / |A_t|`` over the valid out-segments (no model at all).
* ``shortest_path``: goal-directed. The out-segments on a shortest path to the trip's destination by segment
  length, ``S_t = argmin_a length(a) + J(head a)`` (``J``: Dijkstra cost-to-go), share ``1 - eps``; the others
  share ``eps``. ``eps`` is the maximum-likelihood off-path rate on train: the share of the training decisions
  that leave ``S_t``, among those where some out-segment is off it.
* ``markov``: next segment given the current segment (the start node for a trip's first turn), training counts
  plus ``alpha`` per valid slot (:class:`~learch_torch.iohc.graph_models.MarkovModel`), ``alpha`` of the best
  validation log-probability in :data:`MARKOV_ALPHAS`. It knows no destination.

Per decision each is scored as the task scores the learned model: ``turn_log_prob`` (log p of the driver's turn)
and ``turn_accuracy`` (the most likely turn is the driver's; a tie among ``k`` most likely counts ``1 / k``, the
expected accuracy of a random tie-break, so the uniform guess scores ``mean 1 / |A_t|``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from learch_torch.iohc.graph_models import GraphDemos, MarkovModel

MARKOV_ALPHAS = (0.01, 0.1, 0.5, 1.0, 2.0)  # the Markov smoothing grid (as scripts/repro_taxi.py)
EPS_CLIP = 1e-6  # the off-path rate is kept in [EPS_CLIP, 1 - EPS_CLIP] (no log 0 on a new decision)
NAMES = ("random", "shortest_path", "markov")


def random_log_probs(demos: GraphDemos) -> np.ndarray:
    """(N, A) log p of the uniform guess: ``-log |A_t|`` on the valid slots, ``-inf`` on padding."""
    k = demos.valid.sum(axis=1, keepdims=True)
    return np.where(demos.valid, -np.log(k), -np.inf)


def shortest_path_slots(demos: GraphDemos, lengths: np.ndarray) -> np.ndarray:
    """(N, A) bool: the valid out-segments ``a`` of each decision with ``length(a) + J(head a)`` minimal, ``J``
    the (n,) cost-to-go to the decision's destination on the (E,) segment ``lengths`` (ties within 1e-9
    relative)."""
    g = demos.graph
    lengths = np.asarray(lengths, dtype=np.float64)
    J = np.stack([g.cost_to_go(lengths, int(goal)) for goal in demos.goals])  # (G, n)
    q = lengths[demos.actions] + J[demos.goal_index[:, None], g.head[demos.actions]]  # (N, A)
    q = np.where(demos.valid, q, np.inf)
    best = q.min(axis=1, keepdims=True)
    return demos.valid & (q <= best + 1e-9 * np.maximum(np.abs(best), 1.0))


def fit_off_path_rate(train: GraphDemos, lengths: np.ndarray) -> float:
    """The maximum-likelihood ``eps`` of :func:`shortest_path_log_probs` on ``train``: off-path turns over the
    decisions with an off-path slot (the others do not depend on ``eps``), clipped to ``[1e-6, 1 - 1e-6]``;
    0.5 when no decision has an off-path slot."""
    on = shortest_path_slots(train, lengths)
    informative = on.sum(axis=1) < train.valid.sum(axis=1)
    if not informative.any():
        return 0.5
    off = ~on[np.arange(train.num_steps), train.chosen]
    return float(np.clip(off[informative].mean(), EPS_CLIP, 1 - EPS_CLIP))


def shortest_path_log_probs(demos: GraphDemos, lengths: np.ndarray, eps: float) -> np.ndarray:
    """(N, A) log p of the goal-directed guess: ``(1 - eps) / |S_t|`` on the shortest-path slots ``S_t``,
    ``eps / (|A_t| - |S_t|)`` on the other valid ones (uniform where every slot is on a shortest path)."""
    on = shortest_path_slots(demos, lengths)
    n_on = on.sum(axis=1, keepdims=True)
    n_off = demos.valid.sum(axis=1, keepdims=True) - n_on
    p_on = np.where(n_off > 0, (1 - eps) / n_on, 1.0 / n_on)
    p_off = eps / np.maximum(n_off, 1)
    with np.errstate(divide="ignore"):
        return np.where(on, np.log(p_on), np.where(demos.valid, np.log(p_off), -np.inf))


def choose_markov(
    train: GraphDemos, val: GraphDemos | None, alphas: Sequence[float] = MARKOV_ALPHAS
) -> MarkovModel:
    """The Markov model on the training counts whose smoothing ``alpha`` (of ``alphas``) has the best mean
    log-probability of the ``val`` turns (the first on a tie); ``alpha = 1`` without validation turns."""
    if val is None or val.num_steps == 0:
        return MarkovModel.fit(train, 1.0)

    def score(a: float) -> float:
        logp = MarkovModel.fit(train, a).log_probs(val)
        return float(logp[np.arange(val.num_steps), val.chosen].mean())

    return MarkovModel.fit(train, max(alphas, key=score))


def baseline_log_probs(
    train: GraphDemos, val: GraphDemos | None, demos: GraphDemos, lengths: np.ndarray
) -> dict[str, np.ndarray]:
    """Per baseline name (:data:`NAMES`), the (N, A) log p of the decisions of ``demos``, fitted on ``train``
    (the Markov smoothing on ``val``); ``lengths`` the (E,) segment lengths of the shortest path."""
    return {
        "random": random_log_probs(demos),
        "shortest_path": shortest_path_log_probs(demos, lengths, fit_off_path_rate(train, lengths)),
        "markov": choose_markov(train, val).log_probs(demos),
    }


def decision_scores(logp: np.ndarray, chosen: np.ndarray) -> dict[str, np.ndarray]:
    """Per decision of (N, A) ``logp`` with (N,) ``chosen`` slots: ``turn_log_prob`` and ``turn_accuracy`` (1 / k
    when the driver's turn is one of k equally most likely, else 0)."""
    n = np.arange(len(chosen))
    top = logp >= logp.max(axis=1, keepdims=True)
    return {"turn_log_prob": logp[n, chosen], "turn_accuracy": top[n, chosen] / top.sum(axis=1)}


__all__ = [
    "MARKOV_ALPHAS",
    "NAMES",
    "baseline_log_probs",
    "choose_markov",
    "decision_scores",
    "fit_off_path_rate",
    "random_log_probs",
    "shortest_path_log_probs",
    "shortest_path_slots",
]
