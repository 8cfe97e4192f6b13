"""Parametric deep cost learners: one convolutional network trained by plain gradient descent (Adam).

Where functional-gradient LEARCH appends a new fitted ensemble every iteration, these learners keep *one*
network and update its weights: each iteration takes ``steps`` Adam steps, each on fresh plans of the current
network, and hands the trainer a copy of the network as a *replacing* term (``decay = 0``: the score caches
re-evaluate it on every map). The three differ only in the per-cell gradient ``g = dL/dc`` of their loss with
respect to the costs, which is then back-propagated through ``c = link(s)`` and the network ``s = f_theta(x)``:

- :class:`MaxEntDeep` (maximum-entropy deep IRL, Wulfmeier et al. 2016): the NLL of each demonstration under
  the soft (MaxEnt) planner, Eq. 9.3, ``L_i = (mu_i . c - V_T(c)) / T``, whose gradient is the demonstrated
  minus the expected visitation, ``(mu_i - E[mu]) / T``.
- :class:`DirectMMP`: the MMP objective of Eq. 6.1, ``mu_i . c - min_mu (c - l_i) . mu``, whose subgradient
  is ``mu_i - mu*_i`` (the loss-augmented A* plan).
- :class:`Blackbox` (Vlastelica et al. 2020): the Hamming loss of the planned path against the demonstration;
  the planner is differentiated as a black box, ``dL/dc = (v(c') - v(c)) / lambda`` with ``v`` the A*
  visitation and ``c' = c + lambda dL/dv`` the perturbed costs.

Every loss is the objective's per-example ``scale`` (1/B_i for ``normalize=path_length``) times the term,
averaged over the examples. The network's architecture is the configured ``regressor=cnn``'s (width, depth,
receptive field, activation, tile), as one member: the same network functional-gradient LEARCH fits k of.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar, cast

import numpy as np
import torch

from learch_torch.core.conv import CNNRegressor, ConvEnsemble, block_map, pad_grid
from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.evaluation import loss_augmented, plan_examples
from learch_torch.core.example import ExampleSet
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings
from learch_torch.core.regressors import function_from_state, function_state
from learch_torch.planning.elements import ElementPlan, GridPathPlanner, plan_many
from learch_torch.planning.soft_elements import SoftGridPlanner, SoftPlanDivergedError, floor_bound

__all__ = ["Blackbox", "DirectMMP", "MaxEntDeep", "OneNetwork", "ParametricLearner", "soft_planner"]

MIN_COST_MARGIN = 1.25
"""``min_cost: null`` of maximum-entropy deep IRL is this times the existence bound ``floor_bound() * T``."""


N = TypeVar("N", bound=torch.nn.Module)


class OneNetwork(Generic[N]):
    """The state of a learner that trains one network by Adam (these learners and behavioural cloning): the
    network, its optimiser, frozen snapshots for the model's term, and exact resume (the network and Adam's
    moments are the learner's ``state_dict``)."""

    name: str
    lr: float
    weight_decay: float
    net: N | None
    opt: torch.optim.Adam | None

    def _start(self, net: N) -> None:
        self.net = net.requires_grad_(True)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=self.lr, weight_decay=self.weight_decay)

    def _snapshot(self) -> N:
        assert self.net is not None
        return copy.deepcopy(self.net).requires_grad_(False)

    def state_dict(self) -> dict[str, Any]:
        """The network and Adam's moments (exact resume)."""
        assert self.net is not None and self.opt is not None
        return {"net": function_state(self.net), "adam": self.opt.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if "net" not in state:
            raise ValueError(f"learner={self.name}: the checkpoint holds no network state; start a new run")
        self._start(cast(N, function_from_state(state["net"])))
        assert self.opt is not None
        self.opt.load_state_dict(state["adam"])

    def to_device(self, device: torch.device) -> None:
        """Move the network (and Adam's moments) to the features' device."""
        assert self.net is not None and self.opt is not None
        if next(self.net.parameters()).device != device:
            adam = self.opt.state_dict()
            self._start(self.net.to(device))
            self.opt.load_state_dict(adam)  # Adam casts its moments to the parameters' device


@dataclass
class ParametricLearner(OneNetwork[ConvEnsemble], ObjectiveSettings):
    """One network, Adam on the loss of :meth:`cell_gradients`; see the module docstring.

    Args:
        regressor: a :class:`~learch_torch.core.conv.CNNRegressor` (``regressor=cnn``): the architecture of the
            one network (its ``members``, ``steps``, ``lr``, ``max_samples`` and ``weight_decay`` are unused).
        lr: Adam learning rate.
        steps: Adam steps per training iteration, each on plans of the current network.
        weight_decay: Adam's L2 on the weights.
        min_cost: costs are ``min_cost + exp(s)`` (0: ``exp(s)``, the link of exponentiated LEARCH).
        loss_floor, normalize, objective_kind: the objective (:class:`ObjectiveSettings`; ``l2`` is unused, use
            ``weight_decay``).
    """

    regressor: Any = field(default_factory=CNNRegressor)
    lr: float = 0.01
    steps: int = 10
    weight_decay: float = 0.0
    min_cost: float | None = 0.0

    name = "parametric"

    def __post_init__(self) -> None:
        _ = self.objective  # validates loss_floor, normalize and objective_kind
        if not isinstance(self.regressor, CNNRegressor):
            raise ValueError(
                f"learner={self.name} trains one convolutional network: add regressor=cnn "
                f"(got {type(self.regressor).__name__})"
            )
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise ValueError(f"learner.steps must be a positive integer, got {self.steps!r}")
        if not (isinstance(self.lr, (int, float)) and self.lr > 0):
            raise ValueError(f"learner.lr must be > 0, got {self.lr!r}")
        if not (isinstance(self.weight_decay, (int, float)) and self.weight_decay >= 0):
            raise ValueError(f"learner.weight_decay must be >= 0, got {self.weight_decay!r}")
        m = self.cost_floor
        if not (math.isfinite(m) and m >= 0):
            raise ValueError(f"learner.min_cost must be >= 0 or null, got {self.min_cost!r}")
        self.net: ConvEnsemble | None = None
        self.opt: torch.optim.Adam | None = None

    @property
    def cost_floor(self) -> float:
        """The smallest cost of the model (``min_cost``)."""
        return float(self.min_cost or 0.0)

    # ------------------------------------------------------------------ the trainer's side
    def init_model(self, standardizer: Standardizer) -> CostFunction:
        m = self.cost_floor
        return CostFunction(standardizer, link="exp_floor" if m > 0 else "exp", min_cost=m if m > 0 else 1e-3)

    def setup(self, model: CostFunction, train: ExampleSet, generator: torch.Generator) -> None:
        """A new run: the network from ``generator`` (its output layer zero, so every initial cost is
        ``link(0)`` as for the other learners), appended to the model as its one term."""
        if not len(train) or any(s is None for s in train.shapes):
            raise ValueError(
                f"learner={self.name} needs features on an image grid (examples with a grid shape, e.g. "
                "task=navigation)"
            )
        r = self.regressor
        net = ConvEnsemble(train.dim, 1, r.width, r.depth, r.receptive_field, r.activation, r.tile)
        net.reset(generator)
        with torch.no_grad():
            net.weights[-1].zero_()
        self._start(net.to(model.device))
        model.append(self._snapshot(), 1.0, 0.0)

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        """``steps`` Adam steps on the loss, each on the plans of the current network; the new network as a
        replacing term."""
        assert self.net is not None and self.opt is not None
        ex = data.examples
        self.to_device(ex.device)
        dtype = self.net.weights[0].dtype
        maps = [
            block_map(model.standardizer(b.to(ex.device, torch.float32)).to(dtype), s)
            for b, s in zip(ex.blocks, ex.shapes, strict=True)
        ]
        scores: Sequence[torch.Tensor] = data.scores
        losses, gnorms = [], []
        for k in range(self.steps):
            if k > 0:
                with torch.no_grad():
                    scores = ex.split([self.net.evaluate_map(x).double() for x in maps])
            costs = [model.costs_from_score(s).cpu().numpy() for s in scores]
            loss, grads = self.cell_gradients(ex, costs, data.aug_plans if k == 0 else None)
            # d link(s) / d s = exp(s) = c - min_cost for both exponential links
            dlds = [torch.from_numpy(g * (c - self.cost_floor)) for g, c in zip(grads, costs, strict=True)]
            self.opt.zero_grad(set_to_none=True)
            backprop(self.net, maps, ex, dlds)
            gnorms.append(grad_norm(self.net))
            self.opt.step()
            losses.append(loss)
        stats = {
            f"fit/{self.loss_name}": losses[0],
            f"fit/{self.loss_name}_last": losses[-1],
            "fit/grad_norm": gnorms[0],
            "step_size": float(self.lr),
        }
        return IterationOutput(Term(self._snapshot(), 1.0, 0.0), stats)

    # ------------------------------------------------------------------ the loss
    loss_name = "loss"

    def cell_gradients(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], aug_plans: Sequence[ElementPlan] | None
    ) -> tuple[float, list[np.ndarray]]:
        """The loss (mean over examples of ``scale_i L_i``) and per example its (M_i,) gradient dL/dc.

        Args:
            examples: the training examples.
            costs: per example (M_i,) float64 current costs.
            aug_plans: the trainer's loss-augmented plans of these costs, or None (plan anew).
        """
        raise NotImplementedError

    def weights(self, examples: ExampleSet) -> np.ndarray:
        """(N,) ``scale_i / N``: each example's weight in the mean loss."""
        obj = self.objective
        return np.array([obj.scale(e.demo) for e in examples]) / max(len(examples), 1)


