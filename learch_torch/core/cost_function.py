"""The learned cost function: standardisation, a sequence of fitted terms, and a positive link.

Scores follow the recursion ``s_{t+1}(x) = decay_t * s_t(x) + alpha_t * h_t(x)`` from ``s_0 = init``; costs are
``exp(s)`` (exponentiated LEARCH, Algorithm 11), ``max(s, min_cost)`` (additive / gradient boosting, 6.3) or
``min_cost + exp(s)`` (the parametric learners' floored link, which keeps a soft planner finite).
``decay = 1`` adds a boosting step; ``decay = 0`` replaces the function (linear models keep one term).
An optional fixed *prior* term ``p(x)`` (e.g. the novelty of :class:`~learch_torch.core.regressors.NoveltyDistance`)
is added outside the recursion, ``score = s_t(x) + prior_weight * p(x)``, so a replacing step keeps it.
:class:`ScoreCache` keeps s_t for fixed feature blocks and applies only the newest term per iteration.
A convolutional term (:mod:`~learch_torch.core.conv`) reads the block as a (d, H, W) map, so every evaluation takes
the block's grid ``shape`` (H, W) (``ExampleSet.shapes``); row-wise terms ignore it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from learch_torch.core.conv import block_map, is_grid_function
from learch_torch.core.regressors import function_from_state, function_state

LINKS = ("exp", "linear", "exp_floor")
Shape = tuple[int, int] | None
"""A feature block's grid shape (H, W), or None for blocks that are not image grids."""

# Rows per chunk when a fitted function is evaluated over a feature block. On the CPU a chunk whose hidden
# activations fit in the cache (4,096 rows x 120 units of the default ensemble = 2 MB) is about 5x faster than one
# of 262,144 rows, whose 126 MB of activations go to memory and back (scripts/bench_footstep.py, 1.95M rows); an
# accelerator wants large chunks (few kernel launches). Results do not depend on the chunking (rows are independent).
CPU_CHUNK_ROWS = 4096
DEVICE_CHUNK_ROWS = 262144


def chunk_rows(device: torch.device) -> int:
    """Rows per evaluation chunk on ``device``: cache-sized on the CPU, large elsewhere."""
    return CPU_CHUNK_ROWS if device.type == "cpu" else DEVICE_CHUNK_ROWS


