"""The training loop shared by every learner and task: plan, collect impulses, fit, step, validate, log, save.

Per iteration t (1-based): the cached scores give costs c_t for every training example; the objective's
augmented costs are planned in one batched call; the learner fits its direction to the impulses and appends a
term; the caches advance by that term alone; validation plans with the new model. Step 0 logs the initial model
(uniform costs under the exp link: straight-line paths), the baseline every run starts from.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer
from learch_torch.core.evaluation import evaluate, loss_augmented, plan_examples
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.learners.base import IterationInput, Learner, state_of
from learch_torch.core.objective import MMPObjective
from learch_torch.core.task import TaskHooks
from learch_torch.io.checkpoint import load_checkpoint, save_checkpoint
from learch_torch.io.tensorboard import NullLogger
from learch_torch.threads import ThreadGovernor

RESUME_MUST_MATCH = ("task", "learner", "regressor", "seed")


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
        threads: the run's CPU thread budget (None: the CPUs this process may use, ``os.sched_getaffinity``).
            The batched planner uses up to ``threads`` threads; torch uses ``torch_threads`` of them. Planning and
            fitting alternate, so the two share one budget instead of oversubscribing the cores.
        torch_threads: torch intra-op threads while training (restored afterwards). ``auto`` (default): before
            each iteration, the cores of the budget that other processes left free since the last measurement
            (at least 0.1 s back: fast iterations keep the previous count;
            :class:`~learch_torch.threads.ThreadGovernor`): all of them on an idle machine (1.6x faster per
            iteration than one thread on 2 cores), one when another job holds a core (two threads were then 1.6x
            slower than one: an OpenMP region waits for the thread whose core is taken). An integer fixes the
            count (capped at ``threads``) and makes runs bitwise repeatable whatever the load (torch's float32
            reductions split by thread: different counts differ in the last bits); null leaves torch's own
            setting, capped at ``threads``. GPU fits are unaffected.
        seed: seeds the regressor fits (the only randomness of training).
        resume: continue from ``checkpoint_dir/last.pt`` if it exists.
        checkpoint_dir: where ``last.pt`` and ``best.pt`` go ('' disables checkpoints).
        save_every: write ``last.pt`` every this many iterations and after the last one (1: every iteration).
            Each write is a full checkpoint with an fsync; for runs of many fast iterations that is most of the
            time. A killed run resumes from the last written iteration (``best.pt`` is still written whenever
            the monitored metric improves; without validation data it is the newest model, written with
            ``last.pt``).
        train_metrics: also plan the unaugmented training problems for train metrics (cost ratio, match).
        progress: show a console progress bar.
        backend: ``local`` (this process, threads) or ``ray`` (examples sharded over Ray workers;
            ``learch_torch.distributed.fit_ray``, run by ``learch-train``; docs/scale.md).
        ray: Ray settings for ``backend=ray``: ``address`` (null: a local cluster; ``auto``: the running one),
            ``workers``, ``threads_per_worker``.
        feature_cache: a folder for out-of-core example sets (``learch-train`` builds the splits shard by shard
            and memory-maps their features from ``.npy`` files there; ``auto``: ``RUN_DIR/feature_cache``;
            null: in memory; :mod:`learch_torch.core.feature_cache`, docs/scale.md).
    """

    iterations: int = 30
    patience: int | None = None
    monitor: str = "val/objective"
    eval_every: int = 1
    threads: int | None = None
    torch_threads: int | str | None = "auto"
    seed: int = 0
    resume: bool = False
    checkpoint_dir: str = "checkpoints"
    save_every: int = 1
    train_metrics: bool = True
    progress: bool = True
    backend: str = "local"
    ray: dict[str, Any] | None = None
    feature_cache: str | None = None

    def __post_init__(self) -> None:
        if self.backend not in ("local", "ray"):
            raise ValueError(f"trainer.backend must be local or ray, got {self.backend!r}")
        if not isinstance(self.iterations, int) or self.iterations < 0:
            raise ValueError(f"trainer.iterations must be a non-negative integer, got {self.iterations!r}")
        for name in ("eval_every", "save_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"trainer.{name} must be a positive integer, got {value!r}")
        if self.patience is not None and (not isinstance(self.patience, int) or self.patience < 1):
            raise ValueError(f"trainer.patience must be a positive integer or null, got {self.patience!r}")
        for name in ("threads", "torch_threads"):
            value = getattr(self, name)
            if name == "torch_threads" and value == "auto":
                continue
            if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < 1):
                extra = ", auto" if name == "torch_threads" else ""
                raise ValueError(f"trainer.{name} must be a positive integer{extra} or null, got {value!r}")

    @property
    def thread_budget(self) -> int:
        """CPU threads the run may use: ``threads``, or the CPUs available to this process."""
        if self.threads is not None:
            return self.threads
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # not on Linux
            return max(1, os.cpu_count() or 1)

    @property
    def torch_thread_count(self) -> int:
        """Torch intra-op threads during training (see ``torch_threads``); with ``auto``, 1 (the count of the
        setup and of Ray's actors; the local loop then chooses per iteration)."""
        if self.torch_threads == "auto":
            return 1
        n = self.torch_threads if isinstance(self.torch_threads, int) else torch.get_num_threads()
        return max(1, min(n, self.thread_budget))

    # ------------------------------------------------------------------ main loop
    def fit(
        self,
        learner: Learner,
        train: ExampleSet | Sequence[Example],
        val: ExampleSet | Sequence[Example] = (),
        *,
        hooks: TaskHooks | None = None,
        logger: Any = None,
        config: dict[str, Any] | None = None,
        on_iteration: Callable[[int, dict[str, float]], None] | None = None,
    ) -> TrainResult:
        """Train ``learner`` on ``train``, validating on ``val``; returns the final model and metric history.

        Args:
            learner: any :class:`~learch_torch.core.learners.base.Learner`.
            train, val: the examples (an :class:`ExampleSet`, or examples grouped by :meth:`ExampleSet.of`).
            hooks: the task's metrics and pictures (None: the objective only).
            logger: scalars, images and histograms sink (None: nothing is logged).
            config: the resolved run config, saved in checkpoints and compared on resume.
            on_iteration: called with (t, metrics row) after each iteration.
        """
        train, val = ExampleSet.of(train), ExampleSet.of(val)
        if not len(train):
            raise ValueError("no training examples: check the task's data (train/ split)")
        previous = torch.get_num_threads()
        torch.set_num_threads(self.torch_thread_count)
        try:
            return self._fit(learner, train, val, hooks, logger, config, on_iteration)
        finally:
            torch.set_num_threads(previous)

    def _fit(
        self,
        learner: Learner,
        train: ExampleSet,
        val: ExampleSet,
        hooks: TaskHooks | None,
        logger: Any,
        config: dict[str, Any] | None,
        on_iteration: Callable[[int, dict[str, float]], None] | None,
    ) -> TrainResult:
        run = _Run(self, learner, train, val, hooks, logger or NullLogger(), config or {})
        return self._loop(run, hooks, on_iteration)

    def _loop(
        self,
        run: _Run,
        hooks: TaskHooks | None,
        on_iteration: Callable[[int, dict[str, float]], None] | None,
    ) -> TrainResult:
        """Iterations ``run.start + 1 .. iterations`` of ``run`` (a :class:`_Run`, or the Ray backend's)."""
        governor = ThreadGovernor(self.thread_budget) if self.torch_threads == "auto" else None
        if run.start == 0:
            run.record_initial()
        bar = _progress(self.progress, run.start, self.iterations, _progress_keys(hooks))
        stopped = False
        for t in range(run.start + 1, self.iterations + 1):
            if governor is not None:
                torch.set_num_threads(governor.choose())
            row = run.iteration(t)
            row["time/torch_threads"] = float(torch.get_num_threads())
            if run.n_val and (t % self.eval_every == 0 or t == self.iterations):
                run.validate(t, row)
            stopped = self.patience is not None and run.bad >= self.patience
            save = t % self.save_every == 0 or t == self.iterations or stopped
            if not run.n_val:
                run.best = dict(row)  # nothing to validate on: the newest model is the best we know
                if save:
                    run.save("best.pt", t)
            run.history.append(row)
            run.logger.scalars({k: v for k, v in row.items() if k != "iteration"}, t)
            if save:
                run.save("last.pt", t)
            if on_iteration is not None:
                on_iteration(t, row)
            bar.update(row)
            if stopped:
                break
        bar.close()
        last = run.history[-1]["iteration"] if run.history else run.start
        return TrainResult(run.model, run.history, run.best, int(last), stopped)


