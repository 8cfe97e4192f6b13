"""The L2 functional bundle method (thesis 4.3) and its function-value variant (11.2), for the MMP functional.

The risk R[f] depends on f only through its values at the data points (here: every element of every training
example), so each iteration's functional (sub)gradient a_t (the impulses of Eq. 6.2, as a vector over the data
points) gives a cut ``R[f] >= b_t + a_t . f`` with ``b_t = R[f_t] - a_t . f_t``. With the L2 functional
regulariser ``lambda/2 rho sum_j f(x_j)^2`` (4.3.1; rho = 1 / number of points) the bundle (Eq. 4.22-4.23) is

    min_f max_t (b_t + a_t . f) + lambda/2 f^T D f,     D = rho I.

Its dual is a QP on the simplex (Eq. 4.27-4.28): ``max_{beta >= 0, sum beta = 1} b . beta - 1/(2 lambda)
beta^T C beta``. Two hypothesis spaces:

- ``combination`` (4.3.3): f = sum_k gamma_k g_k, a linear combination of the approximators fitted so far
  (G[k, j] = g_k(x_j)). With P = G A^T and K = G D G^T: ``C = P^T K^{-1} P`` and ``gamma = -K^{-1} P beta /
  lambda``. (The thesis prints C = A^T (G G^T)^{-1} A and gamma = C^{-1} A beta; the forms here are what the
  Lagrangian of the restricted problem gives, and reduce to Eq. 4.26-4.27 when G spans every point.)
- ``values`` (11.2): the unrestricted function-value problem, ``C = A D^{-1} A^T`` and ``f* = -D^{-1} A^T beta /
  lambda`` (Eq. 4.26); one approximator is then fitted to the optimal values f*, so the representation stays one
  function however many cuts the bundle holds.

:func:`solve_simplex_qp` solves the dual to a stated primal-dual gap: for any beta on the simplex the primal
value of the induced hypothesis is ``max_t grad_t + beta^T C beta / (2 lambda)`` with ``grad = b - C beta /
lambda``, so the gap is ``max_t grad_t - beta . grad`` (the Frank-Wolfe gap), zero exactly at the optimum.

The MMP functional is convex in the cost values where neither the link's truncation at ``min_cost`` nor the
loss-augmentation floor binds; there the cuts are true lower bounds. Costs are ``max(s_0 + f, min_cost)`` (the
additive link, s_0 = 1).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.impulses import ImpulseSet, build_impulses
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings, ShardContext
from learch_torch.core.objective import NORMALIZATIONS
from learch_torch.core.qp import DualSolution, solve_simplex_qp
from learch_torch.core.regressors import LinearCombination, MLPEnsembleRegressor

VARIANTS = ("combination", "values")
# mu of learner.prox=auto (combination), chosen on the validation maps of data seeds 5-6 (docs/learners.md)
PROX_AUTO = 2.0
CUTS = ("auto", "local", "convex")


def combination_coefficients(
    p: np.ndarray,
    k: np.ndarray,
    b: np.ndarray,
    lam: float,
    *,
    ridge: float = 1e-10,
    prox: float = 0.0,
    center: np.ndarray | None = None,
    **solver: Any,
) -> tuple[np.ndarray, DualSolution]:
    """The restricted bundle of 4.3.3: coefficients gamma of f = sum_k gamma_k g_k.

    With ``prox`` mu > 0 and a centre f_c = sum_k c_k g_k it minimises the proximal bundle
    ``max_t (b_t + a_t . f) + lambda/2 f^T D f + mu/2 (f - f_c)^T D (f - f_c)``: the same QP in
    ``h = f - m``, ``m = mu/(lambda+mu) f_c``, with offsets ``b + P^T gamma_m`` and weight ``lambda + mu``.

    Args:
        p: (K, T) ``P = G A^T`` (approximator k against cut t).
        k: (K, K) ``G D G^T``.
        b: (T,) cut offsets.
        lam: lambda.
        ridge: relative Tikhonov term on K (approximators may be nearly collinear).
        prox: mu of the proximal term (0: the plain bundle, the centre unused).
        center: (K,) the centre's coefficients c (zeros where None).
        solver: passed to :func:`solve_simplex_qp`.

    Returns:
        (gamma (K,), the dual solution of the problem in h).
    """
    if prox > 0:
        m = prox / (lam + prox) * (np.zeros(len(k)) if center is None else np.asarray(center, np.float64))
        gamma, sol = combination_coefficients(p, k, b + p.T @ m, lam + prox, ridge=ridge, **solver)
        return gamma + m, sol
    kr = k + ridge * max(float(np.trace(k)) / max(len(k), 1), 1e-300) * np.eye(len(k))
    kinv_p = np.linalg.solve(kr, p)
    sol = solve_simplex_qp(p.T @ kinv_p, b, lam, **solver)
    return -(kinv_p @ sol.beta) / lam, sol


def bundle_value(
    a: np.ndarray, b: np.ndarray, f: np.ndarray, lam: float, rho: float | np.ndarray = 1.0
) -> float:
    """B_T(f) of Eq. 4.22: ``max_t (b_t + a_t . f) + lambda/2 f^T D f`` for dense (T, N) cuts ``a``."""
    return float(np.max(b + a @ f) + 0.5 * lam * np.sum(rho * f * f))


# ---------------------------------------------------------------------------------------------- the learner
@dataclass
class FunctionalBundle(ObjectiveSettings):
    """The L2 functional bundle method for the MMP functional (4.3 with Eq. 6.1-6.2; 11.2).

    Each iteration adds the cut of the current hypothesis and (``combination``) one approximator fitted to the
    impulses, solves the dual to ``gap_tol``, and replaces the hypothesis by the bundle's minimiser:
    ``s = s_0 + sum_k gamma_k g_k`` (``combination``), or ``s = s_0 + scale * h`` with h fitted to the bundle's
    optimal function values (``values``, 11.2). Costs are ``max(s, min_cost)``.

    Args:
        regressor: fits the approximators (impulses for ``combination``, function values for ``values``).
        l2: lambda of the functional regulariser (per point, rho = 1 / number of training elements). The first
            bundle step moves f by about 2 / lambda on the paths' features, so lambda of 1-4 suits ``combination``;
            ``values`` puts the unrestricted optimum (about 30 / lambda on path cells) into its labels and wants
            lambda of about 50.
        variant: ``combination`` or ``values``.
        gap_tol: relative primal-dual gap the dual QP is solved to.
        max_qp_iterations: cap on the QP solver's iterations.
        ridge: relative Tikhonov term on G D G^T.
        loss_floor: minimum of the loss-augmented costs.
        normalize: per-example normalisation of the risk and the impulses (``path_length`` | ``none`` |
            ``example``; the risk uses 1/B_i for ``path_length`` and 1 otherwise).
        min_cost: truncation of the linear link.
        background: ``values`` only: points without any cut on them added to the fit, per point with one.
        cuts: ``local``: the gradient of the risk as evaluated, with the cells where the link's truncation or the
            loss-augmentation floor binds left out (the risk does not move with f there); ``convex``: the gradient
            of the untruncated MMP functional, which is convex in f, so that every cut is a true lower bound of
            it; ``auto``: ``local`` for ``combination`` (measured better on navigation) and ``convex`` for
            ``values`` (whose hypothesis is the bundle's optimal values themselves, which a non-convex model
            drives to the smallest function the flat local cuts allow).
        prox: ``combination`` only: mu of a proximal term ``mu/2 rho ||f - f_c||^2`` around the stability
            centre f_c, the iterate with the lowest regularised risk so far (a serious step replaces the centre
            when the new iterate's regularised risk is lower; otherwise the cut is kept and the centre stays: the
            proximal bundle method, Kiwiel 1990). 0 is the plain cutting-plane bundle of 4.3, whose iterates
            jump between cuts on MMP: its regularised risk and validation objective swing by 2x from one
            iteration to the next (:func:`combination_coefficients` solves the proximal QP). ``auto`` (the
            default): :data:`PROX_AUTO` for ``combination``, 0 for ``values``.
    """

    regressor: Any = field(default_factory=MLPEnsembleRegressor)
    l2: float = 0.5
    variant: str = "combination"
    gap_tol: float = 1e-9
    max_qp_iterations: int = 20000
    ridge: float = 1e-10
    min_cost: float = 0.01
    background: float = 1.0
    cuts: str = "auto"
    prox: float | str = "auto"

    def __post_init__(self) -> None:
        if self.cuts not in CUTS:
            raise ValueError(f"learner.cuts must be one of {CUTS}, got {self.cuts!r}")
        if self.variant not in VARIANTS:
            raise ValueError(f"learner.variant must be one of {VARIANTS}, got {self.variant!r}")
        if not self.l2 > 0:
            raise ValueError(f"learner.l2 (the bundle's lambda) must be > 0, got {self.l2!r}")
        if not self.gap_tol > 0:
            raise ValueError(f"learner.gap_tol must be > 0, got {self.gap_tol!r}")
        if not isinstance(self.max_qp_iterations, int) or self.max_qp_iterations < 1:
            raise ValueError(
                f"learner.max_qp_iterations must be a positive integer, got {self.max_qp_iterations!r}"
            )
        if not self.loss_floor > 0:
            raise ValueError(f"learner.loss_floor must be > 0, got {self.loss_floor!r}")
        if not self.min_cost > 0:
            raise ValueError(f"learner.min_cost must be > 0, got {self.min_cost!r}")
        if self.normalize not in NORMALIZATIONS:
            raise ValueError(f"learner.normalize must be one of {NORMALIZATIONS}, got {self.normalize!r}")
        if self.prox == "auto":
            self.prox = PROX_AUTO if self.variant == "combination" else 0.0
        if isinstance(self.prox, (str, bool)) or not self.prox >= 0:
            raise ValueError(f"learner.prox (the proximal weight mu) must be >= 0 or auto, got {self.prox!r}")
        self.prox = float(self.prox)
        if self.prox > 0 and self.variant != "combination":
            raise ValueError(
                "learner.prox needs learner.variant=combination (the values variant has no centre)"
            )
        if not self.background >= 0:
            raise ValueError(f"learner.background must be >= 0, got {self.background!r}")
        if self.regressor is None:
            raise ValueError(
                "the functional bundle needs a regressor (regressor=mlp_ensemble, tree or linear)"
            )
        self._cuts: list[tuple[torch.Tensor, torch.Tensor]] = []  # (point indices, values) of each a_t
        self._offsets_b: list[float] = []  # b_t
        self._components: list[torch.nn.Module] = []
        self._g: torch.Tensor | None = None  # (K, N) float32 approximator values at the points
        self._keys: tuple[int, ...] = ()
        self._center: tuple[float, torch.Tensor] | None = None  # (regularised risk, gamma) of the centre

    def init_model(self, standardizer: Standardizer) -> CostFunction:
        return CostFunction(standardizer, link="linear", init=1.0, min_cost=self.min_cost)

    # ------------------------------------------------------------------ state (resume)
    def state_dict(self) -> dict[str, Any]:
        return {
            "cut_index": [i.clone() for i, _ in self._cuts],
            "cut_value": [v.clone() for _, v in self._cuts],
            "b": list(self._offsets_b),
            **(
                {"center_risk": self._center[0], "center_gamma": self._center[1].clone()}
                if self._center is not None
                else {}
            ),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._cuts = list(zip(state.get("cut_index", []), state.get("cut_value", []), strict=True))
        self._offsets_b = [float(x) for x in state.get("b", [])]
        if "center_risk" in state:
            self._center = (float(state["center_risk"]), state["center_gamma"].clone())

    # ------------------------------------------------------------------ data points
    def _prepare(self, model: CostFunction, examples: Sequence[Example]) -> None:
        keys = tuple(id(ex) for ex in examples)
        if keys != self._keys:
            eset = ExampleSet.of(examples)
            self._blocks: list[torch.Tensor] = eset.blocks
            rows = eset.block_rows
            self._offset = rows[:-1]  # first point of each block
            self._row = rows[eset.block_of] + eset.offsets  # first point of each example
            self._n = int(rows[-1])
            self._keys = keys
            self._g = None
        current = model.terms[-1].fn if model.terms else None
        comps = list(current.components) if isinstance(current, LinearCombination) else []
        if self.variant == "combination" and (
            self._g is None
            or len(comps) != len(self._components)
            or any(a is not b for a, b in zip(comps, self._components, strict=True))
        ):  # first call or resumed: the approximators' values at the points, from the model's components
            self._components = comps
            self._g = torch.zeros(len(comps), self._n, dtype=torch.float32)
            for k, comp in enumerate(comps):
                self._g[k] = self._values(model, comp)

    def _values(self, model: CostFunction, fn: torch.nn.Module) -> torch.Tensor:
        """(N,) float32 values of ``fn`` at every point (all blocks, concatenated)."""
        return torch.cat([model.evaluate(fn, b).float().cpu() for b in self._blocks])

    def _scale(self, ex: Example) -> float:
        return 1.0 / ex.demo.total if self.normalize == "path_length" else 1.0

    @property
    def _local_cuts(self) -> bool:
        return self.cuts == "local" or (self.cuts == "auto" and self.variant == "combination")

    def _cut(self, data: IterationInput, f: torch.Tensor, min_cost: float) -> tuple[float, float]:
        """Add the cut at f (values of s - s_0 at the points); returns (R[f_t], b_t).

        The risk is ``R = 1/N sum_i (mu_i . c - mu*_i . aug(c)) / B_i`` with ``c = max(s, min_cost)`` and the
        floored loss augmentation ``aug``. ``local`` cuts count the demonstration's cells where the cost is not
        truncated and the plan's cells where neither the truncation nor the floor binds; ``convex`` cuts count
        them all (the gradient of the functional without truncation and floor, Eq. 6.2).
        """
        points, coef, risks = self.cut_terms(
            data.examples, data.scores, data.aug_plans, self._row, len(data.examples), min_cost
        )
        pi, pv = torch.from_numpy(points), torch.from_numpy(coef)
        risk = float(np.mean(risks))
        b = risk - float((pv * f[pi]).sum())
        self._cuts.append((pi, pv))
        self._offsets_b.append(b)
        return risk, b

    def cut_terms(
        self,
        examples: Sequence[Example],
        scores: Sequence[torch.Tensor],
        aug_plans: Sequence[Any],
        row: np.ndarray,
        n: int,
        min_cost: float,
    ) -> tuple[np.ndarray, np.ndarray, list[float]]:
        """The cut a_t of :meth:`_cut` over ``examples`` (all of them, or one shard's: the Ray backend).

        Args:
            examples, scores, aug_plans: per example, its (M_i,) scores s_t and loss-augmented plan.
            row: (n_i,) first point of each example (its block's first row plus its offset).
            n: number of examples the risk averages over (all training examples, also for a shard).
            min_cost: truncation of the link.

        Returns:
            (the cut's points (P,) ascending, its nonzero (P,) coefficients, per example its risk term).
        """
        idx, val, risks = [], [], []
        for i, (ex, plan) in enumerate(zip(examples, aug_plans, strict=True)):
            off = int(row[i])
            score = scores[i].double().cpu().numpy()
            costs = np.maximum(score, min_cost)
            scale = self._scale(ex)
            risks.append(scale * (ex.demo.dot(costs) - plan.value))
            v = plan.visitation
            if self._local_cuts:
                live_d = score[ex.demo.indices] > min_cost
                cp, lp = costs[v.indices], ex.loss[v.indices]
                live_p = (score[v.indices] > min_cost) & (
                    (cp <= self.loss_floor) | (cp - lp >= self.loss_floor)
                )
            else:
                live_d, live_p = 1.0, 1.0
            idx += [ex.demo.indices + off, v.indices + off]
            val += [ex.demo.weights * live_d * scale / n, -v.weights * live_p * scale / n]
        if not idx:
            return np.zeros(0, np.int64), np.zeros(0), risks
        points, inv = np.unique(np.concatenate(idx), return_inverse=True)
        coef = np.bincount(inv, weights=np.concatenate(val), minlength=len(points))
        keep = coef != 0
        return points[keep], coef[keep], risks

    def _point_features(self, model: CostFunction, points: np.ndarray) -> torch.Tensor:
        """Standardised features (n, d) at global point indices (n,)."""
        block = np.searchsorted(self._offset, points, side="right") - 1
        out = torch.empty(len(points), self._blocks[0].shape[1])
        for bi in np.unique(block):
            mask = block == bi
            rows = torch.from_numpy(points[mask] - self._offset[bi])
            out[torch.from_numpy(mask)] = model.standardizer(self._blocks[bi][rows].float()).cpu()
        return out

    # ------------------------------------------------------------------ one iteration
    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        self._prepare(model, data.examples)
        s0, lam, rho = model.init, self.l2, 1.0 / self._n
        # f_t at the points: the trainer's cached scores minus s_0, block by block.
        f = torch.zeros(self._n, dtype=torch.float64)
        for i, s in enumerate(data.scores):
            off = int(self._row[i])
            f[off : off + s.shape[0]] = s.double().cpu() - s0
        risk, _ = self._cut(data, f, model.min_cost)
        regularized = risk + 0.5 * lam * rho * float((f * f).sum())
        b = np.asarray(self._offsets_b)
        stats: dict[str, float] = {
            "bundle/risk": risk,
            "bundle/regularized": regularized,
            "bundle/cuts": len(b),
        }
        if self.prox > 0:
            stats.update(self._serious_step(model, regularized))
        if self.variant == "combination":
            term, more = self._combination(model, data, b, rho)
        else:
            term, more = self._function_values(model, data, b, lam, rho)
        stats.update(more)
        return IterationOutput(term, stats)

    def _combination(
        self, model: CostFunction, data: IterationInput, b: np.ndarray, rho: float
    ) -> tuple[Term, dict[str, float]]:
        imp = build_impulses(
            data.examples,
            [p.visitation for p in data.aug_plans],
            normalize=self.normalize,
            transform=model.standardizer,
        )
        stats: dict[str, float] = {"impulses": float(len(imp))}
        if len(imp) > 0:
            g, fit_loss = self.regressor.fit(imp, data.generator)
            g.requires_grad_(False)
            self._components = [*self._components, g]
            g_prev = self._g if self._g is not None else torch.zeros(0, self._n)
            self._g = torch.cat([g_prev, self._values(model, g)[None]])
            stats["fit/loss"] = fit_loss
        if not self._components or self._g is None:
            return self.combination_term(model, None, None, b), stats
        gd = self._g.double()
        p = np.stack([(gd[:, idx] @ val).numpy() for idx, val in self._cuts], axis=1)  # (K, T): P = G A^T
        k = rho * (gd @ gd.T).numpy()
        term, more = self.combination_term(model, p, k, b)
        return term, {**stats, **more}

    def shard_settings(self, block_rows: Any) -> dict[str, Any]:
        """Shards build their part of every cut (:class:`~learch_torch.core.learners.bundle_shards.ShardBundle`)
        and, for ``combination``, the impulses; the l2 of the settings is 0 (the bundle's ``l2`` is its lambda)."""
        return {
            "normalize": self.normalize,
            "l2": 0.0,
            "impulses": self.variant == "combination",
            "design": None,
            "bundle": bundle_settings(self, block_rows),
        }

    def sharded_step(self, model: CostFunction, ctx: ShardContext) -> IterationOutput:
        """The bundle's step from the shards' cut parts and new columns
        (:class:`ShardedBundleStep`)."""
        imp = ctx.impulses() if self.variant == "combination" else None
        step = ShardedBundleStep(self, ctx.num_points)
        return step.step(model, ctx.results, imp, ctx.generator, ctx.add_column, ctx.rows_of)

    def combination_term(
        self, model: CostFunction, p: np.ndarray | None, k: np.ndarray | None, b: np.ndarray
    ) -> tuple[Term, dict[str, float]]:
        """The hypothesis ``s_0 + sum_k gamma_k g_k`` over :attr:`_components` from the bundle's QP (with the
        proximal term around the centre when ``prox`` > 0), and the dual's statistics; with no approximator yet
        (``p`` None) the constant ``s_0``. Shared by the local step and the Ray backend, which sums ``p`` and
        ``k`` over its shards.

        Args:
            model: the current model (its standardiser's dimension and ``init`` s_0).
            p: (K, T) ``P = G A^T``, or None.
            k: (K, K) ``rho G G^T``, or None.
            b: (T,) cut offsets.
        """
        dim = model.standardizer.mean.shape[0]
        if p is None or k is None:
            return Term(LinearCombination.of(dim, bias=model.init), 1.0, 0.0), {}
        gamma, sol = combination_coefficients(
            p,
            k,
            b,
            self.l2,
            ridge=self.ridge,
            prox=self.prox,
            center=self._center_coefficients(len(self._components)),
            tol=self.gap_tol,
            max_iter=self.max_qp_iterations,
        )
        fn = LinearCombination.of(dim, bias=model.init, components=self._components, gamma=gamma)
        return Term(fn, 1.0, 0.0), _dual_stats(sol)

    def _serious_step(self, model: CostFunction, regularized: float) -> dict[str, float]:
        """Make the current iterate the centre when its regularised risk is the lowest so far (a serious step)."""
        current = model.terms[-1].fn if model.terms else None
        gamma = current.gamma.detach().cpu().double() if isinstance(current, LinearCombination) else None
        serious = self._center is None or regularized < self._center[0]
        if serious:
            self._center = (regularized, gamma if gamma is not None else torch.zeros(0, dtype=torch.float64))
        assert self._center is not None
        return {"bundle/center_regularized": self._center[0], "bundle/serious_step": float(serious)}

    def _center_coefficients(self, k: int) -> np.ndarray:
        """(K,) the centre's coefficients, padded with zeros for the approximators added since."""
        c = np.zeros(k)
        if self._center is not None:
            c[: len(self._center[1])] = self._center[1].numpy()
        return c

    def _function_values(
        self, model: CostFunction, data: IterationInput, b: np.ndarray, lam: float, rho: float
    ) -> tuple[Term, dict[str, float]]:
        support = np.unique(np.concatenate([idx.numpy() for idx, _ in self._cuts]))
        col = {int(p): j for j, p in enumerate(support)}
        a = np.zeros((len(self._cuts), len(support)))
        for t, (idx, val) in enumerate(self._cuts):
            a[t, [col[int(p)] for p in idx.numpy()]] = val.numpy()
        sol = solve_simplex_qp((a @ a.T) / rho, b, lam, tol=self.gap_tol, max_iter=self.max_qp_iterations)
        values = -(a.T @ sol.beta) / (lam * rho)  # f* on the support, 0 elsewhere (Eq. 4.26)
        n_bg = int(round(self.background * len(support)))
        bg = torch.randint(0, self._n, (n_bg,), generator=data.generator).numpy()
        bg = bg[~np.isin(bg, support)]
        points = np.concatenate([support, bg])
        targets = np.concatenate([values, np.zeros(len(bg))])
        scale = float(np.sqrt(np.mean(targets**2))) or 1.0
        data_set = ImpulseSet(
            features=self._point_features(model, points),
            targets=torch.from_numpy(targets / scale).float(),
            weights=torch.ones(len(points)),
            example=np.zeros(len(points), np.int64),
            element=points,
        )
        h, fit_loss = self.regressor.fit(data_set, data.generator)
        h.requires_grad_(False)
        fn = LinearCombination.of(
            model.standardizer.mean.shape[0], bias=model.init, components=[h], gamma=[scale]
        )
        stats = {"fit/loss": fit_loss, "bundle/value_scale": scale, "bundle/support": float(len(support))}
        stats.update(_dual_stats(sol))
        return Term(fn, 1.0, 0.0), stats


def _dual_stats(sol: DualSolution) -> dict[str, float]:
    return {
        "bundle/dual": sol.dual,
        "bundle/primal": sol.primal,
        "bundle/gap": sol.gap,
        "bundle/qp_iterations": float(sol.iterations),
        "bundle/active_cuts": float((sol.beta > 1e-9).sum()),
    }


def bundle_settings(learner: FunctionalBundle, block_rows: np.ndarray) -> dict[str, Any]:
    """What every worker needs of the driver's bundle: its cut settings, the global (B + 1,) first row of
    each training block, and the cuts so far (global points, for a resumed run or a replaced worker)."""
    return {
        "normalize": learner.normalize,
        "loss_floor": learner.loss_floor,
        "min_cost": learner.min_cost,
        "cuts": learner.cuts,
        "variant": learner.variant,
        "block_rows": np.asarray(block_rows, np.int64),
        "cut_points": [i.numpy().astype(np.int64) for i, _ in learner._cuts],
        "cut_values": [v.numpy().astype(np.float64) for _, v in learner._cuts],
    }


class ShardedBundleStep:
    """The driver's half of a bundle iteration on sharded examples (the local :meth:`FunctionalBundle.update`).

    Args:
        learner: the driver's bundle (its cuts, offsets b_t and approximators; checkpoints save its state).
        num_points: N, all training elements (rho = 1 / N).
    """

    def __init__(self, learner: FunctionalBundle, num_points: int) -> None:
        self.learner, self.num_points = learner, int(num_points)

    def cut(self, results: Sequence[Mapping[str, Any]], num_examples: int) -> dict[str, float]:
        """Add the iteration's cut from the shards' parts; returns the bundle's risk statistics."""
        learner, lam, rho = self.learner, self.learner.l2, 1.0 / self.num_points
        risks = np.zeros(num_examples)
        for r in results:
            risks[r["ids"]] = r["bundle"]["risks"]
        risk = float(np.mean(risks.tolist()))
        parts = [r["bundle"] for r in results]
        points = np.concatenate([p["points"] for p in parts]).astype(np.int64)
        coef = np.concatenate([p["coef"] for p in parts]).astype(np.float64)
        order = np.argsort(points, kind="stable")
        learner._cuts.append((torch.from_numpy(points[order]), torch.from_numpy(coef[order])))
        learner._offsets_b.append(risk - float(sum(p["dot"] for p in parts)))
        f2 = float(sum(p["f2"] for p in parts))
        return {
            "bundle/risk": risk,
            "bundle/regularized": risk + 0.5 * lam * rho * f2,
            "bundle/cuts": len(learner._offsets_b),
        }

    def step(
        self,
        model: CostFunction,
        results: Sequence[Mapping[str, Any]],
        impulses: ImpulseSet | None,
        generator: torch.Generator,
        add_column: Any,
        rows_of: Any = None,
    ) -> IterationOutput:
        """The bundle's step: cut, fit g to the impulses, the new column on the shards, the QP (``values``:
        the local learner's step, its points' features from the shards).

        Args:
            model: the driver's model.
            results: the shards' ``iterate`` answers (with their ``bundle`` parts).
            impulses: the gathered, standardised impulses (as the local learner builds them; ``combination``).
            generator: the run's generator (the regressor's randomness).
            add_column: ``add_column(fn) -> list of the shards' {"p", "k"}`` (the workers' new columns).
            rows_of: ``rows_of(points) -> (n, d) float32 tensor``, raw features at global points (``values``).
        """
        learner = self.learner
        if learner.variant != "combination":
            stats = self.cut(results, sum(len(r["ids"]) for r in results))
            rho = 1.0 / self.num_points
            driver = _PointsOnShards(learner, self.num_points, rows_of)
            data = IterationInput(0, cast(ExampleSet, None), (), (), generator)
            b = np.asarray(learner._offsets_b)
            term, more = FunctionalBundle._function_values(
                cast(FunctionalBundle, driver), model, data, b, learner.l2, rho
            )
            return IterationOutput(term, {**stats, **more})
        current = model.terms[-1].fn if model.terms else None
        learner._components = list(current.components) if isinstance(current, LinearCombination) else []
        stats: dict[str, float] = self.cut(results, sum(len(r["ids"]) for r in results))
        if learner.prox > 0:  # the proximal bundle: the centre moves on a serious step, as locally
            stats.update(learner._serious_step(model, stats["bundle/regularized"]))
        assert impulses is not None, "the combination variant fits the gathered impulses"
        stats["impulses"] = float(len(impulses))
        sums: Sequence[Mapping[str, Any]] = [r["bundle"] for r in results]
        if len(impulses) > 0:
            g, fit_loss = learner.regressor.fit(impulses, generator)
            g.requires_grad_(False)
            learner._components = [*learner._components, g]
            sums = add_column(g)
            stats["fit/loss"] = fit_loss
        b = np.asarray(learner._offsets_b)
        if not learner._components:
            term, more = learner.combination_term(model, None, None, b)
            return IterationOutput(term, {**stats, **more})
        rho = 1.0 / self.num_points
        kk, tt = len(learner._components), len(b)
        p = sum((np.asarray(s["p"]).reshape(kk, tt) for s in sums), np.zeros((kk, tt)))
        k = rho * sum((np.asarray(s["k"]).reshape(kk, kk) for s in sums), np.zeros((kk, kk)))
        term, more = learner.combination_term(model, p, k, b)
        return IterationOutput(term, {**stats, **more})


class _PointsOnShards:
    """The driver's bundle as the local ``values`` step sees it, with the training elements on the shards:
    every attribute is the learner's, except N (``_n``) and the features at given points, fetched raw from the
    shards and standardised here (:meth:`FunctionalBundle._point_features` does the same per block)."""

    def __init__(self, learner: FunctionalBundle, num_points: int, rows_of: Any) -> None:
        self._learner, self._n, self._rows_of = learner, int(num_points), rows_of

    def __getattr__(self, name: str) -> Any:
        return getattr(self._learner, name)

    def _point_features(self, model: CostFunction, points: np.ndarray) -> torch.Tensor:
        rows = self._rows_of(np.asarray(points, np.int64))
        return model.standardizer(rows.to(model.standardizer.mean.device).float()).cpu()
