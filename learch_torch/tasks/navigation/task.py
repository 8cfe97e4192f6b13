"""The overhead-navigation task: images in, demonstrated paths as examples, cost maps and paths out."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import Example, ExampleSet, ExampleShard, assign_blocks, block_work
from learch_torch.core.policy import path_policy, rollout_grid
from learch_torch.core.task import Prediction
from learch_torch.planning import ElementPlan, GridPathPlanner, astar, visitation_from_path
from learch_torch.tasks.base import (
    CachedRecords,
    GeneratedSplits,
    SplitFolder,
    check_query,
    query_int_pair,
    query_path,
)
from learch_torch.tasks.data_config import check_counts, parse_data_config
from learch_torch.tasks.navigation.experts import EXPERTS, demonstrate, expert_costs, sample_endpoints
from learch_torch.tasks.navigation.features import (
    DEFAULT_SIGMAS,
    FEATURE_KINDS,
    check_sigmas,
    feature_names,
    feature_tensor,
    feature_tiles,
    pixel_tensor,
)
from learch_torch.tasks.navigation.folder import NavigationRecord, read_image, read_split, write_split
from learch_torch.tasks.navigation.geo import GEO_QUERY_KEYS, data_source, read_geo_image, read_geo_split
from learch_torch.tasks.navigation.geo_query import query_cell, write_geo_outputs
from learch_torch.tasks.navigation.loss import hamming_loss_field
from learch_torch.tasks.navigation.metrics import cost_ratio, path_cost, path_match
from learch_torch.tasks.navigation.render import costmap_picture, overlay
from learch_torch.tasks.navigation.scale import scale_note, training_image_sizes
from learch_torch.tasks.navigation.world import check_world, make_world


@dataclass(frozen=True)
class GeneratedData(GeneratedSplits):
    """The default benchmark: generated worlds with one expert's demonstrations.

    Args:
        num_train, num_val, num_test: worlds per split.
        size: world side in cells.
        paths_per_map: demonstrations per world (random distant endpoints).
        expert: ``road`` or ``stealthy``.
        seed: the generator seed (each split uses its own stream).
        min_distance: endpoint separation as a fraction of ``size``.
        world: ``classic`` (the default benchmark) or ``aerial`` (rendered aerial imagery, navigation.aerial).
    """

    num_train: int = 32
    num_val: int = 4
    num_test: int = 16
    size: int = 128
    paths_per_map: int = 3
    expert: str = "road"
    seed: int = 0
    min_distance: float = 0.5
    world: str = "classic"

    def __post_init__(self) -> None:
        check_world(self.world)
        if self.expert not in EXPERTS:
            raise ValueError(f"task.data.generated.expert must be one of {EXPERTS}, got {self.expert!r}")
        check_counts(self, ("num_train", "num_val", "num_test", "size", "paths_per_map"))
        if self.size < 16:
            raise ValueError(f"task.data.generated.size must be at least 16 cells, got {self.size}")
        if self.paths_per_map < 1:
            raise ValueError(
                "task.data.generated.paths_per_map must be at least 1: an image without demonstrations "
                "teaches nothing"
            )
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise ValueError(f"task.data.generated.seed must be an integer, got {self.seed!r}")
        if not isinstance(self.min_distance, (int, float)) or not 0 <= self.min_distance <= 1.5:
            raise ValueError(
                f"task.data.generated.min_distance must be a fraction of the size in [0, 1.5], got "
                f"{self.min_distance!r}"
            )


def generate_split(cfg: GeneratedData, split: str) -> list[NavigationRecord]:
    """The worlds and demonstrations of one split (deterministic in ``cfg.seed`` and the split)."""
    rng = cfg.rng(split)
    records = []
    for k in range(cfg.count(split)):
        world = make_world(cfg.world, cfg.size, rng)
        hidden = expert_costs(world.classes, cfg.expert)
        paths = []
        for _ in range(cfg.paths_per_map):
            s, g = sample_endpoints(world.classes, rng, cfg.min_distance * cfg.size)
            paths.append(demonstrate(hidden, s, g))
        records.append(NavigationRecord(f"{split}_{k:03d}", world.image, paths, hidden))
    return records


class NavigationTask(CachedRecords[NavigationRecord]):
    """Overhead navigation (thesis 5.6, 6.6.1).

    Queries: ``{"image": PNG, "start": [r, c], "goal": [r, c]}``; answers ``{"image", "path": [[r, c], ...],
    "cost"}`` with the pictures ``costmap`` (learned cost map) and ``overlay`` (image | cost map with the path).
    With ``data.format=geo`` the image is a GeoTIFF, start and goal may be world coordinates and the answer keeps
    the georeference (:mod:`~learch_torch.tasks.navigation.geo_query`).

    Args:
        data: ``root`` (a folder in the format of ``learch_torch.tasks.navigation.folder``; null: generate),
            ``format`` (``folder``, or ``geo``: GeoTIFFs + GPS tracks, :mod:`~learch_torch.tasks.navigation.geo`),
            ``geo`` (:class:`~learch_torch.tasks.navigation.geo.GeoOptions` fields) and ``generated``
            (:class:`GeneratedData` fields).
        sigmas: Gaussian smoothing scales of the features.
        loss_radius: cells over which the Hamming loss rises from 0 to 1.
        loss_scale: multiplier of the loss field (the margin, in cost units; 0.1: chosen by a sweep over data
            seeds 1-3).
        connectivity: planner neighbourhood, 8 or 4.
        match_radius: cells within which a learned-path cell counts as matching the expert's path.
        device: torch device for features.
        tile: prediction evaluates costs in tiles of this many cells a side (plus a halo, see
            :func:`~learch_torch.tasks.navigation.features.feature_tiles`), so memory stays bounded on large
            images; the costs equal the untiled ones. Training featurises its (small) images whole.
        features: ``engineered`` (colour, smoothings over ``sigmas``, gradients, texture: 36 per cell) or
            ``pixels`` (the image's three bands in [0, 1], for convolutional regressors: ``regressor=cnn``).
    """

    Generated = GeneratedData  # the fields of task.data.generated
    name = "navigation"
    headline_metrics = ("cost_ratio", "path_match")
    query_keys = ("image", "start", "goal", *GEO_QUERY_KEYS)
    query_help = {  # for learch-predict --help
        "image": "overhead image file (PNG/JPEG; grayscale, RGBA and 16-bit are converted, with a note)",
        "start": "[row, col] start cell",
        "goal": "[row, col] goal cell",
        "start_xy": "task.data.format=geo: [x, y] start in the raster's CRS (or in crs=), instead of start",
        "goal_xy": "task.data.format=geo: [x, y] goal in the raster's CRS (or in crs=), instead of goal",
        "crs": "task.data.format=geo: CRS of start_xy/goal_xy, e.g. EPSG:4326 for [lon, lat] (default: the raster's)",
        "geo_out": "task.data.format=geo: folder for STEM_costmap.tif (GeoTIFF) and STEM_path.geojson",
    }
    data_format = SplitFolder(read_split, write_split)  # learch_torch.tasks.navigation.folder

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        sigmas: Sequence[float] = DEFAULT_SIGMAS,
        loss_radius: float = 3.0,
        loss_scale: float = 0.1,
        connectivity: int = 8,
        match_radius: float = 3.0,
        device: str = "cpu",
        tile: int = 256,
        features: str = "engineered",
    ) -> None:
        self.root, self.generated = parse_data_config(data, GeneratedData, extra=("format", "geo"))
        self.format, self.geo = data_source(
            **{k: v for k, v in (data or {}).items() if k in ("format", "geo")}
        )
        if self.format == "geo" and not self.root:
            raise ValueError(
                "task.data.format=geo reads task.data.root=DIR (GeoTIFFs + tracks); give the folder"
            )
        self.sigmas = check_sigmas(sigmas)
        for key, value in (("loss_scale", loss_scale), ("loss_radius", loss_radius)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"task.{key} must be a number > 0, got {value!r}")
        if isinstance(match_radius, bool) or not isinstance(match_radius, (int, float)) or match_radius < 0:
            raise ValueError(f"task.match_radius must be a number >= 0, got {match_radius!r}")
        if connectivity not in (4, 8) or isinstance(connectivity, bool):
            raise ValueError(f"task.connectivity must be 4 or 8, got {connectivity!r}")
        if isinstance(tile, bool) or not isinstance(tile, int) or tile < 16 or tile % 16:
            raise ValueError(f"task.tile must be a positive multiple of 16 cells, got {tile!r}")
        self.loss_radius, self.loss_scale = float(loss_radius), float(loss_scale)
        self.connectivity = int(connectivity)
        self.match_radius = float(match_radius)
        if features not in FEATURE_KINDS:
            raise ValueError(f"task.features must be one of {FEATURE_KINDS}, got {features!r}")
        self.device = device
        self.tile = tile
        self.features = features

    # ------------------------------------------------------------------ data
    @property
    def feature_names(self) -> list[str]:
        return ["r", "g", "b"] if self.features == "pixels" else feature_names(self.sigmas)

    def generate_split(self, split: str) -> list[NavigationRecord]:
        return generate_split(self.generated, split)

    def read_records(self, split: str) -> list[NavigationRecord]:
        """The records of ``split`` under ``root``: the folder format, or GeoTIFFs + GPS tracks (``format=geo``)."""
        if self.format == "geo":
            assert self.root is not None
            return read_geo_split(self.root, split, self.geo)
        return super().read_records(split)

    def describe(self, split: str) -> str:
        """One line saying what a split holds, e.g. ``train: 32 images, 96 paths (generated: ...)``."""
        recs = self.records(split)
        n_paths = sum(len(r.paths) for r in recs)
        shapes = sorted({r.image.shape[:2] for r in recs})
        size = f"{shapes[0][0]}x{shapes[0][1]}" if len(shapes) == 1 else f"{len(shapes)} sizes"
        ratio = sum(r.hidden_costs is not None for r in recs)
        where = (
            f"from {Path(self.root) / split}"
            if self.root
            else f"generated ({self.generated.expert} expert, seed {self.generated.seed})"
        )
        hidden = "hidden costs for all" if ratio == len(recs) else f"hidden costs for {ratio}"
        images = f"{len(recs)} image{'s' if len(recs) != 1 else ''}"
        return f"{split}: {images} ({size}), {n_paths} path{'s' if n_paths != 1 else ''}, {hidden} {where}"

    def featurize(self, image: np.ndarray) -> torch.Tensor:
        """(H*W, d) features of an RGB image (``task.features``)."""
        if self.features == "pixels":
            return pixel_tensor(image, self.device)
        return feature_tensor(image, self.sigmas, self.device)

    def examples(self, split: str) -> ExampleSet:
        """One :class:`Example` per demonstrated path; the paths of one image share its feature block."""
        return ExampleSet.of([ex for rec in self.records(split) for ex in self._record_examples(rec)])

    def examples_shard(self, split: str, shard_index: int, num_shards: int) -> ExampleShard:
        """Shard ``shard_index`` of ``split`` (the optional :class:`~learch_torch.core.task.ShardedTask` hook):
        only the shard's images are featurised; equal to ``take_shard(examples(split), ...)``. The records
        (images, paths, hidden costs) of the whole split are still read or generated (a few bytes per cell,
        against 4 d = 144 bytes per cell of features)."""
        if not 0 <= shard_index < num_shards:
            raise ValueError(f"shard index must be in [0, {num_shards}), got {shard_index}")
        recs = [r for r in self.records(split) if len(r.paths)]  # an image without paths has no block
        owner = assign_blocks(
            block_work([r.image.shape[0] * r.image.shape[1] for r in recs], [len(r.paths) for r in recs]),
            num_shards,
        )
        first = np.concatenate([[0], np.cumsum([len(r.paths) for r in recs])]).astype(np.int64)
        blocks = np.flatnonzero(owner == shard_index).astype(np.int64)
        examples = [ex for b in blocks for ex in self._record_examples(recs[int(b)])]
        ids = [np.arange(first[b], first[b + 1], dtype=np.int64) for b in blocks]
        return ExampleShard(
            ExampleSet.of(examples),
            np.concatenate(ids) if ids else np.zeros(0, np.int64),
            blocks,
            int(first[-1]),
            len(recs),
        )

    def _record_examples(self, rec: NavigationRecord) -> list[Example]:
        """The examples of one image: one per path, all on the image's (H*W, d) feature block."""
        if not len(rec.paths):
            return []
        feats = self.featurize(rec.image)
        shape = rec.image.shape[:2]
        out = []
        for j, path in enumerate(rec.paths):
            start, goal = tuple(map(int, path[0])), tuple(map(int, path[-1]))
            out.append(
                Example(
                    features=feats,
                    demo=visitation_from_path(path, shape[1]),
                    loss=self.loss_scale * hamming_loss_field(shape, path, self.loss_radius).ravel(),
                    planner=GridPathPlanner(shape, start, goal, self.connectivity),
                    name=f"{rec.name}/{j}",
                    info={"image": rec.image, "path": path, "shape": shape, "hidden_costs": rec.hidden_costs},
                    grid_shape=(int(shape[0]), int(shape[1])),
                )
            )
        return out

    # ------------------------------------------------------------------ hooks for the trainer
    def metrics(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Mean path match, and mean cost ratio where hidden costs are known, over the plans that reach the goal
        (a policy's rollout may not: :class:`~learch_torch.core.policy.Rollout`; its failures are counted apart)."""
        ratios, matches = [], []
        for ex, plan in zip(examples, plans, strict=True):
            if not getattr(plan, "reached", True):
                continue
            expert = ex.info["path"]
            matches.append(path_match(plan.path, expert, ex.info["shape"], self.match_radius))
            if ex.info.get("hidden_costs") is not None:
                ratios.append(cost_ratio(ex.info["hidden_costs"], plan.path, expert))
        out = {"path_match": float(np.mean(matches))} if matches else {}
        if ratios:
            out["cost_ratio"] = float(np.mean(ratios))
        return out

    baselines_fit_on_train = False  # the rule fits nothing: learch-evaluate reads no train split

    def baselines(self, train: ExampleSet, examples: ExampleSet) -> dict[str, list[np.ndarray]]:
        """The straight line (:mod:`~learch_torch.tasks.navigation.baselines`): ``baseline_straight_line``."""
        from learch_torch.tasks.navigation.baselines import straight_line_costs

        return {"straight_line": straight_line_costs(examples)}

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """Image | learned cost map with the demonstration, the loss-augmented plan and the learned plan, start and
        goal, a legend, the cost colour bar, and a title with their learned costs and the cost ratio (hidden
        cost of the learned plan / the demonstration's) where hidden costs are known."""
        shape = example.info["shape"]
        grid = costs.reshape(shape)
        demo = example.info["path"]
        parts = [f"{example.name}: learned costs: demonstration {path_cost(grid, demo):.4g}"]
        if plan is not None:
            parts.append(f"learned plan {path_cost(grid, plan.path):.4g}")
        if aug_plan is not None:
            parts.append(f"loss-augmented plan {path_cost(grid, aug_plan.path):.4g}")
        title = ", ".join(parts)
        hidden = example.info.get("hidden_costs")
        if hidden is not None and plan is not None:
            title += f"; cost ratio {cost_ratio(hidden, plan.path, demo):.3f} (hidden costs)"
        return overlay(
            example.info["image"],
            grid,
            demo,
            None if aug_plan is None else aug_plan.path,
            None if plan is None else plan.path,
            title=title,
        )

    # ------------------------------------------------------------------ inference
    def cost_map(self, model: CostFunction, image: np.ndarray, progress: bool | None = None) -> np.ndarray:
        """(H, W) float64 learned costs of an image, evaluated tile by tile (``self.tile`` cells a side).

        Memory beyond the image and the cost map is bounded by one tile's features and scores, about
        (tile + 2 halo)^2 * 36 * 4 bytes (~18 MB at the default 256) plus OpenCV and torch temporaries; time is
        linear in the pixels. The values equal those of ``model.costs(self.featurize(image), shape=(H, W))``.
        With ``task.features=pixels``, or a convolutional term (whose own tiles overlap by its receptive field,
        :meth:`~learch_torch.core.conv.ConvEnsemble.evaluate_map`), the image's features are computed whole: d
        floats a cell (3 for pixels) plus one tile of the network's activations.

        Args:
            progress: show a progress bar over the tiles (None: when stderr is a terminal and the image has
                more than 16 tiles).
        """
        h, w = image.shape[:2]
        if self.features == "pixels" or model.needs_grid:
            return model.costs(self.featurize(image), shape=(h, w)).cpu().numpy().reshape(h, w)
        out = np.empty((h, w), np.float64)
        n_tiles = -(-h // self.tile) * -(-w // self.tile)
        show = sys.stderr.isatty() and n_tiles > 16 if progress is None else progress
        bar = None
        if show:
            from tqdm import tqdm

            bar = tqdm(total=n_tiles, desc=f"costs {h}x{w}", unit="tile", file=sys.stderr)
        for rows, cols, feats in feature_tiles(image, self.sigmas, self.tile):
            x = torch.from_numpy(np.ascontiguousarray(feats).reshape(-1, feats.shape[-1])).to(self.device)
            out[rows, cols] = model.costs(x).cpu().numpy().reshape(feats.shape[:2])
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        return out

    def plan_image(
        self, model: CostFunction, image: np.ndarray, start: Sequence[int], goal: Sequence[int]
    ) -> dict[str, Any]:
        """Plan on a new image with a learned cost function: path (K, 2), cost and the (H, W) cost map. A model
        holding a path policy (``learner=bc``) is rolled out instead (``rollout``: ``reached``, ``loop`` or
        ``step_cap``)."""
        costs = self.cost_map(model, image)
        if path_policy(model) is not None:
            r = rollout_grid(model, self.featurize(image), image.shape[:2], start, goal, costs.ravel())
            return {"path": r.path, "cost": r.value, "costs": costs, "rollout": r.failure or "reached"}
        res = astar(costs, tuple(start), tuple(goal), connectivity=self.connectivity)
        return {"path": res.path, "cost": res.cost, "costs": costs}

    def scale_note(self, query: Mapping[str, Any], base_dir: Path | None = None) -> str | None:
        """One line when the query's image is much larger or smaller than the training images
        (:class:`~learch_torch.core.task.HasScaleNote`; the training sizes are read once)."""
        level = cv2.utils.logging.getLogLevel()
        if self.format == "geo":  # OpenCV reads a GeoTIFF's size but warns about every GeoTIFF tag
            cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
        try:
            if "_train_sizes" not in self.__dict__:
                self._train_sizes = training_image_sizes(self.root, self.generated.size)
            return scale_note(self._train_sizes, query, base_dir)
        finally:
            cv2.utils.logging.setLogLevel(level)

    def predict(
        self, model: CostFunction, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer ``{"image", "start", "goal"}``: the learned path and its cost, with the cost map pictures.

        A relative ``image`` is looked up beside ``base_dir`` first, then as given.
        """
        folder = self.format == "folder"
        needed = ("image", "start", "goal") if folder else ("image",)
        check_query(query, needed, "image=IMG.png start=[r,c] goal=[r,c]", self.query_keys, self.name)
        given = [k for k in GEO_QUERY_KEYS if query.get(k) is not None]
        if folder and given:
            raise ValueError(f"{given} need a model trained with task.data.format=geo (GeoTIFF data)")
        name = query["image"]
        if not isinstance(name, (str, Path)) or not str(name):
            raise ValueError(f"image must be the file name of an image, got {name!r}")
        path = query_path(name, base_dir)
        geo = None if folder else read_geo_image(path, self.geo)
        image = read_image(path) if geo is None else geo.image
        if geo is None:
            start, goal = query_int_pair(query["start"], "start"), query_int_pair(query["goal"], "goal")
        else:
            start, goal = query_cell(query, "start", geo), query_cell(query, "goal", geo)
        res = self.plan_image(model, image, start, goal)
        title = (
            f"{Path(str(name)).name} ({image.shape[0]}x{image.shape[1]}): learned path {start} -> {goal}, "
            f"{len(res['path'])} cells, cost {res['cost']:.4g} (learned costs)"
        )
        answer = {"image": str(name), "path": res["path"].tolist(), "cost": float(res["cost"])}
        if "rollout" in res:  # a policy's rollout (learner=bc): reached, loop or step_cap
            answer["rollout"] = res["rollout"]
            title = title.replace("learned path", f"rollout ({res['rollout']})")
        if geo is not None:
            answer.update(write_geo_outputs(query, str(name), geo, res))
        return Prediction(
            answer=answer,
            pictures={
                "costmap": costmap_picture(res["costs"], res["path"], title=title),
                "overlay": overlay(image, res["costs"], plan=res["path"], title=title),
            },
        )
