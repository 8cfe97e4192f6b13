"""The footstep task (thesis 6.5.1): boards and demonstrated step sequences in, one argmin decision per step.

Each demonstrated step is one :class:`~learch_torch.core.example.Example` whose elements are the 961 candidate
footholds of the 31 x 31 square ahead of the swing foot; the demonstration is the candidate nearest to the
demonstrated foothold (snapped: at most half a candidate spacing diagonally, 0.7 cm at the default 1 cm), the
planner an argmin. All candidates of all decisions of a split are one (N * 961, d) feature block, so one cost
evaluation covers every decision.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.example import Example, ExampleSet
from learch_torch.planning.elements import ArgminPlanner, ElementPlan, Visitation
from learch_torch.tasks.base import CachedRecords, GeneratedSplits, check_query, query_int, query_path
from learch_torch.tasks.data_config import check_choice, check_counts, parse_data_config, parse_fields, plain
from learch_torch.tasks.footstep.baselines import fixed_offset_index, nearest_neighbour_indices, pick_costs
from learch_torch.tasks.footstep.expert import (
    ExpertParams,
    expert_chooser,
    expert_costs,
    walk_board,
    within_limits,
)
from learch_torch.tasks.footstep.features import decision_features, feature_names
from learch_torch.tasks.footstep.folder import (
    FootstepFolder,
    FootstepRecord,
    Step,
    check_heights,
    check_step,
    map_extent,
)
from learch_torch.tasks.footstep.geometry import Robot
from learch_torch.tasks.footstep.maps import expert_maps, feature_maps
from learch_torch.tasks.footstep.render import decision_picture, sequence_picture
from learch_torch.tasks.footstep.rollout import Rollout, rollout
from learch_torch.tasks.footstep.terrain import TerrainConfig, generate_board

LOSSES = ("squared", "bounded")


@dataclass(frozen=True)
class GeneratedData(GeneratedSplits):
    """The default benchmark: generated boards walked by the hidden expert.

    Args:
        num_train, num_val, num_test: boards per split.
        sequences_per_board: expert walks per board (random lateral start and heading).
        length, width: board size (m).
        max_heading: headings are drawn uniformly in [-max_heading, max_heading] (rad).
        seed: generator seed (each split uses its own stream).
        max_steps: cap on the steps of one walk (0: walk to the far end).
    """

    num_train: int = 8
    num_val: int = 2
    num_test: int = 4
    sequences_per_board: int = 2
    length: float = 3.0
    width: float = 1.5
    max_heading: float = 0.12
    seed: int = 0
    max_steps: int = 0

    def __post_init__(self) -> None:
        check_counts(self, ("num_train", "num_val", "num_test", "sequences_per_board", "max_steps"))
        if not (self.length >= 0.8 and self.width >= 0.5):
            raise ValueError(
                f"task.data.generated.length and width must be at least 0.8 m and 0.5 m, got {self.length}, {self.width}"
            )


def generate_record(
    cfg: GeneratedData,
    robot: Robot,
    expert: ExpertParams,
    rng: np.random.Generator,
    name: str,
    cell_size: float = 0.01,
) -> FootstepRecord:
    """One board and the expert's walks across it (from x = 0.2 m until the body passes length - 0.25 m)."""
    board = generate_board(rng, TerrainConfig(length=cfg.length, width=cfg.width, cell_size=cell_size))
    emaps = torch.from_numpy(expert_maps(board.heights, cell_size)).double()
    sequences = []
    for _ in range(cfg.sequences_per_board):
        y = rng.uniform(0.3 * cfg.width, 0.7 * cfg.width)
        heading = float(rng.uniform(-cfg.max_heading, cfg.max_heading))
        walk = walk_board(
            robot,
            emaps,
            cell_size,
            expert,
            rng,
            np.array([0.2, y]),
            heading,
            cfg.length - 0.25,
            cfg.max_steps or 400,
        )
        sequences.append(
            [
                Step(walk.stances[0, t], heading, int(walk.feet[0, t]), walk.footholds[0, t])
                for t in range(walk.feet.shape[1])
            ]
        )
    return FootstepRecord(name, board.heights, cell_size, sequences, expert)


