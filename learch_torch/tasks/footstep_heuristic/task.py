"""``learch-train task=footstep_heuristic``: a footstep planner's heuristic learned by regressed MMP (thesis
6.6.2, the two-stage approach of 8.1) on the user's boards or on generated ones.

Per board and query the footstep planner plans optimally (A* with the admissible Euclidean heuristic); the plan's
body path on the 2-D grid is a demonstration. Each iteration of the fit is one MmpBoost stage (10-leaf trees,
Algorithm 12) on those paths (stage 1: a 2-D cost map under which the grid planner reproduces them), then the
least-squares scale of the 2-D cost-to-go to the footstep planner's true remaining cost over every state of the
training plans (stage 2, :func:`~learch_torch.tasks.footstep_heuristic.fit_scale`). The model is a
:class:`~learch_torch.tasks.footstep_heuristic.NavigationHeuristic` (cost function and scale), fitted by the task
itself (:class:`~learch_torch.core.task.SelfFitting`) in the fit loop, so ``best.pt`` / ``last.pt``, resume and
TensorBoard are every run's. Validation (every iteration) plans each validation query with the learned heuristic
uninflated and best-first and reports the expansion ratio over Euclidean and the cost excess over the optimum
(:func:`~learch_torch.tasks.footstep_heuristic.evaluation.compare_with_euclidean`); ``best.pt`` is the iterate of
the largest mean uninflated expansion ratio by default (``task.trainer_defaults``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction, ScoreCache, Standardizer
from learch_torch.core.evaluation import loss_augmented
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.learners.base import IterationInput, state_of
from learch_torch.core.splits import check_split
from learch_torch.core.task import FitReport, FitRun, FittedModel, Prediction
from learch_torch.io.notes import note
from learch_torch.planning.elements import ElementPlan
from learch_torch.planning.errors import NoPathError
from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Biped,
    FootstepLattice,
    Quadruped,
    build_lattice,
    plan_footsteps,
)
from learch_torch.tasks.base import GeneratedSplits, check_query, query_path
from learch_torch.tasks.data_config import (
    check_choice,
    check_trainer_defaults,
    parse_data_config,
    parse_fields,
)
from learch_torch.tasks.footstep_heuristic.boards import BOARD_FAMILIES, STREAMS, generated_board
from learch_torch.tasks.footstep_heuristic.evaluation import (
    Baseline,
    compare_with_euclidean,
    euclidean_baselines,
)
from learch_torch.tasks.footstep_heuristic.folder import (
    HeuristicBoard,
    HeuristicFolder,
    check_heights,
    check_query_doc,
)
from learch_torch.tasks.footstep_heuristic.learning import (
    Demonstration,
    NavigationHeuristic,
    demo_examples,
    demonstrate,
    fit_scale,
    regressed_mmp_learner,
    sample_query,
)
from learch_torch.tasks.footstep_heuristic.mmsr import METHODS, MmsrSettings
from learch_torch.tasks.footstep_heuristic.mmsr import fit_steps as mmsr_fit_steps


@dataclass(frozen=True)
class GeneratedBoards(GeneratedSplits):
    """Generated boards (``task.data.generated``): board i of a split from ``default_rng([seed, stream, i])``
    with the benchmark's streams (train 1, val 2, test 3), one query each from the left flat end to the right
    one; a board whose goal is unreachable is replaced by the next (the benchmark's boards, in its order).
    """

    num_train: int = 16  # reachable boards per split
    num_val: int = 4
    num_test: int = 16
    seed: int = 0  # the data seed
    terrain: str = (
        "default"  # the board family (BOARD_FAMILIES: default, rough, walls, walls-large, walls-xl)
    )

    def __post_init__(self) -> None:
        check_choice(self.terrain, tuple(BOARD_FAMILIES), "task.data.generated.terrain")
        for split in STREAMS:
            _integer(self.count(split), 0, f"task.data.generated.num_{split}")


@dataclass(frozen=True)
class FitSettings:
    """Regressed MMP's first stage (``task.fit``; its stages: ``trainer.iterations``).

    Args:
        inner_iterations: linear-MMP subgradient steps per MmpBoost stage.
        leaves: leaves of each regression tree.
        alpha0: the subgradient step ``alpha0 / sqrt(t)``.
    """

    inner_iterations: int = 10
    leaves: int = 10
    alpha0: float = 0.3

    def __post_init__(self) -> None:
        _integer(self.inner_iterations, 1, "task.fit.inner_iterations")
        _integer(self.leaves, 2, "task.fit.leaves")
        _positive(self.alpha0, "task.fit.alpha0")


ROBOTS = ("biped", "quadruped")


def _integer(value: Any, minimum: int, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{key} must be an integer >= {minimum}, got {value!r}")
    return value


def _positive(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise ValueError(f"{key} must be a number > 0, got {value!r}")
    return float(value)


class FootstepHeuristicTask:
    """A 2-D navigation heuristic for the footstep planner, learned from its own optimal plans.

    Queries (``learch-predict``): ``{"heights": "board.npy", "start": [x, y, heading], "goal": [x, y]}`` with
    optional ``cell_size`` (0.01 m), ``radius`` (0.15 m), ``weight`` (1, 2.5 or ``best-first``) and ``foot``
    (``left`` | ``right``, the biped's start stance foot); the answer is the footstep plan under the learned
    heuristic.

    Args:
        data: ``root`` (a folder of train/ val/ [test/]: :mod:`learch_torch.tasks.footstep_heuristic.folder`;
            null: generate) and ``generated`` (:class:`GeneratedBoards` fields).
        robot: ``biped`` or ``quadruped``.
        lattice_cell: metres per footstep lattice cell.
        headings: headings of the lattice.
        grid_cell: metres per cell of the 2-D planner's grid (null: the lattice's cell).
        clearance: add the distance-to-height-jump features.
        loss_scale: margin of the Hamming loss field (cost units).
        scale_quantile: null: the least-squares scale; q in (0, 1]: the largest scale at which the heuristic is
            at most the true remaining cost on a fraction q of the training-plan states.
        fit: :class:`FitSettings`.
        method: ``regressed_mmp`` (the two-stage approach), ``mmsr`` (maximum margin structured regression,
            thesis 8: the 2-D costs trained so that the planned cost-to-go matches the true one) or
            ``mmsr_value`` (MMSR with value features, 8.5): :mod:`learch_torch.tasks.footstep_heuristic.mmsr`.
        mmsr: :class:`~learch_torch.tasks.footstep_heuristic.mmsr.MmsrSettings`.
        trainer_defaults: trainer options this task sets (``monitor``, ``mode``; read by conf/trainer).
    """

    name = "footstep_heuristic"
    Generated = GeneratedBoards
    headline_metrics = ("uninflated/expansion_ratio_mean", "uninflated/cost_excess_pct_mean")
    query_keys = ("heights", "cell_size", "start", "goal", "radius", "weight", "foot")
    query_help = {  # for learch-predict --help
        "heights": "an (H, W) .npy of heights in metres",
        "cell_size": "metres per height cell (0.01)",
        "start": "[x, y, heading] start body pose (m, rad)",
        "goal": "[x, y] goal point (m)",
        "radius": "goal radius (m, 0.15)",
        "weight": "heuristic weight: 1 (uninflated), 2.5, or best-first",
        "foot": "the biped's stance foot at the start: left or right",
    }
    data_format = HeuristicFolder()

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        robot: str = "biped",
        lattice_cell: float = 0.05,
        headings: int = 16,
        grid_cell: float | None = None,
        clearance: bool = False,
        loss_scale: float = 1.0,
        scale_quantile: float | None = None,
        fit: dict[str, Any] | None = None,
        trainer_defaults: dict[str, Any] | None = None,
        method: str = "regressed_mmp",
        mmsr: dict[str, Any] | MmsrSettings = MmsrSettings(),  # noqa: B008 - frozen, shared safely
    ) -> None:
        self.trainer_defaults = check_trainer_defaults(trainer_defaults)
        self.root, self.generated = parse_data_config(data, GeneratedBoards)
        self.robot = check_choice(robot, ROBOTS, "task.robot")
        self.lattice_cell = _positive(lattice_cell, "task.lattice_cell")
        self.headings = _integer(headings, 4, "task.headings")
        if headings % 4:
            raise ValueError(f"task.headings must be a multiple of 4, got {headings!r}")
        self.grid_cell = None if grid_cell is None else _positive(grid_cell, "task.grid_cell")
        self.clearance = check_choice(clearance, (False, True), "task.clearance")
        self.loss_scale = _positive(loss_scale, "task.loss_scale")
        if scale_quantile is not None:
            q = _positive(scale_quantile, "task.scale_quantile")
            if q > 1:
                raise ValueError(f"task.scale_quantile must be in (0, 1] or null, got {scale_quantile!r}")
        self.scale_quantile = scale_quantile
        self.fit_settings = parse_fields(FitSettings, fit, "task.fit")
        self.method = check_choice(method, METHODS, "task.method")
        self.mmsr_settings = (
            mmsr if isinstance(mmsr, MmsrSettings) else parse_fields(MmsrSettings, mmsr, "task.mmsr")
        )
        self._demos: dict[str, list[Demonstration]] = {}
        self._baselines: dict[str, list[Baseline]] = {}

    # ------------------------------------------------------------------ data
    def lattice(self, heights: np.ndarray, cell_size: float) -> FootstepLattice:
        """The footstep lattice of a board under this task's robot, cell and headings."""
        robot = Biped() if self.robot == "biped" else Quadruped()
        return build_lattice(robot, heights, cell_size, cell=self.lattice_cell, headings=self.headings)

    def _generated(self, split: str) -> list[Demonstration]:
        g, out = self.generated, []
        for i in range(4 * g.count(split)):  # unreachable goals are replaced by the next board
            if len(out) == g.count(split):
                break
            board, cfg, rng = generated_board(g.terrain, g.seed, STREAMS[split], i)
            query = sample_query((cfg.length, cfg.width), rng)
            try:
                out.append(
                    demonstrate(
                        board.heights, board.cell_size, self.lattice(board.heights, board.cell_size), query
                    )
                )
            except NoPathError:
                continue
        return out

    def _read(self, split: str) -> list[Demonstration]:
        """The demonstrations of a data folder's split; a query this robot cannot plan (an infeasible start
        stance, an unreachable goal) is skipped with a note on stderr naming it."""
        out, skipped = [], self.__dict__.setdefault("_skipped", {})
        for b in self.data_format.read_split(str(self.root), split):
            lat = self.lattice(b.heights, b.cell_size)
            for j, q in enumerate(b.queries):
                try:
                    out.append(demonstrate(b.heights, b.cell_size, lat, q))
                except (ValueError, NoPathError) as exc:
                    skipped[split] = skipped.get(split, 0) + 1
                    note(
                        f"{self.root}/{split}/{b.name}.json query {j} skipped for the {self.robot}: "
                        f"{str(exc).splitlines()[0]}"
                    )
        if not out:
            raise ValueError(f"{self.root}/{split}: no query the {self.robot} can plan (see the notes above)")
        return out

    def demonstrations(self, split: str) -> list[Demonstration]:
        """The optimal footstep plans of a split's queries (cached); training lattices keep their states only."""
        check_split(split)
        if split not in self._demos:
            demos = self._read(split) if self.root else self._generated(split)
            if (
                split == "train"
            ):  # learning reads states only; held-out lattices keep their steps for planning
                demos = [dataclasses.replace(d, lattice=d.lattice.without_edges()) for d in demos]
            self._demos[split] = demos
        return self._demos[split]

    def records(self, split: str) -> list[HeuristicBoard]:
        """The boards of a split with their queries, in the folder format's records (one per demonstration:
        ``data_format.write_split`` writes generated boards as a data folder)."""
        return [
            HeuristicBoard(f"{split}_{i:03d}", d.heights, d.cell_size, [d.query])
            for i, d in enumerate(self.demonstrations(split))
        ]

    def baselines(self, split: str) -> list[Baseline]:
        """The Euclidean heuristic's plans of a split's queries (cached)."""
        if split not in self._baselines:
            self._baselines[split] = euclidean_baselines(self.demonstrations(split))
        return self._baselines[split]

    def describe(self, split: str) -> str:
        demos = self.demonstrations(split)
        where = f"{self.root}/{split}" if self.root else f"generated {self.generated.terrain} boards"
        states = demos[0].lattice.num_states if demos else 0
        skipped = self.__dict__.get("_skipped", {}).get(split, 0)
        extra = f", {skipped} skipped" if skipped else ""
        return f"{split}: {len(demos)} {self.robot} queries ({where}; lattices of {states} states{extra})"

    def examples(self, split: str) -> ExampleSet:
        """One :class:`~learch_torch.planning.GridPathPlanner` example per query: its body path."""
        return demo_examples(
            self.demonstrations(split), split, self.loss_scale, self.grid_cell, self.clearance
        )

    # ------------------------------------------------------------------ the heuristic
    def heuristic(self, model: CostFunction) -> NavigationHeuristic:
        """The heuristic of a learned 2-D cost function, its scale fitted on the training plans (stage 2)."""
        h = NavigationHeuristic(model, grid_cell=self.grid_cell, clearance=self.clearance)
        h.scale = fit_scale(h, self.demonstrations("train"), self.scale_quantile)
        return h

    def compare(self, heuristic: NavigationHeuristic, split: str) -> dict[str, float]:
        """Expansion ratio over Euclidean and cost excess of ``heuristic`` on a split's queries."""
        return compare_with_euclidean(
            lambda d: heuristic(d.heights, d.cell_size, d.lattice, d.query.goal),
            self.demonstrations(split),
            self.baselines(split),
        )

    # ------------------------------------------------------------------ SelfFitting
    def fits_itself(self) -> bool:
        """Always: the model is the heuristic (cost function and scale), fitted by :meth:`fit_steps`."""
        return True

    def fit_steps(self, run: FitRun) -> Iterator[FitReport]:
        """Regressed MMP, one MmpBoost stage and one scale fit per iteration; every iteration reports
        ``train/objective``, ``val/objective`` (the MMP objective of the validation paths) and the validation
        expansion ratios and cost excesses, with the generator state that ``run.resume`` continues from.
        ``task.method=mmsr`` / ``mmsr_value``: :func:`~learch_torch.tasks.footstep_heuristic.mmsr.fit_steps`."""
        if self.method != "regressed_mmp":
            yield from mmsr_fit_steps(self, run)
            return
        fs = self.fit_settings
        learner = regressed_mmp_learner(fs.inner_iterations, fs.leaves, fs.alpha0)
        train, val = self.examples("train"), self.examples("val")
        generator = torch.Generator().manual_seed(int(run.seed))
        if run.resume is None:
            model = learner.init_model(Standardizer.fit(train.blocks))
        else:
            resumed = run.resume.model
            assert isinstance(resumed, NavigationHeuristic) and resumed.model is not None
            model = resumed.model
            generator.set_state(run.resume.state["rng"]["torch"])
            if hasattr(learner, "load_state_dict"):
                learner.load_state_dict(run.resume.state.get("learner", {}))
        train_cache, val_cache = ScoreCache(model, train.blocks), ScoreCache(model, val.blocks)

        def report(t: int, row: dict[str, float]) -> FitReport:
            heuristic = self.heuristic(model)
            row["train/scale"] = heuristic.scale
            if len(val):
                costs = val.costs(lambda b, _block: val_cache.score(b), model.costs_from_score)
                row["val/objective"] = float(
                    np.mean(loss_augmented(val, costs, learner.objective, run.threads)[1])
                )
                row.update({f"val/{k}": v for k, v in self.compare(heuristic, "val").items()})
            state = {"rng": {"torch": generator.get_state()}, "learner": state_of(learner) or {}}
            return FitReport(t, row, heuristic, state)

        if run.resume is None:
            yield report(0, {})
        for t in range((run.resume.iteration if run.resume else 0) + 1, run.iterations + 1):
            costs = train.costs(lambda b, _block: train_cache.score(b), model.costs_from_score)
            aug_plans, terms = loss_augmented(train, costs, learner.objective, run.threads)
            out = learner.update(
                model, IterationInput(t, train, train.split(train_cache.scores), aug_plans, generator)
            )
            model.append(out.term.fn, out.term.alpha, out.term.decay)
            train_cache.advance(model.terms[-1])
            val_cache.advance(model.terms[-1])
            yield report(t, {"train/objective": float(np.mean(terms)), **out.stats})

    def fitted_from_state(self, state: dict[str, Any]) -> NavigationHeuristic:
        """The heuristic of a checkpoint (``ValueError`` when its 2-D grid settings are not this config's)."""
        h = NavigationHeuristic.from_state_dict(state)
        if h.model is None or h.grid_cell != self.grid_cell or h.clearance != self.clearance:
            raise ValueError(
                f"the saved heuristic (grid_cell {h.grid_cell}, clearance {h.clearance}) does not fit task.grid_cell="
                f"{self.grid_cell}, task.clearance={self.clearance}"
            )
        return h

    def evaluate_fitted(self, model: FittedModel, split: str) -> dict[str, Any]:
        """The expansion ratios over Euclidean and the cost excesses on ``split`` (mean, median, worst), and the
        cost excess of the Euclidean heuristic's own best-first plans (``baseline_euclidean``)."""
        if split == "train":
            raise ValueError(
                "split=train: the training queries keep their lattices' states only (the steps are dropped to "
                "save memory), so they are not planned on again; evaluate split=val or split=test"
            )
        assert isinstance(model, NavigationHeuristic)
        demos = self.demonstrations(split)
        euclid = {}  # the Euclidean heuristic's own best-first plans, for scale
        excess = np.array(
            [100 * (b.cost["best_first"] - b.optimal) / b.optimal for b in self.baselines(split)]
        )
        if len(excess):
            euclid = {
                "best_first/cost_excess_pct_mean": float(excess.mean()),
                "best_first/cost_excess_pct_worst": float(excess.max()),
            }
        return {
            "queries": len(demos),
            "scale": model.scale,
            **self.compare(model, split),
            "baseline_euclidean": euclid,
        }

    def predict_fitted(
        self, model: FittedModel, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Plan one query's footsteps under ``model`` (the task's robot and lattice)."""
        assert isinstance(model, NavigationHeuristic)
        check_query(
            query,
            ("heights", "start", "goal"),
            "heights=B.npy start=[x,y,h] goal=[x,y]",
            self.query_keys,
            self.name,
        )
        path = query_path(str(query["heights"]), base_dir)
        if not path.is_file():
            raise ValueError(f"heights {path}: no such file")
        try:
            heights = check_heights(np.load(path, allow_pickle=False), str(path))
        except (OSError, EOFError, ValueError) as err:  # an empty, truncated or pickled file
            raise ValueError(f"heights {path}: not a height map in .npy format ({err})") from None
        cell_size = _positive(query.get("cell_size", 0.01), "cell_size")
        doc = {k: query[k] for k in ("start", "goal", "radius") if query.get(k) is not None}
        q = check_query_doc(
            doc, "query", ((heights.shape[1] - 1) * cell_size, (heights.shape[0] - 1) * cell_size)
        )
        weight = query.get("weight", 1.0)
        w = BEST_FIRST_WEIGHT if weight == "best-first" else _positive(weight, "weight")
        foot = check_choice(query.get("foot", "right"), ("left", "right"), "foot")
        lat = self.lattice(heights, cell_size)
        h = model(heights, cell_size, lat, q.goal)
        plan = plan_footsteps(lat, q.start, q.goal, radius=q.radius, foot=foot, heuristic=h, weight=w)
        return Prediction(
            {
                "cost": plan.cost,
                "steps": plan.num_steps,
                "expanded": plan.expanded,
                "body": plan.body.round(4).tolist(),
                "footholds": plan.footholds.round(4).tolist(),
            }
        )

    # ------------------------------------------------------------------ the Task protocol's LEARCH side
    def metrics(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """``path_cost_ratio``: the demonstrated body path's 2-D cost over the planned one's (>= 1, 1 at best)."""
        ratios = [
            ex.demo.dot(c) / max(p.value, 1e-12) for ex, c, p in zip(examples, costs, plans, strict=True)
        ]
        return {"path_cost_ratio": float(np.mean(ratios)) if ratios else float("nan")}

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """(ny, nx, 3) uint8: the 2-D cost map in grey (dark: cheap), the body path red, the plan green, the
        loss-augmented plan blue."""
        shape = example.info["shape"]
        c = np.log(np.asarray(costs, dtype=np.float64).reshape(shape))
        grey = 255 * (c - c.min()) / max(float(np.ptp(c)), 1e-12)
        img = np.repeat(grey.astype(np.uint8)[:, :, None], 3, axis=2)
        for p, colour in ((aug_plan, (0, 0, 255)), (plan, (0, 200, 0))):
            if p is not None and len(p.path):
                img[p.path[:, 0], p.path[:, 1]] = colour
        demo = example.info["path"]
        img[demo[:, 0], demo[:, 1]] = (255, 0, 0)
        return img

    def predict(
        self, model: CostFunction, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """:meth:`predict_fitted` with the heuristic of a bare 2-D cost function (scale fitted on train)."""
        return self.predict_fitted(self.heuristic(model), query, base_dir)
