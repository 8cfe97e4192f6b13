"""Algorithm 15 (exponentiated gradient descent on the log-weights of the linear Gibbs / IOHC models) and the
three-step strategy of 9.3, as a small trainer over :class:`~learch_torch.iohc.data.GridDemos`.

Each iteration recomputes the optimal paths (F*) for the current cost weights, evaluates the chosen objective
(the NLL of Eq. 9.3 or one of its convex approximations, per demonstrated step, plus ``l2/2 |w|^2``) and its
gradient g = d objective / d w by autograd, and updates ``log w <- log w - alpha_k g`` in its multiplicative
form ``w <- w exp(-alpha_k g)`` (exponentiated gradient; ``w`` stays positive, so the costs ``F w_c`` stay
positive for features >= 0). The iterate is ``w`` alone, so a fit resumed from saved weights continues bit for
bit. The history records the true per-step NLL on the training steps (whatever the objective) and, with
validation demonstrations, on those.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import torch

from learch_torch.iohc.data import GridDemos
from learch_torch.iohc.objectives import OBJECTIVES, nll

MODELS = ("gibbs", "iohc")


@dataclass
class GibbsModel:
    """Linear Gibbs (``w_v`` unused) or IOHC model weights.

    Attributes:
        kind: ``gibbs`` (Eq. 9.1, no value features) or ``iohc`` (Eq. 9.2).
        w_c: (d,) positive cost weights.
        w_v: (L,) positive value weights (ignored by ``gibbs``).
        lags: momentum lags of the value features.
    """

    kind: str
    w_c: np.ndarray
    w_v: np.ndarray
    lags: tuple[int, ...]

    @property
    def value_weights(self) -> np.ndarray | None:
        return self.w_v if self.kind == "iohc" else None

    def state_dict(self) -> dict:
        return {
            "kind": self.kind,
            "w_c": self.w_c.tolist(),
            "w_v": self.w_v.tolist(),
            "lags": list(self.lags),
        }

    @classmethod
    def from_state_dict(cls, s: dict) -> GibbsModel:
        return cls(s["kind"], np.asarray(s["w_c"], float), np.asarray(s["w_v"], float), tuple(s["lags"]))


@dataclass
class FitResult:
    """The fitted model and one record per iteration (``objective``, ``train_nll_per_step``,
    ``val_nll_per_step``, ``seconds``, ``stage``)."""

    model: GibbsModel
    history: list[dict[str, float]] = field(default_factory=list)


Step = tuple[int, dict[str, float], GibbsModel]
"""What a step generator yields after each iteration: (iteration, record, iterate)."""


def per_step_nll(model: GibbsModel, demos: GridDemos) -> float:
    """Mean NLL per demonstrated step of ``demos`` under ``model``."""
    batch = demos.batch(model.w_c, value=model.kind == "iohc")
    w_v = torch.from_numpy(model.w_v if model.kind == "iohc" else np.zeros(0))
    return float(nll(batch, w_v, torch.from_numpy(model.w_c))) / max(batch.num_steps, 1)


def algorithm15_steps(
    train: GridDemos,
    *,
    model: str = "iohc",
    objective: str = "nll",
    iterations: int = 50,
    step: float = 0.1,
    schedule: str = "sqrt",
    l2: float = 0.0,
    val: GridDemos | None = None,
    init: GibbsModel | None = None,
    update: str = "both",
    stage: int = 0,
    history: list[dict[str, float]] | None = None,
    done: int = 0,
    t0: int = 0,
) -> Generator[Step, None, FitResult]:
    """Algorithm 15 step by step: yields (iteration, record, iterate) after each step and returns the
    :class:`FitResult`; :func:`algorithm15` runs it to the end.

    Args:
        train: training demonstrations.
        model: ``gibbs`` or ``iohc``.
        objective: ``nll`` (Eq. 9.3), ``perceptron`` (9.6), ``expert_augmentation`` (9.4.2) or ``soft_backup``
            (Algorithm 16).
        iterations: K.
        step: alpha_0.
        schedule: ``constant`` or ``sqrt`` (alpha_k = alpha_0 / sqrt(k + 1)).
        l2: lambda of ``lambda/2 |w|^2``.
        val: validation demonstrations (their per-step NLL is recorded).
        init: starting weights (default: log w = 0, all weights 1, as Algorithm 15).
        update: ``both``, ``cost`` (w_v fixed) or ``value`` (w_c fixed): the stages of 9.3.
        stage: recorded in the history.
        history: continue this history list.
        done: iterations of this schedule already done (resuming: ``init`` is the iterate after them and the
            loop runs k = done, ..., iterations - 1, with the step sizes of those k).
        t0: added to the iteration numbers yielded (``t0 + len(history)``: iterations reported before
            ``history`` began).
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {sorted(OBJECTIVES)}, got {objective!r}")
    if schedule not in ("constant", "sqrt"):
        raise ValueError(f"schedule must be constant or sqrt, got {schedule!r}")
    L, d = train.dims
    use_value = model == "iohc"
    cur = init or GibbsModel(model, np.ones(d), np.ones(L), tuple(train.lags))
    hist = history if history is not None else []
    fn = OBJECTIVES[objective]
    for k in range(int(done), iterations):
        start = time.perf_counter()
        w_c = torch.tensor(cur.w_c, requires_grad=True)
        w_v = torch.tensor(cur.w_v if use_value else np.zeros(0), requires_grad=True)
        batch = train.batch(cur.w_c, value=use_value)
        n = max(batch.num_steps, 1)
        obj = fn(batch, w_v, w_c) / n + 0.5 * l2 * ((w_c**2).sum() + (w_v**2).sum())
        obj.backward()
        with torch.no_grad():
            train_nll = float(nll(batch, w_v, w_c)) / n
        alpha = step / np.sqrt(k + 1) if schedule == "sqrt" else step
        new_c, new_v = cur.w_c, cur.w_v
        if update in ("both", "cost"):
            new_c = cur.w_c * np.exp(-alpha * w_c.grad.numpy())
        if use_value and update in ("both", "value"):
            new_v = cur.w_v * np.exp(-alpha * w_v.grad.numpy())
        rec = {"objective": float(obj.detach()), "train_nll_per_step": train_nll, "stage": float(stage)}
        cur = GibbsModel(model, new_c, new_v, tuple(train.lags))
        rec["seconds"] = time.perf_counter() - start
        if val is not None:
            rec["val_nll_per_step"] = per_step_nll(cur, val)
        hist.append(rec)
        yield t0 + len(hist), rec, cur
    return FitResult(cur, hist)


