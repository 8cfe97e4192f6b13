"""The functional bundle's shard state (thesis 4.3.3 and 11.2, ``learner=bundle``) on sharded examples.

Locally, :class:`~learch_torch.core.learners.bundle.FunctionalBundle` keeps every approximator's values g_k at
every training element (G, K x N) and every cut a_t (sparse over the demonstrated and planned elements), and
forms ``P = G A^T`` (K x T) and ``K = rho G G^T`` (K x K) for the dual QP each iteration. Elements belong to
whole feature blocks and blocks to one shard, so both sums split over the shards: each worker keeps its
shard's columns of G and its part of every cut (:class:`ShardBundle`), and sends back only its partial (K, T)
and (K, K) sums, its examples' risk terms and its part of the newest cut (the same sparse points the local
learner keeps for checkpoints). The driver (the bundle's ``sharded_step``:
:class:`~learch_torch.core.learners.bundle.ShardedBundleStep`) fits each new approximator g on the
gathered impulses, as locally; the workers evaluate g on their shard once (:meth:`ShardBundle.add_column`) and
keep the column. The driver adds the partial sums in shard order, solves the QP and appends the combination.

Per iteration that is two calls per worker (plan and cut; the new column) and nothing per cell. Nothing here
knows the backend: the driver's questions to the shards come in as callables (``add_column``, ``rows_of``).

The ``values`` variant (11.2) needs no columns: its QP matrix ``A D^-1 A^T`` and the optimal values on the cuts'
support come from the cuts alone, which the driver keeps anyway, so the driver runs the local learner's own
step and asks the shards only for the raw feature rows of the points it fits (the support and the random
background points, :meth:`ShardBundle.rows`): about the cuts' size, growing with the iterations, not with the
cells.

The driver's learner keeps the cuts in global element indices, so its checkpoints are the local learner's and
a Ray run resumes from a local checkpoint and back; a replaced worker rebuilds its columns from the model's
components and its cut parts from the driver's, as the local learner does on resume.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import ExampleSet
from learch_torch.core.learners.bundle import FunctionalBundle
from learch_torch.core.regressors import LinearCombination


class ShardBundle:
    """One worker's part of the bundle: G's columns at its elements, its part of every cut, and the partial
    sums ``P_s = G_s A_s^T`` (K, T) and ``K_s = G_s G_s^T`` (K, K) (float64).

    Args:
        model: the worker's model (its newest term's components are the approximators so far).
        train: the shard's training examples.
        blocks: (B_s,) global index of each of the shard's blocks.
        settings: :func:`~learch_torch.core.learners.bundle.bundle_settings`.
        num_examples: all training examples (the risk's 1/N).
    """

    def __init__(
        self,
        model: CostFunction,
        train: ExampleSet,
        blocks: np.ndarray,
        settings: Mapping[str, Any],
        num_examples: int,
    ) -> None:
        self.train, self.n_total = train, int(num_examples)
        self.learner = FunctionalBundle(
            regressor=object(),  # never fitted here: the driver fits
            normalize=settings["normalize"],
            loss_floor=float(settings["loss_floor"]),
            min_cost=float(settings["min_cost"]),
            cuts=str(settings["cuts"]),
            variant=str(settings["variant"]),
            l2=2.0,
            prox=0.0,
        )
        local_rows = train.block_rows
        self.row = local_rows[train.block_of] + train.offsets  # (n_s,) first local point of each example
        self.n = int(local_rows[-1])
        # local point p of block b is global point p - local_rows[b] + global_rows[blocks[b]]
        glob = np.asarray(settings["block_rows"], np.int64)
        self._local_start = local_rows[:-1]
        self._global_start = glob[np.asarray(blocks, np.int64)] if len(blocks) else np.zeros(0, np.int64)
        self._sizes = np.diff(local_rows)
        self.g: list[torch.Tensor] = []  # (N_s,) float32 column per approximator (4 B per element each)
        self.cuts: list[tuple[torch.Tensor, torch.Tensor]] = []  # local points, coefficients
        for pts, val in zip(settings["cut_points"], settings["cut_values"], strict=True):
            self.cuts.append(self._own(np.asarray(pts, np.int64), np.asarray(val, np.float64)))
        current = model.terms[-1].fn if model.terms else None
        comps = list(current.components) if isinstance(current, LinearCombination) else []
        if self.learner.variant != "combination":  # the values variant keeps no columns
            comps = []
        for comp in comps:  # resumed or replaced: the columns from the model's components (as _prepare)
            self.g.append(self._values(model, comp))
        kk, tt = len(self.g), len(self.cuts)
        self.p = np.array([[self._dot(g, c) for c in self.cuts] for g in self.g], np.float64).reshape(kk, tt)
        self.k = np.array([[float(a.double() @ b.double()) for b in self.g] for a in self.g], np.float64)
        self.k = self.k.reshape(kk, kk)

    # ------------------------------------------------------------------ points
    def to_global(self, points: np.ndarray) -> np.ndarray:
        """Global point indices of local ``points`` (ascending stays ascending: blocks keep their order)."""
        b = np.searchsorted(self._local_start, points, side="right") - 1
        return points - self._local_start[b] + self._global_start[b]

    def rows(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """Raw feature rows at those of the global ``points`` (n,) this shard holds: ``at`` their positions in
        ``points``, ``rows`` (n_s, d) float32."""
        local, at = self._own(np.asarray(points, np.int64), np.arange(len(points), dtype=np.float64))
        idx, pos = local.numpy(), at.numpy().astype(np.int64)
        dim = self.train.blocks[0].shape[1] if self.train.blocks else 0
        out = np.zeros((len(idx), dim), np.float32)
        b = np.searchsorted(self._local_start, idx, side="right") - 1
        for bi in np.unique(b).tolist():
            mask = b == bi
            rows = torch.from_numpy(idx[mask] - self._local_start[bi])
            out[mask] = self.train.blocks[bi][rows.to(self.train.blocks[bi].device)].float().cpu().numpy()
        return {"at": pos, "rows": out}

    def _own(self, points: np.ndarray, values: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """The part of a cut (global points) on this shard's elements, in local points."""
        if not len(self._global_start):
            return torch.zeros(0, dtype=torch.int64), torch.zeros(0, dtype=torch.float64)
        order = np.argsort(self._global_start, kind="stable")
        gs, ls, sz = self._global_start[order], self._local_start[order], self._sizes[order]
        b = np.searchsorted(gs, points, side="right") - 1
        ok = b >= 0
        ok[ok] &= points[ok] < gs[b[ok]] + sz[b[ok]]
        local = points[ok] - gs[b[ok]] + ls[b[ok]]
        order2 = np.argsort(local, kind="stable")
        return torch.from_numpy(local[order2]), torch.from_numpy(values[ok][order2])

    def _values(self, model: CostFunction, fn: torch.nn.Module) -> torch.Tensor:
        """(N_s,) float32 values of ``fn`` at the shard's elements, as the local learner keeps them (sums use
        them in float64, as its ``G.double()``)."""
        return torch.cat([model.evaluate(fn, b).float().cpu() for b in self.train.blocks])

    @staticmethod
    def _dot(g: torch.Tensor, cut: tuple[torch.Tensor, torch.Tensor]) -> float:
        return float(g[cut[0]].double() @ cut[1])

    # ------------------------------------------------------------------ per iteration
    def add_cut(self, model: CostFunction, scores: Sequence[torch.Tensor], aug_plans: Sequence[Any]) -> dict:
        """This shard's part of the cut at the current model (:meth:`FunctionalBundle._cut`).

        Args:
            model: the worker's model (its ``init`` s_0 and ``min_cost``).
            scores: per example of the shard (M_i,) float64 s_t.
            aug_plans: per example its loss-augmented plan.

        Returns:
            ``risks`` (n_s,) per example risk terms, ``points``/``coef`` the cut part (global points), ``dot``
            its sum of ``a_t . f_t``, ``f2`` the shard's ``sum f_t^2``, and the partial ``p``, ``k``.
        """
        f = torch.zeros(self.n, dtype=torch.float64)
        for i, s in enumerate(scores):
            off = int(self.row[i])
            f[off : off + s.shape[0]] = s.double().cpu() - model.init
        points, coef, risks = self.learner.cut_terms(
            self.train, scores, aug_plans, self.row, self.n_total, model.min_cost
        )
        cut = (torch.from_numpy(points), torch.from_numpy(coef))
        self.cuts.append(cut)
        column = np.array([self._dot(g, cut) for g in self.g], np.float64).reshape(len(self.g), 1)
        self.p = np.concatenate([self.p, column], axis=1)
        return {
            "risks": np.asarray(risks, np.float64),
            "points": self.to_global(points) if len(points) else points,
            "coef": coef,
            "dot": float((cut[1] * f[cut[0]]).sum()),
            "f2": float((f * f).sum()),
            "p": self.p,
            "k": self.k,
        }

    def add_column(self, model: CostFunction, fn: torch.nn.Module) -> dict:
        """Evaluate the newest approximator g on the shard once, keep its column; the partial sums after it."""
        g = self._values(model, fn)
        row = np.array([self._dot(g, c) for c in self.cuts], np.float64).reshape(1, len(self.cuts))
        g64 = g.double()
        kr = np.array([float(a.double() @ g64) for a in self.g], np.float64)
        self.g.append(g)
        self.p = np.concatenate([self.p, row], axis=0)
        k = np.zeros((len(self.g), len(self.g)))
        k[:-1, :-1] = self.k
        k[-1, :-1] = k[:-1, -1] = kr
        k[-1, -1] = float(g64 @ g64)
        self.k = k
        return {"p": self.p, "k": self.k}
