"""Grasp prediction against the baselines a user tries first (the best fixed cell, the nearest training example's
preshape, a direct regressor from features to the preshape), paired per held-out example.

For each data seed the generated benchmark of the shipped config (conf/task/grasp.yaml: 12 / 3 / 6 objects, two
approach directions each, so 24 / 6 / 12 examples, the Ferrari-Canny expert, rays + contact features) with
``task.data.generated.seed`` the seed, and the documented run ``learch-train experiment=grasp`` (exponentiated
LEARCH, 3-unit MLP ensembles, step 0.3, 30 iterations; ``best.pt`` by ``val/fingertip_loss_cm``). Every test
example is scored with the task's metrics, ``fingertip_loss_cm`` (the headline, Eq. 6.3) and ``force_closure``,
for

* ``learned``: the argmin cell of the learned costs (``best.pt``);
* ``fixed_cell``: the cell of least mean loss over the training examples, for every object (``learch-evaluate``'s
  ``baseline_fixed_cell``);
* ``nearest_neighbour`` and ``regressor``: :mod:`learch_torch.tasks.grasp.baselines` (``baseline_NAME``).

Nothing is chosen on the reported seeds 0-2 (the features were chosen on validation seed 5, the step size on
seeds 100-101, docs/grasp.md); the regressor's penalty is chosen by leave-one-out on each seed's training split.
Simulations are cached in ``--cache`` so a rerun skips them.

    python scripts/repro_grasp_baselines.py            # seeds 0 1 2, docs/results/grasp_baselines.md
    python scripts/repro_grasp_baselines.py --quick    # 3 tiny objects, a 4 x 3 x 2 grid, 2 iterations (the test)
    python scripts/repro_grasp_baselines.py --curve 6 12 24 48 --out outputs/repro_grasp_curve   # learning curve
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.apps.common import load_trained
from learch_torch.core.evaluation import example_costs
from learch_torch.core.example import ExampleSet
from learch_torch.experiments.common import start
from learch_torch.experiments.common_baselines import (
    Study,
    curve_sizes,
    scratch,
    study_parser,
    train_run,
)

TITLE = "Grasp: learned against the best fixed cell, nearest neighbour and a regressor (paired per example)"
LEARNED = ("learned",)
BASELINES = ("fixed_cell", "nearest_neighbour", "regressor")
METRICS = {"fingertip_loss_cm": -1, "force_closure": 1}
SMALL = {  # the grasp CLI tests' tiny task (tests/test_grasp_cli.py): a 4 x 3 x 2 grid, few coarse rays
    "preshapes": {"rolls": 4, "spreads": 3, "standoffs": 2},
    "rays": {"tip_rings": 1, "tip_ring_size": 4, "palm_grid": 2, "palm_cone": 4},
    "data.generated": {"num_train": 3, "num_val": 1, "num_test": 2, "approaches_per_object": 1},
    "": {"voxel": 0.006, "pca_dim": 5, "expert.candidates": 24},
}
QUICK = [
    *(f"task.{group + '.' if group else ''}{k}={v}" for group, kv in SMALL.items() for k, v in kv.items()),
    *("regressor.members=2", "regressor.steps=20", "trainer.iterations=2"),
]


def per_example(task: Any, examples: ExampleSet, costs: Sequence[np.ndarray]) -> dict[str, np.ndarray]:
    """Per example, ``fingertip_loss_cm`` (Eq. 6.3, cm) and ``force_closure`` (epsilon > 0) of the argmin cell of
    its ``costs``, as ``GraspTask.metrics`` scores them."""
    cells = [int(np.argmin(c)) for c in costs]
    loss = [100 * ex.info["tip_loss"][k] for ex, k in zip(examples, cells, strict=True)]
    closure = [float(task.epsilon(ex, k) > 0) for ex, k in zip(examples, cells, strict=True)]
    return {"fingertip_loss_cm": np.array(loss, dtype=np.float64), "force_closure": np.array(closure)}


def run_seed(seed: int, extra: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """Train the documented run on one data seed; per method the per-example test scores."""
    with scratch() as tmp:
        ck = train_run(
            ["experiment=grasp", f"seed={seed}", f"task.data.generated.seed={seed}", *extra], Path(tmp)
        )
        trained = load_trained(str(ck))
    task = trained.task
    test, train = task.examples("test"), task.examples("train")
    costs: dict[str, list[np.ndarray]] = task.baselines(train, test)  # type: ignore[attr-defined]
    with torch.no_grad():
        costs["learned"] = example_costs(test, trained.model.score, trained.model.costs_from_score)
    return {name: per_example(task, test, costs[name]) for name in (*LEARNED, *BASELINES)}


STUDY = Study(TITLE, LEARNED, BASELINES, METRICS, run_seed)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_grasp_baselines.py``."""
    p = study_parser(__doc__, "grasp", [0, 1, 2])
    p.add_argument("--cache", default="outputs/grasp_cache", help="task.cache_dir: simulations kept on disk")
    p.add_argument("--objects", type=int, default=12, help="task.data.generated.num_train (training objects)")
    p.add_argument(
        "--curve",
        type=int,
        nargs="+",
        metavar="OBJECTS",
        help="a learning curve instead: the study at each of these training-object counts (same seeds, hence "
        "the same val and test objects; the training objects of a smaller count are the first of a larger), "
        "written to OUT/curve.png and table.md",
    )
    return p


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line), run every seed, write results.json, table.md and plot.png."""
    a = parser().parse_args(argv)
    cache = [f"task.cache_dir={a.cache}"] if a.cache else []
    seeds, extra = (a.seeds[:1], [*QUICK, *cache]) if a.quick else (a.seeds, cache)
    if a.curve:
        sizes, extra = curve_sizes(a.curve, "task.data.generated.num_train", extra)
        STUDY.curve(start(a), seeds, sizes, extra, quick=bool(a.quick))
    else:
        objects = [] if a.quick else [f"task.data.generated.num_train={a.objects}"]
        STUDY.run(start(a), seeds, [*objects, *extra], quick=bool(a.quick), train_objects=a.objects)
