"""LADAR point-cloud classification as MMSC on associative Markov networks (thesis 7.4.2).

Every point of a scan is labelled ground, building, tree or shrub. As in the thesis, ground is split off by a
height threshold (``ground_threshold`` metres above the estimated ground) and the other points are labelled by
an AMN over their k-nearest-neighbour graph (K = 4: ground stays a label, for ground points the threshold
leaves above it) with whitened per-point features
(:mod:`~learch_torch.tasks.ladar.features`), one constant edge feature per class, and alpha-expansion inference.
The task fits its own model (:class:`~learch_torch.core.task.SelfFitting`) by the subgradient method or the
approximate Newton step (:mod:`~learch_torch.structured.amn_fit`), one iteration per fit-loop step.

Scenes are generated (:mod:`~learch_torch.tasks.ladar.scene`) or read from ``task.data.root``:
``ROOT/{train,val,test}/*.npz|*.npy|*.ply`` point clouds with per-point classes
(:mod:`~learch_torch.tasks.ladar.data`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.splits import check_split
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.task import FitReport, FitRun, FittedModel, Prediction
from learch_torch.structured.amn import AMNGraph, AMNModel, amn_objective, make_graph
from learch_torch.structured.amn_fit import AMNFitSettings, amn_fit_steps
from learch_torch.tasks.base import FitsOnlyItself, check_query, query_path
from learch_torch.tasks.data_config import check_trainer_defaults, parse_data_config, parse_fields
from learch_torch.tasks.ladar.data import read_points, scene_files, write_points
from learch_torch.tasks.ladar.features import Whitener, knn_edges, point_features
from learch_torch.tasks.ladar.scene import CLASSES, GeneratedScene, generate_scene


@dataclass(frozen=True)
class LadarFit:
    """``task.fit``: how the AMN is fitted (:class:`~learch_torch.structured.amn_fit.AMNFitSettings`)."""

    method: str = "subgradient"
    schedule: str = "sqrt"
    alpha0: float = 0.5
    l2: float | None = None
    eps: float = 0.1

    def __post_init__(self) -> None:
        self.settings  # noqa: B018 - checked when built

    @property
    def settings(self) -> AMNFitSettings:
        """The fit's settings (one-line ``ValueError`` naming ``task.fit.KEY`` on a bad value)."""
        try:
            return AMNFitSettings(self.method, StepSize(self.schedule, self.alpha0), self.l2, self.eps)
        except ValueError as exc:
            raise ValueError(f"task.fit.{str(exc).replace('step_size.', '')}") from None