class _Run:
    """The state of one training run (model, score caches, history, best) and its steps."""

    def __init__(
        self,
        trainer: Trainer,
        learner: Learner,
        train: ExampleSet,
        val: ExampleSet,
        hooks: TaskHooks | None,
        logger: Any,
        config: dict[str, Any],
    ) -> None:
        self._init_run(trainer, learner, hooks, logger, config, len(val))
        self.train, self.val = train, val
        if not self._resume_if_asked(train.device):
            self.model = learner.init_model(Standardizer.fit(train.blocks).to(train.device))
            setup = getattr(learner, "setup", None)
            if callable(setup):  # fixed parts of the model fitted to the data (the novelty prior)
                setup(self.model, train, self.generator)
        # a learner may train without its prior and apply it to validation and held-out maps only
        self.train_cache = ScoreCache(
            self.model, train.blocks, prior=bool(getattr(learner, "train_with_prior", True))
        )
        self.val_cache = ScoreCache(self.model, val.blocks)

    def _init_run(
        self,
        trainer: Trainer,
        learner: Learner,
        hooks: TaskHooks | None,
        logger: Any,
        config: dict[str, Any],
        n_val: int,
    ) -> None:
        """The state every run starts with (shared with the Ray backend's run)."""
        self.trainer, self.learner, self.n_val = trainer, learner, int(n_val)
        self.hooks, self.logger, self.config = hooks, logger, config
        self.objective: MMPObjective = learner.objective
        self.ckdir = Path(trainer.checkpoint_dir) if trainer.checkpoint_dir else None
        self.generator = torch.Generator().manual_seed(int(trainer.seed))
        self.history: list[dict[str, float]] = []
        self.best: dict[str, float] = {}
        self.start, self.bad = 0, 0

    def _resume_if_asked(self, device: torch.device | str) -> bool:
        """Continue from ``last.pt`` when ``trainer.resume`` and it exists (returns whether it did)."""
        if self.trainer.resume and self.ckdir is not None and (self.ckdir / "last.pt").is_file():
            self._resume(load_checkpoint(self.ckdir / "last.pt"), device)
            return True
        return False

    def _resume(self, ck: dict[str, Any], device: torch.device | str = "cpu") -> None:
        _check_resume_config(ck["config"], self.config)
        self.model = CostFunction.from_state_dict(ck["model"], device)
        self.start = int(ck["iteration"])
        self.generator.set_state(ck["rng"]["torch"])
        self.history, self.best, self.bad = list(ck["history"]), dict(ck["best"]), int(ck["bad"])
        if hasattr(
            self.learner, "load_state_dict"
        ):  # learners with state of their own (iterate averages, ...)
            self.learner.load_state_dict(ck.get("learner", {}))

    # ------------------------------------------------------------------ pieces of an iteration
    @staticmethod
    def costs(model: CostFunction, cache: ScoreCache, examples: ExampleSet) -> list[np.ndarray]:
        """Per example (M_i,) costs from the cached per-block scores."""
        return examples.costs(lambda b, _block: cache.score(b), model.costs_from_score)

    def save(self, name: str, t: int) -> None:
        """Write ``checkpoints/NAME`` atomically (no-op without a checkpoint directory)."""
        if self.ckdir is None:
            return
        learner_state = state_of(self.learner)
        task_state = state_of(self.hooks) if self.hooks is not None else None
        save_checkpoint(
            self.ckdir / name,
            {
                "config": self.config,
                "model": self.model.state_dict(),
                "objective": self.objective.state_dict(),
                "iteration": t,
                "rng": {"torch": self.generator.get_state()},
                "history": self.history,
                "best": self.best,
                "bad": self.bad,
                **({"learner": learner_state} if learner_state is not None else {}),
                **({"task_state": task_state} if task_state is not None else {}),
            },
        )

    def record_initial(self) -> None:
        """Iteration 0: the initial model's validation metrics, saved as both checkpoints."""
        row: dict[str, float] = {"iteration": 0}
        if self.n_val:
            vals, _ = self.evaluate_val(())
            row.update(vals)
            monitor = self.trainer.monitor
            if monitor not in row:
                known = sorted(k for k in row if k.startswith("val/"))
                raise ValueError(
                    f"trainer.monitor={monitor} is not a validation metric of this task; known: {known}"
                )
        self.history.append(row)
        self.logger.scalars({k: v for k, v in row.items() if k != "iteration"}, 0)
        self.best = dict(row)
        self.save("best.pt", 0)
        self.save("last.pt", 0)

    def iteration(self, t: int) -> dict[str, float]:
        """Plan, let the learner step, advance the caches; returns the iteration's metrics row."""
        trainer, train, model = self.trainer, self.train, self.model
        row: dict[str, float] = {"iteration": t}
        t0 = time.perf_counter()
        costs = self.costs(model, self.train_cache, train)
        t1 = time.perf_counter()
        aug_plans, obj = loss_augmented(train, costs, self.objective, trainer.thread_budget)
        if trainer.train_metrics and self.hooks is not None:
            plans = plan_examples(train, costs, trainer.thread_budget)
            row.update({f"train/{k}": v for k, v in self.hooks.metrics(train, costs, plans).items()})
        t2 = time.perf_counter()
        scores = train.split(self.train_cache.scores)
        out = self.learner.update(model, IterationInput(t, train, scores, aug_plans, self.generator))
        t3 = time.perf_counter()
        model.append(out.term.fn, out.term.alpha, out.term.decay)
        self.train_cache.advance(model.terms[-1])
        self.val_cache.advance(model.terms[-1])
        t4 = time.perf_counter()
        row["train/objective"] = float(np.mean(obj))
        row.update(out.stats)
        row.update(
            {"time/cost_eval": (t1 - t0) + (t4 - t3), "time/planning": t2 - t1, "time/fitting": t3 - t2}
        )
        if out.impulses is not None:
            self.logger.histogram("impulses/weights", out.impulses.signed.cpu().numpy(), t)
        return row

    def evaluate_val(self, render: Sequence[int]) -> tuple[dict[str, float], dict[int, np.ndarray]]:
        """``val/`` metrics of the current model and the pictures of the validation examples ``render``."""
        vcosts = self.costs(self.model, self.val_cache, self.val)
        vals, vaug, vplans = evaluate(
            self.val, vcosts, self.objective, self.hooks, self.trainer.thread_budget, "val/"
        )
        pictures = {}
        if self.hooks is not None and vplans:
            for i in render:
                pictures[i] = self.hooks.render(self.val[i], vcosts[i], vaug[i], vplans[i])
        return vals, pictures

    def validate(self, t: int, row: dict[str, float]) -> None:
        """Validation metrics into ``row``, pictures, ``best.pt`` and the early-stopping count."""
        t5 = time.perf_counter()
        every = getattr(self.logger, "images_every", 0)
        render: Sequence[int] = ()
        if self.hooks is not None and every and t % every == 0:
            render = range(min(self.logger.num_images, self.n_val))
        vals, pictures = self.evaluate_val(render)
        row.update(vals)
        row["time/validation"] = time.perf_counter() - t5
        for i in render:
            if i in pictures:
                self.logger.image(f"val/costmap_{i}", pictures[i], t)
        monitor = self.trainer.monitor
        if monitor in row and (monitor not in self.best or row[monitor] < self.best[monitor]):
            self.best, self.bad = dict(row), 0
            self.save("best.pt", t)
        else:
            self.bad += 1


