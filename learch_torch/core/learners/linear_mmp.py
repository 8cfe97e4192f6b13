"""Linear maximum margin planning (thesis 5.3, with the subgradient methods of chapters 3 and 7).

Costs are linear in the standardised features plus a bias, ``c(x) = w . [x, 1]`` (float64), and ``w`` minimises
the regularised MMP risk (Eq. 5.7, with the per-example normalisation 1/B_i of Eq. 7.4):

    R(w) = 1/N sum_i (w^T F_i mu_i - min_mu (w^T F_i - l_i^T) mu) / B_i + lambda/2 ||w||^2,

whose subgradient is Eq. 5.8, ``1/N sum_i F_i (mu_i - mu*_i) / B_i + lambda w`` with mu*_i the loss-augmented
plan. The subgradient method (Eq. 5.9) steps ``w <- P[w - alpha_t g_t]``, where P is the approximate projection
onto cost positivity of Algorithm 10. Theory (chapter 3, Theorem 3.2.2 and 3.3) speaks of the *averaged*
iterate, which is what :class:`LinearMMP` hands to validation, checkpoints and prediction when ``average=true``.

Cost positivity: with ``positivity="augmented"`` (the default) the constraints are ``w . x_j >= floor + l_j``
for every training element j (l_j the largest loss any example puts on it), so the loss-augmented costs the
planner sees are positive without flooring, and the objective the method descends is exactly Eq. 5.7 (convex).
``positivity="cost"`` asks only ``w . x_j >= min_cost`` (then the loss-augmentation floor may bind), and
``"none"`` skips the projection (costs are then only truncated at ``min_cost``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.impulses import ImpulseSet, build_impulses
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings, ShardContext
from learch_torch.core.objective import MMPObjective
from learch_torch.core.regressors import LinearCombination
from learch_torch.core.step_sizes import SubgradientStep
from learch_torch.planning.elements import ElementPlan, plan_many

POSITIVITY = ("augmented", "cost", "none")
MODES = ("batch", "incremental")
PROJECTION_TOL = 1e-9  # a constraint counts as satisfied when violated by at most this
PROJECTION_WORKING_SET = 512  # rows Algorithm 10 searches between refreshes


@dataclass(frozen=True)
class ProjectionInfo:
    """What :func:`approximate_projection` did: plane projections taken, the largest violation left."""

    steps: int
    violation: float


def approximate_projection(
    w: torch.Tensor,
    features: torch.Tensor,
    min_costs: torch.Tensor,
    *,
    tol: float = PROJECTION_TOL,
    max_steps: int = 10000,
    working_set: int = PROJECTION_WORKING_SET,
) -> tuple[torch.Tensor, ProjectionInfo]:
    """Algorithm 10: approximate projection onto the cost-positivity constraints ``features @ w >= min_costs``.

    Repeatedly takes the most violated constraint i and projects w onto its plane,
    ``w <- w + (c_i - w . f_i) f_i / ||f_i||^2`` (Eq. 5.15). Every such step moves w closer to every feasible point
    (Theorem 5.3.1), which is the approximate-projection property of Eq. 3.10. For speed the most violated
    constraint is searched within a working set of the ``working_set`` most violated rows, refreshed from all rows
    whenever the working set is satisfied; each step is still a projection onto a violated constraint's plane, so
    the property holds unchanged.

    Args:
        w: (D,) float64 weights.
        features: (n, D) float64 constraint rows f_i (rows of zeros are ignored).
        min_costs: (n,) minimum costs c_i.
        tol: a constraint counts as satisfied when ``c_i - w . f_i <= tol``.
        max_steps: cap on plane projections (the loop converges, but possibly only asymptotically).
        working_set: rows searched between full refreshes.

    Returns:
        (projected w, :class:`ProjectionInfo`).
    """
    if features.ndim != 2 or features.shape[1] != w.shape[0] or min_costs.shape != features.shape[:1]:
        raise ValueError(
            f"projection shapes disagree: w {tuple(w.shape)}, features {tuple(features.shape)}, "
            f"min_costs {tuple(min_costs.shape)}"
        )
    f = features.double().cpu()  # a sequential algorithm: numpy on the CPU, the result on w's device
    c = min_costs.double().cpu()
    norms = (f * f).sum(1)
    live = norms > 0
    if not bool(live.all()):
        f, c, norms = f[live], c[live], norms[live]
    return projection_loop(
        w,
        lambda x, k: top_violations(f, c, norms, x, k, tol),
        tol=tol,
        max_steps=max_steps,
        working_set=working_set,
    )


Violations = tuple[float | None, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def top_violations(
    f: torch.Tensor, c: torch.Tensor, norms: torch.Tensor, x: np.ndarray, k: int, tol: float
) -> Violations:
    """The constraints ``f @ x >= c`` at x: (largest violation or None without rows, rows violated by more than
    ``tol``, and the values (k',), rows (k', D), minimum costs (k',) and squared norms (k',) of the k' = min(k,
    violated) most violated, most violated first). A shard of the rows answers for its own rows (Ray)."""
    v = c - f @ torch.from_numpy(x)
    if not v.numel():
        return None, 0, np.zeros(0), np.zeros((0, f.shape[1])), np.zeros(0), np.zeros(0)
    count = int((v > tol).sum())
    idx = torch.topk(v, min(k, count)).indices
    return float(v.max()), count, v[idx].numpy(), f[idx].numpy(), c[idx].numpy(), norms[idx].numpy()


def merge_violations(parts: Sequence[Violations], k: int) -> Violations:
    """One :data:`Violations` answer from those of disjoint row sets (the k most violated of their union)."""
    vmaxes = [p[0] for p in parts if p[0] is not None]
    count = sum(p[1] for p in parts)
    vals = np.concatenate([p[2] for p in parts])
    order = torch.topk(torch.from_numpy(vals), min(k, len(vals))).indices.numpy()
    return (
        max(vmaxes) if vmaxes else None,
        count,
        vals[order],
        np.concatenate([p[3] for p in parts])[order],
        np.concatenate([p[4] for p in parts])[order],
        np.concatenate([p[5] for p in parts])[order],
    )


def projection_loop(
    w: torch.Tensor,
    violations: Callable[[np.ndarray, int], Violations],
    *,
    tol: float = PROJECTION_TOL,
    max_steps: int = 10000,
    working_set: int = PROJECTION_WORKING_SET,
) -> tuple[torch.Tensor, ProjectionInfo]:
    """Algorithm 10's loop (see :func:`approximate_projection`) over any source of the most violated
    constraints: ``violations(x, working_set)`` (:func:`top_violations`, or the merged answers of the shards)."""
    x = w.detach().double().cpu().numpy().copy()
    steps = 0
    while True:
        vmax_or_none, _, _, fs, cs, ns = violations(x, working_set)
        vmax = 0.0 if vmax_or_none is None else vmax_or_none
        if vmax <= tol or steps >= max_steps:
            return torch.from_numpy(x).to(w.device), ProjectionInfo(steps, max(vmax, 0.0))
        while steps < max_steps:
            vs = cs - fs @ x
            j = int(np.argmax(vs))
            if vs[j] <= tol:
                break
            x += (vs[j] / ns[j]) * fs[j]
            steps += 1


class LinearDesign:
    """The training examples as a linear cost model sees them.

    Per feature block b of the example set the float64 design matrix ``X_b = [standardised F_b, 1, extra
    columns]`` (M_b, D), on the features' device, and the per-row minimum costs of the positivity constraints.
    Example i's elements are rows ``offsets[i] + j`` of its block's design. Extra columns are MmpBoost's learned
    features.

    Args:
        standardizer: the model's feature standardisation.
        examples: training examples.
        loss_floor: minimum of the loss-augmented costs.
        positivity: ``augmented``, ``cost`` or ``none`` (see the module docstring).
        min_cost: minimum cost (truncation of the linear link; the bound for ``positivity="cost"``).
    """

    def __init__(
        self,
        standardizer: Standardizer,
        examples: ExampleSet | Sequence[Example],
        *,
        loss_floor: float,
        positivity: str = "augmented",
        min_cost: float = 1e-3,
    ) -> None:
        if positivity not in POSITIVITY:
            raise ValueError(f"learner.positivity must be one of {POSITIVITY}, got {positivity!r}")
        self.examples = ExampleSet.of(examples)
        self.loss_floor, self.min_cost, self.positivity = float(loss_floor), float(min_cost), positivity
        self.device = self.examples.device
        self.block_features = self.examples.blocks  # the raw (M_b, d) feature tensor of each block
        self.designs: list[torch.Tensor] = []
        for block in self.block_features:
            x = standardizer(block.float()).double()
            self.designs.append(
                torch.cat([x, torch.ones(x.shape[0], 1, dtype=x.dtype, device=x.device)], dim=1)
            )
        self.base_dim = self.designs[0].shape[1] - 1  # d; column d is the bias
        if positivity == "augmented":
            self.min_costs = [
                torch.from_numpy(self.loss_floor + m).to(self.device) for m in self.examples.max_loss()
            ]
        elif positivity == "cost":
            self.min_costs = [
                torch.full((x.shape[0],), self.min_cost, dtype=torch.float64, device=self.device)
                for x in self.designs
            ]
        else:
            self.min_costs = []
        self._stacked: tuple[torch.Tensor, torch.Tensor] | None = None

    def matches(self, examples: Sequence[Example]) -> bool:
        """Whether ``examples`` are the examples this design was built on."""
        return len(examples) == len(self.examples) and all(
            a is b for a, b in zip(examples, self.examples, strict=True)
        )

    @property
    def num_examples(self) -> int:
        """N: the training examples."""
        return len(self.examples)

    @property
    def block_of(self) -> np.ndarray:
        """(N,) the block (index into ``designs``) of each example."""
        return self.examples.block_of

    @property
    def dim(self) -> int:
        """D: columns of the design (features, bias, extra columns)."""
        return int(self.designs[0].shape[1])

    def example_design(self, i: int, elements: np.ndarray) -> torch.Tensor:
        """(K, D) design rows of example i's ``elements``."""
        rows = torch.as_tensor(self.examples.offsets[i] + elements, device=self.device)
        return self.designs[int(self.examples.block_of[i])][rows]

    def add_column(self, columns: Sequence[torch.Tensor]) -> None:
        """Append one extra column: per block (M_b,) values."""
        self.designs = [
            torch.cat([x, col.detach().double().to(x.device).reshape(-1, 1)], dim=1)
            for x, col in zip(self.designs, columns, strict=True)
        ]
        self._stacked = None

    def add_learned(self, model: CostFunction, fn: torch.nn.Module) -> None:
        """Append the column of a learned feature: ``fn``'s values (through the model's standardisation)."""
        self.add_column([model.evaluate(fn, b) for b in self.block_features])

    def visit_terms(
        self, plans: Sequence[ElementPlan], normalize: str
    ) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Per example i, scaled by 1/B_i (``path_length``) or 1: ``(X_d^T w_d - X_p^T w_p, X_d^T diag(w_d) X_d
        + X_p^T diag(w_p) X_p)`` of its demonstration d and its plan p, (D,) and (D, D) (Theorem 6.4.1)."""
        out = []
        for i, plan in enumerate(plans):
            ex = self.examples[i]
            scale = 1.0 / ex.demo.total if normalize == "path_length" else 1.0
            xd, wd = (
                self.example_design(i, ex.demo.indices),
                torch.from_numpy(ex.demo.weights).to(self.device),
            )
            xp = self.example_design(i, plan.visitation.indices)
            wp = torch.from_numpy(plan.visitation.weights).to(self.device)
            out.append(
                (
                    scale * (xd.T @ wd - xp.T @ wp),
                    scale * (xd.T @ (wd[:, None] * xd) + xp.T @ (wp[:, None] * xp)),
                )
            )
        return out

    def impulses(
        self, plans: Sequence[ElementPlan], normalize: str, transform: Callable[[torch.Tensor], torch.Tensor]
    ) -> ImpulseSet:
        """The impulses of Eq. 6.2 of every example under ``plans`` (their features through ``transform``)."""
        return build_impulses(
            self.examples, [p.visitation for p in plans], normalize=normalize, transform=transform
        )

    def initial_weights(self, bias: float) -> torch.Tensor:
        """(D,) weights of the uniform cost ``bias``."""
        w = torch.zeros(self.dim, dtype=torch.float64, device=self.device)
        w[self.base_dim] = bias
        return w

    def example_costs(self, w: torch.Tensor) -> list[np.ndarray]:
        """Per example (M_i,) costs ``max(X w, min_cost)`` (the linear link), each block computed once."""
        return self.examples.split([(x @ w).clamp_min(self.min_cost).cpu().numpy() for x in self.designs])

    def aug_plans(
        self, w: torch.Tensor, which: Sequence[int] | None = None, objective: MMPObjective | None = None
    ) -> list[ElementPlan]:
        """Loss-augmented optimal plans of the examples ``which`` (default all) under ``w``."""
        which = range(len(self.examples)) if which is None else which
        objective = objective or MMPObjective(self.loss_floor)
        costs = self.example_costs(w)
        exs = [self.examples[i] for i in which]
        aug = [objective.augment(costs[i], ex.loss) for i, ex in zip(which, exs, strict=True)]
        return plan_many([ex.planner for ex in exs], aug)

    def risk_terms(
        self, w: torch.Tensor, plans: Sequence[ElementPlan], which: Sequence[int], normalize: str
    ) -> tuple[np.ndarray, torch.Tensor]:
        """Per example ``(mu_i . c - min aug cost) / B_i`` and the stacked subgradients (n, D) of those terms,
        ``F_i (mu_i - mu*_i) / B_i`` (Eq. 5.8 without the mean and the regulariser)."""
        if normalize not in ("none", "path_length"):
            raise ValueError(f"linear MMP normalize must be 'none' or 'path_length', got {normalize!r}")
        costs = self.example_costs(w)
        risks, grads = [], []
        for i, plan in zip(which, plans, strict=True):
            ex = self.examples[i]
            scale = 1.0 / ex.demo.total if normalize == "path_length" else 1.0
            risks.append(scale * (ex.demo.dot(costs[i]) - plan.value))
            v = plan.visitation
            g = self.example_design(i, ex.demo.indices).T @ torch.from_numpy(ex.demo.weights).to(
                self.device
            ) - self.example_design(i, v.indices).T @ torch.from_numpy(v.weights).to(self.device)
            grads.append(scale * g)
        return np.asarray(risks), torch.stack(grads)

    def risk_and_subgradient(
        self, w: torch.Tensor, l2: float, normalize: str, plans: Sequence[ElementPlan] | None = None
    ) -> tuple[float, torch.Tensor]:
        """R(w) of Eq. 5.7 (with 1/B_i when ``normalize="path_length"``) and its subgradient, Eq. 5.8."""
        which = list(range(self.num_examples))
        plans = self.aug_plans(w) if plans is None else plans
        risks, grads = self.risk_terms(w, plans, which, normalize)
        return float(risks.mean() + 0.5 * l2 * float(w @ w)), grads.mean(0) + l2 * w

    def stacked(self) -> tuple[torch.Tensor, torch.Tensor]:
        """All constraint rows (n, D) and their minimum costs (n,)."""
        if self._stacked is None:
            self._stacked = (torch.cat(self.designs), torch.cat(self.min_costs))
        return self._stacked

    def project(self, w: torch.Tensor, max_steps: int) -> tuple[torch.Tensor, ProjectionInfo]:
        """Algorithm 10 over every training element (identity when ``positivity="none"``)."""
        if self.positivity == "none":
            return w, ProjectionInfo(0, 0.0)
        x, c = self.stacked()
        return approximate_projection(w, x, c, max_steps=max_steps)

    def term(self, w: torch.Tensor, components: Sequence[torch.nn.Module] = ()) -> Term:
        """The cost-function term ``bias + w . x + sum_k w_k h_k(x)`` replacing the previous one (decay 0)."""
        d = self.base_dim
        fn = LinearCombination.of(d, w=w[:d], bias=w[d], components=components, gamma=w[d + 1 :])
        return Term(fn, 1.0, 0.0)


def _check_common(learner: Any) -> None:
    _ = learner.objective  # validates loss_floor, normalize, l2 and objective_kind
    if not learner.min_cost > 0:
        raise ValueError(f"learner.min_cost must be > 0, got {learner.min_cost!r}")
    if learner.positivity not in POSITIVITY:
        raise ValueError(f"learner.positivity must be one of {POSITIVITY}, got {learner.positivity!r}")
    if learner.normalize not in ("none", "path_length"):
        raise ValueError(f"learner.normalize must be 'none' or 'path_length', got {learner.normalize!r}")
    if not isinstance(learner.projection_steps, int) or learner.projection_steps < 1:
        raise ValueError(
            f"learner.projection_steps must be a positive integer, got {learner.projection_steps!r}"
        )
    if learner.step_size.schedule == "inverse_lambda" and not learner.l2 > 0:
        raise ValueError("step_size.schedule=inverse_lambda (1/(lambda t)) needs learner.l2 > 0")


def design_shard_settings(
    learner: ObjectiveSettings, positivity: str, min_cost: float, *, columns: bool
) -> dict[str, Any]:
    """The :meth:`~learch_torch.core.learners.base.ShardedLearner.shard_settings` of a learner whose shards
    answer a :class:`LinearDesign`'s questions (with one column per learned feature when ``columns``)."""
    design = {
        "loss_floor": learner.loss_floor,
        "positivity": positivity,
        "min_cost": min_cost,
        "columns": columns,
    }
    return {
        "normalize": learner.normalize,
        "l2": learner.l2,
        "impulses": False,
        "design": design,
        "bundle": None,
    }