class Standardizer(nn.Module):
    """Per-feature affine standardisation fitted on training features; constant columns pass unchanged."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    @classmethod
    def fit(cls, blocks: Sequence[torch.Tensor]) -> Standardizer:
        """Fit mean and std over the rows of all ``blocks`` (each (M_i, d)), computed in float64."""
        d = blocks[0].shape[1]
        n = sum(b.shape[0] for b in blocks)
        total = sum(b.double().sum(0) for b in blocks)
        mean = total / n
        var = sum(((b.double() - mean) ** 2).sum(0) for b in blocks) / n
        std = var.sqrt()
        const = std < 1e-8
        mean[const], std[const] = 0.0, 1.0
        out = cls(d)
        out.mean.copy_(mean.float())
        out.std.copy_(std.float())
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean.to(x)) / self.std.to(x)


@dataclass
class Term:
    """One step of the score recursion: ``s <- decay * s + alpha * fn(standardised x)``."""

    fn: nn.Module
    alpha: float
    decay: float = 1.0


class CostFunction:
    """c(x) = link(s(x)) with s built from :class:`Term` steps.

    Args:
        standardizer: fitted feature standardisation.
        link: ``"exp"`` (cost = exp(s), s_0 = 0, so every cost starts at 1), ``"linear"`` (cost =
            max(s, min_cost), s_0 = init) or ``"exp_floor"`` (cost = min_cost + exp(s), s_0 = 0).
        init: s_0, the initial score.
        min_cost: floor of the linear link (truncation keeps costs positive, 6.4.2) and offset of ``exp_floor``.
    """

    def __init__(
        self, standardizer: Standardizer, link: str = "exp", init: float | None = None, min_cost: float = 1e-3
    ) -> None:
        if link not in LINKS:
            raise ValueError(f"link must be one of {LINKS}, got {link!r}")
        if not min_cost > 0:
            raise ValueError(f"min_cost must be > 0, got {min_cost!r}")
        self.standardizer = standardizer
        self.link = link
        self.init = float(init if init is not None else (1.0 if link == "linear" else 0.0))
        self.min_cost = float(min_cost)
        self.terms: list[Term] = []
        self.prior: Term | None = None

    def set_prior(self, fn: nn.Module, weight: float) -> None:
        """Add the fixed term ``weight * fn(standardised x)`` to every score, outside the recursion (a step with
        ``decay = 0`` keeps it). Set it before scores are cached."""
        self.prior = Term(fn.to(self.device), float(weight), 1.0)

    def prior_score(
        self, features: torch.Tensor, chunk: int | None = None, shape: Shape = None
    ) -> torch.Tensor | None:
        """(M,) float64 ``prior_weight * prior(x)``, or None without a prior."""
        if self.prior is None:
            return None
        return self.prior.alpha * self.evaluate(self.prior.fn, features, chunk, shape)

    @property
    def device(self) -> torch.device:
        return self.standardizer.mean.device

    @property
    def needs_grid(self) -> bool:
        """Whether a term (or the prior) is convolutional: evaluations need the block's grid shape."""
        fns = [t.fn for t in self.terms] + ([self.prior.fn] if self.prior is not None else [])
        return any(is_grid_function(fn) for fn in fns)

    def to(self, device: torch.device | str) -> CostFunction:
        self.standardizer.to(device)
        for t in self.terms + ([self.prior] if self.prior is not None else []):
            t.fn.to(device)
        return self

    def append(self, fn: nn.Module, alpha: float, decay: float = 1.0) -> None:
        """Add a term; terms wiped out by a later ``decay = 0`` are dropped (inference cost stays bounded)."""
        if decay == 0.0:
            self.terms.clear()
        self.terms.append(Term(fn.to(self.device), float(alpha), float(decay)))

    def init_score(self, n: int, device: torch.device | str | None = None) -> torch.Tensor:
        """(n,) float64 s_0."""
        return torch.full((n,), self.init, dtype=torch.float64, device=device or self.device)

    @torch.no_grad()
    def evaluate(
        self,
        fn: Callable[[torch.Tensor], torch.Tensor],
        features: torch.Tensor,
        chunk: int | None = None,
        shape: Shape = None,
    ) -> torch.Tensor:
        """``fn(standardised features)`` for (M, d) features, in chunks of ``chunk`` rows (None: :func:`chunk_rows`
        of the model's device): (M,) float64. A convolutional ``fn`` sees the standardised block as a (d, H, W)
        map of grid ``shape`` (its own tiles bound the memory) and needs that shape."""
        if is_grid_function(fn):
            if shape is None:
                raise ValueError(
                    "a convolutional cost term needs the feature block's grid shape (H, W): pass shape= "
                    "(ExampleSet.shapes), on examples of a task whose features are image grids"
                )
            x = self.standardizer(features.to(self.device, torch.float32))
            return fn.evaluate_map(block_map(x, shape)).to(features.device, torch.float64)  # type: ignore[attr-defined]
        h = torch.empty(features.shape[0], dtype=torch.float64, device=features.device)
        chunk = chunk or chunk_rows(self.device)
        for i in range(0, features.shape[0], chunk):
            x = self.standardizer(features[i : i + chunk].to(self.device, torch.float32))
            h[i : i + chunk] = fn(x).to(h)
        return h

    @staticmethod
    def step(term: Term, score: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """``decay * score + alpha * h`` (``alpha * h`` when decay = 0)."""
        return term.decay * score + term.alpha * h if term.decay != 0.0 else term.alpha * h

    @torch.no_grad()
    def apply_term(
        self,
        term: Term,
        score: torch.Tensor,
        features: torch.Tensor,
        chunk: int | None = None,
        shape: Shape = None,
    ) -> torch.Tensor:
        """One recursion step on a cached score: (M,) float64, features (M, d) -> (M,) float64."""
        return self.step(term, score, self.evaluate(term.fn, features, chunk, shape).to(score))

    @torch.no_grad()
    def score(self, features: torch.Tensor, shape: Shape = None) -> torch.Tensor:
        """s(x) for (M, d) features (of grid ``shape`` when a term is convolutional): replays every term and adds
        the prior, (M,) float64."""
        s = self.score_terms(features, shape)
        prior = self.prior_score(features, shape=shape)
        return s if prior is None else s + prior

    @torch.no_grad()
    def score_terms(self, features: torch.Tensor, shape: Shape = None) -> torch.Tensor:
        """The recursion s_t(x) alone (no prior): (M, d) -> (M,) float64."""
        s = self.init_score(features.shape[0], features.device)
        for term in self.terms:
            s = self.apply_term(term, s, features, shape=shape)
        return s

    def costs_from_score(self, score: torch.Tensor) -> torch.Tensor:
        """Positive costs from scores (same shape)."""
        if self.link == "exp":
            return torch.exp(
                score.clamp(-60.0, 60.0)
            )  # beyond e^60 A* sums overflow nothing but lose meaning
        if self.link == "exp_floor":
            return self.min_cost + torch.exp(score.clamp(-60.0, 60.0))
        return score.clamp_min(self.min_cost)

    def costs(self, features: torch.Tensor, shape: Shape = None) -> torch.Tensor:
        """(M,) float64 positive costs c(x) (``shape``: the grid shape, for convolutional terms)."""
        return self.costs_from_score(self.score(features, shape))

    def state_dict(self) -> dict[str, Any]:
        return {
            "link": self.link,
            "init": self.init,
            "min_cost": self.min_cost,
            "standardizer": {k: v.cpu() for k, v in self.standardizer.state_dict().items()},
            "terms": [{"fn": function_state(t.fn), "alpha": t.alpha, "decay": t.decay} for t in self.terms],
            "prior": None
            if self.prior is None
            else {"fn": function_state(self.prior.fn), "alpha": self.prior.alpha},
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any], device: torch.device | str = "cpu") -> CostFunction:
        std = Standardizer(state["standardizer"]["mean"].shape[0])
        std.load_state_dict(state["standardizer"])
        model = cls(std.to(device), state["link"], state["init"], state["min_cost"])
        for t in state["terms"]:
            model.terms.append(Term(function_from_state(t["fn"], device), t["alpha"], t["decay"]))
        if state.get("prior") is not None:
            model.set_prior(function_from_state(state["prior"]["fn"], device), state["prior"]["alpha"])
        return model