def _progress_keys(hooks: TaskHooks | None) -> tuple[str, ...]:
    headline = tuple(getattr(hooks, "headline_metrics", ())) if hooks is not None else ()
    return ("train/objective", "val/objective", *(f"val/{k}" for k in headline))


def _check_resume_config(saved: dict[str, Any], current: dict[str, Any]) -> None:
    diff = [k for k in RESUME_MUST_MATCH if k in saved and k in current and saved[k] != current[k]]
    if diff:
        raise ValueError(
            f"trainer.resume=true but the config differs from the checkpoint's in {diff}; resume with the same "
            "task, learner, regressor and seed, or start a new run directory"
        )


class _progress:
    """A tqdm bar showing iteration and key metrics (silent when disabled or when stderr is not a terminal, so
    logs are not filled with bar redraws)."""

    def __init__(self, enabled: bool, start: int, total: int, keys: Sequence[str]) -> None:
        self.keys = tuple(keys)
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=start, desc="LEARCH", unit="it", dynamic_ncols=True)

    def update(self, row: dict[str, float]) -> None:
        if self._bar is not None:
            self._bar.set_postfix(
                {
                    k.split("/", 1)[0][0] + ":" + k.split("/", 1)[1]: f"{row[k]:.3g}"
                    for k in self.keys
                    if k in row
                }
            )
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
