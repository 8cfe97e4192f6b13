"""The pedestrian prediction task (thesis 9.5.3): office floor plans, tracks of people, where they go next.

``task.model=maxent`` trains through ``learch-train`` (any learner with ``learner.objective_kind=nll``): each
track is an example whose planner is the MaxEnt soft planner toward the track's goal over the free cells
(:class:`~learch_torch.planning.soft_elements.SoftGridPlanner`), so the objective is T x the track's NLL and
``learner=exp_learch`` fits its functional gradient with the MLP ensemble (the nonlinear model), ``loglinear``
the linear MaxEnt model. ``task.model=gibbs|iohc`` are the linear Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) models
with their own optimiser (Algorithm 15, :mod:`learch_torch.iohc`): the task fits them itself
(:class:`~learch_torch.core.task.SelfFitting`), so ``learch-train task.model=iohc`` runs Algorithm 15 with the
settings of ``task.fit`` and ``learch-evaluate`` / ``learch-predict`` use its checkpoints (as does
``scripts/train_iohc.py``).
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.task import FitReport, FitRun, FittedModel, Prediction
from learch_torch.iohc.data import GridDemos
from learch_torch.iohc.grid import DEFAULT_LAGS, NEIGHBOURS, optimal_path_features
from learch_torch.iohc.objectives import OBJECTIVES, nll, step_log_probs
from learch_torch.iohc.optimize import GibbsModel, algorithm15_steps, three_step_steps
from learch_torch.iohc.rollout import GridPolicy, occupancy, sample_futures, summarize, track_metrics
from learch_torch.planning import ElementPlan, visitation_from_path
from learch_torch.planning.soft import soft_cost_to_go
from learch_torch.planning.soft_elements import SoftGridPlanner, SoftPlanDivergedError
from learch_torch.tasks.base import (
    CachedRecords,
    GeneratedSplits,
    SplitFolder,
    check_query,
    query_int,
    query_int_pair,
    query_path,
)
from learch_torch.tasks.data_config import (
    check_choice,
    check_learner_defaults,
    parse_data_config,
    parse_fields,
)
from learch_torch.tasks.pedestrian.features import DEFAULT_SIGMAS, feature_names, state_features
from learch_torch.tasks.pedestrian.floorplan import generate_floorplan
from learch_torch.tasks.pedestrian.folder import (
    PedestrianRecord,
    read_occupancy,
    read_split,
    write_split,
)
from learch_torch.tasks.pedestrian.render import costmap_picture, occupancy_picture
from learch_torch.tasks.pedestrian.ros_map import read_ros_map
from learch_torch.tasks.pedestrian.simulate import CrowdConfig, simulate_tracks
from learch_torch.tasks.pedestrian.track_records import TrackSource, read_track_records
from learch_torch.tasks.pedestrian.tracks import check_track

MODELS = ("maxent", "gibbs", "iohc")
SOURCES = ("example", "generated")
FORMATS = ("folder", "tracks")  # task.data.format: a data folder (data.root) | track files over a ROS map
DATA_KEYS = ("source", "format", "tracks", "map", "fps", "goals")  # task.data besides root and generated
STRATEGIES = ("joint", "three_step")
METRIC_RNGS = ("sequential", "per_track")


@dataclass(frozen=True)
class FitSettings:
    """Algorithm 15 settings of the linear Gibbs / IOHC models (``task.fit``; iterations: trainer.iterations).

    Args:
        step: alpha_0 of the exponentiated-gradient step on the log-weights (2: chosen on the validation tracks
            of data seeds 4 and 5, docs/pedestrian.md).
        schedule: ``sqrt`` (alpha_k = alpha_0 / sqrt(k + 1)) or ``constant``.
        objective: ``nll`` (Eq. 9.3) or a convex approximation (``perceptron``, ``expert_augmentation``,
            ``soft_backup``).
        l2: lambda of ``lambda/2 |w|^2``.
        strategy: ``joint`` (all weights at once) or ``three_step`` (9.3: Gibbs, then w_v, then both; iohc).
        temperature: T of the energy ``w . F / T``; the weights absorb it, so it sets only where Algorithm 15
            starts: ``w_0 = 1 / T`` (the thesis: all weights 1).
    """

    step: float = 2.0
    schedule: str = "sqrt"
    objective: str = "nll"
    l2: float = 0.0
    strategy: str = "joint"
    temperature: float = 1.0

    def __post_init__(self) -> None:
        t = self.temperature
        if not (isinstance(t, (int, float)) and np.isfinite(t) and t > 0):
            raise ValueError(f"task.fit.temperature must be > 0, got {t!r}")
        if not (isinstance(self.step, (int, float)) and np.isfinite(self.step) and self.step > 0):
            raise ValueError(f"task.fit.step must be > 0, got {self.step!r}")
        if self.schedule not in ("sqrt", "constant"):
            raise ValueError(f"task.fit.schedule must be sqrt or constant, got {self.schedule!r}")
        if self.objective not in OBJECTIVES:
            raise ValueError(
                f"task.fit.objective must be one of {sorted(OBJECTIVES)}, got {self.objective!r}"
            )
        if not (isinstance(self.l2, (int, float)) and self.l2 >= 0):
            raise ValueError(f"task.fit.l2 must be >= 0, got {self.l2!r}")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"task.fit.strategy must be one of {STRATEGIES}, got {self.strategy!r}")


def _example_root() -> Path:
    """The shipped example: ``data/pedestrian_example`` of a source checkout, else the copy an installed (not
    editable) package carries in ``learch_torch/data/pedestrian_example`` (setup.py bundles it)."""
    package = Path(__file__).resolve().parents[2]
    checkout = package.parent / "data" / "pedestrian_example"
    return checkout if checkout.is_dir() else package / "data" / "pedestrian_example"


EXAMPLE_ROOT = _example_root()


@dataclass(frozen=True)
class GeneratedData(GeneratedSplits):
    """Simulated default data: one generated office per ``seed``, tracks split in order of entry.

    Args:
        num_train, num_val, num_test: tracks per split (thesis: 20 and 20).
        seed: floor plan and crowd seed.
        width, height: the office in metres.
        cell_size: metres per cell (thesis: 0.15).
        waypoints: (min, max) intermediate waypoints per person.
    """

    num_train: int = 20
    num_val: int = 20
    num_test: int = 20
    seed: int = 0
    width: float = 12.0
    height: float = 9.0
    cell_size: float = 0.15
    waypoints: tuple[int, int] = (0, 1)

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints", tuple(self.waypoints))  # a config gives a list


def generate_records(cfg: GeneratedData) -> dict[str, list[PedestrianRecord]]:
    """Simulate one office with jupedsim and split its tracks into train / val / test (needs the extra)."""
    rng = np.random.default_rng([cfg.seed, 12])
    plan = generate_floorplan(rng, cfg.width, cfg.height, cfg.cell_size)
    need = cfg.num_train + cfg.num_val + cfg.num_test
    crowd = CrowdConfig(people=int(need * 1.3) + 5, waypoints=tuple(cfg.waypoints))
    tracks = simulate_tracks(plan, crowd, rng)
    while len(tracks) < need:  # top up (people who did not arrive in time are dropped)
        tracks += simulate_tracks(
            plan, CrowdConfig(people=need - len(tracks) + 5, waypoints=crowd.waypoints), rng
        )
    return {
        split: [PedestrianRecord(f"office_{cfg.seed:03d}", plan.free, cfg.cell_size, part)]
        for split, part in cfg.in_order(tracks).items()
    }


def _cell(value: Any, name: str) -> np.ndarray:
    return np.array(query_int_pair(value, name), dtype=np.int64)


class PedestrianTask(CachedRecords[PedestrianRecord]):
    """Pedestrian prediction on office floor plans.

    Queries: ``{"map": PNG, "observed": [[r, c], ...], "goal": [r, c], "horizon": H}``; answers the next-step
    distribution from the last observed cell, the H-step occupancy probabilities and sampled futures, with the
    pictures ``occupancy`` (heatmap over the floor plan) and ``costmap``.

    Args:
        model: ``maxent`` (a LEARCH cost function through the learner), ``gibbs`` or ``iohc`` (fitted by the task,
            Algorithm 15 with ``fit``).
        data: ``root`` (a folder in the pedestrian format; null: ``source``), ``source`` (``example``: the
            shipped ``data/pedestrian_example``; ``generated``: simulate with jupedsim) and ``generated``
            (:class:`GeneratedData` fields); or ``format: tracks`` with ``tracks`` (a ``frame id x y`` text or
            jupedsim SQLite file, or one per split), ``map`` (a ROS map YAML), ``fps`` and ``goals``
            (:class:`~learch_torch.tasks.pedestrian.track_records.TrackSource`, docs/your_data.md).
        temperature: T of the MaxEnt model (energy = cost / T); 2 with ``floor`` 2, chosen on the validation
            tracks of data seeds 4-5 (docs/pedestrian.md).
        floor: the MaxEnt model's cost floor in units of T: it plans with ``c + floor * T``. An 8-connected soft
            value exists for every ``c >= 0`` when ``floor`` exceeds
            :func:`~learch_torch.planning.soft_elements.floor_bound` (1.78), so no learner step can leave the
            model (0: no floor; the learned costs must then stay above 1.78 T themselves).
        sigmas: Gaussian smoothing scales (cells) of the obstacle-map features.
        lags: momentum lags of the IOHC value features.
        horizon: moves ahead of the occupancy metric and of predictions by default.
        cut_every: the occupancy metric predicts from every ``cut_every``-th step of each track.
        samples: sampled futures per occupancy estimate.
        coverage_mass: probability mass of the predicted region the coverage metric checks.
        futures: sampled futures returned by predict.
        seed: seed of the metric's and predict's sampling.
        metric_rng: ``sequential`` (one random stream over the tracks of a split, in order: the default, as
            every reported coverage was measured) or ``per_track`` (a stream per track from ``seed`` and its
            name, so shards compute the same coverage: what ``trainer.backend=ray`` needs).
        device: torch device of the features.
        fit: :class:`FitSettings` of the gibbs / iohc models.
        learner_defaults: learner options this task sets by default
            (:data:`~learch_torch.tasks.data_config.LEARNER_DEFAULT_KEYS`; the learner configs read them and a
            command-line ``learner.*`` wins). ``novelty: 0``: exp LEARCH's novelty prior is off for pedestrians
            (it raised the validation NLL/step of seeds 4-5 from 1.31 to 1.47 at the chosen T and floor: every
            other office's cells look novel, docs/pedestrian.md).
    """

    Generated = GeneratedData  # the fields of task.data.generated
    name = "pedestrian"
    headline_metrics = ("nll_per_step", "next_step_accuracy")
    query_keys = ("map", "observed", "goal", "horizon")
    query_help = {  # for learch-predict --help
        "map": "occupancy map PNG (0 obstacle, 255 free), or a ROS map YAML (task.data.format=tracks)",
        "observed": "the observed track prefix [[r, c], ...], 8-connected",
        "goal": "[row, col] cell the person walks to",
        "horizon": "steps of the predicted occupancy and sampled futures",
    }
    data_format = SplitFolder(read_split, write_split)  # learch_torch.tasks.pedestrian.folder

    def __init__(
        self,
        model: str = "maxent",
        data: dict[str, Any] | None = None,
        temperature: float = 2.0,
        floor: float = 2.0,
        sigmas: Sequence[float] = DEFAULT_SIGMAS,
        lags: Sequence[int] = DEFAULT_LAGS,
        horizon: int = 20,
        cut_every: int = 10,
        samples: int = 100,
        coverage_mass: float = 0.9,
        futures: int = 10,
        seed: int = 0,
        metric_rng: str = "sequential",
        device: str = "cpu",
        fit: dict[str, Any] | None = None,
        learner_defaults: dict[str, Any] | None = None,
    ) -> None:
        check_learner_defaults(learner_defaults)
        self.metric_rng = check_choice(metric_rng, METRIC_RNGS, "task.metric_rng")
        check_choice(model, MODELS, "task.model")
        self.root, self.generated = parse_data_config(data, GeneratedData, extra=DATA_KEYS)
        source = dict(data or {}).get("source") or "example"
        self.source = check_choice(source, SOURCES, "task.data.source")
        self.format = check_choice(dict(data or {}).get("format") or "folder", FORMATS, "task.data.format")
        self.track_source = TrackSource.from_config(dict(data or {})) if self.format == "tracks" else None
        if self.track_source is not None and self.root:
            raise ValueError(
                "task.data.format=tracks reads task.data.tracks and task.data.map; leave task.data.root null"
            )
        if not (np.isfinite(temperature) and temperature > 0):
            raise ValueError(f"task.temperature must be > 0, got {temperature!r}")
        if not (isinstance(floor, (int, float)) and np.isfinite(floor) and floor >= 0):
            raise ValueError(f"task.floor must be >= 0 (in units of task.temperature), got {floor!r}")
        self.model = model
        self.temperature = float(temperature)
        self.floor = float(floor)
        self.sigmas = tuple(float(s) for s in sigmas)
        self.lags = tuple(int(k) for k in lags)
        self.horizon, self.cut_every, self.samples = int(horizon), int(cut_every), int(samples)
        self.coverage_mass, self.futures, self.seed = float(coverage_mass), int(futures), int(seed)
        self.device = device
        self.fit_settings = parse_fields(FitSettings, fit, "task.fit")
        if self.fit_settings.strategy == "three_step" and model != "iohc":
            raise ValueError(
                f"task.fit.strategy=three_step fits the IOHC model; give task.model=iohc, not {model}"
            )

    # ------------------------------------------------------------------ data
    @property
    def feature_names(self) -> list[str]:
        return feature_names(self.sigmas)

    def record_root(self) -> str | Path | None:
        """``data.root``, the map of ``data.format=tracks``, else the shipped example (``data.source=example``);
        None: simulate."""
        if self.track_source is not None:
            return self.track_source.map
        if self.root or self.source != "example":
            return self.root
        if not EXAMPLE_ROOT.is_dir():
            raise FileNotFoundError(
                f"the shipped pedestrian example {EXAMPLE_ROOT} is not in this installation; "
                "give task.data.root=DIR or task.data.source=generated"
            )
        return EXAMPLE_ROOT

    def read_records(self, split: str) -> list[PedestrianRecord]:
        """The records of ``split``: from the data folder, or converted from ``task.data.tracks`` (read once)."""
        if self.track_source is None:
            return super().read_records(split)
        every = self.__dict__.get("_track_records")
        if every is None:
            every = self.__dict__.setdefault("_track_records", read_track_records(self.track_source))
        if split not in every:
            raise FileNotFoundError(f"task.data.tracks gives no {split} tracks; add a {split} file")
        return every[split]

    def generate_all(self) -> dict[str, list[PedestrianRecord]]:
        """One simulated office, its tracks split in order of entry (needs the jupedsim extra)."""
        return generate_records(self.generated)

    def describe(self, split: str) -> str:
        recs = self.records(split)
        n = sum(len(r.tracks) for r in recs)
        steps = sum(t.steps for r in recs for t in r.tracks)
        return f"{split}: {n} tracks ({steps} steps) on {len(recs)} floor plan(s)"

    def grid_features(self, free: np.ndarray) -> np.ndarray:
        """(H, W, d) float64 state features of a floor plan."""
        return state_features(free, self.sigmas)

    def grid_demos(self, split: str) -> GridDemos:
        """The split's tracks for the linear Gibbs / IOHC models of :mod:`learch_torch.iohc`."""
        recs = self.records(split)
        feats = [self.grid_features(r.free) for r in recs]
        tracks = [(m, t.cells) for m, r in enumerate(recs) for t in r.tracks]
        return GridDemos(feats, [r.free for r in recs], tracks, self.lags)

    def examples(self, split: str) -> ExampleSet:
        """One MaxEnt example per track; the tracks of one floor plan share its (free cells, d) block."""
        if self.model != "maxent":
            raise ValueError(
                f"task.model={self.model} is a linear Gibbs / IOHC model the task fits itself (Algorithm 15, "
                "PedestrianTask.fit, as learch-train does): it has no LEARCH examples; task.model=maxent has"
            )
        out = []
        for rec in self.records(split):
            free = rec.free
            H, W = free.shape
            grid = self.grid_features(free)
            feats = torch.from_numpy(grid.reshape(H * W, -1)[free.ravel()].astype(np.float32)).to(self.device)
            element = np.full(H * W, -1, dtype=np.int64)
            element[np.flatnonzero(free.ravel())] = np.arange(int(free.sum()))
            for j, tr in enumerate(rec.tracks):
                vis = visitation_from_path(tr.cells, W)
                demo = type(vis)(element[vis.indices], vis.weights)
                planner = SoftGridPlanner(
                    (H, W),
                    tuple(tr.cells[0]),
                    tuple(tr.goal),
                    self.temperature,
                    free=free,
                    floor=self.floor_cost,
                    floor_weight=float(demo.weights.sum()),
                )
                out.append(
                    Example(
                        feats,
                        demo,
                        np.zeros(feats.shape[0]),
                        planner,
                        f"{rec.name}/{j}",
                        {"cells": tr.cells, "goal": tr.goal, "free": free, "cell_size": rec.cell_size},
                    )
                )
        return ExampleSet.of(out)

    # ------------------------------------------------------------------ models as policies
    @property
    def floor_cost(self) -> float:
        """The absolute cost floor ``floor * T`` the MaxEnt model adds to every cell."""
        return self.floor * self.temperature

    def maxent_policy(self, grid_costs: np.ndarray, goal: Sequence[int]) -> GridPolicy:
        """The Gibbs policy of the MaxEnt model of learned (H, W) ``grid_costs`` (``inf`` blocked): energy
        (q + V_soft(next)) / T with q the floored costs ``grid_costs + floor * T``."""
        grid_costs = grid_costs + self.floor_cost
        field = soft_cost_to_go(grid_costs, tuple(int(g) for g in goal), temperature=self.temperature)
        if field.diverged:
            raise SoftPlanDivergedError(
                f"the learned costs are too small for task.temperature={self.temperature}: no finite soft value"
            )
        return GridPolicy(
            grid_costs, field.value, tuple(int(g) for g in goal), self.temperature, None, self.lags
        )

    def policy_metrics(
        self, policies: Sequence[GridPolicy], tracks: Sequence[np.ndarray], names: Sequence[str] | None = None
    ) -> dict[str, float]:
        """``nll_per_step``, ``next_step_accuracy`` and ``coverage`` of policies on their tracks."""
        return self.combine_metrics(self.track_parts(policies, tracks, names))

    def track_parts(
        self, policies: Sequence[GridPolicy], tracks: Sequence[np.ndarray], names: Sequence[str] | None = None
    ) -> list[dict[str, float]]:
        """Per track the sums of :func:`~learch_torch.iohc.rollout.track_metrics` (NLL, correct steps, covered
        and future cells), the coverage sampled from one stream over the tracks in order or, with
        ``metric_rng=per_track``, from a stream per track (seeded by ``seed`` and the track's name)."""
        shared = np.random.default_rng(self.seed)
        names = list(names) if names is not None else [str(i) for i in range(len(tracks))]
        parts = []
        for p, c, name in zip(policies, tracks, names, strict=True):
            rng = (
                shared if self.metric_rng == "sequential" else np.random.default_rng([self.seed, _key(name)])
            )
            parts.append(
                track_metrics(
                    p,
                    c,
                    horizon=self.horizon,
                    cut_every=self.cut_every,
                    samples=self.samples,
                    mass=self.coverage_mass,
                    rng=rng,
                )
            )
        return parts

    # ------------------------------------------------------------------ hooks for the trainer
    @property
    def shardable_metrics(self) -> bool:
        """Whether shards compute the same metrics as one process (``metric_rng=per_track``)."""
        return self.metric_rng == "per_track"

    def metrics(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Per-step NLL and next-step accuracy of the MaxEnt policy on the tracks, and the coverage of the true
        next ``horizon`` cells by the ``coverage_mass`` region of the predicted occupancy."""
        return self.combine_metrics(self.metric_parts(examples, costs, plans))

    def metric_parts(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> list[dict[str, float]]:
        """Per track the additive parts of :meth:`metrics` (:meth:`track_parts`)."""
        policies = [
            self.maxent_policy(ex.planner.grid_costs(c), ex.info["goal"])  # type: ignore[attr-defined]
            for ex, c in zip(examples, costs, strict=True)
        ]
        return self.track_parts(policies, [ex.info["cells"] for ex in examples], [ex.name for ex in examples])

    def combine_metrics(self, parts: Sequence[Mapping[str, float]]) -> dict[str, float]:
        """The metrics of the tracks whose parts are ``parts`` (ratios of their sums)."""
        return summarize(parts)

    def baseline_metrics(self, split: str) -> dict[str, dict[str, float]]:
        """The metrics on ``split`` of the uniform guess, the shortest path and the Markov model of
        :mod:`~learch_torch.tasks.pedestrian.baselines`, fitted on train (the Markov smoothing on val where
        there is one): learch-evaluate's ``baseline_NAME``."""
        from learch_torch.tasks.pedestrian.baselines import baseline_policies

        records, train = self.records(split), self.records("train")
        try:
            val = self.records("val")
        except (FileNotFoundError, ValueError):
            val = None
        cells = [tr.cells for rec in records for tr in rec.tracks]
        names = [f"{rec.name}/{j}" for rec in records for j in range(len(rec.tracks))]
        pols = baseline_policies(train, val, records, self.lags)
        return {name: self.policy_metrics(p, cells, names) for name, p in pols.items()}

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """Learned cost map with the track (cyan), the most likely path (green) and the goal."""
        grid = example.planner.grid_costs(costs)  # type: ignore[attr-defined]
        return costmap_picture(
            example.info["free"],
            grid,
            [example.info["cells"]],
            None if plan is None else plan.path,
            example.info["goal"],
            cell_size=example.info.get("cell_size"),
            title=f"{example.name}: learned costs",
        )

    # ------------------------------------------------------------------ inference
    def predict(
        self, model: CostFunction, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer ``{"map", "observed", "goal", "horizon"}``: next-step distribution, occupancy, futures."""
        free, observed, goal, horizon, name = self.parse_query(query, base_dir)
        H, W = free.shape
        feats = self.grid_features(free).reshape(H * W, -1)[free.ravel()].astype(np.float32)
        c = model.costs(torch.from_numpy(feats).to(model.device)).cpu().numpy()
        grid = np.full(H * W, np.inf)
        grid[free.ravel()] = c
        grid = grid.reshape(H, W)
        policy = self.maxent_policy(grid, goal)
        return self.answer(policy, free, observed, horizon, name)

    def parse_query(
        self, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, str]:
        """(H, W) free map, (K, 2) observed cells, (2,) goal, horizon and map name of a checked query."""
        check_query(
            query,
            ("map", "observed", "goal"),
            "map=MAP.png observed=[[r,c],...] goal=[r,c] [horizon=H]",
            self.query_keys,
            self.name,
        )
        name = query["map"]
        if not isinstance(name, (str, Path)):
            raise ValueError(f"map must be the file name of an occupancy PNG, got {name!r}")
        path = query_path(name, base_dir)
        free = read_ros_map(path).free if Path(path).suffix in (".yaml", ".yml") else read_occupancy(path)
        goal = _cell(query["goal"], "goal")
        obs = query["observed"]
        if not isinstance(obs, (list, tuple)) or not obs:
            raise ValueError("observed must be a non-empty list of [row, col] cells")
        observed = np.stack([_cell(c, f"observed[{i}]") for i, c in enumerate(obs)])
        # the observed cells must lie on the map, on free cells and be 8-connected; the goal must be free
        if len(observed) > 1:
            check_track(observed, observed[-1], free, "observed")
        for what, cell in (("observed cell", observed[-1]), ("goal", goal)):
            if not (0 <= cell[0] < free.shape[0] and 0 <= cell[1] < free.shape[1]) or not free[tuple(cell)]:
                raise ValueError(
                    f"{what} {cell.tolist()} is outside the {free.shape[0]}x{free.shape[1]} map or in an obstacle"
                )
        horizon = query_int(query.get("horizon"), "horizon", 1, self.horizon)
        return free, observed, goal, horizon, str(name)

    def answer(
        self, policy: GridPolicy, free: np.ndarray, observed: np.ndarray, horizon: int, name: str = ""
    ) -> Prediction:
        """The prediction record and pictures of any grid policy (MaxEnt, Gibbs, IOHC) from ``observed``."""
        from learch_torch.iohc.rollout import history_of

        rng = np.random.default_rng(self.seed)
        logp = policy.log_probs(history_of(observed, max(policy.lags))[None])[0]
        p = np.exp(logp)
        cur = observed[-1]
        next_step = [
            {"cell": (cur + NEIGHBOURS[a]).tolist(), "probability": float(p[a])}
            for a in np.argsort(-p)
            if p[a] > 0
        ]
        many = sample_futures(policy, observed, horizon, max(self.samples, 10 * self.futures), rng)
        occ = occupancy(many, free.shape)
        shown = [f for f in many[: self.futures]]
        answer = {
            "map": name,
            "next_step": next_step,
            "horizon": int(horizon),
            "occupancy": np.round(occ, 4).tolist(),
            "futures": [f.tolist() for f in shown],
        }
        pictures = {
            "occupancy": occupancy_picture(free, occ, observed, policy.goal, None, shown),
            "costmap": costmap_picture(free, policy.costs, [observed], None, policy.goal),
        }
        return Prediction(answer, pictures)

    # ------------------------------------------------------------------ the linear Gibbs / IOHC models (SelfFitting)
    def fits_itself(self) -> bool:
        """gibbs / iohc are fitted by :meth:`fit` (Algorithm 15), not by a LEARCH learner."""
        return self.model != "maxent"

    def gibbs_policy(self, model: GibbsModel, free: np.ndarray, goal: Sequence[int]) -> GridPolicy:
        """The Gibbs / IOHC policy on a floor plan: linear costs ``F w_c``, their hard cost-to-go, T = 1."""
        F = self.grid_features(free)
        costs = np.where(free, F @ model.w_c, np.inf)
        J, _ = optimal_path_features(costs, F, tuple(int(g) for g in goal))
        return GridPolicy(costs, J, tuple(int(g) for g in goal), 1.0, model.value_weights, model.lags)

    def fitted_policies(self, model: GibbsModel, split: str) -> tuple[list[GridPolicy], list[np.ndarray]]:
        """The policy of every track of ``split`` and the tracks' cells."""
        pols, cells = [], []
        for rec in self.records(split):
            for tr in rec.tracks:
                pols.append(self.gibbs_policy(model, rec.free, tr.goal))
                cells.append(tr.cells)
        return pols, cells

    @staticmethod
    def step_metrics(model: GibbsModel, demos: GridDemos) -> dict[str, float]:
        """``nll_per_step`` and ``next_step_accuracy`` of ``model`` on every demonstrated step (no sampling)."""
        use_v = model.kind == "iohc"
        batch = demos.batch(model.w_c, value=use_v)
        w_c = torch.from_numpy(np.asarray(model.w_c, float))
        w_v = torch.from_numpy(np.asarray(model.w_v if use_v else np.zeros(0), float))
        n = max(batch.num_steps, 1)
        with torch.no_grad():
            total = float(nll(batch, w_v, w_c))
            acc = float((step_log_probs(batch, w_v, w_c).argmax(1) == batch.chosen).double().sum())
        return {"nll_per_step": total / n, "next_step_accuracy": acc / n}

    def fit_steps(self, run: FitRun) -> Iterator[FitReport]:
        """Algorithm 15 (or the three-step strategy) on the train tracks, the validation tracks' per-step NLL
        (``val/objective`` = ``val/nll_per_step``) and next-step accuracy reported after every iteration (and for
        the initial weights first, unless resuming).

        The reported state is where the schedule stands (``done`` iterations of ``stage``; three-step: the
        stage lengths ``split``); the iterate is the weights alone, so ``run.resume`` continues exactly."""
        fs = self.fit_settings
        train, val = self.grid_demos("train"), self.grid_demos("val")
        L, d = train.dims
        w0 = 1.0 / fs.temperature
        init = GibbsModel(self.model, np.full(d, w0), np.full(L, w0), tuple(train.lags))
        k = run.iterations // 3
        split = [k, k, run.iterations - 2 * k] if fs.strategy == "three_step" else [run.iterations]
        resume = run.resume
        if resume is not None and fs.strategy == "three_step" and resume.state.get("split") != split:
            raise ValueError(
                f"trainer.iterations={run.iterations} splits the three-step strategy into {split} iterations, the "
                f"interrupted run into {resume.state.get('split')}: resume task.fit.strategy=three_step with "
                "the trainer.iterations it started with"
            )

        def row(rec: dict[str, float] | None, model: GibbsModel) -> dict[str, float]:
            out: dict[str, float] = {}
            if rec is None:
                out["train/nll_per_step"] = self.step_metrics(model, train)["nll_per_step"]
            else:
                out["train/objective"] = rec["objective"]
                out["train/nll_per_step"] = rec["train_nll_per_step"]
                out["time/iteration"] = rec["seconds"]
                out["train/stage"] = rec["stage"]
            v = self.step_metrics(model, val) if val.num_steps else {}
            out.update({f"val/{k}": x for k, x in v.items()})
            if v:
                out["val/objective"] = v["nll_per_step"]
            return out

        def state(t: int, stage: int) -> dict[str, Any]:
            return {"stage": stage, "done": t - sum(split[: max(stage - 1, 0)]), "split": split}

        if resume is None:
            yield FitReport(0, row(None, init), init, state(0, 1 if fs.strategy == "three_step" else 0))
        common = dict(step=fs.step, schedule=fs.schedule, l2=fs.l2)
        t0 = 0 if resume is None else resume.iteration
        if fs.strategy == "three_step":
            at = (
                None
                if resume is None
                else (int(resume.state["stage"]), int(resume.state["done"]), resume.model)
            )
            steps = three_step_steps(train, iterations=tuple(split), w0=w0, resume=at, t0=t0, **common)  # type: ignore[arg-type]
        else:
            steps = algorithm15_steps(
                train,
                model=self.model,
                objective=fs.objective,
                iterations=run.iterations,
                init=init if resume is None else resume.model,  # type: ignore[arg-type]
                done=t0,
                t0=t0,
                **common,  # type: ignore[arg-type]
            )
        for t, rec, model in steps:
            yield FitReport(t, row(rec, model), model, state(t, int(rec["stage"])))

    def fitted_from_state(self, state: dict[str, Any]) -> GibbsModel:
        model = GibbsModel.from_state_dict(state)
        d = len(self.feature_names)
        if model.w_c.shape != (d,) or model.w_v.shape != (len(self.lags),):
            raise ValueError(
                f"the saved weights have {model.w_c.size} cost / {model.w_v.size} value entries; this task config "
                f"has {d} cost features and {len(self.lags)} lags"
            )
        return model

    def evaluate_fitted(self, model: FittedModel, split: str) -> dict[str, Any]:
        """``nll_per_step``, ``next_step_accuracy``, ``coverage`` of the Gibbs / IOHC policy on ``split``, and
        the same of the initial weights (all 1) as ``baseline_initial``."""
        assert isinstance(model, GibbsModel)
        pols, cells = self.fitted_policies(model, split)
        out: dict[str, Any] = {"tracks": len(cells), **self.policy_metrics(pols, cells)}
        start = GibbsModel(model.kind, np.ones_like(model.w_c), np.ones_like(model.w_v), model.lags)
        out["baseline_initial"] = self.policy_metrics(*self.fitted_policies(start, split))
        return out

    def predict_fitted(
        self, model: FittedModel, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer a query (as :meth:`predict`) with the Gibbs / IOHC policy."""
        assert isinstance(model, GibbsModel)
        free, observed, goal, horizon, name = self.parse_query(query, base_dir)
        return self.answer(self.gibbs_policy(model, free, goal), free, observed, horizon, name)


def _key(name: str) -> int:
    """A stable integer of a track's name (seeds its own random stream: the same in every process)."""
    return zlib.crc32(name.encode())
