"""Arm motion (LEARCH through CHOMP) against the planner a user runs without demonstrations, paired per test
problem.

For each data seed the task's documented default run, ``learch-train task=arm`` (conf/task/arm.yaml: 3 / 2 / 3
generated household scenes, 5 demonstrated motions each, the hidden preference ``above``; exponentiated LEARCH
with step 0.25 and no novelty prior, ``best.pt`` by ``val/path_distance_cm``) for ``--iterations`` iterations
(15 by default, as the held-out table of docs/results/arm.md; the documented run's 30 take twice as long), with
the data seed ``task.data.generated.seed`` and the regressor seed set to the seed. Its held-out test problems are planned with

* ``learned``: CHOMP with the learned workspace cost (``best.pt``);
* ``default_planner``: CHOMP with no workspace cost (:mod:`learch_torch.tasks.arm.baselines`;
  ``learch-evaluate``'s ``baseline_default_planner``);
* ``uniform``: CHOMP with the initial model, 1 per metre of body-point motion (``baseline_uniform``).

Per problem: the mean body-point distance to the demonstration (cm, the headline), the hidden preference's cost
of the plan over the demonstration's (``preference_ratio``) and the dense check's verdict (``success``). Nothing
is chosen here: the step size was chosen on validation seeds 1-3 (docs/arm.md); the reported seeds 10, 11, 12
are disjoint from them.

    python scripts/repro_arm_baselines.py            # seeds 10 11 12, docs/results/arm_baselines.md
    python scripts/repro_arm_baselines.py --quick    # 1 scene per split, 2 iterations (the test)
    python scripts/repro_arm_baselines.py --curve 1 3 6 --out outputs/repro_arm_curve   # learning curve
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import cast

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
from learch_torch.planning.elements import ElementPlan
from learch_torch.tasks.arm import ArmTask, ChompElementPlanner

TITLE = "Arm: learned workspace cost against the default planner (paired per test problem)"
LEARNED = ("learned",)
BASELINES = ("default_planner", "uniform")
METRICS = {"path_distance_cm": -1, "preference_ratio": -1, "success": 1}
QUICK = [
    "task.data.generated.num_train=1",
    "task.data.generated.num_val=1",
    "task.data.generated.num_test=1",
    "task.data.generated.problems_per_scene=2",
    "task.chomp.iterations=20",
    "task.chomp.max_iterations=40",
    "trainer.iterations=2",
]


def problem_scores(task: ArmTask, test: ExampleSet, plans: list[ElementPlan]) -> dict[str, np.ndarray]:
    """Per test problem: body-path distance to the demonstration (cm), the hidden preference's cost of the plan
    over the demonstration's, and the dense check's success (0/1); the task's metrics, not averaged."""
    dist = [100 * task.path_distance(ex, p.path) for ex, p in zip(test, plans, strict=True)]
    ratio = []
    for ex, p in zip(test, plans, strict=True):
        hp, hd = task.preference_cost(ex, p.visitation), task.preference_cost(ex, ex.demo)
        ratio.append(np.nan if hp is None or hd is None else hp / max(hd, 1e-12))
    ok = [float(bool(getattr(p, "success", True))) for p in plans]
    return {"path_distance_cm": np.array(dist), "preference_ratio": np.array(ratio), "success": np.array(ok)}


def run_seed(seed: int, extra: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """Train the default run on one data seed; per planner the per-problem test scores."""
    args = ["task=arm", f"seed={seed}", f"task.data.generated.seed={seed}", *extra]
    with scratch() as tmp:
        trained = load_trained(str(train_run(args, Path(tmp) / "arm")))
    task = trained.task
    assert isinstance(task, ArmTask)
    test = task.examples("test")
    planners = [cast(ChompElementPlanner, ex.planner) for ex in test]
    with torch.no_grad():
        learned = example_costs(test, trained.model.score, trained.model.costs_from_score)
    costs = {
        "learned": learned,
        "default_planner": task.baselines(test, test)["default_planner"],
        "uniform": [np.ones(ex.num_elements) for ex in test],
    }
    return {
        name: problem_scores(task, test, ChompElementPlanner.plan_batch(planners, c))
        for name, c in costs.items()
    }


STUDY = Study(TITLE, LEARNED, BASELINES, METRICS, run_seed)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_arm_baselines.py``."""
    p = study_parser(__doc__, "arm", [10, 11, 12], 15)
    p.add_argument(
        "--curve",
        type=int,
        nargs="+",
        metavar="SCENES",
        help="a learning curve instead: the study at each of these training-scene counts "
        "(task.data.generated.num_train; same seeds, hence the same val and test scenes), written to "
        "OUT/curve.png and table.md",
    )
    return p


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line), run every seed, write results.json, table.md and plot.png."""
    a = parser().parse_args(argv)
    seeds, extra = (a.seeds[:1], QUICK) if a.quick else (a.seeds, [f"trainer.iterations={a.iterations}"])
    iterations = 2 if a.quick else a.iterations
    if a.curve:
        sizes, extra = curve_sizes(a.curve, "task.data.generated.num_train", extra)
        STUDY.curve(start(a), seeds, sizes, extra, quick=bool(a.quick), iterations=iterations)
    else:
        STUDY.run(start(a), seeds, extra, quick=bool(a.quick), iterations=iterations)
