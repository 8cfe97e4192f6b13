"""The LADAR study of thesis 7.4.2 / Fig. 7.2: the subgradient method and the approximate Newton step against
the relaxed problem's QP on a training subset small enough for the QP (objective per iteration), then both
trained on the whole training scenes and scored by per-point accuracy on held-out scenes
(``scripts/repro_ladar.py`` writes docs/results/ladar.md from it)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from learch_torch.core.step_sizes import StepSize
from learch_torch.structured.amn import AMNGraph, make_graph
from learch_torch.structured.amn_fit import AMNFitSettings, amn_fit_steps
from learch_torch.structured.amn_qp import relaxed_qp
from learch_torch.tasks.ladar.features import knn_edges
from learch_torch.tasks.ladar.scene import CLASSES
from learch_torch.tasks.ladar.task import LadarModel, LadarTask, cloud_picture

# chosen on the tiny two-label problems of tests/test_structured_amn.py (data seeds 100-102, 200-202)
SETTINGS = {
    "subgradient": AMNFitSettings("subgradient", StepSize("sqrt", 0.5)),
    "newton": AMNFitSettings("newton", StepSize("sqrt", 0.3), eps=0.1),
}


def random_subgraph(g: AMNGraph, points: np.ndarray, nodes: int, neighbours: int, seed: int) -> AMNGraph:
    """A uniform random subset of ``nodes`` of the graph's points, with their own k-nearest-neighbour edges
    (a sparser cloud of the same scene, every class in it)."""
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.choice(len(points), min(nodes, len(points)), replace=False))
    edges = knn_edges(points[keep], neighbours)
    return make_graph(g.x[keep], edges, g.y[keep], None, g.x.dtype)


@dataclass
class SeedRun:
    """One data seed of the study.

    Attributes:
        seed: the scenes' seed.
        qp_value, qp_seconds: the relaxed QP's optimum on the subset and its solve time.
        subset_nodes, subset_edges: the subset's size.
        objective: method -> (T + 1,) c(w_t) on the subset (alpha-expansion max).
        accuracy: method -> per-point test accuracy after the full-scene fit (every point; ground by height).
        amn_accuracy: method -> the same over the points above the ground threshold.
        fit_seconds: method -> seconds of the full-scene fit.
        points: training points (all scenes), test points.
        picture: (H, W, 3) the first test scene labelled by the Newton step's model (Fig. 7.2, left).
    """

    seed: int
    qp_value: float
    qp_seconds: float
    subset_nodes: int
    subset_edges: int
    objective: dict[str, np.ndarray] = field(default_factory=dict)
    accuracy: dict[str, float] = field(default_factory=dict)
    amn_accuracy: dict[str, float] = field(default_factory=dict)
    fit_seconds: dict[str, float] = field(default_factory=dict)
    points: tuple[int, int] = (0, 0)
    picture: np.ndarray | None = None

    def first_below(self, method: str, rel: float = 0.0) -> int | None:
        """The first iteration whose objective is at or below (1 + rel) times the QP's (None: never within the
        run)."""
        hit = np.nonzero(self.objective[method] <= (1.0 + rel) * self.qp_value)[0]
        return int(hit[0]) if len(hit) else None


def run_seed(
    seed: int,
    points: int,
    train_scenes: int,
    test_scenes: int,
    subset: int,
    qp_iterations: int,
    iterations: int,
) -> SeedRun:
    """The study on the scenes of one data seed (see the module docstring)."""
    task = LadarTask(
        data={"generated": {"seed": seed, "points": points}},
        train_scenes=train_scenes,
        val_scenes=0,
        test_scenes=test_scenes,
    )
    train = task.graphs("train")
    scene = task.split_scenes("train")[0]
    small = random_subgraph(train[0], scene.points[scene.above], subset, task.neighbours, seed)
    lam = SETTINGS["newton"].lam(1)
    tic = time.perf_counter()
    _, qp_value = relaxed_qp([small], len(CLASSES), lam)
    out = SeedRun(seed, qp_value, time.perf_counter() - tic, small.nodes, int(small.edges.shape[0]))
    test_scenes_ = task.split_scenes("test")
    out.points = (
        sum(len(s.points) for s in task.split_scenes("train")),
        sum(len(s.points) for s in test_scenes_),
    )
    for name, settings in SETTINGS.items():
        steps = amn_fit_steps([small], len(CLASSES), _with_l2(settings, lam), qp_iterations)
        out.objective[name] = np.array([s.objective for s in steps])
        tic = time.perf_counter()
        last = None
        for step in amn_fit_steps(train, len(CLASSES), settings, iterations):
            last = step
        out.fit_seconds[name] = time.perf_counter() - tic
        assert last is not None
        metrics = task.evaluate_fitted(LadarModel(last.model, task.whitener), "test")
        out.accuracy[name], out.amn_accuracy[name] = metrics["accuracy"], metrics["amn_accuracy"]
        if name == "newton" and test_scenes_:
            first = test_scenes_[0]
            labels = np.zeros(len(first.points), np.int64)
            labels[first.above] = last.model.predict(task.graph(first, task.whitener)).numpy()
            out.picture = cloud_picture(first.points, labels)
    return out


def _with_l2(settings: AMNFitSettings, lam: float) -> AMNFitSettings:
    return AMNFitSettings(settings.method, settings.step_size, lam, settings.eps)


def study(
    seeds: list[int],
    points: int = 20000,
    train_scenes: int = 2,
    test_scenes: int = 2,
    subset: int = 300,
    qp_iterations: int = 200,
    iterations: int = 60,
) -> list[SeedRun]:
    """:func:`run_seed` for every data seed (one thread: the graph cuts are serial)."""
    torch.set_num_threads(1)
    return [run_seed(s, points, train_scenes, test_scenes, subset, qp_iterations, iterations) for s in seeds]
