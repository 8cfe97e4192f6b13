"""Functional-gradient regressors: the functions h_t each LEARCH iteration fits to the impulses.

The default is an ensemble of k small MLPs (one hidden layer of sigmoid units, thesis 6.5 footnote 3) whose
members are trained together in one batched tensor computation. Each member sees its own weighted bootstrap
of the impulses (drawn with probability proportional to |g|), which is bagging and importance sampling at once:
its unit-weight squared loss has the weighted least-squares loss of 4.1.1 as expectation. The convolutional
ensemble of :mod:`~learch_torch.core.conv` (:class:`~learch_torch.core.conv.CNNRegressor`, ``regressor=cnn``) is fitted the same way to
patches of image bands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import torch
from torch import nn

from learch_torch.core.conv import ConvEnsemble, check_fit_settings
from learch_torch.core.impulses import ImpulseSet
from learch_torch.core.policy import MovePolicy
from learch_torch.io.notes import note

_ACTIVATIONS = {"sigmoid": torch.sigmoid, "tanh": torch.tanh, "relu": torch.relu}
# in-place versions, for a fresh (N, k*h) pre-activation that nothing else reads (saves one (N, k*h) tensor)
_ACTIVATIONS_ = {"sigmoid": torch.sigmoid_, "tanh": torch.tanh_, "relu": torch.relu_}


class MLPEnsemble(nn.Module):
    """Mean of k one-hidden-layer MLPs, evaluated as one matmul: (N, d) -> (N,).

    Args:
        in_dim: feature dimension d.
        members: ensemble size k.
        hidden: hidden units per member.
        activation: ``sigmoid`` (thesis), ``tanh`` or ``relu``.
    """

    def __init__(self, in_dim: int, members: int = 8, hidden: int = 15, activation: str = "sigmoid") -> None:
        super().__init__()
        if activation not in _ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(_ACTIVATIONS)}, got {activation!r}")
        if members < 1 or hidden < 1 or in_dim < 1:
            raise ValueError(f"in_dim, members and hidden must be >= 1, got {in_dim}, {members}, {hidden}")
        self.in_dim, self.members, self.hidden, self.activation = in_dim, members, hidden, activation
        self.w1 = nn.Parameter(torch.zeros(members, in_dim, hidden))
        self.b1 = nn.Parameter(torch.zeros(members, hidden))
        self.w2 = nn.Parameter(torch.zeros(members, hidden))
        self.b2 = nn.Parameter(torch.zeros(members))

    def init_args(self) -> dict[str, Any]:
        return {
            "in_dim": self.in_dim,
            "members": self.members,
            "hidden": self.hidden,
            "activation": self.activation,
        }

    def reset(self, generator: torch.Generator) -> None:
        """Random initialisation from ``generator`` (deterministic given its state)."""
        k, d, h = self.w1.shape
        with torch.no_grad():
            dev, dt = self.w1.device, self.w1.dtype
            self.w1.copy_(torch.randn(k, d, h, generator=generator).to(dev, dt) / math.sqrt(d))
            self.b1.copy_(0.1 * torch.randn(k, h, generator=generator).to(dev, dt))
            self.w2.copy_(torch.randn(k, h, generator=generator).to(dev, dt) / math.sqrt(h))
            self.b2.zero_()

    def members_forward(self, x: torch.Tensor) -> torch.Tensor:
        """Per-member outputs for per-member inputs: (k, n, d) -> (k, n)."""
        a = _ACTIVATIONS[self.activation](torch.baddbmm(self.b1.unsqueeze(1), x, self.w1))  # (k, n, h)
        return torch.einsum("knh,kh->kn", a, self.w2) + self.b2.unsqueeze(1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Ensemble mean h(x): (N, d) -> (N,)."""
        k, d, h = self.w1.shape
        x = x.to(self.w1.dtype)
        pre = torch.addmm(self.b1.reshape(k * h), x, self.w1.permute(1, 0, 2).reshape(d, k * h))  # (N, k*h)
        a = _ACTIVATIONS_[self.activation](pre)  # in place: autograd-safe (addmm's backward needs no output)
        return a @ (self.w2.reshape(k * h) / k) + self.b2.mean()