def algorithm15(
    train: GridDemos,
    *,
    callback: Callable[[int, dict[str, float], GibbsModel], None] | None = None,
    **settings: Any,
) -> FitResult:
    """Optimise a linear Gibbs / IOHC model by exponentiated gradient (Algorithm 15): :func:`algorithm15_steps`
    with the keyword arguments ``settings`` run to the end, ``callback(iteration, record, model)`` after each
    iteration."""
    return run_steps(algorithm15_steps(train, **settings), callback)


def run_steps(
    steps: Generator[Step, None, FitResult],
    callback: Callable[[int, dict[str, float], GibbsModel], None] | None = None,
) -> FitResult:
    """Run a step generator (:func:`algorithm15_steps`, :func:`three_step_steps`) to its end, calling
    ``callback(iteration, record, model)`` after each step; returns what it returns."""
    while True:
        try:
            t, rec, model = next(steps)
        except StopIteration as done:
            return cast(FitResult, done.value)
        if callback is not None:
            callback(t, rec, model)


def three_step(
    train: GridDemos,
    *,
    callback: Callable[[int, dict[str, float], GibbsModel], None] | None = None,
    **settings: Any,
) -> FitResult:
    """The strategy of 9.3: :func:`three_step_steps` with the keyword arguments ``settings`` run to the end,
    ``callback(iteration, record, model)`` after each iteration."""
    return run_steps(three_step_steps(train, **settings), callback)


def three_step_steps(
    train: GridDemos,
    *,
    iterations: tuple[int, int, int] = (30, 30, 30),
    step: float = 0.1,
    schedule: str = "sqrt",
    l2: float = 0.0,
    val: GridDemos | None = None,
    w0: float = 1.0,
    resume: tuple[int, int, GibbsModel] | None = None,
    t0: int = 0,
) -> Generator[Step, None, FitResult]:
    """The strategy of 9.3: (1) the Gibbs model (w_v = 0), (2) w_c fixed, the value weights (convex in w_v),
    (3) both jointly; each stage by Algorithm 15 on the NLL, starting from weights ``w0`` (Algorithm 15: 1).

    ``resume=(stage, done, model)`` continues stage ``stage`` (1-3) after its first ``done`` iterations from
    ``model`` (the iterate then) and runs the later stages as an uninterrupted fit would; ``t0`` is the
    iteration number reached before (the yielded numbering goes on from it). Yields and returns as
    :func:`algorithm15_steps`.
    """
    L, d = train.dims
    stage0, done0, model0 = resume if resume is not None else (1, 0, None)
    if stage0 not in (1, 2, 3) or not 0 <= done0 <= iterations[stage0 - 1]:
        raise ValueError(
            f"resume must be (stage 1-3, done <= that stage's iterations, model), got {resume!r}"
        )
    common = dict(step=step, schedule=schedule, l2=l2, val=val, t0=t0)
    hist: list[dict[str, float]] = []
    cur = model0 or GibbsModel("gibbs", np.full(d, w0), np.full(L, w0), tuple(train.lags))
    for stage, kind, update in ((1, "gibbs", "both"), (2, "iohc", "value"), (3, "iohc", "both")):
        if stage < stage0:
            continue
        if stage == 2 and stage0 < 2:  # the value weights start at w0 with the Gibbs model's cost weights
            cur = GibbsModel("iohc", cur.w_c, np.full(L, w0), tuple(train.lags))
        fit = yield from algorithm15_steps(
            train,
            model=kind,
            iterations=iterations[stage - 1],
            init=GibbsModel(kind, cur.w_c, cur.w_v, tuple(train.lags)),
            update=update,
            stage=stage,
            history=hist,
            done=done0 if stage == stage0 else 0,
            **common,  # type: ignore[arg-type]
        )
        cur = fit.model
    return FitResult(cur, hist)
