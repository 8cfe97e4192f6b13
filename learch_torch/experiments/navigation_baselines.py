"""Navigation against the baselines a user tries first (the straight line, uniform costs), paired per held-out
demonstration.

For each data seed the documented default run, ``learch-train`` (conf/task/navigation.yaml: generated 128 x 128
maps with the road expert, 3 demonstrations per map; exponentiated LEARCH with the 8 x 15-unit MLP ensemble and
the novelty prior; ``best.pt`` by the validation objective), with ``task.data.generated.seed`` and the regressor
seed set to the seed and, to keep the study to minutes on 2 cores, ``--train-maps`` training maps (16; the
default 32) and ``--iterations`` iterations (15; the default 30). Every test demonstration is planned with

* ``learned``: A* on the learned costs (``best.pt``);
* ``straight_line``: the straight segment from start to goal (:mod:`learch_torch.tasks.navigation.baselines`;
  ``learch-evaluate``'s ``baseline_straight_line``);
* ``uniform``: A* on uniform costs, the initial model of the exponentiated learners (``baseline_uniform``);

and scored with the task's metrics: ``cost_ratio`` (hidden cost of the plan over the expert's, the headline) and
``path_match`` (share of the plan within 3 cells of the demonstration). Nothing is chosen here: the task's loss
scale was chosen on data seeds 1-3 and the novelty prior on seeds 3-4 (docs/navigation.md); the reported seeds
10, 11, 12 are disjoint from them. Other learners on the same benchmark: docs/results/learners.md.

    python scripts/repro_navigation_baselines.py            # seeds 10 11 12, docs/results/navigation_baselines.md
    python scripts/repro_navigation_baselines.py --quick    # 2 small maps, 2 iterations (the test)
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.apps.common import load_trained
from learch_torch.core.evaluation import example_costs, plan_examples
from learch_torch.core.example import ExampleSet
from learch_torch.experiments.common import start
from learch_torch.experiments.common_baselines import Study, scratch, study_parser, train_run

TITLE = "Navigation: learned against the straight line and uniform costs (paired per demonstration)"
LEARNED = ("learned",)
BASELINES = ("straight_line", "uniform")
METRICS = {"cost_ratio": -1, "path_match": 1}
QUICK = [
    "task.data.generated.num_train=2",
    "task.data.generated.num_val=1",
    "task.data.generated.num_test=2",
    "task.data.generated.size=48",
    "regressor.members=2",
    "regressor.steps=40",
]


def example_scores(task: Any, examples: ExampleSet, costs: Sequence[np.ndarray]) -> dict[str, np.ndarray]:
    """Per example, the task's metrics of its plan under ``costs`` (``task.metrics`` of that example alone)."""
    plans = plan_examples(examples, costs)
    rows = [task.metrics([ex], [c], [p]) for ex, c, p in zip(examples, costs, plans, strict=True)]
    return {m: np.array([r[m] for r in rows]) for m in METRICS}


def run_seed(seed: int, extra: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """Train the default run on one data seed; per planner the per-demonstration test scores."""
    args = ["task=navigation", f"seed={seed}", f"task.data.generated.seed={seed}", *extra]
    with scratch() as tmp:
        trained = load_trained(str(train_run(args, Path(tmp) / "navigation")))
    task, test = trained.task, trained.task.examples("test")
    with torch.no_grad():
        learned = example_costs(test, trained.model.score, trained.model.costs_from_score)
    costs = {
        "learned": learned,
        "straight_line": task.baselines(test, test)["straight_line"],  # type: ignore[attr-defined]
        "uniform": [np.ones(ex.num_elements) for ex in test],
    }
    return {name: example_scores(task, test, c) for name, c in costs.items()}


STUDY = Study(TITLE, LEARNED, BASELINES, METRICS, run_seed)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_navigation_baselines.py``."""
    p = study_parser(__doc__, "navigation", [10, 11, 12], 15)
    p.add_argument("--train-maps", type=int, default=16, help="task.data.generated.num_train")
    return p


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line), run every seed, write results.json, table.md and plot.png."""
    a = parser().parse_args(argv)
    iterations, maps = (2, 2) if a.quick else (a.iterations, a.train_maps)
    extra = [
        *(QUICK if a.quick else [f"task.data.generated.num_train={maps}"]),
        f"trainer.iterations={iterations}",
    ]
    seeds = a.seeds[:1] if a.quick else a.seeds
    STUDY.run(start(a), seeds, extra, quick=bool(a.quick), iterations=iterations, train_maps=maps)