class LinearFunction(nn.Module):
    """h(x) = w . x: the direction set of log-linear LEARCH and linear MMP (6.4, 5.3)."""

    def __init__(self, in_dim: int) -> None:
        super().__init__()
        self.in_dim = in_dim
        self.w = nn.Parameter(torch.zeros(in_dim))

    def init_args(self) -> dict[str, Any]:
        return {"in_dim": self.in_dim}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x.to(self.w.dtype) @ self.w


class LinearCombination(nn.Module):
    """h(x) = bias + w . x + sum_k gamma_k g_k(x): one module for every learner whose steps re-weight a fixed
    set of functions instead of adding a new one.

    Linear MMP and log-linear LEARCH (5.3, 6.4) use only ``bias + w . x``; MmpBoost (Algorithm 12) adds the
    learned features g_k = h_k with their MMP weights; the functional bundle (4.3.3) uses only the fitted
    approximators with its dual-derived coefficients. Weights are float64 buffers (exact resumes); component
    outputs are cast to float64 before mixing, so a :class:`~learch_torch.core.cost_function.ScoreCache` may
    cache each component's values and re-mix them when only the weights change.

    Args:
        in_dim: feature dimension d.
        components: saved ``{"kind", "args"}`` of the component functions (their tensors are in this module's
            state dict); use :meth:`of` to build one from live modules.
        linear: whether the ``w . x`` part exists.
    """

    def __init__(self, in_dim: int, components: Sequence[dict[str, Any]] = (), linear: bool = True) -> None:
        super().__init__()
        if in_dim < 1:
            raise ValueError(f"in_dim must be >= 1, got {in_dim}")
        self.in_dim, self.linear = int(in_dim), bool(linear)
        self.components = nn.ModuleList([_build_function(c) for c in components])
        self.register_buffer("bias", torch.zeros((), dtype=torch.float64))
        self.register_buffer("w", torch.zeros(self.in_dim if self.linear else 0, dtype=torch.float64))
        self.register_buffer("gamma", torch.zeros(len(self.components), dtype=torch.float64))

    @classmethod
    def of(
        cls,
        in_dim: int,
        *,
        w: torch.Tensor | None = None,
        bias: float | torch.Tensor = 0.0,
        components: Sequence[nn.Module] = (),
        gamma: Sequence[float] | torch.Tensor = (),
    ) -> LinearCombination:
        """A combination sharing the given component modules (not copies): (d,) ``w`` or None, K ``gamma``."""
        out = cls(in_dim, linear=w is not None)
        out.components = nn.ModuleList(list(components))
        gamma = torch.as_tensor(gamma, dtype=torch.float64).reshape(-1)
        if gamma.numel() != len(out.components):
            raise ValueError(f"{len(out.components)} components but {gamma.numel()} coefficients")
        if w is not None:
            w = torch.as_tensor(w, dtype=torch.float64).reshape(-1)
            if w.numel() != in_dim:
                raise ValueError(f"w must have {in_dim} entries, got {w.numel()}")
            out.w = w.clone()
        out.gamma = gamma.clone()
        out.bias = torch.as_tensor(bias, dtype=torch.float64).reshape(()).clone()
        return out

    def init_args(self) -> dict[str, Any]:
        return {
            "in_dim": self.in_dim,
            "linear": self.linear,
            "components": [{"kind": type(c).__name__, "args": c.init_args()} for c in self.components],
        }

    def linear_part(self, x: torch.Tensor) -> torch.Tensor:
        """(N, d) -> (N,) float64 ``bias + w . x``."""
        base = self.bias.expand(x.shape[0]).to(x.device)
        return base + x.double() @ self.w if self.linear else base.clone()

    def mix(self, base: torch.Tensor, values: Sequence[torch.Tensor]) -> torch.Tensor:
        """``base + sum_k gamma_k values_k`` in float64 (values (N,) per component, in component order)."""
        out = base
        for k, v in enumerate(values):
            out = out + self.gamma[k] * v.double()
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, d) -> (N,) float64."""
        return self.mix(self.linear_part(x), [c(x) for c in self.components])


class RegressionTree(nn.Module):
    """A fitted binary regression tree evaluated as batched tensor gathers, one per level: (N, d) -> (N,).

    Nodes follow scikit-learn's layout: ``x[feature] <= threshold`` goes to ``left``; leaves have ``left = -1``.
    Inputs are compared in float32 (as scikit-learn does), so predictions equal ``DecisionTreeRegressor.predict``.

    Args:
        in_dim: feature dimension d.
        nodes: number of tree nodes.
        depth: tree depth (number of levels below the root).
    """

    def __init__(self, in_dim: int, nodes: int = 1, depth: int = 0) -> None:
        super().__init__()
        self.in_dim, self.nodes, self.depth = int(in_dim), int(nodes), int(depth)
        self.register_buffer("feature", torch.zeros(nodes, dtype=torch.int64))
        self.register_buffer("threshold", torch.zeros(nodes, dtype=torch.float64))
        self.register_buffer("left", torch.full((nodes,), -1, dtype=torch.int64))
        self.register_buffer("right", torch.full((nodes,), -1, dtype=torch.int64))
        self.register_buffer("value", torch.zeros(nodes, dtype=torch.float64))

    @classmethod
    def from_sklearn(cls, tree: Any, in_dim: int) -> RegressionTree:
        """Convert a fitted ``sklearn.tree.DecisionTreeRegressor`` (single output)."""
        t = tree.tree_
        out = cls(in_dim, int(t.node_count), int(t.max_depth))
        out.feature = torch.as_tensor(t.feature, dtype=torch.int64).clamp_min(0)
        out.threshold = torch.as_tensor(t.threshold, dtype=torch.float64)
        out.left = torch.as_tensor(t.children_left, dtype=torch.int64)
        out.right = torch.as_tensor(t.children_right, dtype=torch.int64)
        out.value = torch.as_tensor(t.value[:, 0, 0], dtype=torch.float64)
        return out

    def init_args(self) -> dict[str, Any]:
        return {"in_dim": self.in_dim, "nodes": self.nodes, "depth": self.depth}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.float()
        node = torch.zeros(x.shape[0], dtype=torch.int64, device=x.device)
        for _ in range(self.depth):
            leaf = self.left[node] < 0
            xv = x.gather(1, self.feature[node].unsqueeze(1)).squeeze(1).double()
            nxt = torch.where(xv <= self.threshold[node], self.left[node], self.right[node])
            node = torch.where(leaf, node, nxt)
        return self.value[node].float()


class NoveltyDistance(nn.Module):
    """How unlike a reference set a feature vector is: ``min(cap, max(0, d(x) / scale - 1))`` with d(x) the
    Euclidean distance from x to the nearest of K cluster centres of the reference rows, (N, d) -> (N,) float64.

    0 on anything as close to the reference set as most of its own rows (d below ``scale``, a quantile of the
    reference rows' own distances), rising linearly beyond, capped at ``cap``. Fitted by :func:`fit_novelty`.

    Args:
        in_dim: feature dimension d.
        clusters: number of centres K.
    """

    def __init__(self, in_dim: int, clusters: int = 1) -> None:
        super().__init__()
        self.in_dim, self.clusters = int(in_dim), int(clusters)
        self.register_buffer("centers", torch.zeros(self.clusters, self.in_dim))
        self.register_buffer("scale", torch.ones((), dtype=torch.float64))
        self.register_buffer("cap", torch.full((), 4.0, dtype=torch.float64))

    def init_args(self) -> dict[str, Any]:
        return {"in_dim": self.in_dim, "clusters": self.clusters}

    def distance(self, x: torch.Tensor) -> torch.Tensor:
        """(N, d) -> (N,) float64 distance to the nearest centre."""
        return torch.cdist(x.float(), self.centers.to(x.device)).min(dim=1).values.double()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (self.distance(x) / self.scale - 1.0).clamp(0.0, float(self.cap))


MIN_ROWS_PER_CENTRE = 2
"""Fewer reference rows than this per k-means centre make most rows their own centre (:func:`fit_novelty`)."""
DEGENERATE_SCALE = 1e-6
"""The smallest familiar radius; radii at or below it (rows on their centres: discrete features) are noted."""


def fit_novelty(
    x: torch.Tensor,
    generator: torch.Generator,
    *,
    clusters: int = 32,
    quantile: float = 0.9,
    cap: float = 4.0,
    iterations: int = 20,
    max_samples: int = 20000,
) -> NoveltyDistance:
    """Fit a :class:`NoveltyDistance` to reference rows ``x`` (n, d) by Lloyd's k-means.

    Args:
        x: (n, d) reference rows (e.g. the standardised features of every demonstrated element).
        generator: draws the subsample and the initial centres.
        clusters: centres K (fewer when there are fewer than ``MIN_ROWS_PER_CENTRE * K`` rows).
        quantile: ``scale`` is this quantile of the reference rows' distances to their nearest centre.
        cap: largest novelty.
        iterations: Lloyd iterations.
        max_samples: rows used (a uniform subsample beyond this).

    Degenerate cases are reported as :class:`~learch_torch.io.notes.DataNote` warnings: fewer than
    :data:`MIN_ROWS_PER_CENTRE` rows per centre (as one demonstrated element per example gives) lowers the
    centres to ``n // MIN_ROWS_PER_CENTRE`` (with K >= n every row would be its own centre, the familiar radius
    zero and every unseen element at the cap); a radius of at most :data:`DEGENERATE_SCALE` (rows on their
    centres, as discrete features give) is kept: only elements equal to a reference row are familiar.
    """
    if x.ndim != 2 or x.shape[0] < 1:
        raise ValueError(f"novelty needs (n, d) reference rows with n >= 1, got shape {tuple(x.shape)}")
    if not 0.0 < quantile < 1.0:
        raise ValueError(f"novelty quantile must be in (0, 1), got {quantile!r}")
    if not cap > 0:
        raise ValueError(f"novelty cap must be > 0, got {cap!r}")
    x = x.detach().float()
    k = int(clusters)
    if x.shape[0] < MIN_ROWS_PER_CENTRE * k:  # else most rows would be their own centre, at distance 0
        k = max(1, x.shape[0] // MIN_ROWS_PER_CENTRE)
        note(
            f"the novelty prior has {x.shape[0]} reference rows for {int(clusters)} centres: using {k} "
            f"(at least {MIN_ROWS_PER_CENTRE} rows a centre)"
        )
    if x.shape[0] > max_samples:
        x = x[torch.randperm(x.shape[0], generator=generator)[:max_samples].to(x.device)]
    centers = x[torch.randperm(x.shape[0], generator=generator)[:k].to(x.device)].clone()
    for _ in range(iterations):
        assign = torch.cdist(x, centers).argmin(dim=1)
        sums = torch.zeros_like(centers).index_add_(0, assign, x)
        counts = torch.bincount(assign, minlength=k).to(x.dtype)
        keep = counts > 0
        centers[keep] = sums[keep] / counts[keep, None]
    out = NoveltyDistance(x.shape[1], k).to(x.device)
    out.centers.copy_(centers)
    scale = float(torch.quantile(out.distance(x), quantile))
    if not scale > DEGENERATE_SCALE:  # discrete features: familiar means equal to a reference row
        distinct = int(torch.unique(x, dim=0).shape[0])
        note(
            f"the novelty prior's reference rows have no spread ({x.shape[0]} rows, {distinct} distinct, for {k} "
            f"centres): only elements equal to a reference row count as familiar, every other gets up to the cap "
            f"{cap:g}"
        )
    out.scale.fill_(max(scale, DEGENERATE_SCALE))
    out.cap.fill_(float(cap))
    return out


FUNCTIONS: dict[str, type[nn.Module]] = {
    "MLPEnsemble": MLPEnsemble,
    "LinearFunction": LinearFunction,
    "LinearCombination": LinearCombination,
    "RegressionTree": RegressionTree,
    "NoveltyDistance": NoveltyDistance,
    "ConvEnsemble": ConvEnsemble,
    "MovePolicy": MovePolicy,
}


def _build_function(spec: dict[str, Any]) -> nn.Module:
    kind = spec.get("kind")
    if kind not in FUNCTIONS:
        raise ValueError(f"unknown regressor kind {kind!r}; known: {sorted(FUNCTIONS)}")
    return FUNCTIONS[kind](**spec["args"])


def function_state(fn: nn.Module) -> dict[str, Any]:
    """Serialisable description of a fitted function (class name, constructor args, tensors)."""
    return {
        "kind": type(fn).__name__,
        "args": fn.init_args(),
        "state": {k: v.detach().cpu() for k, v in fn.state_dict().items()},
    }


def function_from_state(state: dict[str, Any], device: torch.device | str = "cpu") -> nn.Module:
    """Rebuild a function saved by :func:`function_state`."""
    fn = _build_function(state)
    fn.load_state_dict(state["state"])
    return fn.to(device)


@runtime_checkable
class Regressor(Protocol):
    """Fits the direction h_t of one functional-gradient step to an :class:`ImpulseSet` (4.1.1)."""

    def fit(self, data: ImpulseSet, generator: torch.Generator) -> tuple[nn.Module, float]:
        """The fitted function (N, d) -> (N,) and its weighted training loss; randomness only from
        ``generator``."""
        ...

    def zero(self, dim: int) -> nn.Module:
        """A function of this regressor's kind that is 0 everywhere on d = ``dim`` features (the step of an
        iteration without impulses)."""
        ...


@dataclass
class MLPEnsembleRegressor:
    """Fits an :class:`MLPEnsemble` to impulses by weighted least squares; all members in one batched program.

    Args:
        members: ensemble size k (thesis: 8).
        hidden: hidden sigmoid units per member (thesis: 15).
        activation: hidden non-linearity.
        steps: full-batch Adam steps per fit.
        lr: Adam learning rate.
        max_samples: bootstrap sample size per member (at most the number of impulses... or this).
        weight_decay: L2 on the weights, for smooth functions.
        device: torch device the fit runs on (``"cpu"``, ``"cuda"``).
    """

    members: int = 8
    hidden: int = 15
    activation: str = "sigmoid"
    steps: int = 150
    lr: float = 0.03
    max_samples: int = 4096
    weight_decay: float = 0.0
    device: str = "cpu"

    def __post_init__(self) -> None:
        check_fit_settings(self, ("members", "hidden", "steps", "max_samples"))

    def zero(self, dim: int) -> MLPEnsemble:
        """An all-zero ensemble (its output is 0 everywhere)."""
        return MLPEnsemble(dim, self.members, self.hidden, self.activation).to(self.device)

    def fit(self, data: ImpulseSet, generator: torch.Generator) -> tuple[MLPEnsemble, float]:
        """Fit to ``data``; returns the ensemble and its final weighted training loss (mean over members).

        Randomness (initialisation, bootstrap) comes only from ``generator``, so fits are reproducible.
        """
        n, d = data.features.shape
        dev = torch.device(self.device)
        model = MLPEnsemble(d, self.members, self.hidden, self.activation).to(dev)
        model.reset(generator)
        x = data.features.to(dev, torch.float32)
        y = data.targets.to(dev, torch.float32)
        p = data.weights.detach().to("cpu", torch.float64)
        m = min(self.max_samples, n)
        # Weighted bootstrap per member: indices drawn with probability proportional to |g|.
        draws = torch.multinomial(
            (p / p.sum()).expand(self.members, n), m, replacement=True, generator=generator
        )
        draws = draws.to(dev)
        xb, yb = x[draws], y[draws]  # (k, m, d), (k, m)
        opt = torch.optim.Adam(model.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        loss = torch.zeros(())
        for _ in range(self.steps):
            opt.zero_grad(set_to_none=True)
            loss = ((model.members_forward(xb) - yb) ** 2).mean(dim=1).sum()
            loss.backward()
            opt.step()
        model.requires_grad_(False)
        with torch.no_grad():
            fit_loss = float((data.weights.to(dev) * (model(x) - y) ** 2).sum() / data.weights.sum().to(dev))
        return model, fit_loss


@dataclass
class TreeRegressor:
    """Fits a regression tree with at most ``max_leaf_nodes`` leaves to the impulses by weighted least squares
    (scikit-learn's ``DecisionTreeRegressor``; MmpBoost's dictionary in 6.6.1 uses 10 leaves).

    Args:
        max_leaf_nodes: leaves per tree (thesis: 10).
        min_samples_leaf: smallest leaf.
        max_samples: fit on a weighted subsample of at most this many impulses (None: all of them).
    """

    max_leaf_nodes: int = 10
    min_samples_leaf: int = 1
    max_samples: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.max_leaf_nodes, int) or self.max_leaf_nodes < 2:
            raise ValueError(f"regressor.max_leaf_nodes must be an integer >= 2, got {self.max_leaf_nodes!r}")
        if not isinstance(self.min_samples_leaf, int) or self.min_samples_leaf < 1:
            raise ValueError(
                f"regressor.min_samples_leaf must be a positive integer, got {self.min_samples_leaf!r}"
            )
        if self.max_samples is not None and (not isinstance(self.max_samples, int) or self.max_samples < 1):
            raise ValueError(
                f"regressor.max_samples must be a positive integer or null, got {self.max_samples!r}"
            )

    def zero(self, dim: int) -> RegressionTree:
        """A one-leaf tree predicting 0."""
        return RegressionTree(dim)

    def fit(self, data: ImpulseSet, generator: torch.Generator) -> tuple[RegressionTree, float]:
        """Fit to ``data``; returns the tree (as a torch module) and its weighted training loss."""
        from sklearn.tree import DecisionTreeRegressor

        seed = int(torch.randint(0, 2**31 - 1, (1,), generator=generator))
        x = data.features.detach().cpu().float()
        y = data.targets.detach().cpu().double()
        w = data.weights.detach().cpu().double()
        if self.max_samples is not None and len(y) > self.max_samples:
            idx = torch.multinomial(w / w.sum(), self.max_samples, replacement=True, generator=generator)
            x, y, w = x[idx], y[idx], torch.ones(self.max_samples, dtype=torch.float64)
        tree = DecisionTreeRegressor(
            max_leaf_nodes=self.max_leaf_nodes, min_samples_leaf=self.min_samples_leaf, random_state=seed
        ).fit(x.numpy(), y.numpy(), sample_weight=w.numpy())
        fn = RegressionTree.from_sklearn(tree, x.shape[1]).to(data.features.device)
        with torch.no_grad():
            pred = fn(data.features).double()
            fit_loss = float(
                (data.weights.double() * (pred - data.targets.double()) ** 2).sum() / data.weights.sum()
            )
        return fn, fit_loss


@dataclass
class LinearRegressor:
    """Fits a linear direction ``bias + w . x`` to the impulses by weighted least squares (closed form).

    With the additive learner this is linear MMP optimised by functional gradient boosting of linear hypotheses
    with costs truncated at a minimum (the baseline of 6.4.2, Fig. 6.2).

    Args:
        ridge: Tikhonov term, relative to the mean diagonal of the weighted Gram matrix.
    """

    ridge: float = 1e-6

    def __post_init__(self) -> None:
        if not self.ridge >= 0:
            raise ValueError(f"regressor.ridge must be >= 0, got {self.ridge!r}")

    def zero(self, dim: int) -> LinearCombination:
        """``0 + 0 . x``."""
        return LinearCombination.of(dim, w=torch.zeros(dim))

    def fit(self, data: ImpulseSet, generator: torch.Generator) -> tuple[LinearCombination, float]:
        del generator  # deterministic
        x = data.features.double()
        x1 = torch.cat([x, torch.ones(x.shape[0], 1, dtype=x.dtype, device=x.device)], dim=1)
        wts, y = data.weights.double(), data.targets.double()
        gram = x1.T @ (wts[:, None] * x1)
        gram = gram + self.ridge * gram.diagonal().mean().clamp_min(1e-12) * torch.eye(
            gram.shape[0], dtype=gram.dtype, device=gram.device
        )
        coef = torch.linalg.solve(gram, x1.T @ (wts * y))
        fn = LinearCombination.of(x.shape[1], w=coef[:-1], bias=coef[-1]).to(data.features.device)
        fit_loss = float((wts * (x1 @ coef - y) ** 2).sum() / wts.sum())
        return fn, fit_loss
