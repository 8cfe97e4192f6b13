"""The training loop shared by every learner and task: plan, collect impulses, fit, step, validate, log, save.

Per iteration t (1-based): the cached scores give costs c_t for every training example; the loss-augmented
costs are planned in one batched call; the learner fits its direction to the impulses and appends a term; the
caches advance by that term alone; validation plans with the new model. Step 0 logs the initial model
(uniform costs under the exp link: straight-line paths), the baseline every run starts from.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer
from learch_torch.core.evaluation import evaluate, example_costs, loss_augmented, plan_examples
from learch_torch.core.example import Example
from learch_torch.core.learners import IterationInput, Learner
from learch_torch.io.checkpoint import load_checkpoint, save_checkpoint
from learch_torch.io.tensorboard import NullLogger
from learch_torch.planning.elements import ElementPlan

RESUME_MUST_MATCH = ("task", "learner", "regressor", "seed")


class TaskHooks(Protocol):
    """What a task offers the trainer (all optional beyond ``metrics``)."""

    def metrics(
        self, examples: Sequence[Example], costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]: ...

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan, plan: ElementPlan
    ) -> np.ndarray: ...


@dataclass
class TrainResult:
    model: CostFunction
    history: list[dict[str, float]]
    best: dict[str, float]
    iterations: int
    stopped_early: bool = False


@dataclass
class Trainer:
    """Runs a learner on examples.

    Args:
        iterations: total iterations T.
        patience: stop when ``monitor`` has not improved for this many validations (None: never).
        monitor: validation metric for early stopping and ``best.pt`` (lower is better).
        eval_every: validate every this many iterations.
        threads: planner threads (None: all CPUs available).
        seed: seeds the regressor fits (the only randomness of training).
        resume: continue from ``checkpoint_dir/last.pt`` if it exists.
        checkpoint_dir: where ``last.pt`` and ``best.pt`` go ('' disables checkpoints).
        train_metrics: also plan the unaugmented training problems for train metrics (cost ratio, match).
        progress: show a console progress bar.
    """

    iterations: int = 30
    patience: int | None = None
    monitor: str = "val/objective"
    eval_every: int = 1
    threads: int | None = None
    seed: int = 0
    resume: bool = False
    checkpoint_dir: str = "checkpoints"
    train_metrics: bool = True
    progress: bool = True
    _history: list[dict[str, float]] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.iterations, int) or self.iterations < 0:
            raise ValueError(f"trainer.iterations must be a non-negative integer, got {self.iterations!r}")
        if not isinstance(self.eval_every, int) or self.eval_every < 1:
            raise ValueError(f"trainer.eval_every must be a positive integer, got {self.eval_every!r}")
        if self.patience is not None and (not isinstance(self.patience, int) or self.patience < 1):
            raise ValueError(f"trainer.patience must be a positive integer or null, got {self.patience!r}")

    def _costs(self, model: CostFunction, cache: ScoreCache, examples: Sequence[Example]) -> list[np.ndarray]:
        return example_costs(examples, cache.score, model.costs_from_score)

    # ------------------------------------------------------------------ main loop
    def fit(
        self,
        learner: Learner,
        train: Sequence[Example],
        val: Sequence[Example] = (),
        *,
        hooks: TaskHooks | None = None,
        logger: Any = None,
        config: dict[str, Any] | None = None,
        on_iteration: Callable[[int, dict[str, float]], None] | None = None,
    ) -> TrainResult:
        """Train ``learner`` on ``train``, validating on ``val``; returns the final model and metric history."""
        if not train:
            raise ValueError("no training examples: check the task's data (train/ split)")
        logger = logger or NullLogger()
        config = config or {}
        ckdir = Path(self.checkpoint_dir) if self.checkpoint_dir else None
        generator = torch.Generator().manual_seed(int(self.seed))
        device = train[0].features.device  # the model lives where the features do
        history: list[dict[str, float]] = []
        best: dict[str, float] = {}
        start, bad = 0, 0
        resumed = self.resume and ckdir is not None and (ckdir / "last.pt").is_file()
        if resumed:
            ck = load_checkpoint(ckdir / "last.pt")
            _check_resume_config(ck["config"], config)
            model = CostFunction.from_state_dict(ck["model"], device)
            start = int(ck["iteration"])
            generator.set_state(ck["rng"]["torch"])
            history, best, bad = list(ck["history"]), dict(ck["best"]), int(ck["bad"])
            if hasattr(
                learner, "load_state_dict"
            ):  # learners with state of their own (iterate averages, ...)
                learner.load_state_dict(ck.get("learner", {}))
        else:
            model = learner.init_model(Standardizer.fit(_unique_blocks(train)).to(device))
        train_cache = ScoreCache(model, [ex.features for ex in train])
        val_cache = ScoreCache(model, [ex.features for ex in val])
        floor = learner.loss_floor

        def save(name: str, t: int) -> None:
            if ckdir is None:
                return
            save_checkpoint(
                ckdir / name,
                {
                    "config": config,
                    "model": model.state_dict(),
                    "iteration": t,
                    "rng": {"torch": generator.get_state()},
                    "history": history,
                    "best": best,
                    "bad": bad,
                    **({"learner": learner.state_dict()} if hasattr(learner, "state_dict") else {}),
                },
            )

        if start == 0:
            row = {"iteration": 0}
            if val:
                vals, _, _ = evaluate(
                    val, self._costs(model, val_cache, val), floor, hooks, self.threads, "val/"
                )
                row.update(vals)
            history.append(row)
            logger.scalars({k: v for k, v in row.items() if k != "iteration"}, 0)
            best = dict(row)
            save("best.pt", 0)
            save("last.pt", 0)

        bar = _progress(self.progress, start, self.iterations)
        stopped = False
        for t in range(start + 1, self.iterations + 1):
            row: dict[str, float] = {"iteration": t}
            t0 = time.perf_counter()
            costs = self._costs(model, train_cache, train)
            t1 = time.perf_counter()
            aug_plans, obj = loss_augmented(train, costs, floor, self.threads)
            if self.train_metrics and hooks is not None:
                plans = plan_examples(train, costs, self.threads)
                row.update({f"train/{k}": v for k, v in hooks.metrics(train, costs, plans).items()})
            t2 = time.perf_counter()
            out = learner.update(
                model,
                IterationInput(
                    t, train, [train_cache.score(ex.features) for ex in train], aug_plans, generator
                ),
            )
            t3 = time.perf_counter()
            model.append(out.term.fn, out.term.alpha, out.term.decay)
            train_cache.advance(model.terms[-1])
            val_cache.advance(model.terms[-1])
            t4 = time.perf_counter()
            row["train/objective"] = float(np.mean(obj))
            row.update(out.stats)
            row.update(
                {"time/cost_eval": (t1 - t0) + (t4 - t3), "time/planning": t2 - t1, "time/fitting": t3 - t2}
            )
            if out.impulses is not None:
                logger.histogram("impulses/weights", out.impulses.signed.cpu().numpy(), t)
            if val and (t % self.eval_every == 0 or t == self.iterations):
                t5 = time.perf_counter()
                vcosts = self._costs(model, val_cache, val)
                vals, vaug, vplans = evaluate(val, vcosts, floor, hooks, self.threads, "val/")
                row.update(vals)
                row["time/validation"] = time.perf_counter() - t5
                if (
                    hasattr(hooks, "render")
                    and logger.images_every
                    and t % logger.images_every == 0
                    and vplans
                ):
                    for i in range(min(logger.num_images, len(val))):
                        logger.image(
                            f"val/costmap_{i}", hooks.render(val[i], vcosts[i], vaug[i], vplans[i]), t
                        )
                if self.monitor in row and (
                    self.monitor not in best or row[self.monitor] < best[self.monitor]
                ):
                    best, bad = dict(row), 0
                    save("best.pt", t)
                else:
                    bad += 1
            elif not val:
                best = dict(row)  # nothing to validate on: the newest model is the best we know
                save("best.pt", t)
            history.append(row)
            logger.scalars({k: v for k, v in row.items() if k != "iteration"}, t)
            save("last.pt", t)
            if on_iteration is not None:
                on_iteration(t, row)
            bar.update(row)
            if self.patience is not None and bad >= self.patience:
                stopped = True
                break
        bar.close()
        return TrainResult(model, history, best, history[-1]["iteration"] if history else start, stopped)


def _unique_blocks(examples: Sequence[Example]) -> list[torch.Tensor]:
    seen: dict[int, torch.Tensor] = {}
    for ex in examples:
        seen.setdefault(id(ex.features), ex.features)
    return list(seen.values())


def _check_resume_config(saved: dict[str, Any], current: dict[str, Any]) -> None:
    diff = [k for k in RESUME_MUST_MATCH if k in saved and k in current and saved[k] != current[k]]
    if diff:
        raise ValueError(
            f"trainer.resume=true but the config differs from the checkpoint's in {diff}; resume with the same "
            "task, learner, regressor and seed, or start a new run directory"
        )


class _progress:
    """A tqdm bar showing iteration and key metrics (silent when disabled)."""

    KEYS = ("train/objective", "val/objective", "val/cost_ratio", "val/path_match")

    def __init__(self, enabled: bool, start: int, total: int) -> None:
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=start, desc="LEARCH", unit="it", dynamic_ncols=True)

    def update(self, row: dict[str, float]) -> None:
        if self._bar is not None:
            self._bar.set_postfix(
                {
                    k.split("/", 1)[0][0] + ":" + k.split("/", 1)[1]: f"{row[k]:.3g}"
                    for k in self.KEYS
                    if k in row
                }
            )
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