@dataclass
class LadarModel:
    """The fitted AMN with the feature whitener it was trained on (so a checkpoint labels new clouds)."""

    amn: AMNModel
    whitener: Whitener

    def state_dict(self) -> dict[str, Any]:
        """AMN weights and whitener as tensors (a ``weights_only`` checkpoint)."""
        return {
            **self.amn.state_dict(),
            "mean": torch.as_tensor(self.whitener.mean),
            "transform": torch.as_tensor(self.whitener.transform),
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> LadarModel:
        """The model saved by :meth:`state_dict` (``ValueError`` on a state of another shape)."""
        for key in ("W", "b", "V", "mean", "transform"):
            if key not in state:
                raise ValueError(f"not a LADAR model: the state has no {key!r}")
        amn = AMNModel.from_state_dict(state)
        mean, tr = (torch.as_tensor(state[k]).double().numpy() for k in ("mean", "transform"))
        if mean.shape != (amn.W.shape[1],) or tr.shape != (len(mean), len(mean)):
            raise ValueError(
                f"not a LADAR model: whitener {mean.shape}, {tr.shape} for {amn.W.shape[1]} features"
            )
        return cls(amn, Whitener(mean, tr))


@dataclass
class Scene:
    """One point cloud: (n, 3) points, (n,) classes (-1 unknown), raw (n, d) features, (n,) non-ground mask."""

    points: np.ndarray
    labels: np.ndarray
    features: np.ndarray
    above: np.ndarray


class LadarDataFormat:
    """``task.data.root`` holds ``train/``, ``val/`` and ``test/`` folders of point clouds with classes."""

    def read_split(self, root: str | Path, split: str) -> list[Any]:
        check_split(split)
        return [read_points(f) for f in scene_files(root, split)]

    def write_split(self, root: str | Path, split: str, records: Sequence[Any]) -> Path:
        for i, (points, labels) in enumerate(records):
            write_points(Path(root) / split / f"scene_{i:04d}.npz", points, labels)
        return Path(root) / split


def scene_from_points(points: np.ndarray, labels: np.ndarray | None, threshold: float) -> Scene:
    """A :class:`Scene` of raw features; ``above`` marks the points more than ``threshold`` above the ground."""
    feats = point_features(points)
    lab = np.full(len(points), -1, np.int64) if labels is None else labels
    return Scene(points, lab, feats, feats[:, 0] > threshold)


class LadarTask(FitsOnlyItself):
    """LADAR scans of outdoor scenes, every point labelled ground / building / tree / shrub.

    Args:
        data: ``root`` (a folder of ``train/ val/ test/`` point clouds; null: generate) and ``generated``
            (:class:`~learch_torch.tasks.ladar.scene.GeneratedScene` fields).
        train_scenes, val_scenes, test_scenes: generated scenes per split (scene indices follow in that order).
        neighbours: k of the k-nearest-neighbour AMN edges.
        ground_threshold: points at most this high above the estimated ground are ground (metres).
        fit: :class:`LadarFit` fields.
        device: unused (graph cuts run on the CPU); kept for the config's shape.
        trainer_defaults: trainer options the task sets (``monitor: val/accuracy``).
    """

    Generated = GeneratedScene
    name = "ladar"
    own_model = "its own AMN"
    headline_metrics = ("accuracy", "amn_accuracy")
    query_keys = ("points",)
    query_help = {"points": "a point cloud, .npy (n, 3) or .ply (x y z) or .npz (points); see docs/ladar.md"}
    data_format = LadarDataFormat()

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        train_scenes: int = 2,
        val_scenes: int = 1,
        test_scenes: int = 2,
        neighbours: int = 4,
        ground_threshold: float = 0.25,
        fit: dict[str, Any] | None = None,
        device: str = "cpu",
        trainer_defaults: dict[str, Any] | None = None,
    ) -> None:
        self.root, self.generated = parse_data_config(data, GeneratedScene)
        counts = {"train": train_scenes, "val": val_scenes, "test": test_scenes}
        for key, v in counts.items():
            low = 1 if key == "train" else 0
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"task.{key}_scenes must be an integer >= {low}, got {v!r}")
        self.scenes = counts
        if isinstance(neighbours, bool) or not isinstance(neighbours, int) or neighbours < 1:
            raise ValueError(f"task.neighbours must be an integer >= 1, got {neighbours!r}")
        self.neighbours = neighbours
        self.ground_threshold = float(ground_threshold)
        self.fit = parse_fields(LadarFit, fit, "task.fit")
        self.device = device
        self.trainer_defaults = check_trainer_defaults(trainer_defaults)
        self._scenes: dict[str, list[Scene]] = {}
        self._whitener: Whitener | None = None

    # ------------------------------------------------------------------ data
    def split_scenes(self, split: str) -> list[Scene]:
        """The scenes of ``split`` (read from ``data.root`` or generated), with raw features."""
        check_split(split)
        if split not in self._scenes:
            if self.root:
                if not Path(self.root).is_dir():
                    raise FileNotFoundError(
                        f"task.data.root {self.root} is not a folder of train/ val/ test/ clouds"
                    )
                clouds = self.data_format.read_split(self.root, split)
                if split == "train" and not clouds:
                    raise FileNotFoundError(
                        f"{Path(self.root) / 'train'} has no .npz, .npy or .ply point clouds"
                    )
            else:
                first = {
                    "train": 0,
                    "val": self.scenes["train"],
                    "test": self.scenes["train"] + self.scenes["val"],
                }
                clouds = [generate_scene(self.generated, first[split] + i) for i in range(self.scenes[split])]
            self._scenes[split] = [scene_from_points(p, y, self.ground_threshold) for p, y in clouds]
        return self._scenes[split]

    @property
    def whitener(self) -> Whitener:
        """The whitener of the training scenes' non-ground features."""
        if self._whitener is None:
            self._whitener = Whitener.fit(
                np.concatenate([s.features[s.above] for s in self.split_scenes("train")])
            )
        return self._whitener

    def graph(self, scene: Scene, whitener: Whitener) -> AMNGraph:
        """The AMN of a scene's points above the ground threshold: whitened features, kNN edges, classes."""
        pts = scene.points[scene.above]
        edges = knn_edges(pts, self.neighbours) if len(pts) > self.neighbours else np.zeros((0, 2), np.int64)
        return make_graph(whitener(scene.features[scene.above]), edges, scene.labels[scene.above])

    def graphs(self, split: str, whitener: Whitener | None = None) -> list[AMNGraph]:
        """The AMN graphs of ``split`` (whitened with the training whitener by default)."""
        w = whitener or self.whitener
        return [self.graph(s, w) for s in self.split_scenes(split)]

    def describe(self, split: str) -> str:
        sc = self.split_scenes(split)
        n, m = sum(len(s.points) for s in sc), sum(int(s.above.sum()) for s in sc)
        return f"{split}: {len(sc)} scenes, {n} points ({m} above the ground threshold)"

    # ------------------------------------------------------------------ SelfFitting
    def fit_steps(self, run: FitRun) -> Iterator[FitReport]:
        """The method of ``task.fit`` on the train scenes' AMNs, one iteration per step; every report has
        ``train/objective`` (c(w), Eq. 7.4, alpha-expansion max), ``train/`` and ``val/`` accuracy (every point)
        and ``amn_accuracy`` (the points above the ground threshold), and ``val/objective``."""
        train, val = self.graphs("train"), self.graphs("val")
        settings = self.fit.settings
        lam = settings.lam(len(train))
        resume = run.resume
        start = resume.model.amn if resume is not None and isinstance(resume.model, LadarModel) else None
        hessian = None if resume is None else resume.state.get("hessian")
        steps = amn_fit_steps(
            train,
            len(CLASSES),
            settings,
            run.iterations,
            start,
            0 if resume is None else resume.iteration,
            hessian,
        )
        for step in steps:
            model = LadarModel(step.model, self.whitener)
            row = {"train/objective": step.objective, "time/iteration": step.seconds}
            row.update({f"train/{k}": v for k, v in self._accuracy(model, "train", train).items()})
            if val:
                row.update({f"val/{k}": v for k, v in self._accuracy(model, "val", val).items()})
                row["val/objective"] = amn_objective(step.model, val, lam)
            state: dict[str, Any] = {"lambda": lam}
            if step.hessian is not None:
                state["hessian"] = step.hessian
            yield FitReport(step.t, row, model, state)

    def _accuracy(self, model: LadarModel, split: str, graphs: Sequence[AMNGraph]) -> dict[str, float]:
        """Per-point accuracy over every point (ground below the threshold) and over the AMN's points."""
        right_amn = total_amn = right_ground = total = 0
        for scene, g in zip(self.split_scenes(split), graphs, strict=True):
            pred = model.amn.predict(g).numpy()
            right_amn += int((pred == scene.labels[scene.above]).sum())
            total_amn += len(pred)
            right_ground += int((scene.labels[~scene.above] == 0).sum())
            total += len(scene.points)
        return {
            "accuracy": (right_amn + right_ground) / max(total, 1),
            "amn_accuracy": right_amn / max(total_amn, 1),
        }

    def fitted_from_state(self, state: dict[str, Any]) -> LadarModel:
        model = LadarModel.from_state_dict(state)
        if model.amn.labels != len(CLASSES) or model.amn.W.shape[1] != 18:
            raise ValueError(
                f"the saved model has {model.amn.labels} labels of {model.amn.W.shape[1]} features; "
                f"task=ladar has {len(CLASSES)} of 18"
            )
        return model

    def evaluate_fitted(self, model: FittedModel, split: str) -> dict[str, Any]:
        """``accuracy`` (every point) and ``amn_accuracy`` (above the ground threshold) on ``split``."""
        assert isinstance(model, LadarModel)
        graphs = self.graphs(split, model.whitener)
        sc = self.split_scenes(split)
        return {
            "scenes": len(sc),
            "points": sum(len(s.points) for s in sc),
            **self._accuracy(model, split, graphs),
        }

    def predict_fitted(
        self, model: FittedModel, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Label every point of ``{"points": FILE}`` (.npy, .ply or .npz); the answer has the class counts and
        the labelled cloud is written beside the prediction as a picture (a top-down view coloured by class)."""
        assert isinstance(model, LadarModel)
        check_query(query, self.query_keys, "points=CLOUD.npy", self.query_keys, self.name)
        path = query_path(str(query["points"]), base_dir)
        points, labels = read_points(path)
        scene = scene_from_points(points, labels, self.ground_threshold)
        pred = np.zeros(len(points), np.int64)
        pred[scene.above] = model.amn.predict(self.graph(scene, model.whitener)).numpy()
        answer: dict[str, Any] = {
            "points": str(path),
            "count": len(points),
            "classes": {c: int((pred == i).sum()) for i, c in enumerate(CLASSES)},
            "labels": pred.tolist(),
        }
        if labels is not None:
            answer["accuracy"] = float((pred == labels).mean())
        return Prediction(answer, {"labels": cloud_picture(points, pred)})


COLOURS = np.array(
    [[150, 150, 150], [220, 40, 40], [40, 170, 40], [40, 80, 220]], np.uint8
)  # ground, building, tree, shrub


def cloud_picture(points: np.ndarray, labels: np.ndarray, size: int = 512) -> np.ndarray:
    """(size, size, 3) uint8 RGB top-down view of a labelled cloud (grey ground, red building, green tree, blue
    shrub; the highest point of a pixel wins)."""
    lo, hi = points[:, :2].min(0), points[:, :2].max(0)
    scale = (size - 1) / max(float((hi - lo).max()), 1e-9)
    ij = ((points[:, :2] - lo) * scale).astype(np.int64)
    order = np.argsort(points[:, 2])  # later (higher) points overwrite
    pic = np.full((size, size, 3), 255, np.uint8)
    pic[size - 1 - ij[order, 1], ij[order, 0]] = COLOURS[np.clip(labels[order], 0, 3)]
    return pic
