"""The Ray backend: shards of examples on Ray actors, one functional-gradient fit on the driver.

Each actor (:class:`ShardWorker`) instantiates the task from its config and builds the split's examples itself,
keeping the feature blocks of its shard only (whole blocks: the paths of one image stay together), so features
are computed where they live and never shipped. Per iteration the driver puts the newest :class:`Term` (its
``function_state``) in the object store once; every actor advances its :class:`ScoreCache` by that term alone
(as the local cache does), plans its loss-augmented problems with the compiled planner and returns only what the
learner needs: the impulse rows (raw features of the touched elements), their coefficients, the per-example
objective terms and per-example metrics. The driver concatenates the impulses in global example order and
standardises them with the model's standardiser, so the fitted regressor equals the local one bit for bit.

The standardiser is fitted from per-block sums and sums of squared deviations computed on the actors and added
in block order, the same two passes and the same additions as :meth:`Standardizer.fit` (bitwise equal).

Metrics: every actor calls the task's ``metrics`` on each of its examples alone, and the driver averages each
key over the examples that report it (keys starting with ``median_`` take the median). That equals the local
value exactly for metrics that are means over examples (navigation, footstep, argmin, grasp); a task whose
metrics are not may offer ``combine_metrics(records) -> dict`` (one record per example, in example order).

A worker that dies (or is killed) is replaced: a new actor rebuilds its shard from the task config (features
recomputed), loads the driver's current model and repeats the call, so the run continues with the same results.
"""

from __future__ import annotations

import os
import pickle
import resource
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer, Term
from learch_torch.core.evaluation import loss_augmented, plan_examples
from learch_torch.core.example import ExampleSet
from learch_torch.core.impulses import ImpulseSet, example_impulses
from learch_torch.core.learners.base import IterationOutput, state_of
from learch_torch.core.learners.functional_gradient import FunctionalGradientLearch
from learch_torch.core.regressors import function_from_state, function_state
from learch_torch.core.trainer import (
    Trainer,
    TrainResult,
    _check_resume_config,
    _progress,
    _progress_keys,
    _Run,
)
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.io.tensorboard import NullLogger

RAY_EXTRA_ERROR = "trainer.backend=ray needs Ray: pip install 'learch-torch[ray]' (or pip install 'ray>=2.9')"
RAY_LEARNERS_ERROR = "trainer.backend=ray supports learner=exp_learch|additive for now"
MAX_REPLACEMENTS = 3


