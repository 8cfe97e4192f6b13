"""Pedestrian next-step prediction against the baselines a user tries first (uniform guess, shortest path, Markov
model of transitions), with paired standard errors per test step.

For each data seed one simulated office (``task.data.source=generated``, conf/task/pedestrian.yaml: 12 x 9 m at
0.15 m, 20 / 20 / 20 tracks split in order of entry, ``task.data.generated.seed`` the seed) and two learned
models, trained exactly as the docs' commands train them and kept as ``checkpoints/best.pt``:

* ``maxent``: ``learch-train experiment=pedestrian_maxent`` (nonlinear MaxEnt through exponentiated LEARCH, the
  task's T = 2 and floor 2, no novelty prior, 30 iterations),
* ``iohc``: ``learch-train experiment=pedestrian_iohc`` (linear IOHC, Algorithm 15, 60 iterations),

scored per test step against the baselines of :mod:`learch_torch.tasks.pedestrian.baselines` (``random``,
``shortest_path``, ``markov``: fitted on the training tracks, the Markov smoothing on the validation tracks;
``learch-evaluate`` reports the same as ``baseline_NAME``, with the sampled coverage) and ``uniform_cost``, the
MaxEnt policy of equal cell costs (the untrained model, ``baseline_uniform`` of ``learch-evaluate``). Nothing is chosen on the reported seeds 0-2: every setting is the
shipped default (T, the floor and the IOHC step were chosen on the validation tracks of seeds 4-5,
docs/pedestrian.md).

Per metric (``nll_per_step``: -log p of the person's move, the headline; ``next_step_accuracy``: the most likely
move is the person's, the first of a tie as the task scores it) the table gives each method's mean over the test
steps of all seeds pooled, and the paired difference learned - baseline per step: its mean, its standard error
over the pooled steps, the per-seed mean differences (mean and worst seed). Steps of one track are not
independent, so the standard errors are optimistic; the per-seed columns show the spread between offices.

    python scripts/repro_pedestrian_baselines.py            # seeds 0 1 2, docs/results/pedestrian_baselines.md
    python scripts/repro_pedestrian_baselines.py --quick    # 6 / 3 / 4 tracks, 2 iterations (the test)
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from learch_torch.apps.common import TaskFittedModel, TrainedModel, load_model
from learch_torch.core.evaluation import example_costs
from learch_torch.experiments.common import start
from learch_torch.experiments.common_baselines import Study, scratch, study_parser, train_run
from learch_torch.iohc.grid import track_histories
from learch_torch.iohc.optimize import GibbsModel
from learch_torch.iohc.rollout import GridPolicy
from learch_torch.tasks.pedestrian import PedestrianTask
from learch_torch.tasks.pedestrian.baselines import Steps, baseline_policies

TITLE = "Pedestrian: learned against the baselines (paired per test step)"
LEARNED = ("maxent", "iohc")
BASELINES = ("random", "uniform_cost", "shortest_path", "markov")
METRICS = {"nll_per_step": -1, "next_step_accuracy": 1}
RUNS = {  # learned model -> the learch-train overrides of its documented command
    "maxent": ["experiment=pedestrian_maxent"],
    "iohc": ["experiment=pedestrian_iohc"],
}
QUICK = [
    "task.data.generated.num_train=6",
    "task.data.generated.num_val=3",
    "task.data.generated.num_test=4",
    "task.samples=10",
    "regressor.members=2",
    "regressor.steps=20",
    "trainer.iterations=2",
]


def step_scores(policies: Sequence[GridPolicy], tracks: Sequence[np.ndarray]) -> dict[str, np.ndarray]:
    """Per demonstrated step of the (K_i, 2) ``tracks`` (track after track), ``nll_per_step`` (-log p of the
    move under its track's policy) and ``next_step_accuracy`` (1 where the most likely move, the first of a tie,
    is the person's), as :func:`~learch_torch.iohc.rollout.track_metrics` counts them."""
    nll, correct = [], []
    for pol, cells in zip(policies, tracks, strict=True):
        logp = pol.log_probs(track_histories(np.asarray(cells), max(pol.lags)))  # (K - 1, 8)
        chosen = Steps.of([cells]).chosen
        nll.append(-logp[np.arange(len(chosen)), chosen])
        correct.append((np.argmax(logp, axis=1) == chosen).astype(np.float64))
    return {"nll_per_step": np.concatenate(nll), "next_step_accuracy": np.concatenate(correct)}


def maxent_policies(
    trained: TrainedModel, uniform: bool = False
) -> tuple[list[GridPolicy], list[np.ndarray]]:
    """The MaxEnt policy of the learned costs (``uniform``: of costs 1, the untrained model, evaluate's
    ``baseline_uniform``) for every test track, and the tracks' cells."""
    task = trained.task
    assert isinstance(task, PedestrianTask)
    test = task.examples("test")
    with torch.no_grad():
        costs = example_costs(test, trained.model.score, trained.model.costs_from_score)
    if uniform:
        costs = [np.ones_like(c) for c in costs]
    pols = [
        task.maxent_policy(ex.planner.grid_costs(c), ex.info["goal"])  # type: ignore[attr-defined]
        for ex, c in zip(test, costs, strict=True)
    ]
    return pols, [ex.info["cells"] for ex in test]


def run_seed(seed: int, extra: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """Train both learned models on one data seed; per method the per-step test scores."""
    data = ["task.data.source=generated", f"task.data.generated.seed={seed}", f"seed={seed}"]
    with scratch() as tmp:
        loaded = {
            name: load_model(str(train_run([*args, *data, *extra], Path(tmp) / name)))
            for name, args in RUNS.items()
        }
    maxent, iohc = loaded["maxent"], loaded["iohc"]
    assert isinstance(maxent, TrainedModel) and isinstance(iohc, TaskFittedModel)
    assert isinstance(iohc.task, PedestrianTask) and isinstance(iohc.model, GibbsModel)
    pols, cells = maxent_policies(maxent)
    out = {"maxent": step_scores(pols, cells)}
    out["uniform_cost"] = step_scores(*maxent_policies(maxent, uniform=True))
    out["iohc"] = step_scores(*iohc.task.fitted_policies(iohc.model, "test"))
    task = iohc.task
    rules = baseline_policies(task.records("train"), task.records("val"), task.records("test"), task.lags)
    for name, p in rules.items():
        out[name] = step_scores(p, cells)
    return {k: out[k] for k in (*LEARNED, *BASELINES)}


STUDY = Study(TITLE, LEARNED, BASELINES, METRICS, run_seed)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_pedestrian_baselines.py``."""
    return study_parser(__doc__, "pedestrian", [0, 1, 2])


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line), run every seed, write results.json, table.md and plot.png."""
    a = parser().parse_args(argv)
    seeds, extra = (a.seeds[:1], QUICK) if a.quick else (a.seeds, [])
    STUDY.run(start(a), seeds, extra, quick=bool(a.quick))
