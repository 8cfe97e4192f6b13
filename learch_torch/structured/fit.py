"""The subgradient methods of MMSC (thesis 7.1-7.2, chapter 3) on chains: batch, incremental and online.

One iteration t = 1, 2, ... of :func:`chain_fit_steps` is

- ``batch``: one step w <- w - alpha_t ((1/N) sum_i g_i + lambda w) along the subgradient of c(w) (Eq. 7.4);
- ``incremental``: one pass over the N training chains in a seeded random order, w <- w - alpha_t (g_i +
  lambda w) after each chain (the thesis's OCR method, 7.4.1: "updates the weights with each term's
  subgradient contribution rather than combining them into a single step"); alpha_t is constant within a pass;
- ``online``: the same pass read as a stream of rounds tau = (t - 1) N + 1, ...: the step alpha_tau is taken
  per round (the constant-regularisation online setting of 7.1.2, Theorem 7.2.4.2).

alpha is a :class:`~learch_torch.core.step_sizes.StepSize` (the thesis's OCR rule alpha_t = 1 / (2 sqrt(t)) is
``StepSize("sqrt", 0.5)``; ``inverse_lambda`` is the 1 / (lambda t) of Theorem 7.2.2) and lambda defaults to
1 / (200 N) (7.4.1). w starts at 0. The order of pass t is ``default_rng([seed, t]).permutation(N)``, so a
resumed fit repeats an uninterrupted one exactly.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from learch_torch.core.step_sizes import StepSize
from learch_torch.structured.chain import ChainBatch
from learch_torch.structured.model import ChainModel
from learch_torch.structured.risks import RISKS, risk_and_subgradient

METHODS = ("batch", "incremental", "online")


@dataclass(frozen=True)
class ChainFitSettings:
    """How a chain model is fitted.

    Args:
        risk: one of :data:`~learch_torch.structured.risks.RISKS`.
        method: one of :data:`METHODS`.
        step_size: alpha_t (default 1 / (2 sqrt(t)), 7.4.1).
        l2: lambda of Eq. 7.4; None: 1 / (200 N) with N training chains (7.4.1).
    """

    risk: str = "structured"
    method: str = "incremental"
    step_size: StepSize = field(default_factory=lambda: StepSize("sqrt", 0.5))
    l2: float | None = None

    def __post_init__(self) -> None:
        if self.risk not in RISKS:
            raise ValueError(f"risk must be one of {RISKS}, got {self.risk!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.l2 is not None and not (
            isinstance(self.l2, (int, float)) and not isinstance(self.l2, bool) and self.l2 >= 0
        ):
            raise ValueError(f"l2 must be a number >= 0 or null (1 / (200 N)), got {self.l2!r}")
        if getattr(self.step_size, "schedule", None) == "inverse_lambda" and self.method == "incremental":
            raise ValueError(
                "step size 1 / (lambda t) (schedule inverse_lambda) with method=incremental: held for a whole pass, "
                "its first step (alpha lambda = 1) erases the weights after every chain; use method=online "
                "(one step per chain, Theorem 7.2.2) or batch, or another schedule"
            )

    def lam(self, n: int) -> float:
        """lambda for N = ``n`` training chains."""
        return float(self.l2) if self.l2 is not None else 1.0 / (200.0 * max(n, 1))


@dataclass
class ChainFitStep:
    """Iteration t of a fit: the model after it, the train objective c(w_t), the seconds the step took."""

    t: int
    model: ChainModel
    objective: float
    seconds: float


class ChainPredictor(Protocol):
    """A chain model: linear (:class:`ChainModel`) or functional
    (:class:`~learch_torch.structured.functional.FunctionalChainModel`)."""

    def predict(self, batch: ChainBatch) -> torch.Tensor: ...


def chain_metrics(model: ChainPredictor, batch: ChainBatch) -> dict[str, float]:
    """``hamming`` (wrong parts / parts) and ``word_error`` (chains with a wrong part / chains) of Viterbi."""
    if len(batch) == 0:
        return {"hamming": float("nan"), "word_error": float("nan")}
    wrong = (model.predict(batch) != batch.y) & batch.mask
    return {
        "hamming": float(wrong.sum()) / float(batch.mask.sum()),
        "word_error": float(wrong.any(1).float().mean()),
    }


def _axpy(model: ChainModel, grad: ChainModel, alpha: float, lam: float, scale: float = 1.0) -> None:
    """In place: w <- w - alpha (scale g + lambda w)."""
    for name in ("W", "b", "T"):
        w = getattr(model, name)
        w.mul_(1.0 - alpha * lam).sub_(getattr(grad, name), alpha=alpha * scale)


def _regularised(model: ChainModel, batch: ChainBatch, risk: str, lam: float) -> float:
    r, _ = risk_and_subgradient(model, batch, risk)
    return float(r.mean()) + 0.5 * lam * float((model.flat() ** 2).sum())


def chain_fit_steps(
    train: ChainBatch,
    labels: int,
    settings: ChainFitSettings,
    iterations: int,
    seed: int = 0,
    start: ChainModel | None = None,
    start_iteration: int = 0,
) -> Iterator[ChainFitStep]:
    """Fit a :class:`ChainModel` on ``train``: yield iteration 0 (w = 0, or ``start``) then t = 1..iterations.

    Args:
        train: N training chains.
        labels: K.
        settings: risk, method, step size and lambda.
        iterations: the last iteration.
        seed: the seed of the passes' orders.
        start, start_iteration: continue after this iteration from this model (no iteration 0 is yielded).
    """
    n, lam, risk = len(train), settings.lam(len(train)), settings.risk
    model = (
        ChainModel.zeros(labels, train.dim, train.x.dtype, train.x.device)
        if start is None
        else ChainModel(*(v.clone().to(train.x) for v in (start.W, start.b, start.T)))
    )
    if start is None:
        yield ChainFitStep(0, _copy(model), _regularised(model, train, risk, lam), 0.0)
    singles = [train.take([i]) for i in range(n)] if settings.method != "batch" else []
    for t in range(start_iteration + 1, iterations + 1):
        tic = time.perf_counter()
        if settings.method == "batch":
            _, g = risk_and_subgradient(model, train, risk)
            _axpy(model, g, settings.step_size(t, lam), lam, 1.0 / max(n, 1))
        else:
            order = np.random.default_rng([seed, t]).permutation(n)
            for r, i in enumerate(order):
                tau = t if settings.method == "incremental" else (t - 1) * n + r + 1
                _, g = risk_and_subgradient(model, singles[i], risk)
                _axpy(model, g, settings.step_size(tau, lam), lam)
        seconds = time.perf_counter() - tic
        yield ChainFitStep(t, _copy(model), _regularised(model, train, risk, lam), seconds)


def _copy(model: ChainModel) -> ChainModel:
    return ChainModel(model.W.clone(), model.b.clone(), model.T.clone())