def require_ray() -> Any:
    """The ``ray`` module, or an ImportError naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ImportError(RAY_EXTRA_ERROR) from None
    return ray


def check_ray_learner(learner: Any) -> FunctionalGradientLearch:
    """``learner`` if the Ray backend can train it (functional-gradient LEARCH without a novelty prior).

    Raises:
        ValueError: one line naming the supported learners (or the unsupported setting).
    """
    if (
        not isinstance(learner, FunctionalGradientLearch)
        or type(learner).update is not FunctionalGradientLearch.update
    ):
        raise ValueError(RAY_LEARNERS_ERROR)
    if learner.novelty:
        raise ValueError(
            "trainer.backend=ray does not support learner.novelty > 0 yet (the prior is fitted on every "
            "demonstrated row); use trainer.backend=local"
        )
    return learner


# ---------------------------------------------------------------------------------------------- sharding
def assign_blocks(weights: Sequence[float], num_shards: int) -> np.ndarray:
    """Owner shard of each block: contiguous runs of blocks with about equal total weight.

    Block b goes to shard ``floor(num_shards * W_<b / W)`` (W_<b: the weight before it): deterministic, contiguous in block order
    and balanced to within one block.

    Args:
        weights: (B,) non-negative work per block (rows times the planning problems on them).
        num_shards: number of shards (>= 1).

    Returns:
        (B,) int64 shard index of each block.
    """
    if num_shards < 1:
        raise ValueError(f"num_shards must be >= 1, got {num_shards}")
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) == 0:
        return np.zeros(0, np.int64)
    if w.sum() <= 0:
        w = np.ones_like(w)
    before = np.cumsum(w) - w
    return np.minimum((num_shards * before / w.sum()).astype(np.int64), num_shards - 1)


def take_shard(
    examples: ExampleSet, shard: int, num_shards: int
) -> tuple[ExampleSet, np.ndarray, np.ndarray]:
    """The examples of one shard, on whole feature blocks.

    Returns:
        (the shard's ExampleSet on its blocks, (n,) global example indices, (b,) global block indices).
    """
    counts = np.bincount(examples.block_of, minlength=len(examples.blocks))
    work = [b.shape[0] * (1 + int(c)) for b, c in zip(examples.blocks, counts, strict=True)]
    owner = assign_blocks(work, num_shards)
    blocks = np.flatnonzero(owner == shard).astype(np.int64)
    local = {int(b): k for k, b in enumerate(blocks)}
    ids = np.flatnonzero(np.isin(examples.block_of, blocks)).astype(np.int64)
    sub = ExampleSet(
        [examples.blocks[int(b)] for b in blocks],
        [examples[int(i)] for i in ids],
        [local[int(examples.block_of[i])] for i in ids],
        examples.offsets[ids].tolist(),
    )
    return sub, ids, blocks


def combine_metrics(records: Sequence[Mapping[str, float]], hooks: Any = None) -> dict[str, float]:
    """One metrics dict from per-example records (in example order).

    The task's ``combine_metrics(records)`` when it has one; else each key's mean over the records holding it
    (``median_*`` keys: the median), which equals the task's own value for metrics that are per-example means.
    """
    fn = getattr(hooks, "combine_metrics", None)
    if callable(fn):
        return dict(fn(list(records)))
    keys: list[str] = []
    for r in records:
        keys += [k for k in r if k not in keys]
    out = {}
    for k in keys:
        values = [r[k] for r in records if k in r]
        out[k] = float(np.median(values)) if k.startswith("median_") else float(np.mean(values))
    return out


def _rss_bytes() -> int:
    """Resident memory of this process now (bytes)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):  # not on Linux: the peak instead
        return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


