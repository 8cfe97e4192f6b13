"""Training AMNs by MMSC (thesis 7.1, 7.4.2): the batch subgradient method and the approximate Newton step.

Both minimise c(w) = (1/N) sum_i r_i(w) + (lambda / 2) |w|^2 (Eq. 7.4) over the associative set
W = {V >= 0}, the max in r_i taken by alpha-expansion (an approximate max: Theorem 7.3.2). Iteration t = 1, 2, ...
computes the subgradient g_t = (1/N) sum_i g_i + lambda w_t and steps

- ``subgradient``: w_{t+1} = P_W(w_t - alpha_t g_t);
- ``newton`` (footnote 9 of 7.4.2, after Hazan, Agarwal & Kale 2006): w_{t+1} = P_W(w_t - alpha_t (H_t +
  eps I)^{-1} g_t) with H_t the running mean of g_s g_s^T, H_t = (t - 1) / t H_{t-1} + 1 / t g_t g_t^T. The
  footnote's recursion H_{t+1} = t / (t + 1) H_t + 1 / (t + 1) g_t g_t^T leaves H_1 open; here, as in the online
  Newton step, the step at t already includes g_t (with H_1 = 0 the first step would be g_1 / eps).

P_W clamps V at 0 (the Euclidean projection; the online Newton step of Hazan et al. projects in the H_t norm,
which the thesis does not specify: this is a documented simplification). w starts at 0.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import torch

from learch_torch.core.step_sizes import StepSize
from learch_torch.structured.amn import AMNGraph, AMNModel, amn_risk_and_subgradient

AMN_METHODS = ("subgradient", "newton")


@dataclass(frozen=True)
class AMNFitSettings:
    """How an AMN is fitted.

    Args:
        method: one of :data:`AMN_METHODS`.
        step_size: alpha_t (default 1 / (2 sqrt(t)), the thesis's MMSC rule of 7.4.1).
        l2: lambda of Eq. 7.4; None: 1 / (200 N) with N training graphs (7.4.1).
        eps: epsilon of the Newton step's (H_t + eps I).
    """

    method: str = "subgradient"
    step_size: StepSize = field(default_factory=lambda: StepSize("sqrt", 0.5))
    l2: float | None = None
    eps: float = 1e-2

    def __post_init__(self) -> None:
        if self.method not in AMN_METHODS:
            raise ValueError(f"method must be one of {AMN_METHODS}, got {self.method!r}")
        if self.l2 is not None and not (isinstance(self.l2, (int, float)) and self.l2 >= 0):
            raise ValueError(f"l2 must be a number >= 0 or null (1 / (200 N)), got {self.l2!r}")
        if not (isinstance(self.eps, (int, float)) and self.eps > 0):
            raise ValueError(f"eps must be > 0, got {self.eps!r}")

    def lam(self, n: int) -> float:
        """lambda for N = ``n`` training graphs."""
        return float(self.l2) if self.l2 is not None else 1.0 / (200.0 * max(n, 1))


@dataclass
class AMNFitStep:
    """Iteration t: the model w_t, the objective c(w_t) (alpha-expansion max), the step's seconds, and the
    Newton step's H_t (None for the subgradient method)."""

    t: int
    model: AMNModel
    objective: float
    seconds: float
    hessian: torch.Tensor | None = None


def objective_and_subgradient(
    model: AMNModel, graphs: Sequence[AMNGraph], lam: float
) -> tuple[float, torch.Tensor]:
    """c(w) (Eq. 7.4) and its subgradient (1/N) sum_i g_i + lambda w (flat), one alpha-expansion per graph."""
    r, g = amn_risk_and_subgradient(model, graphs)
    w = model.flat()
    n = max(len(graphs), 1)
    return float(r.mean()) + 0.5 * lam * float((w**2).sum()), g / n + lam * w


def amn_fit_steps(
    train: Sequence[AMNGraph],
    labels: int,
    settings: AMNFitSettings,
    iterations: int,
    start: AMNModel | None = None,
    start_iteration: int = 0,
    hessian: torch.Tensor | None = None,
) -> Iterator[AMNFitStep]:
    """Fit an :class:`AMNModel` on ``train``: yield iteration 0 (w = 0, or ``start``) then t = 1..iterations.

    Args:
        train: N training graphs (same d and e).
        labels: K.
        settings: method, step size, lambda and eps.
        iterations: the last iteration.
        start, start_iteration, hessian: continue after this iteration from this model (and Newton's H).

    Yields:
        :class:`AMNFitStep` with c(w_t) evaluated at the yielded model.
    """
    if not train:
        raise ValueError("amn_fit_steps: no training graphs")
    g0 = train[0]
    lam = settings.lam(len(train))
    model = (
        AMNModel.zeros(labels, g0.x.shape[1], g0.z.shape[1], g0.x.dtype)
        if start is None
        else AMNModel(*(v.clone().to(g0.x) for v in (start.W, start.b, start.V)))
    )
    size = model.flat().numel()
    H = torch.zeros(size, size, dtype=g0.x.dtype) if hessian is None else hessian.clone()
    value, grad = objective_and_subgradient(model, train, lam)
    if start is None:
        yield AMNFitStep(0, _copy(model), value, 0.0, H.clone() if settings.method == "newton" else None)
    for t in range(start_iteration + 1, iterations + 1):
        tic = time.perf_counter()
        alpha = settings.step_size(t, lam)
        if settings.method == "newton":
            eye = torch.eye(size, dtype=H.dtype)
            H = ((t - 1.0) / t) * H + torch.outer(grad, grad) / t
            direction = torch.linalg.solve(H + settings.eps * eye, grad)
        else:
            direction = grad
        model = model.with_flat(model.flat() - alpha * direction).project()
        value, grad = objective_and_subgradient(model, train, lam)
        seconds = time.perf_counter() - tic
        yield AMNFitStep(t, _copy(model), value, seconds, H.clone() if settings.method == "newton" else None)


def _copy(model: AMNModel) -> AMNModel:
    return AMNModel(model.W.clone(), model.b.clone(), model.V.clone())
