"""The Ray backend: shards of examples on Ray actors, the learner's step on the driver.

Each actor (:class:`ShardWorker`) instantiates the task from its config and builds only its shard of each split
(the task's optional ``examples_shard`` hook, :func:`~learch_torch.core.task.examples_shard`; whole feature
blocks, so the paths of one image stay together), so features are computed where they live and never shipped.
Per iteration the driver puts the newest :class:`Term` (its ``function_state``) in the object store once; every
actor advances its :class:`ScoreCache` by that term alone (as the local cache does), plans its loss-augmented
problems with the compiled planner and returns what the learner asked for, and nothing per cell.

The backend knows learners only through :class:`~learch_torch.core.learners.base.ShardedLearner`: a learner's
``shard_settings`` say what every actor computes (impulse rows; answers to a linear design's questions; the
bundle's cut parts and columns) and its ``sharded_step`` takes the step on the driver from the gathered answers
through a :class:`~learch_torch.core.learners.base.ShardContext` (the impulses in global example order; a
:class:`ShardedDesign` that answers a :class:`LinearDesign`'s questions from the actors: per example D-vectors
and D x D matrices, the most violated positivity constraints of Algorithm 10, impulse rows and plans under
given weights; new bundle columns; feature rows at given points). A fixed part of the model fitted to the
data (the novelty prior) comes from the learner's ``setup_sharded`` with the demonstrated rows the actors send.

The standardiser is fitted from per-block sums and sums of squared deviations computed on the actors and added
in block order, the same two passes and the same additions as :meth:`Standardizer.fit` (bitwise equal).

Metrics: every actor calls the task's ``metrics`` on each of its examples alone, and the driver averages each
key over the examples that report it (keys starting with ``median_`` take the median). That equals the local
value exactly for metrics that are means over examples (navigation, footstep, argmin, grasp); a task whose
metrics are ratios of sums (:class:`~learch_torch.core.task.AdditiveMetrics`: pedestrian, taxi) has its actors
return each example's additive parts, which the driver combines with the task's ``combine_metrics``.

A worker that dies (or is killed) is replaced: a new actor rebuilds its shard from the task config (features
recomputed), loads the driver's current model and repeats the call, so the run continues with the same results.
"""

from __future__ import annotations

import os
import pickle
import resource
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer
from learch_torch.core.evaluation import loss_augmented, plan_examples
from learch_torch.core.example import ExampleSet, ExampleShard
from learch_torch.core.feature_cache import cached_shard
from learch_torch.core.impulses import ImpulseSet, build_impulses
from learch_torch.core.learners.base import IterationInput, IterationOutput, ShardedLearner, state_of
from learch_torch.core.learners.bundle_shards import ShardBundle
from learch_torch.core.learners.linear_mmp import (
    PROJECTION_TOL,
    LinearDesign,
    ProjectionInfo,
    Violations,
    merge_violations,
    projection_loop,
    top_violations,
)
from learch_torch.core.learners.novelty import demo_rows
from learch_torch.core.regressors import LinearCombination, function_from_state, function_state
from learch_torch.core.task import AdditiveMetrics, examples_shard
from learch_torch.core.trainer import Trainer, TrainResult, _Run
from learch_torch.io.tensorboard import NullLogger
from learch_torch.planning.elements import planning_seconds

RAY_EXTRA_ERROR = (
    "trainer.backend=ray needs Ray: pip install -e '.[ray]' in the checkout (or pip install 'ray>=2.9')"
)
RAY_LEARNERS = "exp_learch, additive, loglinear, linear_mmp, mmpboost, bundle"
MAX_REPLACEMENTS = 3


class WorkerLostError(ConnectionError):
    """A shard's Ray workers died more often than :data:`MAX_REPLACEMENTS` within one call."""