# ---------------------------------------------------------------------------------------------- the actor
class ShardWorker:
    """One shard of the training and validation examples, its model copy and score caches (a Ray actor).

    Args:
        task_config: the task's resolved config (a mapping with ``_target_``), instantiated here.
        shard, num_shards: which shard of each split this worker holds.
        torch_threads: torch intra-op threads (the trainer's ``torch_thread_count``, so cost evaluation is
            bitwise the local one).
        plan_threads: planner threads of this worker.
    """

    def __init__(
        self,
        task_config: Mapping[str, Any],
        shard: int,
        num_shards: int,
        torch_threads: int = 1,
        plan_threads: int = 1,
    ) -> None:
        from omegaconf import OmegaConf

        from learch_torch.apps.common import build_task

        torch.set_num_threads(int(torch_threads))
        t0 = time.perf_counter()
        self.shard, self.plan_threads = int(shard), int(plan_threads)
        self.task = build_task(OmegaConf.create(dict(task_config)), "task")
        full = self.task.examples("train")
        self.n_train, self.n_train_blocks = len(full), len(full.blocks)
        self.train, self.train_ids, self.train_blocks = take_shard(full, shard, num_shards)
        del full
        full = self.task.examples("val")
        self.n_val = len(full)
        self.val, self.val_ids, _ = take_shard(full, shard, num_shards)
        del full
        self.task_state = state_of(self.task) if shard == 0 else None
        self.setup_seconds = time.perf_counter() - t0
        self.model: CostFunction | None = None
        self.version = -1
        self.recomputed = 0

    # ------------------------------------------------------------------ setup
    def info(self) -> dict[str, Any]:
        """What the driver needs to know of this shard (sizes, ids, the task's fitted state, memory)."""
        return {
            "shard": self.shard,
            "pid": os.getpid(),
            "n_train": self.n_train,
            "n_val": self.n_val,
            "train_ids": self.train_ids,
            "val_ids": self.val_ids,
            "dim": self.train.dim if len(self.train) else 0,
            "rows": self.train.num_rows,
            "task_state": self.task_state,
            "setup_seconds": self.setup_seconds,
            "rss": _rss_bytes(),
            "cpu_seconds": time.process_time(),
        }

    def block_sums(self) -> list[tuple[int, int, torch.Tensor]]:
        """(global block, rows, float64 column sums) of each training block (the standardiser's first pass)."""
        return [
            (int(g), int(b.shape[0]), b.double().sum(0))
            for g, b in zip(self.train_blocks, self.train.blocks, strict=True)
        ]

    def block_sqdev(self, mean: torch.Tensor) -> list[tuple[int, torch.Tensor]]:
        """(global block, float64 column sums of (x - mean)^2) of each training block (the second pass)."""
        return [
            (int(g), ((b.double() - mean) ** 2).sum(0))
            for g, b in zip(self.train_blocks, self.train.blocks, strict=True)
        ]

    def load(self, model_state: Any, version: int, settings: Mapping[str, Any]) -> int:
        """Take the driver's model (replaying its terms on the cached scores) at ``version``."""
        ray = require_ray()
        if isinstance(model_state, list):  # a boxed object ref: fetched here, not resolved by Ray
            model_state = ray.get(model_state[0])
        self.model = CostFunction.from_state_dict(model_state)
        self.objective = settings["objective"]
        self.normalize, self.l2 = settings["normalize"], float(settings["l2"])
        self.train_cache = ScoreCache(self.model, self.train.blocks, prior=bool(settings["train_with_prior"]))
        self.val_cache = ScoreCache(self.model, self.val.blocks)
        self.version = int(version)
        return self.version

    def _sync(self, version: int, term_box: list[Any] | None) -> int:
        """Advance the caches to ``version`` by the boxed newest term; returns the bytes fetched."""
        if self.model is None:
            raise RuntimeError("shard worker has no model: call load() first")
        if self.version == version:
            return 0
        if self.version != version - 1 or term_box is None:
            raise RuntimeError(f"shard {self.shard} is at model version {self.version}, asked for {version}")
        state = require_ray().get(term_box[0])
        self.model.append(function_from_state(state["fn"]), state["alpha"], state["decay"])
        self.train_cache.advance(self.model.terms[-1])
        self.val_cache.advance(self.model.terms[-1])
        self.version = version
        return int(state["bytes"])

    def _metrics(self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[Any]) -> list[dict]:
        return [
            dict(self.task.metrics(ExampleSet.of([ex]), [c], [p]))
            for ex, c, p in zip(examples, costs, plans, strict=True)
        ]

    # ------------------------------------------------------------------ per iteration
    def iterate(self, version: int, term_box: list[Any] | None, train_metrics: bool) -> dict[str, Any]:
        """Costs, loss-augmented plans, impulses, objective terms and metrics of this training shard."""
        t0, c0 = time.perf_counter(), time.process_time()
        fetched = self._sync(version, term_box)
        assert self.model is not None
        costs = _Run.costs(self.model, self.train_cache, self.train)
        t1 = time.perf_counter()
        aug_plans, obj = loss_augmented(self.train, costs, self.objective, self.plan_threads)
        metrics = None
        if train_metrics:
            metrics = self._metrics(self.train, costs, plan_examples(self.train, costs, self.plan_threads))
        scores = [s.cpu().numpy() for s in self.train.split(self.train_cache.scores)] if self.l2 > 0 else None
        counts, elements, coefs, rows = [], [], [], []
        for i, (ex, plan) in enumerate(zip(self.train, aug_plans, strict=True)):
            e, g = example_impulses(
                ex.demo,
                plan.visitation,
                normalize=self.normalize,
                score=None if scores is None else scores[i],
                l2=self.l2,
            )
            rows.append(ex.features[torch.as_tensor(e, device=ex.features.device)].cpu().numpy())
            counts.append(len(e))
            elements.append(e)
            coefs.append(g)
        t2 = time.perf_counter()
        d = self.train.dim
        out = {
            "ids": self.train_ids,
            "objective": np.asarray(obj, dtype=np.float64),
            "metrics": metrics,
            "counts": np.asarray(counts, dtype=np.int64),
            "elements": np.concatenate(elements) if elements else np.zeros(0, np.int64),
            "coefs": np.concatenate(coefs) if coefs else np.zeros(0),
            "rows": np.concatenate(rows) if rows else np.zeros((0, d), np.float32),
            "time": {"cost_eval": t1 - t0, "planning": t2 - t1, "cpu": time.process_time() - c0},
            "fetched": fetched,
            "rss": _rss_bytes(),
        }
        out["bytes"] = len(pickle.dumps(out, protocol=5))
        return out

    def validate(
        self, version: int, term_box: list[Any] | None, metrics: bool, render: Sequence[int]
    ) -> dict:
        """Objective terms, metrics and requested pictures (global val indices) of this validation shard."""
        t0, c0 = time.perf_counter(), time.process_time()
        fetched = self._sync(version, term_box)
        assert self.model is not None
        costs = _Run.costs(self.model, self.val_cache, self.val)
        aug_plans, obj = loss_augmented(self.val, costs, self.objective, self.plan_threads)
        records, pictures = None, {}
        if metrics:
            plans = plan_examples(self.val, costs, self.plan_threads)
            records = self._metrics(self.val, costs, plans)
            want = {int(i) for i in render}
            for j, gid in enumerate(self.val_ids.tolist()):
                if gid in want:
                    pictures[gid] = self.task.render(self.val[j], costs[j], aug_plans[j], plans[j])
        out = {
            "ids": self.val_ids,
            "objective": np.asarray(obj, dtype=np.float64),
            "metrics": records,
            "pictures": pictures,
            "time": {"total": time.perf_counter() - t0, "cpu": time.process_time() - c0},
            "fetched": fetched,
        }
        out["bytes"] = len(pickle.dumps(out, protocol=5))
        return out

    def kill_self(self) -> None:
        """Exit this worker process at once (for fault tests)."""
        os._exit(1)


