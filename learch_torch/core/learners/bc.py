"""Behavioural cloning (thesis 5.6): a next-move classifier, no cost function.

The thesis' comparison with MMP "directly learning from examples a mapping that takes state features to next
actions": a classifier of the demonstrator's move (one of the 8 neighbours) from the r x r window of standardised
features (or pixels) around the current cell and the direction and distance to the goal
(:class:`~learch_torch.core.policy.MovePolicy`), trained by Adam on the cross-entropy of the demonstrated moves

    L(theta) = -1/n sum_j log p_theta(a_j | x_j, g_j),

with ``a_j`` the move from cell j of a demonstration, ``x_j`` its window and ``g_j`` its goal features. Each
iteration takes ``steps`` minibatch steps and hands the trainer a copy of the classifier as a replacing term
(``decay = 0``), whose score is 0 on every cell; evaluation and prediction roll it out
(:func:`~learch_torch.core.policy.rollout`: a loop or the step cap is a failure, counted). The thesis reports
0.7-0.85 move accuracy and poor paths for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer, Term
from learch_torch.core.example import ExampleSet
from learch_torch.core.learners.base import IterationInput, IterationOutput, ObjectiveSettings
from learch_torch.core.learners.parametric import OneNetwork
from learch_torch.core.policy import (
    Maps,
    MovePolicy,
    MoveSamples,
    check_policy_settings,
    move_scores,
    stack_maps,
)

__all__ = ["BehaviouralCloning"]


@dataclass
class BehaviouralCloning(OneNetwork[MovePolicy], ObjectiveSettings):
    """The next-move classifier of behavioural cloning; see the module docstring.

    Args:
        regressor: unused (learch-train injects ``regressor=``; the classifier is configured here).
        window: r, the window side (odd; cells).
        hidden: units of each hidden layer of the classifier.
        layers: hidden layers (0: a linear classifier).
        activation: ``relu``, ``tanh`` or ``sigmoid``.
        lr: Adam learning rate.
        steps: Adam steps per training iteration, each on a minibatch of demonstrated moves.
        batch_size: demonstrated moves per Adam step (at most all of them).
        weight_decay: Adam's L2 on the weights.
        step_cap: a rollout fails after ``step_cap * (H + W)`` moves without reaching the goal.
        revisits: ``fail``: a rollout that enters a cell it visited is a loop (the policy as learned);
            ``avoid``: it takes the most likely move to a cell not yet visited (none left: a dead end).
    """

    regressor: Any = None
    window: int = 3
    hidden: int = 32
    layers: int = 1
    activation: str = "relu"
    lr: float = 0.003
    steps: int = 50
    batch_size: int = 512
    weight_decay: float = 0.01
    step_cap: float = 4.0
    revisits: str = "fail"

    name = "bc"

    def __post_init__(self) -> None:
        _ = self.objective
        check_policy_settings(
            self.window, self.hidden, self.layers, self.activation, self.step_cap, self.revisits
        )
        for key in ("steps", "batch_size"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"learner.{key} must be a positive integer, got {v!r}")
        if not (isinstance(self.lr, (int, float)) and self.lr > 0):
            raise ValueError(f"learner.lr must be > 0, got {self.lr!r}")
        if not (isinstance(self.weight_decay, (int, float)) and self.weight_decay >= 0):
            raise ValueError(f"learner.weight_decay must be >= 0, got {self.weight_decay!r}")
        self.net: MovePolicy | None = None
        self._cache: dict[str, Any] = {}
        self.opt: torch.optim.Adam | None = None

    # ------------------------------------------------------------------ the trainer's side
    def init_model(self, standardizer: Standardizer) -> CostFunction:
        """A cost function whose costs are ``exp(0) = 1`` everywhere; the policy is its one term."""
        return CostFunction(standardizer, link="exp")

    def setup(self, model: CostFunction, train: ExampleSet, generator: torch.Generator) -> None:
        """A new run: the classifier from ``generator`` (its output layer zero: every move equally likely),
        appended to the model as its one term."""
        if not len(train) or any(s is None for s in train.shapes):
            raise ValueError(
                "learner=bc needs features on an image grid (examples with a grid shape, e.g. task=navigation)"
            )
        conn = {int(getattr(e.planner, "connectivity", 8)) for e in train}
        net = MovePolicy(
            train.dim,
            self.window,
            self.hidden,
            self.layers,
            self.activation,
            max(conn),
            self.step_cap,
            self.revisits,
        )
        net.reset(generator)
        self._start(net.to(model.device))
        model.append(self._snapshot(), 1.0, 0.0)

    def _data(self, model: CostFunction, examples: ExampleSet) -> tuple[Maps, MoveSamples]:
        """The training maps and moves (built once per example set)."""
        if self._cache.get("examples") is not examples:
            maps = stack_maps(model.standardizer, examples.blocks, examples.shapes, self.window, model.device)
            self._cache = {"examples": examples, "maps": maps, "samples": MoveSamples.of(examples)}
        return self._cache["maps"], self._cache["samples"]

    def update(self, model: CostFunction, data: IterationInput) -> IterationOutput:
        """``steps`` Adam steps on minibatches of the demonstrated moves; the new classifier as a replacing term.

        Stats: ``train/objective`` and ``fit/move_accuracy`` (the cross-entropy and accuracy on every training
        move before the step, as the other learners' train objective), ``fit/nll_last`` (the last minibatch's).
        """
        assert self.net is not None and self.opt is not None
        self.to_device(model.device)
        maps, samples = self._data(model, data.examples)
        if not len(samples):
            raise ValueError("learner=bc: the demonstrations hold no move (every path is a single cell)")
        nll0, acc0 = move_scores(self.net, maps, samples)
        batch, last = min(self.batch_size, len(samples)), nll0
        for _ in range(self.steps):
            idx = torch.randperm(len(samples), generator=data.generator)[:batch]
            part = samples.take(idx)
            logits = part.logits(self.net, maps)
            loss = torch.nn.functional.cross_entropy(logits, part.labels.to(logits.device))
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            last = float(loss.detach())
        stats = {
            "train/objective": nll0,
            "fit/move_accuracy": acc0,
            "fit/nll_last": last,
            "step_size": self.lr,
        }
        return IterationOutput(Term(self._snapshot(), 1.0, 0.0), stats)
