"""Functional-gradient regressors: the functions h_t each LEARCH iteration fits to the impulses.

The default is an ensemble of k small MLPs (one hidden layer of sigmoid units, thesis 6.5 footnote 3) whose
members are trained together in one batched tensor computation. Each member sees its own weighted bootstrap
of the impulses (drawn with probability proportional to |g|), which is bagging and importance sampling at once:
its unit-weight squared loss has the weighted least-squares loss of 4.1.1 as expectation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from learch_torch.core.impulses import ImpulseSet

_ACTIVATIONS = {"sigmoid": torch.sigmoid, "tanh": torch.tanh, "relu": torch.relu}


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
        a = _ACTIVATIONS[self.activation](
            x @ self.w1.permute(1, 0, 2).reshape(d, k * h) + self.b1.reshape(k * h)
        )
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


FUNCTIONS: dict[str, type[nn.Module]] = {"MLPEnsemble": MLPEnsemble, "LinearFunction": LinearFunction}


def function_state(fn: nn.Module) -> dict[str, Any]:
    """Serialisable description of a fitted function (class name, constructor args, tensors)."""
    return {
        "kind": type(fn).__name__,
        "args": fn.init_args(),
        "state": {k: v.detach().cpu() for k, v in fn.state_dict().items()},
    }


def function_from_state(state: dict[str, Any], device: torch.device | str = "cpu") -> nn.Module:
    """Rebuild a function saved by :func:`function_state`."""
    kind = state.get("kind")
    if kind not in FUNCTIONS:
        raise ValueError(f"unknown regressor kind {kind!r}; known: {sorted(FUNCTIONS)}")
    fn = FUNCTIONS[kind](**state["args"])
    fn.load_state_dict(state["state"])
    return fn.to(device)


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
        for name in ("members", "hidden", "steps", "max_samples"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"regressor.{name} must be a positive integer, got {value!r}")
        if not self.lr > 0:
            raise ValueError(f"regressor.lr must be > 0, got {self.lr!r}")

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