# ---------------------------------------------------------------------------------------------- the pool
class RayPool:
    """Ray actors holding the shards of one task's examples; survives worker deaths.

    Args:
        task_config: the task's resolved config (with ``_target_``).
        workers: number of shards (actors).
        address: Ray cluster address (``auto`` after ``ray start --head``); None starts a local cluster with
            ``workers * threads_per_worker`` CPUs unless Ray is already initialised.
        threads_per_worker: CPUs each actor reserves and its planner threads.
        torch_threads: torch intra-op threads of each actor.
    """

    def __init__(
        self,
        task_config: Mapping[str, Any],
        workers: int = 2,
        *,
        address: str | None = None,
        threads_per_worker: int = 1,
        torch_threads: int = 1,
    ) -> None:
        ray = require_ray()
        for name, value in (("workers", workers), ("threads_per_worker", threads_per_worker)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"trainer.ray.{name} must be a positive integer, got {value!r}")
        self.ray = ray
        self.task_config = _plain(task_config)
        self.workers, self.threads_per_worker, self.torch_threads = workers, threads_per_worker, torch_threads
        self._owns_ray = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, include_dashboard=False, log_to_driver=True)
            else:
                ray.init(num_cpus=workers * threads_per_worker, include_dashboard=False)
            self._owns_ray = True
        self._actor_cls = ray.remote(ShardWorker)
        self.replacements = 0
        self.reload: Callable[[], tuple[Any, int, dict[str, Any]]] | None = None
        self.actors = [self._spawn(s) for s in range(workers)]
        self.infos = self._gather([a.info.remote() for a in self.actors], "info", ())
        self.n_train, self.n_val = self.infos[0]["n_train"], self.infos[0]["n_val"]
        self.dim = max(i["dim"] for i in self.infos)

    def _spawn(self, shard: int) -> Any:
        return self._actor_cls.options(
            num_cpus=self.threads_per_worker, max_restarts=0, max_task_retries=0, scheduling_strategy="SPREAD"
        ).remote(self.task_config, shard, self.workers, self.torch_threads, self.threads_per_worker)

    def _replace(self, shard: int) -> None:
        """A new actor for ``shard``: rebuilds the shard from the task config, loads the current model."""
        try:
            self.ray.kill(self.actors[shard], no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass
        actor = self._spawn(shard)
        self.actors[shard] = actor
        self.replacements += 1
        self.infos[shard] = self.ray.get(actor.info.remote())
        if self.reload is not None:
            state, version, settings = self.reload()
            self.ray.get(actor.load.remote(state, version, settings))

    def _gather(self, futures: list[Any], method: str, args: tuple) -> list[Any]:
        """Results of one call per shard; a dead worker is replaced and its call repeated."""
        dead = (self.ray.exceptions.RayActorError,) + (
            (self.ray.exceptions.ActorUnavailableError,)
            if hasattr(self.ray.exceptions, "ActorUnavailableError")
            else ()
        )
        out = []
        for shard, fut in enumerate(futures):
            for attempt in range(MAX_REPLACEMENTS + 1):
                try:
                    out.append(self.ray.get(fut))
                    break
                except dead:
                    if attempt == MAX_REPLACEMENTS:
                        raise RuntimeError(
                            f"ray worker of shard {shard} died {MAX_REPLACEMENTS + 1} times in a row during "
                            f"{method}; see the Ray logs (ray logs / /tmp/ray/session_latest/logs)"
                        ) from None
                    self._replace(shard)
                    fut = getattr(self.actors[shard], method).remote(*args)
        return out

    def call(self, method: str, *args: Any, before_get: Callable[[], None] | None = None) -> list[Any]:
        """``method(*args)`` on every shard, in shard order (``before_get`` runs after dispatch)."""
        futures = [getattr(a, method).remote(*args) for a in self.actors]
        if before_get is not None:
            before_get()
        return self._gather(futures, method, args)

    def put(self, value: Any) -> list[Any]:
        """``value`` in the object store, boxed so that actors fetch it only when they need it."""
        return [self.ray.put(value)]

    def fit_standardizer(self) -> Standardizer:
        """The standardiser of all training blocks, bitwise equal to :meth:`Standardizer.fit` on them."""
        parts = sorted((g, n, s) for shard in self.call("block_sums") for g, n, s in shard)
        n = sum(rows for _, rows, _ in parts)
        total = sum(s for _, _, s in parts)
        mean = total / n
        dev = sorted((g, s) for shard in self.call("block_sqdev", mean) for g, s in shard)
        var = sum(s for _, s in dev) / n
        std = var.sqrt()
        const = std < 1e-8
        mean[const], std[const] = 0.0, 1.0
        out = Standardizer(int(mean.shape[0]))
        out.mean.copy_(mean.float())  # type: ignore[operator]
        out.std.copy_(std.float())  # type: ignore[operator]
        return out

    def memory(self) -> list[int]:
        """Resident bytes of each worker now."""
        return [int(i["rss"]) for i in self.call("info")]

    def close(self) -> None:
        """Kill the actors (and shut Ray down if this pool started it)."""
        for a in self.actors:
            try:
                self.ray.kill(a, no_restart=True)
            except Exception:  # noqa: BLE001
                pass
        self.actors = []
        if self._owns_ray:
            self.ray.shutdown()


def _plain(cfg: Any) -> dict[str, Any]:
    """A task config as plain containers (OmegaConf nodes resolved)."""
    try:
        from omegaconf import OmegaConf

        if OmegaConf.is_config(cfg):
            return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except ImportError:  # pragma: no cover - omegaconf comes with hydra-core
        pass
    return dict(cfg)


# ---------------------------------------------------------------------------------------------- the run
class _RayRun(_Run):
    """A training run whose examples live on a :class:`RayPool` (checkpoints by :meth:`_Run.save`)."""

    def __init__(
        self,
        trainer: Trainer,
        learner: FunctionalGradientLearch,
        pool: RayPool,
        hooks: Any,
        logger: Any,
        config: dict[str, Any],
        fault: Callable[[int, str, RayPool], None] | None,
    ) -> None:
        self.trainer, self.learner, self.pool = trainer, learner, pool
        self.hooks, self.logger, self.config, self.fault = hooks, logger, config, fault
        self.objective = learner.objective
        self.ckdir = Path(trainer.checkpoint_dir) if trainer.checkpoint_dir else None
        self.generator = torch.Generator().manual_seed(int(trainer.seed))
        self.history: list[dict[str, float]] = []
        self.best: dict[str, float] = {}
        self.start, self.bad = 0, 0
        self.n_val = pool.n_val
        state = pool.infos[0]["task_state"]
        if state is not None and hooks is not None and hasattr(hooks, "load_state_dict"):
            hooks.load_state_dict(state)  # what the task fitted on its training data, for checkpoints
        if trainer.resume and self.ckdir is not None and (self.ckdir / "last.pt").is_file():
            ck = load_checkpoint(self.ckdir / "last.pt")
            _check_resume_config(ck["config"], self.config)
            self.model = CostFunction.from_state_dict(ck["model"])
            self.start = int(ck["iteration"])
            self.generator.set_state(ck["rng"]["torch"])
            self.history, self.best, self.bad = list(ck["history"]), dict(ck["best"]), int(ck["bad"])
            if hasattr(self.learner, "load_state_dict"):
                self.learner.load_state_dict(ck.get("learner", {}))
        else:
            self.model = learner.init_model(pool.fit_standardizer())
        self.settings = {
            "objective": self.objective,
            "normalize": learner.normalize,
            "l2": learner.l2,
            "train_with_prior": bool(getattr(learner, "train_with_prior", True)),
        }
        self.version = 0
        self.term_box: list[Any] | None = None
        self.term_bytes = 0
        state_box = pool.put(self.model.state_dict())
        pool.reload = lambda: (self.model.state_dict(), self.version, self.settings)
        pool.call("load", state_box, 0, self.settings)

    def _dispatch(self, t: int, method: str, *args: Any) -> list[dict[str, Any]]:
        hook = None if self.fault is None else (lambda: self.fault(t, method, self.pool))  # type: ignore[misc]
        return self.pool.call(method, self.version, self.term_box, *args, before_get=hook)

    def _validation(self, t: int, render: Sequence[int]) -> tuple[dict[str, float], dict[int, Any], list]:
        res = self._dispatch(t, "validate", self.hooks is not None, list(render))
        obj = np.zeros(self.n_val)
        records: list[dict[str, float]] = [{} for _ in range(self.n_val)]
        pictures: dict[int, Any] = {}
        for r in res:
            obj[r["ids"]] = r["objective"]
            for i, rec in zip(r["ids"].tolist(), r["metrics"] or [], strict=False):
                records[i] = rec
            pictures.update(r["pictures"])
        out = {"val/objective": float(np.mean(obj.tolist()))}
        if self.hooks is not None:
            out.update({f"val/{k}": v for k, v in combine_metrics(records, self.hooks).items()})
        return out, pictures, res

    def record_initial(self) -> None:
        """Iteration 0: the initial model's validation metrics, saved as both checkpoints."""
        row: dict[str, float] = {"iteration": 0}
        if self.n_val:
            vals, _, _ = self._validation(0, ())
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

    def impulses(self, results: Sequence[dict[str, Any]]) -> ImpulseSet:
        """The shards' impulses in global example order, as :func:`build_impulses` makes them locally."""
        n = self.pool.n_train
        feats: list[np.ndarray] = [np.zeros((0, self.pool.dim), np.float32)] * n
        coefs: list[np.ndarray] = [np.zeros(0)] * n
        elems: list[np.ndarray] = [np.zeros(0, np.int64)] * n
        for r in results:
            ends = np.concatenate([[0], np.cumsum(r["counts"])])
            for j, gid in enumerate(r["ids"].tolist()):
                a, b = int(ends[j]), int(ends[j + 1])
                feats[gid], coefs[gid], elems[gid] = r["rows"][a:b], r["coefs"][a:b], r["elements"][a:b]
        x = torch.from_numpy(np.concatenate(feats))
        if n:
            x = self.model.standardizer(x.float())
        g = np.concatenate(coefs)
        gt = torch.as_tensor(g, dtype=x.dtype)
        return ImpulseSet(
            features=x,
            targets=torch.sign(gt),
            weights=gt.abs(),
            example=np.concatenate([np.full(len(e), i, dtype=np.int64) for i, e in enumerate(elems)]),
            element=np.concatenate(elems),
        )

    def step(self, t: int, imp: ImpulseSet) -> IterationOutput:
        """The functional-gradient step of :meth:`FunctionalGradientLearch.update` on gathered impulses."""
        learner = cast(FunctionalGradientLearch, self.learner)
        alpha = learner.step_size(t)
        if len(imp) == 0:
            fn = learner.regressor.zero(self.pool.dim)
            return IterationOutput(Term(fn, 0.0), {"fit/loss": 0.0, "step_size": alpha, "impulses": 0.0}, imp)
        fn, fit_loss = learner.regressor.fit(imp, self.generator)
        stats: dict[str, Any] = {"fit/loss": fit_loss, "step_size": alpha, "impulses": float(len(imp))}
        return IterationOutput(Term(fn, alpha), stats, imp)

    def append(self, out: IterationOutput) -> None:
        """Append the newest term to the driver's model and put it in the object store for the actors."""
        self.model.append(out.term.fn, out.term.alpha, out.term.decay)
        term = self.model.terms[-1]
        state = {"fn": function_state(term.fn), "alpha": term.alpha, "decay": term.decay}
        self.term_bytes = len(pickle.dumps(state, protocol=5))
        state["bytes"] = self.term_bytes
        self.term_box = self.pool.put(state)
        self.version += 1

    def iteration(self, t: int) -> dict[str, float]:
        """One iteration over every shard; returns the same metrics row as the local trainer (plus traffic)."""
        row: dict[str, float] = {"iteration": t}
        t0 = time.perf_counter()
        metrics = bool(self.trainer.train_metrics and self.hooks is not None)
        res = self._dispatch(t, "iterate", metrics)
        t1 = time.perf_counter()
        obj = np.zeros(self.pool.n_train)
        records: list[dict[str, float]] = [{} for _ in range(self.pool.n_train)]
        for r in res:
            obj[r["ids"]] = r["objective"]
            for i, rec in zip(r["ids"].tolist(), r["metrics"] or [], strict=False):
                records[i] = rec
        if metrics:
            row.update({f"train/{k}": v for k, v in combine_metrics(records, self.hooks).items()})
        imp = self.impulses(res)
        out = self.step(t, imp)
        fetched = sum(r["fetched"] for r in res)
        self.append(out)
        t2 = time.perf_counter()
        row["train/objective"] = float(np.mean(obj.tolist()))
        row.update(out.stats)
        row.update(
            {
                "time/cost_eval": max(r["time"]["cost_eval"] for r in res),
                "time/planning": max(r["time"]["planning"] for r in res),
                "time/fitting": t2 - t1,
                "time/ray": t1 - t0,
                "ray/bytes_out": float(fetched),
                "ray/bytes_in": float(sum(r["bytes"] for r in res)),
                "ray/worker_cpu": float(sum(r["time"]["cpu"] for r in res)),
                "ray/worker_rss_max": float(max(r["rss"] for r in res)),
                "ray/replacements": float(self.pool.replacements),
            }
        )
        if out.impulses is not None:
            self.logger.histogram("impulses/weights", out.impulses.signed.cpu().numpy(), t)
        return row

    def validate(self, t: int, row: dict[str, float]) -> None:
        """Validation metrics into ``row``, pictures, ``best.pt`` and the early-stopping count."""
        t5 = time.perf_counter()
        every = getattr(self.logger, "images_every", 0)
        render: Sequence[int] = ()
        if self.hooks is not None and every and t % every == 0:
            render = range(min(self.logger.num_images, self.n_val))
        vals, pictures, res = self._validation(t, render)
        row.update(vals)
        row["time/validation"] = time.perf_counter() - t5
        row["ray/bytes_out"] = row.get("ray/bytes_out", 0.0) + float(sum(r["fetched"] for r in res))
        row["ray/bytes_in"] = row.get("ray/bytes_in", 0.0) + float(sum(r["bytes"] for r in res))
        for i in render:
            if i in pictures:
                self.logger.image(f"val/costmap_{i}", pictures[i], t)
        monitor = self.trainer.monitor
        if monitor in row and (monitor not in self.best or row[monitor] < self.best[monitor]):
            self.best, self.bad = dict(row), 0
            self.save("best.pt", t)
        else:
            self.bad += 1


def fit_ray(
    trainer: Trainer,
    learner: Any,
    task_config: Mapping[str, Any],
    *,
    hooks: Any = None,
    logger: Any = None,
    config: dict[str, Any] | None = None,
    on_iteration: Callable[[int, dict[str, float]], None] | None = None,
    address: str | None = None,
    workers: int | None = None,
    threads_per_worker: int | None = None,
    pool: RayPool | None = None,
    fault: Callable[[int, str, RayPool], None] | None = None,
) -> TrainResult:
    """Train like :meth:`Trainer.fit`, with the examples sharded over Ray actors.

    Same contract as :meth:`Trainer.fit` (the same :class:`TrainResult`, history rows, checkpoints and resume),
    but the examples are built on the workers from ``task_config``; rows also carry ``time/ray`` and ``ray/*``
    traffic figures (bytes out: the newest term as fetched by the workers; bytes in: what they return).

    Args:
        trainer: the run's settings (iterations, seed, checkpoints, resume, ...).
        learner: ``exp_learch`` or ``additive`` (:class:`FunctionalGradientLearch`).
        task_config: the task's resolved config (``_target_`` and arguments).
        hooks: the task on the driver (headline metrics, ``combine_metrics``, state for checkpoints); None:
            the objective only, as the local trainer without hooks.
        logger, config, on_iteration: as :meth:`Trainer.fit`.
        address: Ray address (``trainer.ray.address``; None: a local cluster, or the running Ray).
        workers: shards (``trainer.ray.workers``, default 2).
        threads_per_worker: CPUs and planner threads per worker (default 1).
        pool: an existing :class:`RayPool` on the same task config (reused, not closed).
        fault: called as ``fault(t, method, pool)`` after each call is dispatched and before its results are
            awaited (tests kill a worker there).
    """
    check_ray_learner(learner)
    settings = dict(getattr(trainer, "ray", None) or {})
    address = address if address is not None else settings.get("address")
    workers = workers if workers is not None else int(settings.get("workers", 2))
    threads_per_worker = (
        threads_per_worker if threads_per_worker is not None else int(settings.get("threads_per_worker", 1))
    )
    own = pool is None
    if pool is None:
        pool = RayPool(
            task_config,
            workers,
            address=address,
            threads_per_worker=threads_per_worker,
            torch_threads=trainer.torch_thread_count,
        )
    elif pool.task_config != _plain(task_config):
        raise ValueError("fit_ray: the pool holds another task config's examples; build a new RayPool")
    if pool.n_train == 0:
        raise ValueError("no training examples: check the task's data (train/ split)")
    previous = torch.get_num_threads()
    torch.set_num_threads(trainer.torch_thread_count)
    try:
        run = _RayRun(trainer, learner, pool, hooks, logger or NullLogger(), config or {}, fault)
        return _loop(trainer, run, hooks, on_iteration)
    finally:
        torch.set_num_threads(previous)
        pool.reload = None
        if own:
            pool.close()


def _loop(
    trainer: Trainer,
    run: _RayRun,
    hooks: Any,
    on_iteration: Callable[[int, dict[str, float]], None] | None,
) -> TrainResult:
    """The loop of :meth:`Trainer._fit` over a :class:`_RayRun`."""
    if run.start == 0:
        run.record_initial()
    bar = _progress(trainer.progress, run.start, trainer.iterations, _progress_keys(hooks))
    stopped = False
    for t in range(run.start + 1, trainer.iterations + 1):
        row = run.iteration(t)
        if run.n_val and (t % trainer.eval_every == 0 or t == trainer.iterations):
            run.validate(t, row)
        elif not run.n_val:
            run.best = dict(row)
            run.save("best.pt", t)
        run.history.append(row)
        run.logger.scalars({k: v for k, v in row.items() if k != "iteration"}, t)
        run.save("last.pt", t)
        if on_iteration is not None:
            on_iteration(t, row)
        bar.update(row)
        if trainer.patience is not None and run.bad >= trainer.patience:
            stopped = True
            break
    bar.close()
    last = run.history[-1]["iteration"] if run.history else run.start
    return TrainResult(run.model, run.history, run.best, int(last), stopped)