def grad_norm(net: torch.nn.Module) -> float:
    """The Euclidean norm of the parameters' gradients (0 where none)."""
    sq = [float((p.grad.double() ** 2).sum()) for p in net.parameters() if p.grad is not None]
    return math.sqrt(sum(sq))


def backprop(
    net: ConvEnsemble, maps: Sequence[torch.Tensor], examples: ExampleSet, grads: Sequence[torch.Tensor]
) -> None:
    """Accumulate ``d/dtheta sum_cells g . f_theta(x)`` into the network's ``.grad``, map by map and tile by tile
    (memory: one tile's activations and their gradients, whatever the map size); tiles without gradient are
    skipped.

    Args:
        net: the network (one member).
        maps: per block its (C, H, W) standardised map.
        examples: the examples (their blocks and offsets).
        grads: per example (M_i,) float64 dL/ds (summed where examples share a block).
    """
    per_block = [torch.zeros(b.shape[0], dtype=torch.float64) for b in examples.blocks]
    for g, b, o in zip(grads, examples.block_of, examples.offsets, strict=True):
        per_block[int(b)][int(o) : int(o) + g.shape[0]] += g.to(torch.float64)
    r, t = net.receptive_field, net.tile
    for x, g in zip(maps, per_block, strict=True):
        _, h, w = x.shape
        gm = g.reshape(h, w).to(x.device, x.dtype)
        xp = pad_grid(x, r).unsqueeze(0)
        for r0 in range(0, h, t):
            r1 = min(h, r0 + t)
            for c0 in range(0, w, t):
                c1 = min(w, c0 + t)
                gt = gm[r0:r1, c0:c1]
                if not bool(gt.any()):
                    continue
                out = net._map_net(xp[:, :, r0 : r1 + r - 1, c0 : c1 + r - 1])[0].mean(dim=0)
                (out * gt).sum().backward()


