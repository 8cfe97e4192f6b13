"""Taxi turn prediction against the baselines a user tries first, with paired standard errors per test turn.

For each data seed the generated taxi data of the shipped config (conf/task/taxi.yaml: a 9 x 9 grid city,
250 / 100 / 250 trips) and two learned models, trained exactly as the docs' commands train them and kept as
``checkpoints/best.pt`` (the iterate of the lowest validation NLL):

* ``maxent``: ``learch-train task=taxi learner.objective_kind=nll`` (MaxEnt through exponentiated LEARCH, 30
  iterations, the task's default: no novelty prior),
* ``iohc``: ``learch-train experiment=taxi_iohc`` (IOHC on the full features, 50 iterations),

scored per test turn against the baselines of :mod:`learch_torch.tasks.taxi.baselines` (fitted on the training
trips, the Markov smoothing on the validation trips; ``learch-evaluate`` reports the same as ``baseline_NAME``)
and ``uniform_cost``, the MaxEnt policy of equal segment costs (the untrained model, ``baseline_uniform`` of
``learch-evaluate``). Nothing is chosen on the reported seeds 0-2: every setting is the shipped default (the
novelty prior's removal was chosen on validation seeds 3-4, docs/taxi.md).

Per metric (``turn_accuracy``, ``turn_log_prob``) the table gives each method's mean over the test turns of all
seeds pooled, and the paired difference learned - baseline per turn: its mean, its standard error over the pooled
turns, the per-seed mean differences (mean and worst seed).

    python scripts/repro_taxi_baselines.py            # seeds 0 1 2, docs/results/taxi_baselines.md
    python scripts/repro_taxi_baselines.py --quick    # a 4 x 4 city, 2 iterations (the test)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from learch_torch.apps.common import TaskFittedModel, TrainedModel, load_model
from learch_torch.experiments.common import start
from learch_torch.experiments.common_baselines import Study, scratch, study_parser, train_run
from learch_torch.iohc.graph_models import GibbsModel, GraphDemos, log_probs
from learch_torch.tasks.taxi import TaxiTask
from learch_torch.tasks.taxi.baselines import baseline_log_probs, decision_scores

TITLE = "Taxi: learned against the baselines (paired per test turn)"
LEARNED = ("maxent", "iohc")
BASELINES = ("random", "uniform_cost", "shortest_path", "markov")
METRICS = {"turn_accuracy": 1, "turn_log_prob": 1}  # higher is better for both
RUNS = {  # learned model -> the learch-train overrides of its documented command
    "maxent": ["task=taxi", "learner.objective_kind=nll"],
    "iohc": ["experiment=taxi_iohc"],
}
QUICK = [
    "task.data.generated.rows=4",
    "task.data.generated.cols=4",
    "task.data.generated.num_train=10",
    "task.data.generated.num_val=5",
    "task.data.generated.num_test=5",
    "trainer.iterations=2",
]


def maxent_log_probs(task: TaxiTask, costs: np.ndarray, split: str) -> tuple[np.ndarray, np.ndarray]:
    """(N, A) MaxEnt turn log-probabilities of the (E,) segment ``costs`` over the decisions of ``split`` (trip
    after trip, as :class:`~learch_torch.iohc.graph_models.GraphDemos` orders them) and the (N,) chosen slots."""
    parts = [task.turn_log_probs(costs, nodes) for nodes in task.trips(split)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def run_seed(seed: int, extra: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """Train both learned models on one data seed; per method the per-turn test scores."""
    out: dict[str, dict[str, np.ndarray]] = {}
    with scratch() as tmp:
        loaded = {
            name: load_model(str(train_run([*args, f"seed={seed}", *extra], Path(tmp) / name)))
            for name, args in RUNS.items()
        }
    maxent, iohc = loaded["maxent"], loaded["iohc"]
    assert isinstance(maxent, TrainedModel) and isinstance(iohc, TaskFittedModel)
    task = maxent.task
    assert isinstance(task, TaxiTask)
    feats = torch.from_numpy(task.segment_features().astype(np.float32))
    with torch.no_grad():
        costs = maxent.model.costs(feats).cpu().numpy().astype(np.float64)
    out["maxent"] = decision_scores(*maxent_log_probs(task, costs, "test"))
    assert isinstance(iohc.task, TaxiTask) and isinstance(iohc.model, GibbsModel)
    full = iohc.task.demos("test")
    out["iohc"] = decision_scores(log_probs(full, iohc.model), full.chosen)
    net = task.network
    demos = {s: GraphDemos(net.graph, net.features(False), task.trips(s)) for s in ("train", "val", "test")}
    rules = baseline_log_probs(demos["train"], demos["val"], demos["test"], net.length)
    for name, logp in rules.items():
        out[name] = decision_scores(logp, demos["test"].chosen)
    out["uniform_cost"] = decision_scores(*maxent_log_probs(task, np.ones(net.num_edges), "test"))
    return {k: out[k] for k in (*LEARNED, *BASELINES)}


STUDY = Study(TITLE, LEARNED, BASELINES, METRICS, run_seed)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_taxi_baselines.py``."""
    return study_parser(__doc__, "taxi", [0, 1, 2])


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line), run every seed, write results.json, table.md and plot.png."""
    a = parser().parse_args(argv)
    seeds, extra = (a.seeds[:1], QUICK) if a.quick else (a.seeds, [])
    STUDY.run(start(a), seeds, extra, quick=bool(a.quick))