@dataclass
class LinearMMP(ObjectiveSettings):
    """Linear MMP by the subgradient method (5.3): batch or incremental, with the averaged iterate.

    ``mode="batch"``: one step per iteration along the full subgradient (Eq. 5.8). ``mode="incremental"``: one
    step per example (Eq. 5.9 with one example's term and the regulariser), all examples once per iteration in a
    seeded random order. After every step w is projected by Algorithm 10. With ``average=true`` the cost function
    the trainer validates, checkpoints and predicts with is the average of all iterates so far, while the steps
    continue from the last iterate (kept in the learner's state, so resumed runs equal uninterrupted ones).

    Args:
        step_size: :class:`SubgradientStep` (constant, r/sqrt(t), alpha0/t or 1/(lambda t)); t counts steps.
        l2: lambda of Eq. 5.7.
        mode: ``batch`` or ``incremental``.
        average: hand out the averaged iterate (else the last one).
        positivity: constraints of the projection, ``augmented`` | ``cost`` | ``none``.
        loss_floor: minimum of the loss-augmented costs.
        normalize: ``path_length`` (1/B_i with B_i the demonstration's length, Eq. 7.4) or ``none``.
        min_cost: truncation of the linear link (costs on maps the constraints never saw).
        projection_steps: cap on Algorithm 10's plane projections per call.
        regressor: accepted for the command line's uniform wiring; linear MMP fits no regressor.
    """

    step_size: SubgradientStep = field(default_factory=SubgradientStep)
    l2: float = 1e-3
    mode: str = "batch"
    average: bool = True
    positivity: str = "augmented"
    min_cost: float = 1e-3
    projection_steps: int = 10000
    regressor: Any = None

    def __post_init__(self) -> None:
        _check_common(self)
        if self.mode not in MODES:
            raise ValueError(f"learner.mode must be one of {MODES}, got {self.mode!r}")
        self._design: LinearDesign | None = None
        self._w: torch.Tensor | None = None
        self._avg_sum: torch.Tensor | None = None
        self._avg_n = 0
        self._steps = 0
        self._model_is_iterate = False  # does the trainer's model equal the current iterate (plans reusable)?

    def init_model(self, standardizer: Standardizer) -> CostFunction:
        return CostFunction(standardizer, link="linear", init=1.0, min_cost=self.min_cost)

    # ------------------------------------------------------------------ state (resume)
    def state_dict(self) -> dict[str, Any]:
        return {
            "w": None if self._w is None else self._w.clone(),
            "avg_sum": None if self._avg_sum is None else self._avg_sum.clone(),
            "avg_n": self._avg_n,
            "steps": self._steps,
            "model_is_iterate": self._model_is_iterate,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._w = state.get("w")
        self._avg_sum = state.get("avg_sum")
        self._avg_n = int(state.get("avg_n", 0))
        self._steps = int(state.get("steps", 0))
        self._model_is_iterate = bool(state.get("model_is_iterate", False))

    # ------------------------------------------------------------------ one iteration
    def _prepare(self, model: CostFunction, examples: ExampleSet) -> LinearDesign:
        if self._design is None or not self._design.matches(examples):
            self._design = LinearDesign(
                model.standardizer,
                examples,
                loss_floor=self.loss_floor,
                positivity=self.positivity,
                min_cost=self.min_cost,
            )
        return self._design

    def _start(self, model: CostFunction, design: LinearDesign) -> None:
        """The first iterate: the initial weights projected onto the constraints."""
        if self._w is None:
            w0 = design.initial_weights(model.init)
            w, _ = design.project(w0, self.projection_steps)
            self._w = w
            self._model_is_iterate = bool(torch.equal(w, w0))

    def _record(self, w: torch.Tensor) -> None:
        self._avg_sum = w.clone() if self._avg_sum is None else self._avg_sum + w
        self._avg_n += 1

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        return self.step(model, self._prepare(model, data.examples), data)

    def shard_settings(self, block_rows: Any) -> dict[str, Any]:
        """Shards answer the linear design's questions under this learner's positivity constraints."""
        return design_shard_settings(self, self.positivity, self.min_cost, columns=False)

    def sharded_step(self, model: CostFunction, ctx: ShardContext) -> IterationOutput:
        """:meth:`step` on the shards' design."""
        return self.step(model, ctx.design, ctx.data)

    def step(self, model: CostFunction, design: LinearDesign, data: IterationInput) -> IterationOutput:
        """One iteration on ``design`` (the local :class:`LinearDesign`, or the Ray backend's sharded one);
        ``data.aug_plans`` are the trainer's plans under the model, used when the model is the iterate."""
        self._start(model, design)
        w = self._w if self._w is not None else design.initial_weights(model.init)
        steps0, proj_steps, violation = self._steps, 0, 0.0
        if self.mode == "batch":
            plans = data.aug_plans if self._model_is_iterate else design.aug_plans(w)
            risk, grad = design.risk_and_subgradient(w, self.l2, self.normalize, plans)
            self._steps += 1
            alpha = self.step_size(self._steps, self.l2)
            w, info = design.project(w - alpha * grad, self.projection_steps)
            proj_steps, violation = info.steps, info.violation
            self._record(w)
            grad_norm = float(grad.norm())
        else:
            order = torch.randperm(design.num_examples, generator=data.generator).tolist()
            risks, norms = [], []
            for i in order:
                plan = design.aug_plans(w, [i])
                r, g = design.risk_terms(w, plan, [i], self.normalize)
                g = g[0] + self.l2 * w
                risks.append(float(r[0]))
                norms.append(float(g.norm()))
                self._steps += 1
                alpha = self.step_size(self._steps, self.l2)
                w, info = design.project(w - alpha * g, self.projection_steps)
                proj_steps, violation = proj_steps + info.steps, max(violation, info.violation)
                self._record(w)
            risk = float(np.mean(risks) + 0.5 * self.l2 * float(self._w @ self._w))
            grad_norm = float(np.mean(norms))
        self._w = w
        out = self._avg_sum / self._avg_n if self.average else w
        self._model_is_iterate = not self.average
        stats = {
            "mmp/risk_iterate": risk,
            "mmp/grad_norm": grad_norm,
            "mmp/projection_steps": float(proj_steps),
            "mmp/violation": violation,
            "mmp/steps": float(self._steps - steps0),
            "step_size": alpha,
        }
        return IterationOutput(design.term(out), stats)