def soft_planner(planner: Any, temperature: float, solver: str = "linear") -> SoftGridPlanner:
    """The MaxEnt twin of a grid path planner: the same grid, start, goal and connectivity at temperature T.

    Raises:
        ValueError: the planner plans no grid path (one line).
    """
    if isinstance(planner, SoftGridPlanner):
        return planner
    if not isinstance(planner, GridPathPlanner):
        raise ValueError(
            f"learner=maxent_deep plans soft paths on grids; this task's examples plan with "
            f"{type(planner).__name__}: use a task of grid paths (task=navigation)"
        )
    return SoftGridPlanner(
        planner.shape,
        planner.start,
        planner.goal,
        temperature,
        planner.connectivity,
        most_likely_path=False,
        solver=solver,
    )


@dataclass
class MaxEntDeep(ParametricLearner):
    """Maximum-entropy deep IRL (Wulfmeier et al. 2016): the network's cost map, the soft planner's expected
    visitation, gradient ``(mu_i - E[mu]) / T`` of the NLL ``(mu_i . c - V_T(c)) / T`` (Eq. 9.3).

    Args:
        temperature: T of the MaxEnt path distribution ``P(xi) ∝ exp(-c(xi) / T)``.
        min_cost: the smallest cost; null: ``1.25 floor_bound() T`` (1.25 x 1.78 T on 8-connected grids), with
            which the soft value exists for every network (the soft planner cannot diverge). Below the bound a
            divergence stops the run with a one-line error.
        solver: the soft planner's solver (``linear`` | ``log``).
        (the rest as :class:`ParametricLearner`)
    """

    temperature: float = 0.25
    min_cost: float | None = None
    solver: str = "linear"

    name = "maxent_deep"
    loss_name = "nll"

    def __post_init__(self) -> None:
        if not (
            isinstance(self.temperature, (int, float))
            and math.isfinite(self.temperature)
            and self.temperature > 0
        ):
            raise ValueError(f"learner.temperature must be > 0, got {self.temperature!r}")
        super().__post_init__()
        self._soft: dict[int, SoftGridPlanner] = {}

    @property
    def cost_floor(self) -> float:
        if self.min_cost is None:
            return MIN_COST_MARGIN * floor_bound(8) * float(self.temperature)
        return float(self.min_cost)

    def soft_plans(self, examples: ExampleSet, costs: Sequence[np.ndarray]) -> list[ElementPlan]:
        """The soft planner's value and expected visitation of every example (a divergence: one-line error)."""
        planners = [soft_planner(e.planner, self.temperature, self.solver) for e in examples]
        try:
            return plan_many(planners, costs)
        except SoftPlanDivergedError as exc:
            raise ValueError(
                f"learner=maxent_deep: {exc} (learner.min_cost={self.min_cost}; min_cost >= "
                f"{floor_bound(8) * self.temperature:.4g}, or null, rules this out)"
            ) from None

    def cell_gradients(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], aug_plans: Sequence[ElementPlan] | None
    ) -> tuple[float, list[np.ndarray]]:
        plans = self.soft_plans(examples, costs)
        w, t = self.weights(examples), float(self.temperature)
        loss = sum(
            wi * (e.demo.dot(c) - p.value) / t for wi, e, c, p in zip(w, examples, costs, plans, strict=True)
        )
        grads = [
            wi * (e.demo.dense(len(c)) - p.visitation.dense(len(c))) / t
            for wi, e, c, p in zip(w, examples, costs, plans, strict=True)
        ]
        return float(loss), grads


