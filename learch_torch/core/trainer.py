"""The training loop shared by every learner and task: plan, collect impulses, fit, step, validate, log, save.

Per iteration t (1-based): the cached scores give costs c_t for every training example; the objective's
augmented costs are planned in one batched call; the learner fits its direction to the impulses and appends a
term; the caches advance by that term alone; validation plans with the new model. Step 0 logs the initial model
(uniform costs under the exp link: straight-line paths), the baseline every run starts from.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer
from learch_torch.core.evaluation import evaluate, loss_augmented, model_plans
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.learners.base import IterationInput, Learner, state_of
from learch_torch.core.objective import MMPObjective
from learch_torch.core.policy import path_policy
from learch_torch.core.task import FitRun, SelfFitting, TaskHooks
from learch_torch.core.task_fit import TaskFitRun
from learch_torch.engine import RESUME_MUST_MATCH, LoopSettings, check_mode, fit_loop, resume_checkpoint
from learch_torch.io.tensorboard import NullLogger
from learch_torch.planning.elements import planning_seconds
from learch_torch.threads import ThreadGovernor, deterministic_algorithms

__all__ = ["RESUME_MUST_MATCH", "TrainResult", "Trainer"]


@dataclass
class TrainResult:
    """The final model (a :class:`CostFunction`, or the model a task fitted), the metric history (iteration 0
    first), the selected row, the last iteration and whether patience stopped the run."""

    model: Any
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
        monitor: validation metric for early stopping and ``best.pt``.
        mode: ``min`` (lower ``monitor`` is better) or ``max``.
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
        deterministic: reruns equal bit for bit whatever the load: the governor is off and torch runs on a fixed
            count (an integer ``torch_threads``; 1 for ``auto``; torch's own setting, capped at ``threads``, for
            null), with ``torch.use_deterministic_algorithms(True)`` for the run (restored afterwards; on CUDA
            ``CUBLAS_WORKSPACE_CONFIG`` defaults to ``:4096:8``). The planners keep ``threads``: each problem
            is solved by one thread into its own slot, so batch plans do not depend on the thread count. Ray's
            workers get the same fixed count and flag (``learch_torch.distributed.fit_ray``).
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
        backend: ``local`` (this process, threads) or ``ray`` (examples sharded over Ray workers:
            ``learch_torch.distributed.fit_ray``, run by ``learch-train``; docs/scale.md). :meth:`fit` trains
            locally and refuses ``ray``, whose workers build the examples from the task's config.
        ray: Ray settings for ``backend=ray``: ``address`` (null: a local cluster; ``auto``: the running one),
            ``workers``, ``threads_per_worker``.
        feature_cache: a folder for out-of-core example sets (``learch-train`` builds the splits shard by shard
            and memory-maps their features from ``.npy`` files there; ``auto``: ``RUN_DIR/feature_cache``;
            null: in memory; :mod:`learch_torch.core.feature_cache`, docs/scale.md).
    """

    iterations: int = 30
    patience: int | None = None
    monitor: str = "val/objective"
    mode: str = "min"
    eval_every: int = 1
    threads: int | None = None
    torch_threads: int | str | None = "auto"
    deterministic: bool = False
    seed: int = 0
    resume: bool = False
    checkpoint_dir: str = "checkpoints"
    save_every: int = 1
    train_metrics: bool = True
    progress: bool = True
    backend: str = "local"
    ray: dict[str, Any] | None = field(
        default_factory=lambda: {"address": None, "workers": 2, "threads_per_worker": 1, "gpus_per_worker": 0}
    )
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
        check_mode(self.mode)
        if not isinstance(self.deterministic, bool):
            raise ValueError(f"trainer.deterministic must be true or false, got {self.deterministic!r}")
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
        setup and of Ray's actors; the local loop then chooses per iteration, unless ``deterministic``)."""
        if self.torch_threads == "auto":
            return 1
        n = self.torch_threads if isinstance(self.torch_threads, int) else torch.get_num_threads()
        return max(1, min(n, self.thread_budget))

    @property
    def loop_settings(self) -> LoopSettings:
        """The fit loop's rules from these settings (:class:`~learch_torch.engine.LoopSettings`)."""
        same = {f.name: getattr(self, f.name) for f in fields(LoopSettings) if f.name != "checkpoint_dir"}
        return LoopSettings(**same, checkpoint_dir=Path(self.checkpoint_dir) if self.checkpoint_dir else None)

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

        Raises:
            ValueError: ``backend="ray"`` (its workers build the examples from a task config:
                ``learch_torch.distributed.fit_ray`` or ``learch-train trainer.backend=ray``), or no training
                examples.
        """
        if self.backend != "local":
            raise ValueError(
                f"Trainer(backend={self.backend!r}).fit trains on examples in this process; for Ray call "
                "learch_torch.distributed.fit_ray(trainer, learner, task_config) or learch-train "
                "trainer.backend=ray"
            )
        train, val = ExampleSet.of(train), ExampleSet.of(val)
        if not len(train):
            raise ValueError("no training examples: check the task's data (train/ split)")
        return self.drive(
            lambda config, resumed: _Run(
                self, learner, train, val, hooks, logger or NullLogger(), config, resumed
            ),
            hooks,
            config,
            on_iteration,
        )

    def check_local_fit(self, what: str) -> None:
        """Refuse, in one line, a backend other than ``local`` for a model its task fits (``what`` names it)."""
        if self.backend != "local":
            raise ValueError(f"trainer.backend={self.backend}: {what} fits its own model, only locally")

    def fit_task(
        self,
        task: SelfFitting,
        *,
        logger: Any = None,
        config: dict[str, Any] | None = None,
        what: str = "the task",
        on_iteration: Callable[[int, dict[str, float]], None] | None = None,
    ) -> TrainResult:
        """Fit a task's own model (:class:`~learch_torch.core.task.SelfFitting`: pedestrian and taxi
        ``task.model=gibbs|iohc``) in the same fit loop as :meth:`fit`: the same checkpoints, resume, selection
        by ``monitor``/``mode``, ``patience`` and logging.

        Args:
            task: the task.
            logger, config, on_iteration: as :meth:`fit`.
            what: how error messages name the run (``task=taxi with task.model=iohc``).

        Raises:
            ValueError: ``backend`` is not ``local`` (such fits run in this process only).
        """
        self.check_local_fit(what)
        config = config or {}
        resumed = resume_checkpoint(self.loop_settings, config)
        run = TaskFitRun(task, FitRun(self.iterations, self.seed, self.thread_budget), resumed, what)
        out = fit_loop(
            run,
            self.loop_settings,
            config=config,
            logger=logger or NullLogger(),
            resumed=resumed,
            headline=tuple(getattr(task, "headline_metrics", ())),
            on_iteration=on_iteration,
        )
        return TrainResult(run.model, out.history, out.best, out.iterations, out.stopped_early)

    def drive(
        self,
        make_run: Callable[[dict[str, Any], dict[str, Any] | None], Any],
        hooks: TaskHooks | None,
        config: dict[str, Any] | None,
        on_iteration: Callable[[int, dict[str, float]], None] | None,
    ) -> TrainResult:
        """Resume or start the run ``make_run(config, resumed)`` builds (a :class:`_Run`, or the Ray backend's)
        and drive it through the fit loop with this trainer's thread policy (torch threads restored after)."""
        previous = torch.get_num_threads()
        torch.set_num_threads(self.torch_thread_count)
        try:
            with deterministic_algorithms(self.deterministic):
                config = config or {}
                resumed = resume_checkpoint(self.loop_settings, config)
                return self._loop(make_run(config, resumed), hooks, on_iteration, resumed)
        finally:
            torch.set_num_threads(previous)

    def _loop(
        self,
        run: _Run,
        hooks: TaskHooks | None,
        on_iteration: Callable[[int, dict[str, float]], None] | None,
        resumed: dict[str, Any] | None,
    ) -> TrainResult:
        """Iterations ``run.start + 1 .. iterations`` of ``run`` in the fit loop, with the thread governor."""
        governed = self.torch_threads == "auto" and not self.deterministic
        governor = ThreadGovernor(self.thread_budget) if governed else None
        out = fit_loop(
            _Governed(run, governor),
            self.loop_settings,
            config=run.config,
            logger=run.logger,
            resumed=resumed,
            headline=tuple(getattr(hooks, "headline_metrics", ())) if hooks is not None else (),
            on_iteration=on_iteration,
        )
        return TrainResult(run.model, out.history, out.best, out.iterations, out.stopped_early)


class _Governed:
    """A run whose torch thread count the governor chooses before each step (``torch_threads=auto``); rows
    record the count used."""

    def __init__(self, run: _Run, governor: ThreadGovernor | None) -> None:
        self.run, self.governor = run, governor
        self.start, self.family = run.start, run.family

    @property
    def has_validation(self) -> bool:
        return self.run.has_validation

    def initial(self) -> dict[str, float]:
        return self.run.initial()

    def step(self, t: int) -> dict[str, float]:
        if self.governor is not None:
            torch.set_num_threads(self.governor.choose())
        row = self.run.step(t)
        row["time/torch_threads"] = float(torch.get_num_threads())
        return row

    def validate(self, t: int, row: dict[str, float]) -> None:
        self.run.validate(t, row)

    def checkpoint(self) -> dict[str, Any]:
        return self.run.checkpoint()


class _Run:
    """The state of one LEARCH training run (model, score caches, RNG) and its steps: a
    :class:`~learch_torch.engine.Fittable` of the ``learch`` checkpoint family."""

    family = "learch"

    def __init__(
        self,
        trainer: Trainer,
        learner: Learner,
        train: ExampleSet,
        val: ExampleSet,
        hooks: TaskHooks | None,
        logger: Any,
        config: dict[str, Any],
        resumed: dict[str, Any] | None = None,
    ) -> None:
        self._init_run(trainer, learner, hooks, logger, config, len(val))
        self.train, self.val = train, val
        if resumed is not None:
            self._resume(resumed, train.device)
        else:
            self.model = learner.init_model(Standardizer.fit(train.blocks).to(train.device))
            setup = getattr(learner, "setup", None)
            if callable(setup):  # fixed parts of the model fitted to the data (the novelty prior)
                setup(self.model, train, self.generator)
        # a learner may train without its prior and apply it to validation and held-out maps only
        self.train_cache = ScoreCache(
            self.model,
            train.blocks,
            prior=bool(getattr(learner, "train_with_prior", True)),
            shapes=train.shapes,
        )
        self.val_cache = ScoreCache(self.model, val.blocks, shapes=val.shapes)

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
        self.generator = torch.Generator().manual_seed(int(trainer.seed))
        self.start = 0

    @property
    def has_validation(self) -> bool:
        return self.n_val > 0

    def _resume(self, ck: dict[str, Any], device: torch.device | str = "cpu") -> None:
        """Continue from the checkpoint ``ck`` (the fit loop compared its config)."""
        if ck.get("family", "learch") != "learch":
            raise ValueError(
                "trainer.resume=true: last.pt holds a model its task fitted (task.model=...), not a LEARCH cost "
                "function; resume with the same task.model or start a new run directory"
            )
        self.model = CostFunction.from_state_dict(ck["model"], device)
        self.start = int(ck["iteration"])
        self.generator.set_state(ck["rng"]["torch"])
        if hasattr(
            self.learner, "load_state_dict"
        ):  # learners with state of their own (iterate averages, ...)
            self.learner.load_state_dict(ck.get("learner", {}))

    # ------------------------------------------------------------------ pieces of an iteration
    @staticmethod
    def costs(model: CostFunction, cache: ScoreCache, examples: ExampleSet) -> list[np.ndarray]:
        """Per example (M_i,) costs from the cached per-block scores."""
        return examples.costs(lambda b, _block: cache.score(b), model.costs_from_score)

    def checkpoint(self) -> dict[str, Any]:
        """The model, the objective, the RNG and the learner's and task's state (the ``learch`` family)."""
        learner_state = state_of(self.learner)
        task_state = state_of(self.hooks) if self.hooks is not None else None
        return {
            "model": self.model.state_dict(),
            "objective": self.objective.state_dict(),
            "rng": {"torch": self.generator.get_state()},
            **({"learner": learner_state} if learner_state is not None else {}),
            **({"task_state": task_state} if task_state is not None else {}),
        }

    def initial(self) -> dict[str, float]:
        """Iteration 0: the initial model's validation metrics."""
        return self.evaluate_val(())[0] if self.n_val else {}

    def step(self, t: int) -> dict[str, float]:
        """Plan, let the learner step, advance the caches; returns the iteration's metrics row."""
        trainer, train, model = self.trainer, self.train, self.model
        row: dict[str, float] = {"iteration": t}
        t0 = time.perf_counter()
        costs = self.costs(model, self.train_cache, train)
        t1 = time.perf_counter()
        if path_policy(model) is None:
            aug_plans, obj = loss_augmented(train, costs, self.objective, trainer.thread_budget)
        else:  # a policy learns from the demonstrated moves (its stats give train/objective): no plans
            aug_plans, obj = [], [float("nan")]
        tm = time.perf_counter()
        if trainer.train_metrics and self.hooks is not None:
            plans = model_plans(model, train, costs, trainer.thread_budget)
            row.update({f"train/{k}": v for k, v in self.hooks.metrics(train, costs, plans).items()})
        t2 = time.perf_counter()
        scores = train.split(self.train_cache.scores)
        planned = planning_seconds()
        out = self.learner.update(model, IterationInput(t, train, scores, aug_plans, self.generator))
        replanned = planning_seconds() - planned  # plans inside the step (MmpBoost, averaged linear MMP)
        t3 = time.perf_counter()
        model.append(out.term.fn, out.term.alpha, out.term.decay)
        self.train_cache.advance(model.terms[-1])
        self.val_cache.advance(model.terms[-1])
        t4 = time.perf_counter()
        row["train/objective"] = float(np.mean(obj))
        row.update(out.stats)
        row.update(
            {
                "time/cost_eval": (t1 - t0) + (t4 - t3),
                "time/planning": (tm - t1) + replanned,
                "time/metrics": t2 - tm,
                "time/fitting": (t3 - t2) - replanned,
            }
        )
        if out.impulses is not None:
            self.logger.histogram("impulses/weights", out.impulses.signed.cpu().numpy(), t)
        return row

    def evaluate_val(self, render: Sequence[int]) -> tuple[dict[str, float], dict[int, np.ndarray]]:
        """``val/`` metrics of the current model and the pictures of the validation examples ``render``."""
        vcosts = self.costs(self.model, self.val_cache, self.val)
        vals, vaug, vplans = evaluate(
            self.val, vcosts, self.objective, self.hooks, self.trainer.thread_budget, "val/", self.model
        )
        pictures = {}
        if self.hooks is not None and vplans:
            for i in render:
                pictures[i] = self.hooks.render(self.val[i], vcosts[i], vaug[i] if vaug else None, vplans[i])
        return vals, pictures

    def validate(self, t: int, row: dict[str, float]) -> None:
        """Validation metrics into ``row`` and the pictures of the logger's validation examples."""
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
