"""LEARCH through CHOMP (thesis chapter 10, future work): learn a workspace cost for the WAM from trajectories.

Each example is one demonstrated motion in one scene. Its M elements are the voxels of the task's workspace
grid (:class:`~learch_torch.tasks.arm.field.CostGrid`, 6 cm by default), its features the scene's per-voxel
workspace features (:mod:`learch_torch.tasks.arm.features`; one feature block per scene), and its planner CHOMP
with the learned per-voxel cost field, trilinearly interpolated at the body points like the obstacle field,
added to its objective (CHOMP's optional extra workspace potential)::

    U(xi) = f_prior(xi) + w_obs f_obs(xi) + w sum_t sum_u 1/2 (c(x_u(q_{t+1})) + c(x_u(q_t))) ||dx_u||

A plan's visitation is the voxel occupancy of its body points (arc-length and trilinear weights,
:func:`~learch_torch.tasks.arm.field.occupancy`): the gradient of its learned-cost term with respect to the
voxel costs, so the functional gradient of Eq. 6.2 is the usual visitation difference and every learner works
unchanged. The plan's value is its whole CHOMP objective minus the demonstration's fixed part
(``U(plan) - f_prior(demo) - w_obs f_obs(demo)``), so the MMP term ``mu_demo . c - value`` is the objective
difference ``U_c(demo) - U_{c-l}(plan)`` of Eq. 6.1 (CHOMP finds a local minimum, so a term can be negative).

The loss field is ``l(v) = loss_scale (1 - exp(-d(v)^2 / loss_width^2))``, d the distance from voxel v's centre
to the demonstrated body path; the loss-augmented planner is CHOMP on the augmented costs (c - l, floored).

Generated data: household scenes with their furniture moved (:mod:`learch_torch.tasks.arm.scenes`), end
configurations near the benchmark's 15, and an expert that is the same CHOMP with a hidden preference's cost
field (:data:`~learch_torch.tasks.arm.features.PREFERENCES`) in place of the learned one.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.spatial import cKDTree

from learch_torch.chomp import ArmPlanner, ArmRobot, ChompConfig, SmoothnessPrior, household_scene, load_scene
from learch_torch.chomp.planner import INITS
from learch_torch.chomp.render import joint_traces, pose_picture
from learch_torch.chomp.rrt import RRTConfig, resample_path
from learch_torch.chomp.scene import Scene
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.splits import SPLITS
from learch_torch.planning.elements import ElementPlan, Visitation
from learch_torch.tasks.arm.features import FEATURE_NAMES, preference_costs, voxel_features
from learch_torch.tasks.arm.field import CostGrid, VoxelCostField, occupancy
from learch_torch.tasks.arm.folder import ArmFolder, ArmRecord
from learch_torch.tasks.arm.render import fade, trajectories_picture
from learch_torch.tasks.arm.scenes import HOUSEHOLD_CONFIGURATIONS, generated_scene
from learch_torch.tasks.base import CachedRecords, GeneratedSplits, query_path
from learch_torch.tasks.data_config import (
    check_counts,
    check_keys,
    check_learner_defaults,
    check_trainer_defaults,
    parse_data_config,
    plain,
)

__all__ = [
    "ArmTask",
    "ArmPlan",
    "ChompElementPlanner",
    "FallbackResult",
    "GeneratedData",
    "SceneContext",
    "plan_with_fallback",
]

CHOMP_KEYS = {
    "waypoints": 16,
    "method": "covariant",
    "iterations": 100,
    "max_iterations": 200,
    "restart_every": 100,
    "obstacle_weight": 60.0,
    "epsilon": 0.2,
    "voxel": 0.05,
    "margin": 0.0,
    "init": "line",
    "rrt_fallback": True,
    "rrt_margin": -0.02,
    "dtype": "float32",
    "chains": 1,
    "temperature": 1.0,
    "anneal": 0.98,
}
# ChompConfig fields the generated expert may plan with instead of ``chomp``'s (task.expert_chomp)
EXPERT_KEYS = (
    "method",
    "iterations",
    "max_iterations",
    "restart_every",
    "chains",
    "temperature",
    "anneal",
    "init",
    "rrt_fallback",
)
# the generated expert's RRT fallback unless task.expert_chomp.rrt_fallback says otherwise: off, so the
# demonstrations are what the hidden cost makes of the straight line (a problem the expert leaves in collision
# is dropped), not of a random RRT path (docs/arm.md)
EXPERT_FALLBACK = False
# trainer options this task sets when the command line does not (conf/trainer/default.yaml reads them)


@dataclass(frozen=True)
class GeneratedData(GeneratedSplits):
    """The generated benchmark: household scenes per split, each with demonstrations between end configurations.

    Args:
        num_train, num_val, num_test: scenes per split.
        problems_per_scene: demonstrated motions per scene (fewer where the expert fails).
        config_noise: standard deviation (rad) of the offsets added to the 15 benchmark configurations.
        seed: the generator seed (each split has its own stream; the start-goal pairs of the splits are
            disjoint).
    """

    num_train: int = 3
    num_val: int = 2
    num_test: int = 3
    problems_per_scene: int = 5
    config_noise: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        check_counts(self, (f.name for f in fields(self) if f.name != "config_noise"))
        v = self.config_noise
        if not (isinstance(v, (int, float)) and v >= 0):
            raise ValueError(f"task.data.generated.config_noise must be >= 0, got {v!r}")
        if self.problems_per_scene < 1:
            raise ValueError("task.data.generated.problems_per_scene must be at least 1")


@dataclass(eq=False)
class SceneContext:
    """One scene: its planner (distance field, CHOMP, dense check), voxel features and hidden cost.

    Attributes:
        name: scene name.
        scene: the boxes.
        planner: the scene's :class:`~learch_torch.chomp.ArmPlanner`.
        features: ``(M, d)`` float32 voxel features.
        hidden: ``(M,)`` hidden preference cost per voxel (None without a preference).
        rrt_fallback: plan a problem CHOMP leaves in collision once more from an RRT path (the task's setting).
        rrt_margin: clearance (m) the fallback RRT's collision test needs (:func:`plan_with_fallback`).
    """

    name: str
    scene: Scene
    planner: ArmPlanner
    features: torch.Tensor
    hidden: np.ndarray | None
    rrt_fallback: bool = False
    rrt_margin: float = -0.02


@dataclass(frozen=True)
class ArmPlan(ElementPlan):
    """A CHOMP plan: ``path`` is the ``(T, 7)`` trajectory; ``success`` the dense check's verdict; ``rrt``
    whether it started from an RRT-Connect path (the task's ``rrt_fallback``, or ``init: auto | rrt``);
    ``restarts`` the restarts it took (a fallback counts as one more)."""

    success: bool = False
    rrt: bool = False
    restarts: int = 0


@dataclass(frozen=True, eq=False)
class ChompElementPlanner:
    """CHOMP between two configurations of one scene, with per-voxel costs as its extra cost field.

    Attributes:
        context: the scene.
        grid: the voxel grid of the costs.
        start, goal: ``(7,)`` joint angles.
        seed: the problem's noise seed (restarts).
        weight: w, the learned term's weight in CHOMP's objective.
        offset: subtracted from CHOMP's objective to give the plan's value (the demonstration's prior and
            obstacle terms; 0 for queries).
    """

    context: SceneContext
    grid: CostGrid
    start: np.ndarray
    goal: np.ndarray
    seed: int
    weight: float
    offset: float = 0.0

    @property
    def num_elements(self) -> int:
        return self.grid.size

    def plan(self, costs: np.ndarray) -> ElementPlan:
        return self.plan_batch([self], [costs])[0]

    @staticmethod
    def plan_batch(
        planners: Sequence[ChompElementPlanner],
        costs: Sequence[np.ndarray] | None,
        threads: int | None = None,
    ) -> list[ElementPlan]:
        """Plan every problem, one CHOMP batch per scene; ``costs`` None plans plain CHOMP (no extra field)."""
        del threads  # CHOMP runs on the planner's torch threads
        out: list[ElementPlan | None] = [None] * len(planners)
        groups: dict[int, list[int]] = {}
        for i, p in enumerate(planners):
            groups.setdefault(id(p.context), []).append(i)
        for idx in groups.values():
            ctx = planners[idx[0]].context
            pl = ctx.planner
            kw = {"dtype": pl.dtype, "device": pl.device}
            start = torch.tensor(np.stack([planners[i].start for i in idx]), **kw)
            goal = torch.tensor(np.stack([planners[i].goal for i in idx]), **kw)
            seeds = torch.tensor([planners[i].seed for i in idx], dtype=torch.int64)
            weight = planners[idx[0]].weight
            grid = planners[idx[0]].grid
            extra = None
            if costs is not None:
                values = torch.tensor(np.stack([np.asarray(costs[i], np.float64) for i in idx]), **kw)
                extra = VoxelCostField(values, grid, weight)
            r = plan_with_fallback(pl, start, goal, seeds, extra, ctx.rrt_fallback, ctx.rrt_margin)
            with torch.no_grad():
                x, _ = pl.robot.body_points_planar(r.trajectory)
            visits = occupancy(x, grid, weight)
            for k, i in enumerate(idx):
                out[i] = ArmPlan(
                    visits[k],
                    float(r.objective[k]) - planners[i].offset,
                    r.trajectory[k].double().cpu().numpy(),
                    bool(r.success[k]),
                    bool(r.rrt[k]),
                    int(r.restarts[k]),
                )
        return out  # type: ignore[return-value]


@dataclass(frozen=True)
class FallbackResult:
    """What :func:`plan_with_fallback` returns per problem: ``trajectory (B, T, 7)``, ``objective (B,)``,
    ``success (B,)`` (dense check), ``rrt (B,)`` (started from an RRT path), ``restarts (B,)``."""

    trajectory: torch.Tensor
    objective: torch.Tensor
    success: torch.Tensor
    rrt: torch.Tensor
    restarts: torch.Tensor


def plan_with_fallback(
    pl: ArmPlanner,
    start: torch.Tensor,
    goal: torch.Tensor,
    seeds: torch.Tensor,
    extra: VoxelCostField | None,
    fallback: bool,
    margin: float = -0.02,
    init: str | None = None,
    **overrides: Any,
) -> FallbackResult:
    """CHOMP on a batch (``pl.plan`` with ``init`` and ``overrides``) and, with ``fallback``, once more from an
    RRT-Connect path (:meth:`~learch_torch.chomp.ArmPlanner.sample_init` with clearance ``margin``; same seeds,
    same budget and restarts) for the problems the dense check still finds in collision; a fallback result
    replaces the first one only where it passes the dense check. Problems solved by the first run are untouched,
    so a plan that was collision-free without the fallback stays bit-identical.
    """
    result, report = pl.plan(start, goal, seeds=seeds, init=init, extra=extra, **overrides)
    traj, obj = result.trajectory.clone(), result.objective.clone()
    success = report.success.clone()
    restarts = result.restarts.clone().to(torch.int64)
    mode = pl.init if init is None else init
    if isinstance(mode, str) and mode == "rrt":
        rrt = torch.ones_like(success)
    elif result.rebased is not None:
        rrt = result.rebased.clone().to(torch.bool)
    else:
        rrt = torch.zeros_like(success)
    failed = torch.nonzero(~success).flatten()
    if fallback and len(failed):
        xi, found = pl.sample_init(start[failed], goal[failed], seeds[failed], margin=margin)
        restarts[failed] += 1
        sel, idx = torch.nonzero(found).flatten(), failed[found]
        if len(idx):
            sub = None
            if extra is not None:
                sub = VoxelCostField(extra.values.view(-1, extra.size)[idx], extra.grid, extra.weight)
            res2, rep2 = pl.plan(
                start[idx], goal[idx], seeds=seeds[idx], init=xi[sel], extra=sub, **overrides
            )
            restarts[idx] += res2.restarts.to(torch.int64)
            ok = rep2.success
            take = idx[ok]
            traj[take], obj[take], success[take], rrt[take] = (
                res2.trajectory[ok],
                res2.objective[ok],
                True,
                True,
            )
    return FallbackResult(traj, obj, success, rrt, restarts)


class ArmTask(CachedRecords[ArmRecord]):
    """Learn a workspace cost for the WAM arm from demonstrated trajectories (LEARCH through CHOMP, docs/arm.md).

    Args:
        data: ``root`` (a folder in the format of :mod:`learch_torch.tasks.arm.folder`; null: generate) and
            ``generated`` (:class:`GeneratedData` fields).
        preference: the hidden preference of the generated expert, also the metric ``preference_ratio`` on any
            split (``above``, ``clear``, ``high``; null: none, e.g. for user data).
        grid: :class:`~learch_torch.tasks.arm.field.CostGrid` fields (``lower``, ``upper``, ``voxel``).
        cost_weight: w, the weight of the learned (and the hidden) cost functional in CHOMP's objective.
        loss_scale, loss_width: the loss field ``loss_scale (1 - exp(-d^2 / loss_width^2))`` (d in m).
        chomp: planner settings (:data:`CHOMP_KEYS`): waypoints, method (``covariant`` or ``hmc``, thesis
            10.2.3), iterations, max_iterations, restart_every, obstacle_weight, epsilon, voxel (distance field),
            margin, init, dtype, chains, and HMC's temperature and anneal. The learner's plans (loss-augmented
            ones included), the plain-CHOMP baseline, predictions and (unless ``expert_chomp`` says otherwise)
            the generated expert use them. ``init`` is :meth:`~learch_torch.chomp.ArmPlanner.plan`'s (``line``,
            the default: the straight line and its perturbed restarts; ``auto``: RRT paths as the restarts);
            ``rrt_fallback`` (default true): a problem still in collision after the whole budget is planned once
            more from an RRT-Connect path (:func:`plan_with_fallback`), so the planner returns a collision-free
            plan whenever the RRT finds one, while every plan CHOMP solved from the line stays as it was;
            ``rrt_margin`` (-0.02 m) is the clearance the fallback RRT's collision test needs
            (:func:`plan_with_fallback`).
        expert_chomp: :data:`EXPERT_KEYS` the generated expert plans with instead (e.g. ``{method: covariant}``
            to learn with HMC from descent demonstrations); empty: the expert is the learner's CHOMP, except its
            ``rrt_fallback``, which is off (:data:`EXPERT_FALLBACK`) unless given here: the demonstrations are
            what the hidden cost makes of the straight line, and a problem the expert leaves in collision is
            dropped, not demonstrated along a random RRT path.
        learner_defaults: learner options this task sets by default
            (:data:`~learch_torch.tasks.data_config.LEARNER_DEFAULT_KEYS`); the learner configs read them
            (``conf/learner/exp_learch.yaml``: ``novelty``, ``alpha0`` of its step size) and a command-line
            ``learner.*`` still wins. ``novelty: 0``: exp LEARCH's novelty prior is off for the arm (docs/arm.md:
            it multiplies the cost of most of a held-out scene's workspace, which a local optimiser between fixed
            configurations cannot route around).
        trainer_defaults: trainer options this task sets by default
            (:data:`~learch_torch.tasks.data_config.TRAINER_DEFAULT_KEYS`, read by ``conf/trainer/default.yaml``):
            ``monitor: val/path_distance_cm`` (the MMP objective of a local
            planner can fall while its plans leave the demonstrations, docs/arm.md).
        device: torch device of the features.
    """

    Generated = GeneratedData  # the fields of task.data.generated
    name = "arm"
    query_keys = ("scene", "start", "goal")
    query_help = {  # for learch-predict --help
        "scene": "a scene file (YAML/JSON boxes, as plan_arm's scene=); null: the benchmark's household scene",
        "start": "a configuration name of conf/arm/wam.yaml or [q1, ..., q7] joint angles in rad",
        "goal": "a configuration name of conf/arm/wam.yaml or [q1, ..., q7] joint angles in rad",
    }
    headline_metrics = ("path_distance_cm", "preference_ratio")

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        preference: str | None = "above",
        grid: dict[str, Any] | None = None,
        cost_weight: float = 0.6,
        loss_scale: float = 0.1,
        loss_width: float = 0.1,
        chomp: dict[str, Any] | None = None,
        expert_chomp: dict[str, Any] | None = None,
        learner_defaults: dict[str, Any] | None = None,
        trainer_defaults: dict[str, Any] | None = None,
        device: str = "cpu",
    ) -> None:
        self.root, self.generated = parse_data_config(data, GeneratedData)
        if preference is not None:
            preference_costs(str(preference), np.ones((1, len(FEATURE_NAMES))))  # validates the name
        self.preference = None if preference is None else str(preference)
        g = check_keys(grid, (f.name for f in fields(CostGrid)), "task.grid")
        self.grid = CostGrid(
            lower=tuple(g.get("lower", CostGrid.lower)),  # type: ignore[arg-type]
            upper=tuple(g.get("upper", CostGrid.upper)),  # type: ignore[arg-type]
            voxel=float(g.get("voxel", CostGrid.voxel)),
        )
        for key, v in (("cost_weight", cost_weight), ("loss_scale", loss_scale), ("loss_width", loss_width)):
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and v > 0):
                raise ValueError(f"task.{key} must be > 0, got {v!r}")
        self.cost_weight, self.loss_scale, self.loss_width = (
            float(cost_weight),
            float(loss_scale),
            float(loss_width),
        )
        self.chomp = {**CHOMP_KEYS, **check_keys(chomp, CHOMP_KEYS, "task.chomp")}
        self.expert_chomp = check_keys(expert_chomp, EXPERT_KEYS, "task.expert_chomp")
        for key, v in (("chomp", self.chomp.get("init")), ("expert_chomp", self.expert_chomp.get("init"))):
            if v is not None and v not in INITS:
                raise ValueError(f"task.{key}.init must be one of {list(INITS)}, got {v!r}")
        for key, v in (
            ("chomp", self.chomp.get("rrt_fallback")),
            ("expert_chomp", self.expert_chomp.get("rrt_fallback")),
        ):
            if v is not None and not isinstance(v, bool):
                raise ValueError(f"task.{key}.rrt_fallback must be true or false, got {v!r}")
        v = self.chomp["rrt_margin"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise ValueError(f"task.chomp.rrt_margin must be a number (m), got {v!r}")
        ChompConfig(**self._config_kwargs({**self.chomp, **self.expert_chomp}))  # validates both
        self.learner_defaults = check_learner_defaults(learner_defaults)
        self.trainer_defaults = check_trainer_defaults(trainer_defaults)
        self.device = torch.device(device)
        self.robot = ArmRobot.from_urdf()
        self.lower, self.upper = (v.double().numpy() for v in self.robot.limits(torch.zeros(1, 7)))
        self.configurations = {k: np.asarray(v) for k, v in HOUSEHOLD_CONFIGURATIONS.items()}
        self._contexts: dict[tuple[str, str], SceneContext] = {}
        self._examples: dict[str, ExampleSet] = {}

    # ------------------------------------------------------------------ protocol properties
    @property
    def data_format(self) -> ArmFolder:
        return ArmFolder(self.lower, self.upper)

    def describe(self, split: str) -> str:
        recs = self.records(split)
        n = sum(len(r.trajectories) for r in recs)
        return f"{split}: {len(recs)} scenes, {n} demonstrated motions, {self.grid.size} voxels each"

    # ------------------------------------------------------------------ planners
    @staticmethod
    def _config_kwargs(c: Mapping[str, Any]) -> dict[str, Any]:
        """The :class:`ChompConfig` fields of a task.chomp-like mapping."""
        return {
            "method": str(c["method"]),
            "iterations": int(c["iterations"]),
            "max_iterations": None if c["max_iterations"] is None else int(c["max_iterations"]),
            "restart_every": int(c["restart_every"]),
            "chains": int(c["chains"]),
            "temperature": float(c["temperature"]),
            "anneal": float(c["anneal"]),
        }

    def make_planner(self, scene: Scene) -> ArmPlanner:
        """An :class:`ArmPlanner` for ``scene`` with the task's CHOMP settings (grid fitted to the scene)."""
        c = self.chomp
        config = ChompConfig(**self._config_kwargs(c))
        return ArmPlanner(
            self.robot,
            scene,
            None,
            SmoothnessPrior(int(c["waypoints"])),
            objective={"obstacle_weight": float(c["obstacle_weight"]), "epsilon": float(c["epsilon"])},
            config=config,
            margin=float(c["margin"]),
            init=str(c["init"]),
            voxel=float(c["voxel"]),
            dtype=str(c["dtype"]),
            device="cpu",
            # the fallback RRT tests states with the distance field at task.chomp.rrt_margin, as the task's
            # recorded runs did (learch-plan-arm's RRT defaults to the exact checker)
            rrt=RRTConfig(checker="model"),
        )

    def context(self, name: str, scene: Scene, key: str = "") -> SceneContext:
        """The (cached) planner, features and hidden cost of a scene."""
        k = (key, name)
        if k not in self._contexts:
            feats = voxel_features(scene, self.grid.centers())
            hidden = None if self.preference is None else preference_costs(self.preference, feats)
            self._contexts[k] = SceneContext(
                name,
                scene,
                self.make_planner(scene),
                torch.from_numpy(feats).to(self.device),
                hidden,
                bool(self.chomp["rrt_fallback"]),
                float(self.chomp["rrt_margin"]),
            )
        return self._contexts[k]

    def hidden_field(self, contexts: Sequence[SceneContext]) -> VoxelCostField:
        """The hidden preference's cost fields of the given problems' scenes."""
        values = torch.tensor(np.stack([c.hidden for c in contexts]), dtype=torch.float32)  # type: ignore[misc]
        return VoxelCostField(values, self.grid, self.cost_weight)

    # ------------------------------------------------------------------ data
    def _pairs(self, split: str) -> list[tuple[str, str]]:
        """The split's share of the 105 start-goal pairs (disjoint across splits)."""
        names = list(self.configurations)
        pairs = list(itertools.combinations(names, 2))
        rng = np.random.default_rng([self.generated.seed, 99])
        order = rng.permutation(len(pairs))
        k = SPLITS.index(split)
        third = len(pairs) // 3
        return [pairs[i] for i in order[k * third : (k + 1) * third]]

    def generate_split(self, split: str) -> list[ArmRecord]:
        """Generated scenes with the hidden expert's demonstrations (deterministic in the seed and the split)."""
        if self.preference is None:
            raise ValueError(
                "task.preference is null: generated data needs a hidden preference (above|clear|high)"
            )
        cfg = self.generated
        rng = cfg.rng(split)
        pool = self._pairs(split)
        out = []
        for s in range(cfg.count(split)):
            scene, params = generated_scene(rng)
            name = f"{split}_{s:02d}"
            ctx = self.context(name, scene, split)
            pl = ctx.planner
            names = list(self.configurations)
            base = np.stack([self.configurations[n] for n in names])
            noisy = np.clip(base + rng.normal(0.0, cfg.config_noise, base.shape), self.lower, self.upper)
            noisy[0] = base[0]
            both = torch.tensor(np.concatenate([noisy, base]), dtype=pl.dtype)
            clear = (pl.checker.clearance(both) > 0.02).numpy()
            configs = {}
            for i, n in enumerate(names):
                if clear[i]:
                    configs[n] = noisy[i]
                elif clear[len(names) + i]:
                    configs[n] = base[i]
            usable = [p for p in pool if p[0] in configs and p[1] in configs]
            pick = rng.choice(len(usable), size=min(cfg.problems_per_scene, len(usable)), replace=False)
            pairs = [usable[int(i)] for i in pick]
            seeds = [int(v) for v in rng.integers(0, 2**31 - 1, len(pairs))]
            start = torch.tensor(np.stack([configs[a] for a, _ in pairs]), dtype=pl.dtype)
            goal = torch.tensor(np.stack([configs[b] for _, b in pairs]), dtype=pl.dtype)
            field = self.hidden_field([ctx] * len(pairs))
            expert_keys = set(self.expert_chomp) - {"init", "rrt_fallback"}
            expert = self._config_kwargs({**self.chomp, **self.expert_chomp}) if expert_keys else {}
            init = str(self.expert_chomp.get("init", self.chomp["init"]))
            fallback = bool(self.expert_chomp.get("rrt_fallback", EXPERT_FALLBACK))
            result = plan_with_fallback(
                pl,
                start,
                goal,
                torch.tensor(seeds),
                field,
                fallback,
                self.chomp["rrt_margin"],
                init,
                **expert,
            )
            rec = ArmRecord(name, scene, [], [], {**params, "pairs": []})
            for k, (a, b) in enumerate(pairs):
                if bool(result.success[k]):
                    rec.trajectories.append(result.trajectory[k].double().numpy())
                    rec.seeds.append(seeds[k])
                    rec.params["pairs"].append([a, b])
            if rec.trajectories:
                out.append(rec)
        if cfg.count(split) and not out:
            raise ValueError(
                f"generated {split} split: the expert solved none of its problems (dense check); raise "
                "task.chomp.iterations or task.data.generated.problems_per_scene, or change the seed"
            )
        return out

    def examples(self, split: str) -> ExampleSet:
        """One CHOMP :class:`Example` per demonstrated motion; one feature block per scene."""
        if split not in self._examples:
            self._examples[split] = self.build_examples(self.records(split), split)
        return self._examples[split]

    def demo_trajectory(self, q: np.ndarray, planner: ArmPlanner) -> torch.Tensor:
        """A demonstration resampled to the planner's waypoints (by arc length in joint space) when needed."""
        T = planner.objective.waypoints + 2
        traj = torch.tensor(q, dtype=torch.float64)
        if traj.shape[0] != T:
            traj = resample_path(traj.unsqueeze(0), torch.tensor([traj.shape[0]]), T)[0]
        return traj

    def build_examples(self, records: Sequence[ArmRecord], key: str) -> ExampleSet:
        items = []
        blocks: list[torch.Tensor] = []
        for rec in records:
            ctx = self.context(rec.name, rec.scene, key)
            blocks.append(ctx.features)
            for j, (q, seed) in enumerate(zip(rec.trajectories, rec.seeds, strict=True)):
                items.append((len(blocks) - 1, ctx, rec.name, j, q, seed))
        if not items:
            return ExampleSet([], [], [], [])
        centers = self.grid.centers()

        def make(i: int, f: torch.Tensor) -> Example:
            _, ctx, rname, j, q, seed = items[i]
            pl = ctx.planner
            traj = self.demo_trajectory(q, pl)
            with torch.no_grad():
                x, _ = pl.robot.body_points_planar(traj.unsqueeze(0).to(pl.dtype))  # (3, 1, T, P)
                s, g = traj[:1].to(pl.dtype), traj[-1:].to(pl.dtype)
                ev = pl.objective.evaluate(
                    traj[1:-1].unsqueeze(0).to(pl.dtype),
                    s,
                    g,
                    pl.objective.prior.linear_term(s, g),
                    need_grad=False,
                )
            demo = occupancy(x, self.grid, self.cost_weight)[0]
            pts = x[:, 0].double().reshape(3, -1).T.numpy()
            d, _ = cKDTree(pts).query(centers)
            loss = self.loss_scale * (1.0 - np.exp(-((d / self.loss_width) ** 2)))
            planner = ChompElementPlanner(
                ctx,
                self.grid,
                traj[0].numpy(),
                traj[-1].numpy(),
                int(seed),
                self.cost_weight,
                float(ev.value[0]),
            )
            return Example(
                features=f,
                demo=demo,
                loss=loss,
                planner=planner,
                name=f"{rname}/{j}",
                info={"context": ctx, "trajectory": traj.numpy(), "points": x[:, 0].double().numpy()},
            )

        n = len(items)
        return ExampleSet.from_blocks(blocks, [it[0] for it in items], [0] * n, make, [self.grid.size] * n)

    # ------------------------------------------------------------------ metrics
    def body_points(self, trajectory: np.ndarray, pl: ArmPlanner) -> np.ndarray:
        """``(3, T, P)`` float64 body points of a ``(T, 7)`` trajectory."""
        with torch.no_grad():
            x, _ = pl.robot.body_points_planar(torch.as_tensor(trajectory, dtype=pl.dtype).unsqueeze(0))
        return x[:, 0].double().numpy()

    def path_distance(self, example: Example, trajectory: np.ndarray) -> float:
        """Mean distance (m) between the body points of ``trajectory`` and the demonstration's, waypoint by waypoint."""
        pl = example.info["context"].planner
        x = self.body_points(trajectory, pl)
        return float(np.linalg.norm(x - example.info["points"], axis=0).mean())

    def preference_cost(self, example: Example, visitation: Visitation) -> float | None:
        """The hidden preference's cost functional (w included) of a plan's visitation (None without one)."""
        hidden = example.info["context"].hidden
        return None if hidden is None else visitation.dot(hidden)

    def metrics(
        self, examples: Sequence[Example], costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Mean body-path distance to the demonstration (cm), the dense check's success rate, the fraction of plans
        that started from the RRT path (``rrt_starts``) and, with a hidden preference, the plans' hidden cost over
        the demonstrations' (``preference_ratio``, 1 = as good)."""
        if not examples:
            return {}
        dist = [100 * self.path_distance(ex, p.path) for ex, p in zip(examples, plans, strict=True)]
        out = {
            "path_distance_cm": float(np.mean(dist)),
            "worst_path_distance_cm": float(np.max(dist)),
            "success": float(np.mean([bool(getattr(p, "success", True)) for p in plans])),
            "rrt_starts": float(np.mean([bool(getattr(p, "rrt", False)) for p in plans])),
        }
        ratios, excess = [], []
        for ex, c, p in zip(examples, costs, plans, strict=True):
            hp = self.preference_cost(ex, p.visitation)
            if hp is not None:
                hd = float(self.preference_cost(ex, ex.demo))  # type: ignore[arg-type]
                ratios.append(hp / max(hd, 1e-12))
                # the expert's whole objective U_h = prior + w_obs obstacle + hidden, plan minus demonstration
                excess.append(p.value - p.visitation.dot(c) + hp - hd)
        if ratios:
            out["preference_ratio"] = float(np.mean(ratios))
            out["expert_objective_excess"] = float(np.mean(excess))
        return out

    baselines_fit_on_train = False  # the rule fits nothing: learch-evaluate reads no train split

    def baselines(self, train: ExampleSet, examples: ExampleSet) -> dict[str, list[np.ndarray]]:
        """The default planner (CHOMP with no workspace cost, :mod:`~learch_torch.tasks.arm.baselines`) as
        learch-evaluate's ``baseline_default_planner``; nothing is fitted on ``train``."""
        from learch_torch.tasks.arm.baselines import default_planner_costs

        return {"default_planner": default_planner_costs(examples)}

    # ------------------------------------------------------------------ pictures
    def picture(
        self, scene: Scene, rows: Sequence[tuple[np.ndarray, tuple[int, int, int], str]], pl: ArmPlanner
    ) -> np.ndarray:
        """One row per trajectory ``(T, 7)`` (colour RGB, label): poses along it among the boxes, two views."""
        from learch_torch.chomp.render import View

        radii = pl.robot.radii(torch.zeros(1)).double().numpy()
        views = [
            View(-35.0, 25.0, scale=150.0, size=(420, 390)),
            View(180.0, 89.0, scale=150.0, size=(420, 390)),
        ]
        out = []
        for traj, rgb, label in rows:
            x = self.body_points(traj, pl)  # (3, T, P)
            keep = np.unique(np.linspace(0, x.shape[1] - 1, 6).round().astype(int))
            pts = x[:, keep].transpose(1, 2, 0)
            img = pose_picture(scene, pts, radii, views, label, fade(rgb, len(keep)))
            out.append(img[..., ::-1])
        return trajectories_picture(out, [(rgb, label) for _, rgb, label in rows], views[0].scale)

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """Poses of the demonstration (red), the learned plan (green) and the loss-augmented plan (orange)."""
        ctx = example.info["context"]
        rows = [(example.info["trajectory"], (200, 40, 40), f"{example.name} demonstrated")]
        if plan is not None:
            rows.append(
                (plan.path, (40, 160, 40), f"learned ({100 * self.path_distance(example, plan.path):.1f} cm)")
            )
        if aug_plan is not None:
            rows.append((aug_plan.path, (230, 140, 20), "loss-augmented"))
        return self.picture(ctx.scene, rows, ctx.planner)

    # ------------------------------------------------------------------ inference
    def configuration(self, value: Any, key: str) -> np.ndarray:
        """A named configuration or 7 joint values (ValueError naming ``key``)."""
        from learch_torch.tasks.arm.folder import check_waypoints

        value = plain(value)
        if value is None:
            raise ValueError(
                f"query {key} is required: a configuration name ({sorted(self.configurations)}) or 7 joint angles"
            )
        if isinstance(value, str):
            if value not in self.configurations:
                raise ValueError(
                    f"query {key}: unknown configuration {value!r}; known: {sorted(self.configurations)}"
                )
            return self.configurations[value].astype(np.float64)
        return check_waypoints([value, value], f"query {key}", self.lower, self.upper)[0]

    def predict(self, model: Any, query: Mapping[str, Any], base_dir: Path | None = None):
        """A learned-cost CHOMP trajectory between ``start`` and ``goal`` in ``scene`` (a scene file; null: the
        benchmark's household scene).

        Returns:
            :class:`~learch_torch.core.task.Prediction` with answer ``{"scene", "start", "goal", "trajectory":
            [[q1..q7] per waypoint], "success", "clearance_m", "learned_cost", "objective", "restarts",
            "rrt_start"}`` and pictures ``poses`` (the arm along the trajectory) and ``joints`` (joint traces with limits).
        """
        from learch_torch.core.task import Prediction

        spec = query.get("scene")
        if spec is None:
            scene, sname = household_scene(), "household"
        else:
            scene, sname = load_scene(str(query_path(str(spec), base_dir))), str(spec)
        start = self.configuration(query.get("start"), "start")
        goal = self.configuration(query.get("goal"), "goal")
        ctx = self.context(sname, scene, "predict")
        with torch.no_grad():
            costs = model.costs(ctx.features).detach().cpu().double().numpy()
        planner = ChompElementPlanner(
            ctx, self.grid, start, goal, int(query.get("seed") or 0), self.cost_weight
        )
        plan = ChompElementPlanner.plan_batch([planner], [costs])[0]
        pl = ctx.planner
        traj = torch.as_tensor(plan.path, dtype=pl.dtype).unsqueeze(0)
        report = pl.checker.check(traj)
        answer = {
            "scene": sname,
            "start": start.round(9).tolist(),
            "goal": goal.round(9).tolist(),
            "trajectory": np.round(plan.path, 9).tolist(),
            "success": bool(report.success[0]),
            "clearance_m": float(report.min_clearance[0]),
            "learned_cost": float(plan.visitation.dot(costs)),
            "objective": float(plan.value),
            "restarts": int(getattr(plan, "restarts", 0)),
            "rrt_start": bool(getattr(plan, "rrt", False)),
        }
        pictures = {
            "poses": self.picture(scene, [(plan.path, (40, 160, 40), f"{sname}: learned-cost CHOMP")], pl),
            "joints": np.ascontiguousarray(joint_traces(plan.path, self.lower, self.upper)[..., ::-1]),
        }
        return Prediction(answer, pictures)