@dataclass
class DirectMMP(ParametricLearner):
    """The network trained end to end by the MMP subgradient (Eq. 6.1): ``mu_i - mu*_i`` with mu*_i the
    loss-augmented A* plan, back-propagated (no ensemble, no functional gradient)."""

    name = "direct_mmp"
    loss_name = "mmp"

    def cell_gradients(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], aug_plans: Sequence[ElementPlan] | None
    ) -> tuple[float, list[np.ndarray]]:
        if aug_plans is None:
            aug_plans, _ = loss_augmented(examples, costs, self.objective)
        w = self.weights(examples)
        loss = sum(
            wi * (e.demo.dot(c) - p.value) for wi, e, c, p in zip(w, examples, costs, aug_plans, strict=True)
        )
        grads = [
            wi * (e.demo.dense(len(c)) - p.visitation.dense(len(c)))
            for wi, e, c, p in zip(w, examples, costs, aug_plans, strict=True)
        ]
        return float(loss), grads


@dataclass
class Blackbox(ParametricLearner):
    """Differentiation of the A* planner as a black box (Vlastelica et al. 2020).

    The loss of example i is the Hamming loss of the planned path against the demonstration, extended linearly
    to the planner's output, the visitation v (what A* minimises ``c . v`` over):
    ``L_i(v) = (1 - 2 y*_i) . v + |y*_i|`` with ``y*_i`` the demonstrated cells' indicator (for unit cell
    weights, the number of cells in one path and not the other). Its gradient ``dL/dv = 1 - 2 y*`` perturbs the
    costs, ``c' = max(c + lambda (1 - 2 y*), loss_floor)``, a second A* plan gives ``v' = v(c')``, and the
    gradient of the interpolated loss is ``dL/dc = (v' - v) / lambda``.

    Args:
        interpolation: lambda, in cost units.
        (the rest as :class:`ParametricLearner`; ``loss_floor`` keeps the perturbed costs positive)
    """

    interpolation: float = 1.0

    name = "blackbox"
    loss_name = "hamming"

    def __post_init__(self) -> None:
        if not (isinstance(self.interpolation, (int, float)) and self.interpolation > 0):
            raise ValueError(f"learner.interpolation must be > 0, got {self.interpolation!r}")
        super().__post_init__()

    def perturbed(self, examples: ExampleSet, costs: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Per example the costs ``max(c + lambda (1 - 2 y*), loss_floor)`` of the second plan."""
        out = []
        for e, c in zip(examples, costs, strict=True):
            direction = np.ones_like(c)
            direction[e.demo.indices] = -1.0
            out.append(np.maximum(c + self.interpolation * direction, self.loss_floor))
        return out

    def cell_gradients(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], aug_plans: Sequence[ElementPlan] | None
    ) -> tuple[float, list[np.ndarray]]:
        plans = plan_examples(examples, costs)
        second = plan_examples(examples, self.perturbed(examples, costs))
        w, lam = self.weights(examples), float(self.interpolation)
        loss, grads = 0.0, []
        for wi, e, c, p, q in zip(w, examples, costs, plans, second, strict=True):
            m = len(c)
            demo = np.zeros(m)
            demo[e.demo.indices] = 1.0
            loss += wi * float(((1.0 - 2.0 * demo) * p.visitation.dense(m)).sum() + demo.sum())
            grads.append(wi * (q.visitation.dense(m) - p.visitation.dense(m)) / lam)
        return float(loss), grads
