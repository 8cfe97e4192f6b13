"""Footstep timings: LEARCH iterations on about 2,000 decisions (about 1.9M candidate rows) and a 20-step rollout.

    python scripts/bench_footstep.py [--boards 12] [--iterations 3] [--threads 2] [--torch-threads auto]

Targets on 2 CPU cores (docs/footstep.md): an iteration in at most 1.5 s, a 20-step rollout in at most 0.1 s. Prints one
JSON object: decisions, rows, per-iteration seconds split as the trainer logs them (cost evaluation, planning,
fitting, and the torch threads ``trainer.torch_threads`` gave the iteration), the featurisation time, the CPU
seconds of the whole training (``time.process_time``, all threads), the load average before the run, and the
median of 5 rollouts of 20 steps.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import torch

from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.tasks.footstep import FootstepTask
from learch_torch.tasks.footstep.rollout import rollout


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--boards", type=int, default=12, help="training boards (12: about 2,000 decisions)")
    p.add_argument("--iterations", type=int, default=3)
    p.add_argument("--threads", type=int, default=2, help="torch threads outside training (featurisation)")
    p.add_argument("--torch-threads", default="auto", help="trainer.torch_threads: auto or N")
    a = p.parse_args()
    load = os.getloadavg()[0]
    torch.set_num_threads(a.threads)
    task = FootstepTask(
        data={"generated": {"num_train": a.boards, "num_val": 0, "num_test": 1}}, loss_scale=0.3
    )
    task.boards("train")  # generation is not featurisation: build the boards first
    t0 = time.perf_counter()
    train = task.examples("train")
    featurise = time.perf_counter() - t0
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=8, hidden=15, steps=150, max_samples=4096),
        step_size=StepSize("sqrt", 1.0),
        novelty=0.0,
    )
    torch_threads = a.torch_threads if a.torch_threads == "auto" else int(a.torch_threads)
    trainer = Trainer(
        iterations=a.iterations,
        checkpoint_dir="",
        progress=False,
        train_metrics=False,
        torch_threads=torch_threads,
    )
    cpu0 = time.process_time()
    res = trainer.fit(learner, train, [], hooks=task)
    train_cpu = time.process_time() - cpu0
    iters = []
    for r in res.history[1:]:
        it = {k: round(r[k], 3) for k in ("time/cost_eval", "time/planning", "time/fitting")}
        it["total"] = round(sum(it.values()), 3)
        it["torch_threads"] = int(r["time/torch_threads"])
        iters.append(it)
    board = task.boards("test")[0]
    s = board.record.sequences[0][0]
    chooser = task.learned_chooser(res.model, board)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        rollout(task.robot, chooser, s.stance[None], np.array([s.heading]), np.array([s.foot]), 20)
        times.append(time.perf_counter() - t0)
    print(
        json.dumps(
            {
                "decisions": len(train),
                "rows": int(train.num_rows),
                "features": train.dim,
                "threads": a.threads,
                "load_average_before": round(load, 2),
                "featurise_s": round(featurise, 3),
                "iterations": iters,
                "training_cpu_s": round(train_cpu, 3),
                "rollout_20_steps_s": round(float(np.median(times)), 4),
            }
        )
    )


if __name__ == "__main__":
    main()
