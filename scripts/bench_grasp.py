"""Timings of the grasp task (issue 11): the 2,496 grasp configurations and their ray features for one object and
approach, and one exponentiated-LEARCH iteration over 22 examples (3-unit sigmoid ensemble).

    python scripts/bench_grasp.py [--threads 2] [--repeats 3]

Prints a JSON object: field build, controller, features (median seconds over objects of every kind), and the
iteration breakdown (median over iterations 2-6). Targets on 2 CPU cores: at most 2 s per example's cells (they
are computed once and cached across iterations), an iteration in at most 0.5 s.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import torch

from learch_torch.core.learners import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.trainer import Trainer
from learch_torch.tasks.grasp import KINDS, GraspTask, generate_object
from learch_torch.tasks.grasp.controller import simulate_grasps
from learch_torch.tasks.grasp.features import PCAProjection, ray_features
from learch_torch.tasks.grasp.task import random_approach


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--examples", type=int, default=22)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    task = GraspTask()
    rng = np.random.default_rng(0)
    rows = {"field": [], "controller": [], "features": []}
    items = []
    for k in range(args.examples):
        obj = generate_object(KINDS[k % len(KINDS)], rng)
        a = random_approach(rng)
        t0 = time.perf_counter()
        f = task.field(obj)
        t1 = time.perf_counter()
        for _ in range(args.repeats if k < len(KINDS) else 1):
            t2 = time.perf_counter()
            with torch.no_grad():
                gs = simulate_grasps(task.hand, f, a, task.grid, task.closing_steps, task.contact_tolerance)
                t3 = time.perf_counter()
                raw = ray_features(task.hand, f, gs, task.rays, task.ray_scale, task.max_range)
            t4 = time.perf_counter()
            if k < len(KINDS):
                rows["controller"].append(t3 - t2)
                rows["features"].append(t4 - t3)
        rows["field"].append(t1 - t0)
        # a random demonstration is enough for timing the learner
        from learch_torch.tasks.grasp.task import _Simulation

        info = {
            "record": obj.name,
            "grasp": 0,
            "demo_index": int(rng.integers(task.num_cells)),
            "approach": a,
            "obj": obj,
        }
        items.append((_Simulation(f, gs, raw), info))
    pca = PCAProjection.fit(torch.cat([s.raw for s, _ in items]), task.pca_dim)
    train = task.build_examples(items, pca)
    learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(hidden=3, members=8))
    times = []
    Trainer(iterations=6, checkpoint_dir="", progress=False, train_metrics=False).fit(
        learner, train, [], on_iteration=lambda t, row: times.append(row)
    )
    it = {
        k: float(np.median([r[k] for r in times[1:]]))
        for k in ("time/cost_eval", "time/planning", "time/fitting")
    }
    it["total"] = float(
        np.median([sum(r[k] for k in ("time/cost_eval", "time/planning", "time/fitting")) for r in times[1:]])
    )
    med = {k: float(np.median(v)) for k, v in rows.items()}
    out = {
        "threads": args.threads,
        "load_average_1min": os.getloadavg()[0],
        "cells": task.num_cells,
        "rays_per_cell": task.rays.size,
        "seconds_per_example": {**med, "cells_total": med["controller"] + med["features"]},
        "seconds_per_iteration_22_examples": it,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
