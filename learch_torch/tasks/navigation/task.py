"""The overhead-navigation task: images in, demonstrated paths as examples, cost maps and paths out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

from learch_torch.core.example import Example
from learch_torch.io.navigation_folder import SPLITS, NavigationRecord, read_split
from learch_torch.planning import ElementPlan, GridPathPlanner, astar, visitation_from_path
from learch_torch.tasks.navigation.experts import EXPERTS, demonstrate, expert_costs, sample_endpoints
from learch_torch.tasks.navigation.features import DEFAULT_SIGMAS, feature_names, feature_tensor
from learch_torch.tasks.navigation.loss import hamming_loss_field
from learch_torch.tasks.navigation.metrics import cost_ratio, path_match
from learch_torch.tasks.navigation.render import overlay
from learch_torch.tasks.navigation.world import generate_world


@dataclass(frozen=True)
class GeneratedData:
    """The default benchmark: generated worlds with one expert's demonstrations.

    Args:
        num_train, num_val, num_test: worlds per split.
        size: world side in cells.
        paths_per_map: demonstrations per world (random distant endpoints).
        expert: ``road`` or ``stealthy``.
        seed: the generator seed (each split uses its own stream).
        min_distance: endpoint separation as a fraction of ``size``.
    """

    num_train: int = 16
    num_val: int = 4
    num_test: int = 8
    size: int = 128
    paths_per_map: int = 3
    expert: str = "road"
    seed: int = 0
    min_distance: float = 0.5

    def __post_init__(self) -> None:
        if self.expert not in EXPERTS:
            raise ValueError(f"task.data.generated.expert must be one of {EXPERTS}, got {self.expert!r}")
        for f in ("num_train", "num_val", "num_test", "size", "paths_per_map"):
            if not isinstance(getattr(self, f), int) or getattr(self, f) < 0:
                raise ValueError(
                    f"task.data.generated.{f} must be a non-negative integer, got {getattr(self, f)!r}"
                )

    def count(self, split: str) -> int:
        return {"train": self.num_train, "val": self.num_val, "test": self.num_test}[split]


def generate_split(cfg: GeneratedData, split: str) -> list[NavigationRecord]:
    """The worlds and demonstrations of one split (deterministic in ``cfg.seed`` and the split)."""
    rng = np.random.default_rng([cfg.seed, SPLITS.index(split)])
    records = []
    for k in range(cfg.count(split)):
        world = generate_world(cfg.size, rng)
        hidden = expert_costs(world.classes, cfg.expert)
        paths = []
        for _ in range(cfg.paths_per_map):
            s, g = sample_endpoints(world.classes, rng, cfg.min_distance * cfg.size)
            paths.append(demonstrate(hidden, s, g))
        records.append(NavigationRecord(f"{split}_{k:03d}", world.image, paths, hidden))
    return records


class NavigationTask:
    """Overhead navigation (thesis 5.6, 6.6.1).

    Args:
        data: ``root`` (a folder in the format of ``learch_torch.io.navigation_folder``; null: generate) and
            ``generated`` (:class:`GeneratedData` fields).
        sigmas: Gaussian smoothing scales of the features.
        loss_radius: cells over which the Hamming loss rises from 0 to 1.
        loss_scale: multiplier of the loss field (the margin, in cost units).
        connectivity: planner neighbourhood, 8 or 4.
        match_radius: cells within which a learned-path cell counts as matching the expert's path.
        device: torch device for features.
    """

    name = "navigation"

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        sigmas: Sequence[float] = DEFAULT_SIGMAS,
        loss_radius: float = 3.0,
        loss_scale: float = 1.0,
        connectivity: int = 8,
        match_radius: float = 3.0,
        device: str = "cpu",
    ) -> None:
        data = dict(data or {})
        unknown = set(data) - {"root", "generated"}
        if unknown:
            raise ValueError(f"task.data has unknown keys {sorted(unknown)}; expected root and generated")
        self.root = data.get("root")
        gen = dict(data.get("generated") or {})
        known = {f.name for f in fields(GeneratedData)}
        if set(gen) - known:
            raise ValueError(
                f"task.data.generated has unknown keys {sorted(set(gen) - known)}; known: {sorted(known)}"
            )
        self.generated = GeneratedData(**gen)
        self.sigmas = tuple(float(s) for s in sigmas)
        if loss_scale <= 0:
            raise ValueError(f"task.loss_scale must be > 0, got {loss_scale!r}")
        self.loss_radius, self.loss_scale = float(loss_radius), float(loss_scale)
        self.connectivity = int(connectivity)
        self.match_radius = float(match_radius)
        self.device = device
        self._records: dict[str, list[NavigationRecord]] = {}

    # ------------------------------------------------------------------ data
    @property
    def feature_names(self) -> list[str]:
        return feature_names(self.sigmas)

    def records(self, split: str) -> list[NavigationRecord]:
        """Records of a split, read from ``data.root`` or generated (cached)."""
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        if split not in self._records:
            self._records[split] = (
                read_split(self.root, split) if self.root else generate_split(self.generated, split)
            )
        return self._records[split]

    def featurize(self, image: np.ndarray) -> torch.Tensor:
        """(H*W, d) features of an RGB image."""
        return feature_tensor(image, self.sigmas, self.device)

    def examples(self, split: str) -> list[Example]:
        """One :class:`Example` per demonstrated path; paths of one image share its feature tensor."""
        out = []
        for rec in self.records(split):
            feats = self.featurize(rec.image)
            shape = rec.image.shape[:2]
            for j, path in enumerate(rec.paths):
                start, goal = tuple(map(int, path[0])), tuple(map(int, path[-1]))
                out.append(
                    Example(
                        features=feats,
                        demo=visitation_from_path(path, shape[1]),
                        loss=self.loss_scale * hamming_loss_field(shape, path, self.loss_radius).ravel(),
                        planner=GridPathPlanner(shape, start, goal, self.connectivity),
                        name=f"{rec.name}/{j}",
                        info={
                            "image": rec.image,
                            "path": path,
                            "shape": shape,
                            "hidden_costs": rec.hidden_costs,
                        },
                    )
                )
        return out

    # ------------------------------------------------------------------ hooks for the trainer
    def metrics(
        self, examples: Sequence[Example], costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Mean path match, and mean cost ratio where hidden costs are known."""
        ratios, matches = [], []
        for ex, plan in zip(examples, plans, strict=True):
            expert = ex.info["path"]
            matches.append(path_match(plan.path, expert, ex.info["shape"], self.match_radius))
            if ex.info.get("hidden_costs") is not None:
                ratios.append(cost_ratio(ex.info["hidden_costs"], plan.path, expert))
        out = {"path_match": float(np.mean(matches))}
        if ratios:
            out["cost_ratio"] = float(np.mean(ratios))
        return out

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """Image | learned cost map with demonstration (red), loss-augmented plan (blue), learned plan (green)."""
        return overlay(
            example.info["image"],
            costs.reshape(example.info["shape"]),
            example.info["path"],
            None if aug_plan is None else aug_plan.path,
            None if plan is None else plan.path,
        )

    # ------------------------------------------------------------------ inference
    def predict(
        self, model: Any, image: np.ndarray, start: Sequence[int], goal: Sequence[int]
    ) -> dict[str, Any]:
        """Plan on a new image with a learned cost function: path, cost and the cost map."""
        costs = model.costs(self.featurize(image)).cpu().numpy().reshape(image.shape[:2])
        res = astar(costs, tuple(start), tuple(goal), connectivity=self.connectivity)
        return {"path": res.path, "cost": res.cost, "costs": costs}