class ScoreCache:
    """Cached scores s_t of fixed feature blocks, advanced one term at a time (no replay of the history).

    Blocks are indexed by position (an :class:`~learch_torch.core.example.ExampleSet`'s ``blocks``), so
    examples sharing one world share one entry. A term whose function is a
    :class:`~learch_torch.core.regressors.LinearCombination` (MmpBoost, functional bundle) re-weights components
    that earlier terms already used: their values are cached per block and only components not seen before are
    evaluated, so such an iteration too evaluates only the newest regressor.

    Args:
        model: the cost function whose scores are cached.
        blocks: (M_b, d) feature blocks.
        prior: include the model's prior in the scores (False: the recursion alone, for learners that train
            without it and apply it on held-out data only).
        shapes: per block its grid shape (H, W) or None (``ExampleSet.shapes``), for convolutional terms.
    """

    def __init__(
        self,
        model: CostFunction,
        blocks: Sequence[torch.Tensor],
        prior: bool = True,
        shapes: Sequence[Shape] | None = None,
    ) -> None:
        self.model = model
        self._blocks = list(blocks)
        self._shapes = list(shapes) if shapes is not None else [None] * len(self._blocks)
        # the recursion s_t per block (replays existing terms on resume) and the prior, kept apart so that a
        # replacing step (decay 0) keeps the prior; scores are their sum, exactly as CostFunction.score adds them
        self._rec = [model.score_terms(b, s) for b, s in zip(self._blocks, self._shapes, strict=True)]
        self._priors = [
            model.prior_score(b, shape=s) if prior else None
            for b, s in zip(self._blocks, self._shapes, strict=True)
        ]
        self._scores = [r if p is None else r + p for r, p in zip(self._rec, self._priors, strict=True)]
        # block -> id(component) -> (component, its (M,) float64 values); the module is kept to rule out id reuse
        self._components: list[dict[int, tuple[nn.Module, torch.Tensor]]] = [{} for _ in self._blocks]

    def score(self, block: int) -> torch.Tensor:
        """(M_b,) float64 s_t of block ``block``."""
        return self._scores[block]

    @property
    def scores(self) -> list[torch.Tensor]:
        """Per block (M_b,) float64 s_t."""
        return list(self._scores)

    def advance(self, term: Term) -> None:
        """Apply ``term`` to every cached block (call right after ``model.append``)."""
        from learch_torch.core.regressors import LinearCombination

        for b, block in enumerate(self._blocks):
            s = self._rec[b]
            if isinstance(term.fn, LinearCombination) and len(term.fn.components) > 0:
                h = self._combination(b, block, term.fn)
                s = self.model.step(term, s, h.to(s))
            else:
                s = self.model.apply_term(term, s, block, shape=self._shapes[b])
            prior = self._priors[b]
            self._rec[b] = s
            self._scores[b] = s if prior is None else s + prior

    def _combination(self, b: int, block: torch.Tensor, fn: nn.Module) -> torch.Tensor:
        old = self._components[b]
        store: dict[int, tuple[nn.Module, torch.Tensor]] = {}
        values = []
        for comp in fn.components:
            hit = old.get(id(comp))
            if hit is None or hit[0] is not comp:
                hit = (comp, self.model.evaluate(comp, block))
            store[id(comp)] = hit
            values.append(hit[1])
        self._components[b] = store  # components no longer used are dropped
        return fn.mix(self.model.evaluate(fn.linear_part, block), values)
