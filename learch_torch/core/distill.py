"""Distillation (thesis 11.2, ARCHITECTURE "where the work goes"): compress a trained cost function's score, the
sum over all iterations of alpha_t h_t(x), into one network, so that inference cost stops growing with the
number of iterations.

The network is fitted by least squares to the teacher's score s(x) (the log-cost under the exp link, the
pre-truncation cost under the linear link) on a sample of the training elements, in the teacher's standardised
feature space; the student keeps the teacher's standardisation and link. A fixed prior term of the teacher (the
novelty prior, :meth:`CostFunction.set_prior`) is not part of the sum over iterations and is not distilled: the
student fits the recursion alone and carries the same prior, so its caution where the features are unlike the
demonstrations (which the training sample, by construction, barely shows) is exactly the teacher's. What it
costs in accuracy is measured on all training elements and on held-out blocks (RMSE and worst error of s), and
by the caller on the task's metrics.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import torch

from learch_torch.core.cost_function import CostFunction, Standardizer
from learch_torch.core.policy import path_policy
from learch_torch.core.regressors import MLPEnsemble


@dataclass(frozen=True)
class DistillReport:
    """Accuracy of a distilled score.

    Attributes:
        rmse_train: RMSE of s over every training element.
        rmse_heldout: RMSE of s over the held-out blocks (nan without any).
        max_error_heldout: worst |s_student - s_teacher| on the held-out blocks (train when none given).
        score_std: standard deviation of the fitted score (the recursion) on the training elements (the scale of
            the RMSEs).
        teacher_terms: number of terms the teacher evaluates.
        teacher_parameters, student_parameters: parameter counts.
        seconds: fitting time.
    """

    rmse_train: float
    rmse_heldout: float
    max_error_heldout: float
    score_std: float
    teacher_terms: int
    teacher_parameters: int
    student_parameters: int
    seconds: float

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def parameter_count(model: CostFunction) -> int:
    """Number of scalars a cost function evaluates (weights of every term, buffers included)."""
    total = 0
    for term in model.terms:
        total += sum(p.numel() for p in term.fn.parameters())
        total += sum(b.numel() for b in term.fn.buffers())
    return int(total)


def distill(
    model: CostFunction,
    train_blocks: Sequence[torch.Tensor],
    heldout_blocks: Sequence[torch.Tensor] = (),
    *,
    hidden: int = 64,
    members: int = 1,
    activation: str = "tanh",
    steps: int = 1500,
    lr: float = 0.01,
    samples: int = 20000,
    generator: torch.Generator | None = None,
) -> tuple[CostFunction, DistillReport]:
    """Fit one :class:`MLPEnsemble` (``members`` x ``hidden`` units) to ``model``'s score.

    Args:
        model: the teacher cost function (any link, any number of terms).
        train_blocks: (M_b, d) feature tensors the student is fitted on (the training examples' features).
        heldout_blocks: (M_b, d) feature tensors for the held-out accuracy.
        hidden: hidden units per member.
        members: ensemble members (their mean is the student).
        activation: hidden non-linearity.
        steps: full-batch Adam steps (learning rate decays by cosine to 1% of ``lr``).
        lr: initial Adam learning rate.
        samples: training elements drawn (uniformly, without replacement) for the fit.
        generator: the only source of randomness (sample and initialisation).

    Returns:
        (the student: a cost function of one term, ``s = net(x)`` plus the teacher's prior if it has one, same
        standardisation and link; its report).
    """
    for name, value in (("hidden", hidden), ("members", members), ("steps", steps), ("samples", samples)):
        if not isinstance(value, int) or value < 1:
            raise ValueError(f"distill {name} must be a positive integer, got {value!r}")
    if not lr > 0:
        raise ValueError(f"distill lr must be > 0, got {lr!r}")
    if not train_blocks:
        raise ValueError("distillation needs training features")
    if path_policy(model) is not None:
        raise ValueError(
            "the checkpoint holds a path policy (learner=bc), not a cost function: nothing to distil"
        )
    generator = generator or torch.Generator().manual_seed(0)
    t0 = time.perf_counter()
    blocks = list({id(b): b for b in train_blocks}.values())
    # (N,) float64, replays the teacher once; the recursion alone (the prior is carried over, not fitted)
    targets = torch.cat([model.score_terms(b).to(model.device) for b in blocks])
    net = _fit_student_net(model, blocks, targets, members, hidden, activation, steps, lr, samples, generator)
    student = _student(model, net)
    seconds = time.perf_counter() - t0
    return student, _report(model, student, blocks, heldout_blocks, targets, seconds)


def _fit_student_net(
    model: CostFunction,
    blocks: Sequence[torch.Tensor],
    targets: torch.Tensor,
    members: int,
    hidden: int,
    activation: str,
    steps: int,
    lr: float,
    samples: int,
    generator: torch.Generator,
) -> MLPEnsemble:
    """The student network fitted to the standardised teacher scores ``targets`` (N,) of ``samples`` drawn
    elements, with the target standardisation folded into its output layer (``s = sd * net + mu``)."""
    dev = model.device
    n = targets.shape[0]
    pick = torch.randperm(n, generator=generator)[: min(samples, n)].to(dev)
    x_all = torch.cat([model.standardizer(b.to(dev, torch.float32)) for b in blocks])
    x, y = x_all[pick], targets[pick]
    mu, sd = float(y.mean()), float(y.std()) if y.numel() > 1 else 1.0
    sd = sd if sd > 1e-12 else 1.0
    yz = ((y - mu) / sd).float()

    net = MLPEnsemble(x.shape[1], members, hidden, activation).to(dev)
    net.reset(generator)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda k: 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(k, steps) / steps))
    )
    xb = x.expand(members, *x.shape)
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        loss = ((net.members_forward(xb) - yz) ** 2).mean(dim=1).sum()
        loss.backward()
        opt.step()
        sched.step()
    net.requires_grad_(False)
    with torch.no_grad():  # fold the target standardisation into the output layer: s = sd * net + mu
        net.w2.mul_(sd)
        net.b2.mul_(sd).add_(mu)
    return net


def _student(model: CostFunction, net: MLPEnsemble) -> CostFunction:
    """A cost function of one term ``net`` with the teacher's standardisation, link and prior."""
    std = Standardizer(model.standardizer.mean.shape[0]).to(model.device)
    std.load_state_dict(model.standardizer.state_dict())
    student = CostFunction(std, link=model.link, init=model.init, min_cost=model.min_cost)
    student.append(net, 1.0, 0.0)
    if model.prior is not None:
        student.set_prior(model.prior.fn, model.prior.alpha)
    return student


def _report(
    model: CostFunction,
    student: CostFunction,
    blocks: Sequence[torch.Tensor],
    heldout_blocks: Sequence[torch.Tensor],
    targets: torch.Tensor,
    seconds: float,
) -> DistillReport:
    """The student's score errors against the teacher on the training and held-out blocks."""
    err_train = torch.cat([student.score(b) - model.score(b) for b in blocks])
    held = list({id(b): b for b in heldout_blocks}.values())
    err_held = torch.cat([student.score(b) - model.score(b) for b in held]) if held else None
    return DistillReport(
        rmse_train=float(err_train.pow(2).mean().sqrt()),
        rmse_heldout=float(err_held.pow(2).mean().sqrt()) if err_held is not None else float("nan"),
        max_error_heldout=float((err_held if err_held is not None else err_train).abs().max()),
        score_std=float(targets.std()),
        teacher_terms=len(model.terms),
        teacher_parameters=parameter_count(model),
        student_parameters=parameter_count(student),
        seconds=seconds,
    )
