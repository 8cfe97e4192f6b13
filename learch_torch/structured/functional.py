"""The functional-gradient form of MMSC on chains (thesis chapter 7 with the functional gradients of chapter 4
and Algorithm 11): the unary score of label k at part j is a learned function of the pair's features.

The score of a labelling is ``s(x, y) = sum_j u(x_j, y_j) + sum_j T[y_j, y_{j+1}]`` with

- ``link="linear"`` (additive, gradient boosting; 6.3): ``u(x, k) = f(z_k(x))``, ``f = sum_t alpha_t h_t``;
- ``link="exp"`` (exponentiated functional gradient, Algorithm 9 / 11): ``u(x, k) = exp(f(z_k(x)))``,

where ``z_k(x) = [x, e_k]`` (d + K,) is the part's features with the label's indicator (the element (j, k) of
the chain, as a state-action pair is one of a plan in MMP). The structured risk of Eq. 7.4 depends on f only
through the unary scores of the parts, so its functional gradient (the L2 gradient of 6.2, in the unary
coordinates) is a set of impulses at the elements of the chains:

    grad_u r_i = (1 / B_i) sum_j (delta_{z_{y*_ij}(x_ij)} - delta_{z_{y_ij}(x_ij)})            (cf. Eq. 6.2)

with y* the loss-augmented Viterbi labelling (Algorithm 13): + at the loss-augmented prediction's (part, label)
pairs, - at the true labelling's (they cancel where the two agree). The other risks of
:mod:`~learch_torch.structured.risks` give impulses of the same form with their own competitor and weights.
Each iteration fits one regressor h_t of :mod:`learch_torch.core.regressors` to the negative gradient by
weighted least squares (targets sign(-g), weights |g|: the projection of 4.1.1, as
:class:`~learch_torch.core.learners.functional_gradient.FunctionalGradientLearch` does with the planners'
impulses) and adds ``alpha_t h_t`` to f (Algorithm 11's ``s_{t+1} = s_t + alpha_t h_t``; for ``exp`` this is
the log-score, as Algorithm 11 steps the log-cost). The exponentiated link uses the same impulses: Algorithm 9
evaluates the functional gradient at the current hypothesis e^f and steps in the exponent.

The transition table T stays linear and takes the subgradient step of Eq. 7.4 (with lambda |T|^2 / 2): the
feature of a transition is the label pair's indicator alone (the "edge potentials ... constant for each class"
of 7.4.2), a function of a finite set of K^2 indicators is a K x K table, and the least-squares projection of
the functional gradient onto that space (4.1.1) is the subgradient itself, so the functional step on T is the
linear one. f is not regularised (6.1: early stopping plays the regulariser's part).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.regressors import (
    MLPEnsemble,
    MLPEnsembleRegressor,
    Regressor,
    TreeRegressor,
    function_from_state,
    function_state,
)
from learch_torch.core.step_sizes import StepSize
from learch_torch.structured.chain import ChainBatch
from learch_torch.structured.fit import ChainFitSettings
from learch_torch.structured.risks import feature_difference, unary_risk
from learch_torch.structured.viterbi import viterbi

LINKS = ("linear", "exp")
REGRESSORS = ("mlp_ensemble", "tree")
"""The regressors of :mod:`learch_torch.core.regressors` that fit a function of [x, e_k]; the linear one is not
offered: ``w . x + c_k`` adds the same ``w . x`` to every label of a part, so it could only learn label biases."""
CHUNK = 4096
"""Parts per chunk when a function is evaluated at every label (bounds the (parts, K, hidden) tensor)."""


def pair_features(x: torch.Tensor, labels: torch.Tensor, count: int) -> torch.Tensor:
    """(P, d + K) features z_k(x) = [x, e_k] of P (part, label) pairs: (P, d) part features, (P,) labels."""
    return torch.cat([x, torch.nn.functional.one_hot(labels, count).to(x.dtype)], 1)


def values_at_every_label(fn: nn.Module, x: torch.Tensor, count: int) -> torch.Tensor:
    """(P, K) values fn(z_k(x_p)) of a function of pair features at every label k of P parts (P, d).

    An :class:`~learch_torch.core.regressors.MLPEnsemble` is evaluated factored: its first layer on [x, e_k]
    is ``x W_x + W_e[k]``, so the (P, d) product is computed once for all K labels; any other function sees the
    (P K, d + K) rows, in chunks of :data:`CHUNK` parts.
    """
    out = []
    for lo in range(0, x.shape[0], CHUNK):
        xc = x[lo : lo + CHUNK]
        if isinstance(fn, MLPEnsemble):
            out.append(_ensemble_at_every_label(fn, xc, count))
        else:
            p = xc.shape[0]
            lab = torch.arange(count, device=x.device).repeat(p)
            out.append(fn(pair_features(xc.repeat_interleave(count, 0), lab, count)).reshape(p, count))
    if not out:
        return torch.zeros(0, count, dtype=x.dtype, device=x.device)
    return torch.cat(out).to(x.dtype)


def _ensemble_at_every_label(fn: MLPEnsemble, x: torch.Tensor, count: int) -> torch.Tensor:
    """:meth:`MLPEnsemble.forward` on the rows [x_p, e_k] for every k, without building them: (P, d) -> (P, K)."""
    m, dz, h = fn.w1.shape
    d = dz - count
    w1 = fn.w1.permute(1, 0, 2).reshape(dz, m * h)  # (d + K, m h)
    pre = (x.to(w1.dtype) @ w1[:d] + fn.b1.reshape(m * h)).unsqueeze(1) + w1[d:].unsqueeze(0)  # (P, K, m h)
    act = {"sigmoid": torch.sigmoid, "tanh": torch.tanh, "relu": torch.relu}[fn.activation](pre)
    return act @ (fn.w2.reshape(m * h) / m) + fn.b2.mean()


@dataclass
class FunctionalChainModel:
    """The chain model with a learned unary function: ``u(x, k) = link(sum_t alpha_t h_t([x, e_k]))``.

    Attributes:
        labels: K.
        dim: d, the part feature dimension (the functions see d + K).
        T: (K, K) transition scores (linear).
        link: ``linear`` (u = f) or ``exp`` (u = e^f).
        functions: the fitted directions h_t, (P, d + K) -> (P,).
        alphas: their step sizes alpha_t.
    """

    labels: int
    dim: int
    T: torch.Tensor
    link: str = "linear"
    functions: list[nn.Module] = field(default_factory=list)
    alphas: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.link not in LINKS:
            raise ValueError(f"link must be one of {LINKS}, got {self.link!r}")

    def exponent(self, x: torch.Tensor, start: int = 0) -> torch.Tensor:
        """(N, L, K) ``sum_{t >= start} alpha_t h_t([x_ij, e_k])`` of (N, L, d) part features (f, before the
        link)."""
        n, length, d = x.shape
        flat = x.reshape(n * length, d)
        f = torch.zeros(n * length, self.labels, dtype=x.dtype, device=x.device)
        with torch.no_grad():
            for fn, alpha in zip(self.functions[start:], self.alphas[start:], strict=True):
                f += alpha * values_at_every_label(fn, flat, self.labels)
        return f.reshape(n, length, self.labels)

    def unary_of(self, f: torch.Tensor) -> torch.Tensor:
        """The unary scores of the exponent f (the link)."""
        return f.exp() if self.link == "exp" else f

    def unary(self, x: torch.Tensor) -> torch.Tensor:
        """(N, L, K) unary scores u(x_ij, k) of (N, L, d) part features."""
        return self.unary_of(self.exponent(x))

    def predict(self, batch: ChainBatch) -> torch.Tensor:
        """(N, L) Viterbi labels argmax_y s(x_i, y) (Eq. 7.1; -1 at padding)."""
        return viterbi(self.unary(batch.x), self.T, batch.mask)[0]

    def state_dict(self) -> dict[str, Any]:
        """Tensors and plain values only (loads with ``torch.load(..., weights_only=True)``)."""
        return {
            "kind": "functional",
            "labels": self.labels,
            "dim": self.dim,
            "link": self.link,
            "T": self.T.detach().cpu(),
            "functions": [function_state(fn) for fn in self.functions],
            "alphas": torch.tensor(self.alphas, dtype=torch.float64),
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any], device: Any = "cpu") -> FunctionalChainModel:
        """The model saved by :meth:`state_dict`.

        Raises:
            ValueError: the state is not a functional chain model.
        """
        if state.get("kind") != "functional":
            raise ValueError("not a functional chain model (a linear one? set task.model=linear)")
        k, T = int(state["labels"]), torch.as_tensor(state["T"])
        fns = [function_from_state(s, device).requires_grad_(False) for s in state["functions"]]
        alphas = [float(a) for a in torch.as_tensor(state["alphas"]).reshape(-1)]
        if T.shape != (k, k) or len(alphas) != len(fns):
            raise ValueError(f"not a functional chain model: T {tuple(T.shape)}, {len(fns)} functions")
        return cls(k, int(state["dim"]), T.to(device), str(state["link"]), fns, alphas)


class ExponentCache:
    """The exponent f of a fixed batch under a growing model: each new term is evaluated once."""

    def __init__(self, batch: ChainBatch, labels: int) -> None:
        self.batch, self.count = batch, 0
        n, length = batch.mask.shape
        self.f = torch.zeros(n, length, labels, dtype=batch.x.dtype, device=batch.x.device)

    def unary(self, model: FunctionalChainModel) -> torch.Tensor:
        """(N, L, K) unary scores of the batch under ``model`` (which only ever gains terms)."""
        if len(model.functions) > self.count:
            self.f = self.f + model.exponent(self.batch.x, self.count)
            self.count = len(model.functions)
        return model.unary_of(self.f)

    def metrics(self, model: FunctionalChainModel) -> dict[str, float]:
        """``hamming`` and ``word_error`` of Viterbi (as :func:`~learch_torch.structured.fit.chain_metrics`)."""
        b = self.batch
        if len(b) == 0:
            return {"hamming": float("nan"), "word_error": float("nan")}
        wrong = (viterbi(self.unary(model), model.T, b.mask)[0] != b.y) & b.mask
        return {
            "hamming": float(wrong.sum()) / float(b.mask.sum()),
            "word_error": float(wrong.any(1).float().mean()),
        }


def unary_gradient(
    unary: torch.Tensor, T: torch.Tensor, batch: ChainBatch, risk: str
) -> tuple[torch.Tensor, torch.Tensor]:
    """The risks and their subgradients with respect to the unary scores (the functional gradient's impulses).

    Args:
        unary: (N, L, K) scores u_ijk.
        T: (K, K) transition scores.
        batch: the N chains.
        risk: one of :data:`~learch_torch.structured.risks.RISKS`.

    Returns:
        (N,) risks r_i and (N, L, K) ``d r_i / d u_ijk = weight_ij ([y*_ij = k] - [y_ij = k])`` (0 at padding).
    """
    r, other, truth, weight = unary_risk(unary, T, batch, risk)
    return r, _dense(other, truth, weight, batch.mask, unary.shape[2], unary.dtype)


def _dense(
    other: torch.Tensor,
    truth: torch.Tensor,
    weight: torch.Tensor,
    mask: torch.Tensor,
    k: int,
    dtype: torch.dtype,
) -> torch.Tensor:
    """(N, L, K) ``weight_ij ([other_ij = k] - [truth_ij = k])``, 0 at padding."""
    zero = torch.zeros_like(other)
    hat = torch.nn.functional.one_hot(torch.where(mask, other, zero).clamp(min=0), k).to(dtype)
    ref = torch.nn.functional.one_hot(torch.where(mask, truth, zero).clamp(min=0), k).to(dtype)
    return (hat - ref) * (weight * mask).unsqueeze(2)


def chain_impulses(batch: ChainBatch, grad: torch.Tensor) -> ImpulseSet:
    """The negative functional gradient as a regression data set: one row per (chain, part, label) with a
    non-zero gradient g, features [x_ij, e_k], target sign(-g) (+1: raise the score), weight |g|.

    Args:
        batch: the N chains.
        grad: (N, L, K) gradient with respect to the unary scores (summed over the chains it came from).
    """
    i, j, k = torch.nonzero(grad, as_tuple=True)
    g = grad[i, j, k]
    return ImpulseSet(
        pair_features(batch.x[i, j], k, grad.shape[2]),
        -torch.sign(g),
        g.abs(),
        i.cpu().numpy(),
        (j * grad.shape[2] + k).cpu().numpy(),
    )


@dataclass(frozen=True)
class FunctionalForm:
    """The functional form's own settings (``task.functional``): the link, the step size alpha_t of f and T,
    and the regressor fitted each iteration.

    Args:
        link: ``linear`` (additive) or ``exp`` (exponentiated).
        schedule, alpha0: alpha_t (:class:`~learch_torch.core.step_sizes.StepSize`; default 2 / sqrt(t), chosen
            on a validation data seed, docs/results/ocr.md).
        regressor: one of :data:`REGRESSORS`.
        members, hidden, steps, lr: the MLP ensemble (:class:`~learch_torch.core.regressors.MLPEnsembleRegressor`).
        leaves: leaves per regression tree.
    """

    link: str = "linear"
    schedule: str = "sqrt"
    alpha0: float = 2.0
    regressor: str = "mlp_ensemble"
    members: int = 8
    hidden: int = 15
    steps: int = 150
    lr: float = 0.03
    leaves: int = 10

    def __post_init__(self) -> None:
        for key, value, choices in (("link", self.link, LINKS), ("regressor", self.regressor, REGRESSORS)):
            if value not in choices:
                raise ValueError(f"{key} must be one of {choices}, got {value!r}")
        self.step_size  # noqa: B018 - checks the schedule
        self.make_regressor()  # checks the regressor's settings

    @property
    def step_size(self) -> StepSize:
        """alpha_t."""
        return StepSize(self.schedule, self.alpha0)

    def make_regressor(self) -> Regressor:
        """The configured regressor."""
        if self.regressor == "mlp_ensemble":
            return MLPEnsembleRegressor(
                members=self.members, hidden=self.hidden, steps=self.steps, lr=self.lr
            )
        return TreeRegressor(max_leaf_nodes=self.leaves)


@dataclass
class FunctionalStep:
    """Iteration t: the model after it, the train objective, the generator state to continue from, statistics."""

    t: int
    model: FunctionalChainModel
    objective: float
    rng: torch.Tensor
    stats: dict[str, float]
    seconds: float


def functional_fit_steps(
    train: ChainBatch,
    labels: int,
    form: FunctionalForm,
    fit: ChainFitSettings,
    iterations: int,
    seed: int = 0,
    start: FunctionalChainModel | None = None,
    start_iteration: int = 0,
    rng: torch.Tensor | None = None,
) -> Iterator[FunctionalStep]:
    """Fit a :class:`FunctionalChainModel` on ``train``: yield iteration 0 (f = 0, T = 0, or ``start``) then
    t = 1..iterations, each one functional step (Algorithm 11 on chains).

    Iteration t: the impulses of the risk's gradient at every training chain (mean over chains), one regressor
    h_t fitted to them, ``f += alpha_t h_t``, ``T <- T - alpha_t (g_T + lambda T)``. The objective is
    ``(1/N) sum_i r_i + (lambda / 2) |T|^2``.

    Args:
        train: N training chains.
        labels: K.
        form: link, step size and regressor.
        fit: the risk and lambda (of T) of these settings (their method and step size are the linear model's).
        iterations: the last iteration.
        seed: seeds the regressors' generator (initialisation, bootstrap).
        start, start_iteration, rng: continue after this iteration from this model and generator state.
    """
    n, lam, risk = len(train), fit.lam(len(train)), fit.risk
    regressor = form.make_regressor()
    generator = torch.Generator().manual_seed(int(seed))
    if rng is not None:
        generator.set_state(rng)
    if start is None:
        T0 = torch.zeros(labels, labels, dtype=train.x.dtype, device=train.x.device)
        model = FunctionalChainModel(labels, train.dim, T0, form.link)
    else:
        model = FunctionalChainModel(
            labels,
            start.dim,
            start.T.clone().to(train.x),
            start.link,
            list(start.functions),
            list(start.alphas),
        )
    cache = ExponentCache(train, labels)

    def gradients() -> tuple[float, torch.Tensor, torch.Tensor]:
        """The objective and the mean gradients with respect to the unary scores and to T."""
        unary = cache.unary(model)
        r, other, truth, weight = unary_risk(unary, model.T, train, risk)
        grad = _dense(other, truth, weight, train.mask, labels, unary.dtype) / max(n, 1)
        gT = feature_difference(train, other, truth, weight, labels, risk != "independent").T / max(n, 1)
        return float(r.mean()) + 0.5 * lam * float((model.T**2).sum()), grad, gT

    value, grad, gT = gradients()
    if start is None:
        yield FunctionalStep(0, _copy(model), value, generator.get_state(), {}, 0.0)
    for t in range(start_iteration + 1, iterations + 1):
        tic = time.perf_counter()
        alpha = form.step_size(t, lam)
        imp = chain_impulses(train, grad)
        if len(imp):
            fn, fit_loss = regressor.fit(imp, generator)
        else:  # every chain has its margin: nothing to correct
            fn, fit_loss = regressor.zero(train.dim + labels), 0.0
        model.functions.append(fn.requires_grad_(False))
        model.alphas.append(alpha)
        model.T = model.T * (1.0 - alpha * lam) - alpha * gT
        value, grad, gT = gradients()
        stats = {"fit/loss": fit_loss, "step_size": alpha, "impulses": float(len(imp))}
        yield FunctionalStep(t, _copy(model), value, generator.get_state(), stats, time.perf_counter() - tic)


def _copy(model: FunctionalChainModel) -> FunctionalChainModel:
    """A snapshot (the functions are shared: they never change once fitted)."""
    return FunctionalChainModel(
        model.labels, model.dim, model.T.clone(), model.link, list(model.functions), list(model.alphas)
    )