def generate_split(
    cfg: GeneratedData,
    split: str,
    robot: Robot | None = None,
    expert: ExpertParams | None = None,
    cell_size: float = 0.01,
) -> list[FootstepRecord]:
    """The boards and demonstrations of one split (deterministic in ``cfg.seed`` and the split)."""
    rng = cfg.rng(split, 7)
    robot, expert = robot or Robot(), expert or ExpertParams()
    return [
        generate_record(cfg, robot, expert, rng, f"{split}_{k:03d}", cell_size)
        for k in range(cfg.count(split))
    ]


@dataclass
class _Board:
    """A record with its maps on the task's device (cached per split)."""

    record: FootstepRecord
    fmaps: torch.Tensor  # (C, H, W) float32 feature channels, on the task's device
    emaps: torch.Tensor | None  # (5, H, W) float64 expert channels on the CPU (generated data only)


class FootstepTask(CachedRecords[FootstepRecord]):
    """Quadruped footstep prediction (thesis 6.5.1).

    Args:
        data: ``root`` (a folder in the format of :mod:`learch_torch.tasks.footstep.folder`; null: generate) and
            ``generated`` (:class:`GeneratedData` fields).
        robot: :class:`~learch_torch.tasks.footstep.geometry.Robot` fields (stride, grid, spacing).
        sigmas: Gaussian smoothing scales of the terrain features (m).
        fit_radii: half-widths of the two local quadratic fits (m).
        radius_scale: r_scale of the ``exp(-r / r_scale)`` support feature (m).
        loss: ``squared`` (0.5 |v - v_i|^2 / sigma^2, unbounded, as the thesis) or ``bounded``
            (1 - exp(-0.5 |v - v_i|^2 / sigma^2), in [0, 1]).
        loss_sigma: sigma of the loss (m).
        loss_scale: multiplier of the loss field.
        within: a prediction within this distance of the demonstrated foothold counts as a match (m).
        rollout_steps: length of the evaluation rollouts (and of predict's default sequences).
        cell_size: the cell size every board must have (m).
        device: torch device of the features.
    """

    Generated = GeneratedData  # the fields of task.data.generated
    name = "footstep"
    query_keys = ("heights", "cell_size", "stance", "heading", "foot", "steps")
    query_help = {  # for learch-predict --help
        "heights": "(H, W) float32 height map in metres, a .npy file",
        "cell_size": "metres per height-map cell (must equal the trained task.cell_size; null: the task's)",
        "stance": "the four feet [[x, y], [x, y], [x, y], [x, y]] in metres",
        "heading": "body heading in radians",
        "foot": "which foot moves next (0-3)",
        "steps": "closed-loop rollout steps K (null or 0: only the next foothold)",
    }
    headline_metrics = ("foothold_error_cm", "within_2cm", "regret")

    def __init__(
        self,
        data: Mapping[str, Any] | None = None,
        robot: Mapping[str, Any] | None = None,
        sigmas: Sequence[float] = (0.01, 0.02, 0.04, 0.08),
        fit_radii: Sequence[float] = (0.02, 0.05),
        radius_scale: float = 0.03,
        loss: str = "squared",
        loss_sigma: float = 0.02,
        loss_scale: float = 0.3,
        within: float = 0.02,
        rollout_steps: int = 20,
        cell_size: float = 0.01,
        device: str = "cpu",
    ) -> None:
        self.root, self.generated = parse_data_config(data, GeneratedData)
        self.robot = parse_fields(Robot, robot, "task.robot")
        check_choice(loss, LOSSES, "task.loss")
        for key, v in (
            ("loss_sigma", loss_sigma),
            ("loss_scale", loss_scale),
            ("within", within),
            ("cell_size", cell_size),
            ("radius_scale", radius_scale),
        ):
            if not v > 0:
                raise ValueError(f"task.{key} must be > 0, got {v!r}")
        if len(fit_radii) == 0 or len(sigmas) == 0:
            raise ValueError("task.sigmas and task.fit_radii must each list at least one scale (m)")
        self.sigmas = tuple(float(s) for s in sigmas)
        self.fit_radii = tuple(float(r) for r in fit_radii)
        self.radius_scale = float(radius_scale)
        self.loss, self.loss_sigma, self.loss_scale = loss, float(loss_sigma), float(loss_scale)
        self.within = float(within)
        self.rollout_steps = int(rollout_steps)
        self.cell_size = float(cell_size)
        self.device = device
        self._format = FootstepFolder(self.cell_size)
        self._boards: dict[str, list[_Board]] = {}

    # ------------------------------------------------------------------ data
    @property
    def data_format(self) -> FootstepFolder:
        return self._format

    @property
    def feature_names(self) -> list[str]:
        return feature_names(self.sigmas, self.fit_radii)

    def generate_split(self, split: str) -> list[FootstepRecord]:
        return generate_split(self.generated, split, self.robot, cell_size=self.cell_size)

    def boards(self, split: str) -> list[_Board]:
        """The records of a split with their maps (cached)."""
        if split not in self._boards:
            self._boards[split] = [self._board(r) for r in self.records(split)]
        return self._boards[split]

    def _board(self, rec: FootstepRecord) -> _Board:
        fm = torch.from_numpy(feature_maps(rec.heights, rec.cell_size, self.sigmas, self.fit_radii)).to(
            self.device
        )
        em = (
            torch.from_numpy(expert_maps(rec.heights, rec.cell_size)).double()
            if rec.expert is not None
            else None
        )
        return _Board(rec, fm, em)

    def features(
        self,
        board: _Board,
        stance: torch.Tensor,
        heading: torch.Tensor,
        foot: torch.Tensor,
        candidates: torch.Tensor,
    ) -> torch.Tensor:
        """(N * M, d) float32 features of decisions on one board, on the task's device."""
        return decision_features(
            board.fmaps,
            board.record.cell_size,
            len(self.sigmas),
            stance,
            heading,
            foot,
            candidates,
            self.radius_scale,
        )

    def loss_field(self, candidates: torch.Tensor, demo: torch.Tensor) -> torch.Tensor:
        """(N, M) loss of candidates (N, M, 2) against the demonstrated candidates (N, 2) (0 there)."""
        q = 0.5 * ((candidates - demo[:, None, :]) ** 2).sum(-1) / self.loss_sigma**2
        return self.loss_scale * (q if self.loss == "squared" else -torch.expm1(-q))

    def examples(self, split: str) -> ExampleSet:
        """One argmin :class:`Example` per demonstrated step, all rows of the split in one feature block."""
        blocks, infos, hidden, losses = [], [], [], []
        m = self.robot.num_candidates
        for b, board in enumerate(self.boards(split)):
            rec = board.record
            steps = [(i, t, s) for i, seq in enumerate(rec.sequences) for t, s in enumerate(seq)]
            if not steps:
                continue
            stance = torch.as_tensor(np.stack([s.stance for _, _, s in steps]), dtype=torch.float64)
            heading = torch.as_tensor([s.heading for _, _, s in steps], dtype=torch.float64)
            foot = torch.as_tensor([s.foot for _, _, s in steps], dtype=torch.int64)
            chosen = torch.as_tensor(np.stack([s.chosen for _, _, s in steps]), dtype=torch.float64)
            idx, _, inside = self.robot.snap(stance, heading, foot, chosen)
            if not bool(inside.all()):
                i, t, _ = steps[int(torch.nonzero(~inside)[0, 0])]
                raise ValueError(
                    f"{split}/{rec.name}.json sequence {i} step {t}: the chosen foothold lies outside the "
                    f"{self.robot.grid} x {self.robot.grid} candidate square ahead of the swing foot "
                    f"({self.robot.grid * self.robot.spacing:g} m wide, centred {0.625 * self.robot.stride:g} m "
                    "ahead of its nominal spot)"
                )
            cand = self.robot.candidates(stance, heading, foot)  # (N, M, 2)
            blocks.append(self.features(board, stance, heading, foot, cand))
            losses.append(self.loss_field(cand, cand[torch.arange(len(idx)), idx]).numpy())
            hc = None
            if board.emaps is not None:
                hc = expert_costs(
                    self.robot, board.emaps, rec.cell_size, stance, heading, foot, cand, rec.expert
                ).numpy()
            cand_np = cand.numpy()
            for n, (i, t, s) in enumerate(steps):
                infos.append(
                    {
                        "board": b,
                        "record": rec.name,
                        "sequence": i,
                        "step": t,
                        "stance": s.stance,
                        "heading": s.heading,
                        "foot": s.foot,
                        "chosen": s.chosen,
                        "demo_index": int(idx[n]),
                        "candidates": cand_np[n],
                        "heights": rec.heights,
                        "cell_size": rec.cell_size,
                    }
                )
                hidden.append(None if hc is None else hc[n])
        if not infos:
            return ExampleSet([], [], [], [])
        feats = torch.cat(blocks) if len(blocks) > 1 else blocks[0]
        loss = np.concatenate(losses)

        def make(i: int, f: torch.Tensor) -> Example:
            info = dict(infos[i], hidden_costs=hidden[i])
            return Example(
                features=f,
                demo=Visitation(np.array([info["demo_index"]]), np.array([1.0])),
                loss=loss[i],
                planner=ArgminPlanner(m),
                name=f"{info['record']}/{info['sequence']}/{info['step']}",
                info=info,
            )

        n = len(infos)
        return ExampleSet.from_blocks([feats], [0] * n, [m * i for i in range(n)], make, [m] * n)

    # ------------------------------------------------------------------ hooks for the trainer
    def metrics(
        self, examples: Sequence[Example], costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Mean foothold error (cm) and fraction within ``within`` of the demonstration; with hidden costs the
        mean regret (hidden cost of the prediction minus the expert's choice) and mean cost ratio."""
        if not examples:
            return {}
        pred = np.stack(
            [ex.info["candidates"][int(p.path[0])] for ex, p in zip(examples, plans, strict=True)]
        )
        want = np.stack([ex.info["chosen"] for ex in examples])
        err = np.linalg.norm(pred - want, axis=1)
        out = {
            "foothold_error_cm": float(100 * err.mean()),
            "within_2cm": float(np.mean(err <= self.within + 1e-9)),
        }
        known = [
            (ex, p) for ex, p in zip(examples, plans, strict=True) if ex.info.get("hidden_costs") is not None
        ]
        if known:
            got = np.array([ex.info["hidden_costs"][int(p.path[0])] for ex, p in known])
            ref = np.array([ex.info["hidden_costs"][ex.info["demo_index"]] for ex, _ in known])
            out["regret"] = float(np.mean(got - ref))
            out["cost_ratio"] = float(np.mean(got / ref))
        return out

    baselines_fit_on_train = True  # fixed offset / cell and nearest neighbour are fitted on train

    def baselines(self, train: ExampleSet, examples: ExampleSet) -> dict[str, list[np.ndarray]]:
        """The rules of docs/results/footstep_baselines.md, as costs 1 at the rule's candidate and 2 elsewhere.

        ``nominal``: the kinematic default of docs/footstep.md, the candidate at the nominal target (the centre of
        the square, :meth:`~learch_torch.tasks.footstep.geometry.Robot.nominal_target`), whatever the terrain;
        nothing is fitted. ``fixed_offset``: the one offset from the nominal target with the least mean loss on
        ``train``. ``nearest_neighbour``: the demonstrated offset of the training decision (same swing foot)
        whose standardised feature block is nearest
        (:func:`~learch_torch.tasks.footstep.baselines.nearest_neighbour_indices`)."""
        m = self.robot.num_candidates
        centre = int(np.argmin(self.robot.offsets().norm(dim=1).numpy()))
        out = {"nominal": [pick_costs(centre, m) for _ in examples]}
        if len(train):
            fixed = fixed_offset_index(train)
            out["fixed_offset"] = [pick_costs(fixed, m) for _ in examples]
            near = nearest_neighbour_indices(train, examples)
            out["nearest_neighbour"] = [pick_costs(int(k), m) for k in near]
        return out

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """Fig. 6.3: stance (red), desired (purple), predicted (green) and loss-augmented (blue) footholds, then
        the same with the learned cost region."""
        info = example.info
        cand = info["candidates"]
        return decision_picture(
            info["heights"],
            info["cell_size"],
            info["stance"],
            info["foot"],
            cand,
            costs,
            desired=info["chosen"],
            predicted=None if plan is None else cand[int(plan.path[0])],
            augmented=None if aug_plan is None else cand[int(aug_plan.path[0])],
            title=example.name,
        )

    # ------------------------------------------------------------------ rollouts
    def learned_chooser(self, model: Any, board: _Board, keep_costs: list | None = None):
        """A rollout chooser: the argmin of ``model``'s costs over each candidate square (batched over rollouts)."""

        def choose(stance, heading, foot, cand):
            f = self.features(board, stance, heading, foot, cand)
            with torch.no_grad():
                c = model.costs(f).reshape(cand.shape[:2])
            if keep_costs is not None:
                keep_costs.append(c.cpu().numpy())
            return c.argmin(-1).cpu()

        return choose

    def rollouts(
        self, model: Any, split: str = "test", steps: int | None = None, every: int = 20
    ) -> dict[str, float]:
        """Closed-loop rollouts of the learned greedy planner from demonstrated stances, against the expert's
        noise-free rollout from the same starts (thesis Fig. 6.4).

        Starts are every ``every``-th step of every demonstrated sequence with ``steps`` steps left; all
        rollouts on one board advance together.

        Returns:
            ``rollout_distance_cm`` (mean distance between predicted and expert footholds, step by step) and,
            with a hidden expert, ``rollout_within_limits`` (fraction of predicted steps whose reach and support
            triangle stay within the expert's limits), ``expert_within_limits``, and ``rollout_regret`` (mean hidden
            cost of the predicted steps, each in its own stance, minus that of the expert's rollout steps).
        """
        steps = self.rollout_steps if steps is None else int(steps)
        dists, ok, ok_expert, cost, cost_expert = [], [], [], [], []
        for board in self.boards(split):
            rec = board.record
            starts = [
                s[t] for s in rec.sequences for t in range(0, max(len(s) - steps, 0) + 1, every) if len(s) > t
            ]
            if not starts:
                continue
            stance = np.stack([s.stance for s in starts])
            heading = np.array([s.heading for s in starts])
            foot = np.array([s.foot for s in starts])
            learned = rollout(self.robot, self.learned_chooser(model, board), stance, heading, foot, steps)
            if board.emaps is None:
                continue
            ref = rollout(
                self.robot,
                expert_chooser(self.robot, board.emaps, rec.cell_size, rec.expert),
                stance,
                heading,
                foot,
                steps,
            )
            dists.append(np.linalg.norm(learned.footholds - ref.footholds, axis=-1).ravel())
            for ro, sink, paid in ((learned, ok, cost), (ref, ok_expert, cost_expert)):
                k = ro.feet.size
                args = (
                    torch.from_numpy(ro.stances.reshape(k, 4, 2)),
                    torch.from_numpy(np.repeat(ro.headings, ro.feet.shape[1])),
                    torch.from_numpy(ro.feet.reshape(k)),
                )
                hold = torch.from_numpy(ro.footholds.reshape(k, 2))
                sink.append(within_limits(self.robot, *args, hold, rec.expert).numpy())
                paid.append(
                    expert_costs(self.robot, board.emaps, rec.cell_size, *args, hold[:, None], rec.expert)[
                        :, 0
                    ].numpy()
                )
        if not dists:
            return {}
        return {
            "rollout_distance_cm": float(100 * np.concatenate(dists).mean()),
            "rollout_within_limits": float(np.concatenate(ok).mean()),
            "expert_within_limits": float(np.concatenate(ok_expert).mean()),
            "rollout_regret": float(np.concatenate(cost).mean() - np.concatenate(cost_expert).mean()),
        }

    # ------------------------------------------------------------------ inference
    def parse_query(
        self, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> tuple[FootstepRecord, Step, int]:
        """Validate a query; returns (a record holding the heights, the step to decide, the number of steps)."""
        check_query(
            query,
            ("heights", "stance", "heading", "foot"),
            "heights=NAME.npy cell_size=0.01 stance=[[x,y],[x,y],[x,y],[x,y]] heading=THETA foot=K [steps=K]",
        )
        heights = query["heights"]
        if isinstance(heights, (str, Path)):
            path = query_path(heights, base_dir)
            if not path.is_file():
                raise FileNotFoundError(f"heights {path} does not exist")
            try:
                heights = np.load(path, allow_pickle=False)
            except (OSError, EOFError, ValueError) as exc:
                raise ValueError(f"heights {path}: not a readable .npy height map ({exc})") from None
        heights = check_heights(heights, "query heights")
        cs = query.get("cell_size", self.cell_size)
        if isinstance(cs, bool) or not isinstance(cs, (int, float)) or not cs > 0:
            raise ValueError(f"query cell_size must be a positive number (m), got {cs!r}")
        if not np.isclose(float(cs), self.cell_size, rtol=1e-6):
            raise ValueError(
                f"query cell_size {cs:g} differs from the trained task.cell_size {self.cell_size:g}"
            )
        doc = {k: plain(query[k]) for k in ("stance", "heading", "foot")}
        step = check_step({**doc, "chosen": [0.0, 0.0]}, "query", map_extent(heights.shape, float(cs)))
        n = query_int(query.get("steps"), "query steps", 0, 0)
        return FootstepRecord("query", heights, float(cs), [], None), step, n

    def predict(self, model: Any, query: Mapping[str, Any], base_dir: Path | None = None):
        """The learned foothold for one query; with ``steps`` K > 0 also a K-step closed-loop rollout.

        Returns:
            :class:`~learch_torch.core.task.Prediction`: answer ``{"foothold": [x, y], "cost": float}`` (plus
            ``"steps": [{"foot", "foothold", "stance"}, ...]``), pictures ``decision`` (Fig. 6.3) and, with
            steps, ``sequence`` (Fig. 6.4).
        """
        from learch_torch.core.task import Prediction

        rec, step, n = self.parse_query(query, base_dir)
        board = self._board(rec)
        keep: list[np.ndarray] = []
        ro = rollout(
            self.robot,
            self.learned_chooser(model, board, keep),
            step.stance[None],
            np.array([step.heading]),
            np.array([step.foot]),
            max(n, 1),
            keep_candidates=True,
        )
        hold = ro.footholds[0, 0]
        answer: dict[str, Any] = {
            "foothold": hold.round(6).tolist(),
            "cost": float(keep[0][0, ro.chosen[0, 0]]),
        }
        pictures = {
            "decision": decision_picture(
                rec.heights,
                rec.cell_size,
                step.stance,
                step.foot,
                ro.candidates[0, 0],
                keep[0][0],
                predicted=hold,
            )
        }
        if n:
            answer["steps"] = [
                {
                    "foot": int(ro.feet[0, t]),
                    "foothold": ro.footholds[0, t].round(6).tolist(),
                    "stance": ro.stances[0, t].round(6).tolist(),
                }
                for t in range(n)
            ]
            pictures["sequence"] = sequence_picture(
                rec.heights,
                rec.cell_size,
                ro.stances[0],
                ro.footholds[0],
                ro.candidates[0],
                [c[0] for c in keep],
            )
        return Prediction(answer, pictures)


__all__ = ["FootstepTask", "GeneratedData", "Rollout", "generate_record", "generate_split"]