def require_ray() -> Any:
    """The ``ray`` module, or an ImportError naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ImportError(RAY_EXTRA_ERROR) from None
    return ray


def check_ray_learner(learner: Any) -> ShardedLearner:
    """``learner`` if it trains on shards: a :class:`~learch_torch.core.learners.base.ShardedLearner` whose
    ``sharded_step`` is written for its ``update`` (a subclass that overrides ``update`` alone would train
    differently on Ray than locally).

    Raises:
        ValueError: one line naming the learner and what it lacks.
    """
    if not isinstance(learner, ShardedLearner):
        raise ValueError(
            f"trainer.backend=ray does not know how to shard the learner {type(learner).__name__}: it offers no "
            f"shard_settings/sharded_step (learch_torch.core.learners.base.ShardedLearner); supported: {RAY_LEARNERS}"
        )
    mro = type(learner).__mro__
    step_owner = next(c for c in mro if "sharded_step" in vars(c))
    update_owner = next((c for c in mro if "update" in vars(c)), step_owner)
    if update_owner is not step_owner and issubclass(update_owner, step_owner):
        raise ValueError(
            f"trainer.backend=ray does not know how to shard the learner {type(learner).__name__} (its update "
            f"sees every example and its sharded_step is {step_owner.__name__}'s); supported: {RAY_LEARNERS}"
        )
    return learner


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


def impulses_to_wire(imp: ImpulseSet) -> dict[str, np.ndarray]:
    """An ImpulseSet as plain numpy arrays on the CPU (Ray passes numpy arrays without copying them)."""
    return {
        "features": imp.features.detach().cpu().numpy(),
        "targets": imp.targets.detach().cpu().numpy(),
        "weights": imp.weights.detach().cpu().numpy(),
        "example": np.asarray(imp.example, np.int64),
        "element": np.asarray(imp.element, np.int64),
    }


def gather_impulses(
    parts: Sequence[tuple[np.ndarray, Mapping[str, np.ndarray]]],
    dim: int,
    transform: Any,
    device: Any = "cpu",
) -> ImpulseSet:
    """The shards' impulses (raw rows, shard-local example indices) as :func:`build_impulses` makes them locally
    for the whole set: in global example order, rows through ``transform`` (the model's standardiser).

    Args:
        parts: per shard (its (n_s,) global example ids, its impulses as :func:`impulses_to_wire` gives them).
        dim: feature dimension d.
        transform: row-wise map of the float32 rows.
        device: where the result goes (the driver's fit device).
    """
    parts = [(ids, imp) for ids, imp in parts if len(imp["example"])]  # a shard without impulses adds nothing
    example = np.concatenate([ids[imp["example"]] for ids, imp in parts] or [np.zeros(0, np.int64)])
    order = np.argsort(example, kind="stable")

    def cat(key: str, empty: tuple[int, ...]) -> np.ndarray:
        return np.concatenate([imp[key] for _, imp in parts])[order] if parts else np.zeros(empty, np.float32)

    x = torch.from_numpy(np.ascontiguousarray(cat("features", (0, dim)))).to(device)
    if len(order):
        x = transform(x.float())
    return ImpulseSet(
        features=x,
        targets=torch.from_numpy(cat("targets", (0,))).to(device),
        weights=torch.from_numpy(cat("weights", (0,))).to(device),
        example=example[order].astype(np.int64),
        element=cat("element", (0,)).astype(np.int64),
    )


def _rss_bytes() -> int:
    """Resident memory of this process now (bytes)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):  # not on Linux: the peak instead
        return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def _nbytes(value: Any) -> int:
    return len(pickle.dumps(value, protocol=5))


def to_cpu(value: Any) -> Any:
    """``value`` with every tensor in it (dicts, lists, tuples) moved to the CPU, for the wire."""
    if isinstance(value, torch.Tensor):
        return value.cpu()
    if isinstance(value, dict):
        return {k: to_cpu(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(to_cpu(v) for v in value)
    return value


def payload_bytes(value: Any) -> int:
    """About the bytes ``value`` takes on the wire: its arrays' and tensors' data plus a few bytes per scalar
    (cheaper than pickling the result a second time just to measure it)."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if isinstance(value, torch.Tensor):
        return int(value.numel() * value.element_size())
    if isinstance(value, dict):
        return sum(payload_bytes(k) + payload_bytes(v) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return sum(payload_bytes(v) for v in value)
    if isinstance(value, str):
        return len(value)
    if value is None or isinstance(value, (bool, int, float)):
        return 8
    return _nbytes(value)


def _same_module(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return (
        type(a) is type(b)
        and sa.keys() == sb.keys()
        and all(sa[k].shape == sb[k].shape and torch.equal(sa[k], sb[k]) for k in sa)
    )


@dataclass(frozen=True)
class RemotePlans:
    """Loss-augmented plans that stay on the actors: under the model (``w`` None: the iteration's plans) or
    under linear weights ``w`` for the examples ``which`` (global indices; None: all)."""

    w: torch.Tensor | None = None
    which: tuple[int, ...] | None = None


MODEL_PLANS = RemotePlans()


# ---------------------------------------------------------------------------------------------- the actor
class ShardWorker:
    """One shard of the training and validation examples, its model copy and score caches (a Ray actor).

    Args:
        task_config: the task's resolved config (a mapping with ``_target_``), instantiated here.
        shard, num_shards: which shard of each split this worker holds.
        torch_threads: torch intra-op threads (the trainer's ``torch_thread_count``, so cost evaluation is
            bitwise the local one).
        plan_threads: planner threads of this worker.
        feature_cache: a folder for this worker's memory-mapped features (``trainer.feature_cache``; its own
            subfolder ``shard_S_of_N`` on the machine it runs on, :func:`cached_shard`); None: in memory.
        deterministic: ``torch.use_deterministic_algorithms(True)`` for the actor's life
            (``trainer.deterministic``).
    """

    def __init__(
        self,
        task_config: Mapping[str, Any],
        shard: int,
        num_shards: int,
        torch_threads: int = 1,
        plan_threads: int = 1,
        feature_cache: str | None = None,
        deterministic: bool = False,
    ) -> None:
        from omegaconf import OmegaConf

        from learch_torch.core.task import build_task

        torch.set_num_threads(int(torch_threads))
        if deterministic:
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
            torch.use_deterministic_algorithms(True)
        t0 = time.perf_counter()
        self.shard, self.plan_threads = int(shard), int(plan_threads)
        self.task = build_task(OmegaConf.create(dict(task_config)), "task")

        def build(split: str) -> ExampleShard:
            if not feature_cache:
                return examples_shard(self.task, split, shard, num_shards)
            where = Path(feature_cache) / f"shard_{shard}_of_{num_shards}" / split
            return cached_shard(self.task, split, shard, num_shards, where)

        train = build("train")
        self.n_train, self.n_train_blocks = train.total_examples, train.total_blocks
        self.train, self.train_ids, self.train_blocks = train.examples, train.ids, train.blocks
        val = build("val")
        self.n_val, self.val, self.val_ids = val.total_examples, val.examples, val.ids
        self.task_state = state_of(self.task) if shard == 0 else None
        self.setup_seconds = time.perf_counter() - t0
        self.model: CostFunction | None = None
        self.version = -1
        self._plans: tuple[list[Any], list[float]] | None = None
        self._design: LinearDesign | None = None
        self._design_comps: list[torch.nn.Module] = []
        self._constraints: tuple[int, torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        self._bundle: ShardBundle | None = None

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
            (int(g), int(b.shape[0]), b.double().sum(0).cpu())
            for g, b in zip(self.train_blocks, self.train.blocks, strict=True)
        ]

    def block_sizes(self) -> list[tuple[int, int]]:
        """(global block, rows) of each training block."""
        return [(int(g), int(b.shape[0])) for g, b in zip(self.train_blocks, self.train.blocks, strict=True)]

    def block_sqdev(self, mean: torch.Tensor) -> list[tuple[int, torch.Tensor]]:
        """(global block, float64 column sums of (x - mean)^2) of each training block (the second pass)."""
        return [
            (int(g), ((b.double() - mean.to(b.device)) ** 2).sum(0).cpu())
            for g, b in zip(self.train_blocks, self.train.blocks, strict=True)
        ]

    def demo_rows(self) -> dict[str, Any]:
        """Raw features of the demonstrated elements, per example in order (the novelty prior's data)."""
        return {
            "ids": self.train_ids,
            "counts": np.asarray([len(ex.demo.indices) for ex in self.train], np.int64),
            "rows": demo_rows(self.train).cpu(),
        }

    def load(self, model_state: Any, version: int, settings: Mapping[str, Any]) -> int:
        """Take the driver's model (replaying its terms on the cached scores) at ``version``."""
        ray = require_ray()
        if isinstance(model_state, list):  # a boxed object ref: fetched here, not resolved by Ray
            model_state = ray.get(model_state[0])
        self.model = CostFunction.from_state_dict(model_state, self.train.device)
        self.settings = dict(settings)
        self.objective = settings["objective"]
        self.train_cache = ScoreCache(self.model, self.train.blocks, prior=bool(settings["train_with_prior"]))
        self.val_cache = ScoreCache(self.model, self.val.blocks)
        self.version, self._plans = int(version), None
        self._design, self._design_comps = None, []
        spec = settings.get("bundle")
        self._bundle = (
            None
            if spec is None
            else ShardBundle(self.model, self.train, self.train_blocks, spec, self.n_train)
        )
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
        fn = function_from_state(state["fn"], self.model.device)
        prev = self.model.terms[-1].fn if self.model.terms else None
        if isinstance(fn, LinearCombination) and isinstance(prev, LinearCombination):
            for k in range(min(len(fn.components), len(prev.components))):  # keep the cached components
                if _same_module(fn.components[k], prev.components[k]):
                    fn.components[k] = prev.components[k]
        self.model.append(fn, state["alpha"], state["decay"])
        self.train_cache.advance(self.model.terms[-1])
        self.val_cache.advance(self.model.terms[-1])
        self.version, self._plans = version, None
        return int(state["bytes"])

    def _metrics(self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[Any]) -> list[dict]:
        """Per example its metric record: the task's additive parts where it has them (combined on the driver by
        the task's ``combine_metrics``: ratios of sums come out as in one process), else its metrics."""
        if isinstance(self.task, AdditiveMetrics):
            return [dict(r) for r in self.task.metric_parts(examples, costs, plans)]
        return [
            dict(self.task.metrics(ExampleSet.of([ex]), [c], [p]))
            for ex, c, p in zip(examples, costs, plans, strict=True)
        ]

    def _model_plans(self) -> list[Any]:
        """This version's loss-augmented training plans (planned by ``iterate``, or here after a restart)."""
        assert self.model is not None
        if self._plans is None:
            costs = _Run.costs(self.model, self.train_cache, self.train)
            self._plans = loss_augmented(self.train, costs, self.objective, self.plan_threads)
        return self._plans[0]

    # ------------------------------------------------------------------ per iteration
    def iterate(self, version: int, term_box: list[Any] | None, train_metrics: bool) -> dict[str, Any]:
        """Loss-augmented plans, objective terms, metrics and (functional gradient) impulses of this shard."""
        t0, c0 = time.perf_counter(), time.process_time()
        fetched = self._sync(version, term_box)
        assert self.model is not None
        costs = _Run.costs(self.model, self.train_cache, self.train)
        t1 = time.perf_counter()
        self._plans = loss_augmented(self.train, costs, self.objective, self.plan_threads)
        aug_plans, obj = self._plans
        metrics = None
        if train_metrics:
            metrics = self._metrics(self.train, costs, plan_examples(self.train, costs, self.plan_threads))
        imp = None
        if self.settings["impulses"]:
            l2 = float(self.settings["l2"])
            scores = [s.cpu().numpy() for s in self.train.split(self.train_cache.scores)] if l2 > 0 else None
            imp = build_impulses(
                self.train,
                [p.visitation for p in aug_plans],
                normalize=self.settings["normalize"],
                scores=scores,
                l2=l2,
            )
        cut = None
        if self._bundle is not None:
            cut = self._bundle.add_cut(self.model, self.train.split(self.train_cache.scores), aug_plans)
        t2 = time.perf_counter()
        out = {
            "ids": self.train_ids,
            "objective": np.asarray(obj, dtype=np.float64),
            "metrics": metrics,
            "impulses": None if imp is None else impulses_to_wire(imp),
            "bundle": cut,
            "time": {"cost_eval": t1 - t0, "planning": t2 - t1, "cpu": time.process_time() - c0},
            "fetched": fetched,
            "rss": _rss_bytes(),
        }
        out["bytes"] = payload_bytes(out)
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
        out["bytes"] = payload_bytes(out)
        return out

    def bundle_column(self, version: int, term_box: list[Any] | None, fn_state: Mapping[str, Any]) -> dict:
        """The bundle's newest approximator evaluated on this shard once and kept (:class:`ShardBundle`);
        returns the partial sums of the QP's matrices."""
        c0 = time.process_time()
        fetched = self._sync(version, term_box)
        if self._bundle is None or self.model is None:
            raise RuntimeError(f"shard {self.shard} has no bundle state: load() with bundle settings first")
        out: dict[str, Any] = dict(self._bundle.add_column(self.model, function_from_state(dict(fn_state))))
        out.update(fetched=fetched, cpu=time.process_time() - c0)
        out["bytes"] = payload_bytes(out)
        return out

    def bundle_rows(self, version: int, term_box: list[Any] | None, points: np.ndarray) -> dict:
        """Raw feature rows at the global training ``points`` this shard holds (the bundle's values variant)."""
        c0 = time.process_time()
        fetched = self._sync(version, term_box)
        if self._bundle is None:
            raise RuntimeError(f"shard {self.shard} has no bundle state: load() with bundle settings first")
        out: dict[str, Any] = dict(self._bundle.rows(points))
        out.update(fetched=fetched, cpu=time.process_time() - c0)
        out["bytes"] = payload_bytes(out)
        return out

    # ------------------------------------------------------------------ the linear learners' design
    def _linear_design(self) -> LinearDesign:
        """This shard's :class:`LinearDesign`, with one column per learned component of the model (when the
        learner's design has ``columns``)."""
        assert self.model is not None
        spec = self.settings["design"]
        current = self.model.terms[-1].fn if self.model.terms else None
        comps = list(current.components) if spec["columns"] and isinstance(current, LinearCombination) else []
        if (
            self._design is None
            or len(comps) < len(self._design_comps)
            or any(a is not b for a, b in zip(self._design_comps, comps, strict=False))
        ):
            self._design = LinearDesign(
                self.model.standardizer,
                self.train,
                loss_floor=spec["loss_floor"],
                positivity=spec["positivity"],
                min_cost=spec["min_cost"],
            )
            self._design_comps, self._constraints = [], None
        for comp in comps[len(self._design_comps) :]:  # learned features added since: one column each
            self._design.add_learned(self.model, comp)
            self._design_comps.append(comp)
        return self._design

    def _plans_for(self, design: LinearDesign, spec: RemotePlans, which: Sequence[int]) -> list[Any]:
        if spec.w is None:
            plans = self._model_plans()
            return [plans[i] for i in which]
        return design.aug_plans(spec.w.to(design.device), which)

    def linear(self, version: int, term_box: list[Any] | None, op: str, args: Mapping[str, Any]) -> dict:
        """One question of :class:`ShardedDesign` about this shard (``op``: ``risk_terms``, ``visit_terms``,
        ``violations`` or ``impulses``), answered from its :class:`LinearDesign`."""
        c0, p0 = time.process_time(), planning_seconds()
        fetched = self._sync(version, term_box)
        design = self._linear_design()
        n = len(self.train)
        which = list(range(n)) if args.get("which") is None else [int(i) for i in args["which"]]
        out: dict[str, Any] = {"ids": self.train_ids[which] if n else np.zeros(0, np.int64)}
        d = design.dim
        if op == "risk_terms":
            plans = self._plans_for(design, args["plans"], which)
            if which:
                w = args["w"].to(design.device)
                risks, grads = design.risk_terms(w, plans, which, args["normalize"])
                out.update(risks=np.asarray(risks, np.float64), grads=grads.cpu().numpy())
            else:
                out.update(risks=np.zeros(0), grads=np.zeros((0, d)))
        elif op == "visit_terms":
            plans = self._plans_for(design, args["plans"], range(n))
            terms = design.visit_terms(plans, args["normalize"])
            out["g"] = np.stack([g.cpu().numpy() for g, _ in terms]) if terms else np.zeros((0, d))
            out["c"] = np.stack([c.cpu().numpy() for _, c in terms]) if terms else np.zeros((0, d, d))
        elif op == "violations":
            if self._constraints is None or self._constraints[0] != d:
                f, c = design.stacked()
                f, c = f.double().cpu(), c.double().cpu()
                norms = (f * f).sum(1)
                live = norms > 0
                self._constraints = (d, f[live], c[live], norms[live])
            _, f, c, norms = self._constraints
            out["violations"] = top_violations(f, c, norms, args["x"], int(args["k"]), float(args["tol"]))
        elif op == "impulses":
            plans = self._plans_for(design, args["plans"], range(n))
            out["impulses"] = impulses_to_wire(design.impulses(plans, args["normalize"], lambda x: x))
        else:
            raise ValueError(f"unknown linear design question {op!r}")
        out["fetched"] = fetched
        out["cpu"] = time.process_time() - c0
        out["planned"] = planning_seconds() - p0  # re-plans of the learner's step: planning, not fitting
        out["bytes"] = payload_bytes(out)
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
        gpus_per_worker: GPUs each actor reserves (fractions share one; for a task on ``device=cuda``).
        feature_cache: a folder under which every actor memory-maps its shard's features (its own subfolder;
            ``trainer.feature_cache``); None: in memory.
        deterministic: every actor runs torch's deterministic algorithms (``trainer.deterministic``).
    """

    def __init__(
        self,
        task_config: Mapping[str, Any],
        workers: int = 2,
        *,
        address: str | None = None,
        threads_per_worker: int = 1,
        torch_threads: int = 1,
        gpus_per_worker: float = 0.0,
        feature_cache: str | os.PathLike[str] | None = None,
        deterministic: bool = False,
    ) -> None:
        ray = require_ray()
        for name, value in (("workers", workers), ("threads_per_worker", threads_per_worker)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"trainer.ray.{name} must be a positive integer, got {value!r}")
        self.ray = ray
        self.task_config = _plain(task_config)
        self.workers, self.threads_per_worker, self.torch_threads = workers, threads_per_worker, torch_threads
        self.deterministic = bool(deterministic)
        if (
            isinstance(gpus_per_worker, bool)
            or not isinstance(gpus_per_worker, (int, float))
            or gpus_per_worker < 0
        ):
            raise ValueError(f"trainer.ray.gpus_per_worker must be a number >= 0, got {gpus_per_worker!r}")
        self.gpus_per_worker = float(gpus_per_worker)
        if feature_cache is not None and str(feature_cache) == "auto":
            raise ValueError(
                "trainer.feature_cache=auto needs the run directory: learch-train resolves it; pass a folder"
            )
        self.feature_cache = str(Path(feature_cache).resolve()) if feature_cache else None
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
        # called with (shard, pool) after a replacement actor is spawned, before it rebuilds (fault tests)
        self.on_spawn: Callable[[int, RayPool], None] | None = None
        self.actors = [self._spawn(s) for s in range(workers)]
        self.infos = self._gather([a.info.remote() for a in self.actors], range(workers), "info", ())
        self.n_train, self.n_val = self.infos[0]["n_train"], self.infos[0]["n_val"]
        self.dim = max(i["dim"] for i in self.infos)
        # (N,) owner shard and index within it of every training example
        self.owner = np.zeros(self.n_train, np.int64)
        self.local = np.zeros(self.n_train, np.int64)
        for s, info in enumerate(self.infos):
            self.owner[info["train_ids"]] = s
            self.local[info["train_ids"]] = np.arange(len(info["train_ids"]))

    def _spawn(self, shard: int) -> Any:
        return self._actor_cls.options(
            num_cpus=self.threads_per_worker,
            num_gpus=self.gpus_per_worker,
            max_restarts=0,
            max_task_retries=0,
            scheduling_strategy="SPREAD",
        ).remote(
            self.task_config,
            shard,
            self.workers,
            self.torch_threads,
            self.threads_per_worker,
            self.feature_cache,
            self.deterministic,
        )

    def _replace(self, shard: int) -> None:
        """A new actor for ``shard``: rebuilds the shard from the task config, loads the current model (a death
        while it does is raised to :meth:`_gather`, which counts it and tries again)."""
        try:
            self.ray.kill(self.actors[shard], no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass
        actor = self._spawn(shard)
        self.actors[shard] = actor
        self.replacements += 1
        if self.on_spawn is not None:  # tests: fail the rebuild
            self.on_spawn(shard, self)
        self.infos[shard] = self.ray.get(actor.info.remote())
        if self.reload is not None:
            state, version, settings = self.reload()
            self.ray.get(actor.load.remote(state, version, settings))

    def _gather(self, futures: list[Any], shards: Sequence[int], method: str, args: tuple) -> list[Any]:
        """Results of one call per shard; a dead worker is replaced and its call repeated, up to
        :data:`MAX_REPLACEMENTS` deaths of one shard's workers per call (a replacement that dies while it rebuilds
        its shard counts too).

        Raises:
            WorkerLostError: one line, when a shard's workers died more often than that.
        """
        dead = (self.ray.exceptions.RayActorError,) + (
            (self.ray.exceptions.ActorUnavailableError,)
            if hasattr(self.ray.exceptions, "ActorUnavailableError")
            else ()
        )
        out = []
        for shard, fut in zip(shards, futures, strict=True):
            deaths = 0
            while True:
                try:
                    if fut is None:  # the previous worker died: a new one, then the call again
                        self._replace(shard)
                        fut = getattr(self.actors[shard], method).remote(*args)
                    out.append(self.ray.get(fut))
                    break
                except dead:
                    deaths += 1
                    if deaths > MAX_REPLACEMENTS:
                        raise WorkerLostError(
                            f"the Ray workers of shard {shard} died {deaths} times during {method} (at most "
                            f"{MAX_REPLACEMENTS} replacements a call); see the Ray logs "
                            "(ray logs, /tmp/ray/session_latest/logs)"
                        ) from None
                    fut = None
        return out

    def call(
        self,
        method: str,
        *args: Any,
        before_get: Callable[[], None] | None = None,
        shards: Sequence[int] | None = None,
    ) -> list[Any]:
        """``method(*args)`` on every shard (or on ``shards``), in shard order (``before_get`` runs after
        dispatch)."""
        shards = range(self.workers) if shards is None else shards
        futures = [getattr(self.actors[s], method).remote(*args) for s in shards]
        if before_get is not None:
            before_get()
        return self._gather(futures, shards, method, args)

    def put(self, value: Any) -> list[Any]:
        """``value`` in the object store, boxed so that actors fetch it only when they need it."""
        return [self.ray.put(value)]

    def block_rows(self) -> np.ndarray:
        """(B + 1,) first row of each training block in the concatenation of all blocks (and the total)."""
        sizes = dict(gs for shard in self.call("block_sizes") for gs in shard)
        counts = [sizes[g] for g in range(len(sizes))]
        return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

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

    def demo_rows(self) -> torch.Tensor:
        """(n, d) raw demonstrated feature rows of every training example, in global example order."""
        per: list[torch.Tensor] = [torch.zeros(0, self.dim)] * self.n_train
        for r in self.call("demo_rows"):
            ends = np.concatenate([[0], np.cumsum(r["counts"])])
            for j, gid in enumerate(r["ids"].tolist()):
                per[gid] = r["rows"][int(ends[j]) : int(ends[j + 1])]
        return torch.cat(per) if per else torch.zeros(0, self.dim)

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


# ---------------------------------------------------------------------------------------------- linear design
class ShardedDesign(LinearDesign):
    """A :class:`LinearDesign` whose rows live on the Ray actors: what the linear learners' steps ask of their
    design (plans under weights, risk terms and subgradients, log-linear's whitening terms, Algorithm 10's most
    violated constraints, impulses) is answered by the shards, per example D-vectors and D x D matrices, never
    per cell. ``initial_weights``, ``term`` and ``risk_and_subgradient`` are the local ones.

    Args:
        run: the Ray run (its pool, model version and newest term).
        positivity, loss_floor, min_cost: as :class:`LinearDesign`.
        columns: learned feature columns so far (a design with learned columns).
    """

    def __init__(
        self, run: _RayRun, *, positivity: str, loss_floor: float, min_cost: float, columns: int = 0
    ) -> None:  # no super().__init__: the rows are on the actors
        self.run = run
        self.positivity, self.loss_floor, self.min_cost = positivity, float(loss_floor), float(min_cost)
        self.device = run.device
        self.base_dim = int(run.pool.dim)
        self.columns = int(columns)

    @property
    def dim(self) -> int:
        return self.base_dim + 1 + self.columns

    @property
    def num_examples(self) -> int:
        return int(self.run.pool.n_train)

    def matches(self, examples: Sequence[Any]) -> bool:
        return True

    def add_learned(self, model: CostFunction, fn: torch.nn.Module) -> None:
        self.columns += 1  # the actors add the column when the model's newest term carries ``fn``

    def aug_plans(self, w: torch.Tensor, which: Sequence[int] | None = None, objective: Any = None) -> Any:
        return RemotePlans(w.detach().clone(), None if which is None else tuple(int(i) for i in which))

    def _ask(self, op: str, args: dict[str, Any], shards: Sequence[int] | None = None) -> list[dict]:
        return self.run.ask(op, args, shards)

    def risk_terms(
        self, w: torch.Tensor, plans: Any, which: Sequence[int], normalize: str
    ) -> tuple[np.ndarray, torch.Tensor]:
        pool, which = self.run.pool, np.asarray(list(which), np.int64)
        spec = plans if plans.w is None else RemotePlans(plans.w, None)
        risks, grads = np.zeros(len(which)), np.zeros((len(which), self.dim))
        for s in np.unique(pool.owner[which]).tolist():
            mine = np.flatnonzero(pool.owner[which] == s)
            args = {"w": w, "plans": spec, "which": pool.local[which[mine]].tolist(), "normalize": normalize}
            (r,) = self._ask("risk_terms", args, [s])
            risks[mine], grads[mine] = r["risks"], r["grads"]
        return risks, torch.from_numpy(grads).to(self.device)

    def visit_terms(self, plans: Any, normalize: str) -> list[tuple[torch.Tensor, torch.Tensor]]:
        g, c = np.zeros((self.num_examples, self.dim)), np.zeros((self.num_examples, self.dim, self.dim))
        for r in self._ask("visit_terms", {"plans": plans, "normalize": normalize}):
            g[r["ids"]], c[r["ids"]] = r["g"], r["c"]
        return [
            (torch.from_numpy(a).to(self.device), torch.from_numpy(b).to(self.device))
            for a, b in zip(g, c, strict=True)
        ]

    def impulses(
        self, plans: Any, normalize: str, transform: Callable[[torch.Tensor], torch.Tensor]
    ) -> ImpulseSet:
        res = self._ask("impulses", {"plans": plans, "normalize": normalize})
        return gather_impulses(
            [(r["ids"], r["impulses"]) for r in res], self.base_dim, transform, self.device
        )

    def project(self, w: torch.Tensor, max_steps: int) -> tuple[torch.Tensor, ProjectionInfo]:
        if self.positivity == "none":
            return w, ProjectionInfo(0, 0.0)

        def violations(x: np.ndarray, k: int) -> Violations:
            res = self._ask("violations", {"x": x, "k": k, "tol": PROJECTION_TOL})
            return merge_violations([r["violations"] for r in res], k)

        return projection_loop(w, violations, max_steps=max_steps)


# ---------------------------------------------------------------------------------------------- the run
class _RayRun(_Run):
    """A training run whose examples live on a :class:`RayPool`; everything but the data-touching pieces
    (iteration, validation metrics, setup) is the local :class:`_Run`'s."""

    def __init__(
        self,
        trainer: Trainer,
        learner: Any,
        pool: RayPool,
        hooks: Any,
        logger: Any,
        config: dict[str, Any],
        fault: Callable[[int, str, RayPool], None] | None,
        device: torch.device | str = "cpu",
        resumed: dict[str, Any] | None = None,
    ) -> None:
        self.learner_spec = check_ray_learner(learner)
        self.device = torch.device(device)
        self._init_run(trainer, learner, hooks, logger, config, pool.n_val)
        self.pool, self.fault = pool, fault
        state = pool.infos[0]["task_state"]
        if state is not None and hooks is not None and hasattr(hooks, "load_state_dict"):
            hooks.load_state_dict(state)  # what the task fitted on its training data, for checkpoints
        if resumed is not None:
            self._resume(resumed, self.device)
        else:
            self.model = learner.init_model(pool.fit_standardizer().to(self.device))
            setup = getattr(learner, "setup_sharded", None)
            if callable(setup):  # fixed parts of the model fitted to the shards' data (the novelty prior)
                setup(self.model, lambda: pool.demo_rows().to(self.device), self.generator)
        self._block_rows = pool.block_rows()
        self.settings = self._worker_settings()
        spec = self.settings["design"]
        self.design = (
            None if spec is None else ShardedDesign(self, **{k: v for k, v in spec.items() if k != "columns"})
        )
        self.version, self.t = 0, 0
        self.term_box: list[Any] | None = None
        self.traffic = {"out": 0, "in": 0, "cpu": 0.0}
        self.replanned = 0.0  # seconds the shards planned for the learner's questions this iteration
        state_box = pool.put(to_cpu(self.model.state_dict()))
        pool.reload = lambda: (to_cpu(self.model.state_dict()), self.version, self._worker_settings())
        pool.call("load", state_box, 0, self.settings)

    def _worker_settings(self) -> dict[str, Any]:
        """The settings a worker loads with: the learner's (:meth:`ShardedLearner.shard_settings`: with its
        state so far, for resume and replaced workers) and the run's objective."""
        return {
            "objective": self.objective,
            "train_with_prior": bool(getattr(self.learner, "train_with_prior", True)),
            **self.learner_spec.shard_settings(self._block_rows),
        }

    # ------------------------------------------------------------------ calls to the shards
    def _dispatch(self, method: str, *args: Any, shards: Sequence[int] | None = None) -> list[dict[str, Any]]:
        t = self.t
        hook = None if self.fault is None else (lambda: self.fault(t, method, self.pool))  # type: ignore[misc]
        res = self.pool.call(method, self.version, self.term_box, *args, before_get=hook, shards=shards)
        n = len(res)
        self.traffic["out"] += sum(int(r["fetched"]) for r in res) + (_nbytes(args) * n if args else 0)
        self.traffic["in"] += sum(int(r["bytes"]) for r in res)
        self.traffic["cpu"] += sum(float(r.get("cpu", r.get("time", {}).get("cpu", 0.0))) for r in res)
        self.replanned += max((float(r.get("planned", 0.0)) for r in res), default=0.0)  # shards plan at once
        return res

    def ask(self, op: str, args: dict[str, Any], shards: Sequence[int] | None = None) -> list[dict[str, Any]]:
        """One :class:`ShardedDesign` question to the shards (all, or ``shards``)."""
        return self._dispatch("linear", op, args, shards=shards)

    def _traffic_row(self) -> dict[str, float]:
        out = {
            "ray/bytes_out": float(self.traffic["out"]),
            "ray/bytes_in": float(self.traffic["in"]),
            "ray/worker_cpu": float(self.traffic["cpu"]),
        }
        self.traffic = {"out": 0, "in": 0, "cpu": 0.0}
        return out

    # ------------------------------------------------------------------ validation
    def evaluate_val(self, render: Sequence[int]) -> tuple[dict[str, float], dict[int, np.ndarray]]:
        res = self._dispatch("validate", self.hooks is not None, list(render))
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
        return out, pictures

    def initial(self) -> dict[str, float]:
        row = super().initial()
        self._traffic_row()
        return row

    def validate(self, t: int, row: dict[str, float]) -> None:
        self.t = t
        super().validate(t, row)
        for k, v in self._traffic_row().items():
            row[k] = row.get(k, 0.0) + v

    # ------------------------------------------------------------------ one iteration
    def learner_step(self, t: int, res: Sequence[dict[str, Any]]) -> IterationOutput:
        """The learner's step of iteration t from the shards' answers (:meth:`ShardedLearner.sharded_step`)."""
        return self.learner_spec.sharded_step(self.model, _RayContext(self, t, res))

    def append(self, out: IterationOutput) -> None:
        """Append the newest term to the driver's model and put it in the object store for the actors."""
        self.model.append(out.term.fn, out.term.alpha, out.term.decay)
        term = self.model.terms[-1]
        state = {"fn": to_cpu(function_state(term.fn)), "alpha": term.alpha, "decay": term.decay}
        state["bytes"] = _nbytes(state)
        self.term_box = self.pool.put(state)
        self.version += 1

    def step(self, t: int) -> dict[str, float]:
        """One iteration over every shard; returns the same metrics row as the local trainer (plus traffic)."""
        self.t = t
        row: dict[str, float] = {"iteration": t}
        t0 = time.perf_counter()
        metrics = bool(self.trainer.train_metrics and self.hooks is not None)
        res = self._dispatch("iterate", metrics)
        t1 = time.perf_counter()
        obj = np.zeros(self.pool.n_train)
        records: list[dict[str, float]] = [{} for _ in range(self.pool.n_train)]
        for r in res:
            obj[r["ids"]] = r["objective"]
            for i, rec in zip(r["ids"].tolist(), r["metrics"] or [], strict=False):
                records[i] = rec
        if metrics:
            row.update({f"train/{k}": v for k, v in combine_metrics(records, self.hooks).items()})
        self.replanned = 0.0
        out = self.learner_step(t, res)
        self.append(out)
        t2 = time.perf_counter()
        row["train/objective"] = float(np.mean(obj.tolist()))
        row.update(out.stats)
        row.update(
            {
                "time/cost_eval": max(r["time"]["cost_eval"] for r in res),
                "time/planning": max(r["time"]["planning"] for r in res) + self.replanned,
                "time/fitting": t2 - t1 - self.replanned,
                "time/ray": t1 - t0,
                **self._traffic_row(),
                "ray/worker_rss_max": float(max(r["rss"] for r in res)),
                "ray/replacements": float(self.pool.replacements),
            }
        )
        if out.impulses is not None:
            self.logger.histogram("impulses/weights", out.impulses.signed.cpu().numpy(), t)
        return row


class _RayContext:
    """A :class:`~learch_torch.core.learners.base.ShardContext` over a :class:`_RayRun`'s shards."""

    def __init__(self, run: _RayRun, t: int, results: Sequence[dict[str, Any]]) -> None:
        self.run, self.t, self.results = run, t, results
        self.generator, self.dim = run.generator, run.pool.dim
        self.num_points = int(run._block_rows[-1])
        self.design = run.design
        self.data = IterationInput(t, cast(ExampleSet, None), (), cast(Any, MODEL_PLANS), run.generator)

    def impulses(self) -> ImpulseSet:
        parts = [(r["ids"], r["impulses"]) for r in self.results]
        return gather_impulses(parts, self.dim, self.run.model.standardizer, self.run.device)

    def add_column(self, fn: torch.nn.Module) -> list[dict[str, Any]]:
        return self.run._dispatch("bundle_column", to_cpu(function_state(fn)))

    def rows_of(self, points: np.ndarray) -> torch.Tensor:
        out = torch.zeros(len(points), self.dim)
        for r in self.run._dispatch("bundle_rows", points):  # every shard answers for its own points
            out[torch.from_numpy(np.array(r["at"]))] = torch.from_numpy(np.array(r["rows"]))  # writable
        return out


def _new_pool(
    trainer: Trainer,
    task_config: Mapping[str, Any],
    address: str | None,
    workers: int | None,
    threads_per_worker: int | None,
    gpus_per_worker: float | None,
    feature_cache: str | os.PathLike[str] | None,
) -> RayPool:
    """A :class:`RayPool` of ``task_config`` with the given settings, each defaulting to ``trainer.ray``'s."""
    settings = dict(getattr(trainer, "ray", None) or {})
    address = address if address is not None else settings.get("address")
    workers = workers if workers is not None else int(settings.get("workers", 2))
    threads_per_worker = (
        threads_per_worker if threads_per_worker is not None else int(settings.get("threads_per_worker", 1))
    )
    gpus = gpus_per_worker if gpus_per_worker is not None else settings.get("gpus_per_worker", 0.0)
    return RayPool(
        task_config,
        workers,
        address=address,
        threads_per_worker=threads_per_worker,
        torch_threads=trainer.torch_thread_count,
        gpus_per_worker=gpus if gpus is not None else 0.0,
        feature_cache=feature_cache if feature_cache is not None else getattr(trainer, "feature_cache", None),
        deterministic=trainer.deterministic,
    )


def _check_given_pool(pool: RayPool, trainer: Trainer, task_config: Mapping[str, Any]) -> None:
    """Refuse, in one line, a ready-made pool of another task config or thread policy than ``trainer``'s."""
    if pool.task_config != _plain(task_config):
        raise ValueError("fit_ray: the pool holds another task config's examples; build a new RayPool")
    if trainer.deterministic and not (
        pool.deterministic and pool.torch_threads == trainer.torch_thread_count
    ):
        raise ValueError(
            "fit_ray: trainer.deterministic=true needs a RayPool built with deterministic=True and "
            f"torch_threads={trainer.torch_thread_count}; build one, or pass none"
        )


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
    gpus_per_worker: float | None = None,
    device: str | None = None,
    pool: RayPool | None = None,
    fault: Callable[[int, str, RayPool], None] | None = None,
    feature_cache: str | os.PathLike[str] | None = None,
) -> TrainResult:
    """Train like :meth:`Trainer.fit`, with the examples sharded over Ray actors.

    Same contract as :meth:`Trainer.fit` (the same :class:`TrainResult`, history rows, checkpoints and resume;
    the loop is the trainer's own), but the examples are built on the workers from ``task_config``; rows also
    carry ``time/ray`` and ``ray/*`` traffic figures (bytes out: the newest term as fetched by the workers and
    the arguments of the linear learners' questions; bytes in: what the workers return).

    Args:
        trainer: the run's settings (iterations, seed, checkpoints, resume, ...).
        learner: one of :data:`RAY_LEARNERS` (:func:`check_ray_learner`).
        task_config: the task's resolved config (``_target_`` and arguments).
        hooks: the task on the driver (headline metrics, ``combine_metrics``, state for checkpoints); None:
            the objective only, as the local trainer without hooks.
        logger, config, on_iteration: as :meth:`Trainer.fit`.
        address: Ray address (``trainer.ray.address``; None: a local cluster, or the running Ray).
        workers: shards (``trainer.ray.workers``, default 2).
        threads_per_worker: CPUs and planner threads per worker (default 1).
        gpus_per_worker: GPUs each worker reserves (``trainer.ray.gpus_per_worker``, default 0; 0.5 puts two
            workers on one GPU). The workers evaluate costs where the task puts its features (``task.device``).
        device: where the driver's model lives and its fits run (default: the task config's ``device``, else
            the CPU); the gathered impulses move there.
        pool: an existing :class:`RayPool` on the same task config (reused, not closed).
        fault: called as ``fault(t, method, pool)`` after each call is dispatched and before its results are
            awaited (tests kill a worker there).
        feature_cache: a folder for the workers' memory-mapped features (each its own subfolder; default:
            ``trainer.feature_cache``, where ``auto`` needs the run directory that ``learch-train`` resolves).
    """
    check_ray_learner(learner)
    if isinstance(hooks, AdditiveMetrics) and not hooks.shardable_metrics:
        raise ValueError(
            f"trainer.backend=ray: task={getattr(hooks, 'name', '?')} computes its metrics with one random stream "
            "over all examples, which shards cannot share; set task.metric_rng=per_track (or train locally)"
        )
    device = device if device is not None else str(dict(_plain(task_config)).get("device", "cpu"))
    own = pool is None
    if pool is None:
        pool = _new_pool(
            trainer, task_config, address, workers, threads_per_worker, gpus_per_worker, feature_cache
        )
    else:
        _check_given_pool(pool, trainer, task_config)
    if pool.n_train == 0:
        raise ValueError("no training examples: check the task's data (train/ split)")
    try:
        return trainer.drive(
            lambda config, resumed: _RayRun(
                trainer, learner, pool, hooks, logger or NullLogger(), config, fault, device, resumed
            ),
            hooks,
            config,
            on_iteration,
        )
    finally:
        pool.reload = None
        if own:
            pool.close()
