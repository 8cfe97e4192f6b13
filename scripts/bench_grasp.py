"""Timings of the grasp task (docs/grasp.md): one object's field, its 2,496 grasp configurations (the controller),
their ray and contact features and the expert's choice, and one exponentiated-LEARCH iteration over 22 examples (8 x 3-unit
sigmoid ensemble).

    python scripts/bench_grasp.py [--threads 1] [--repeats 3] [--examples 22] [--no-contact-features]

Prints a JSON object with wall and CPU (process) seconds: per example the median over objects of every kind,
per iteration the median over iterations 2-6 of the trainer's cost evaluation, planning and fitting. CPU time is
the honest figure on a shared machine (wall time there grows with the other processes' load, which is printed
too). Targets on 2 CPU cores: at most 2 s per example's cells (computed once and cached across iterations, and on
disk with ``task.cache_dir``), an iteration in at most 0.5 s.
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
from learch_torch.tasks.grasp.features import PCAProjection, contact_features, ray_features
from learch_torch.tasks.grasp.task import _Simulation, random_approach


class Clock:
    def __enter__(self):
        self.w, self.c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall, self.cpu = time.perf_counter() - self.w, time.process_time() - self.c


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--examples", type=int, default=22)
    ap.add_argument(
        "--contact-features",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="time the contact features too and train on rays + contacts (task.contact_features)",
    )
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    load0 = os.getloadavg()[0]
    task = GraspTask(contact_features=args.contact_features)
    rng = np.random.default_rng(0)
    rows: dict[str, list[tuple[float, float]]] = {
        k: [] for k in ("field", "controller", "features", "contact_features", "expert")
    }
    items = []
    for k in range(args.examples):
        obj = generate_object(KINDS[k % len(KINDS)], rng)
        a = random_approach(rng)
        with Clock() as cf:
            f = task.field(obj)
        rows["field"].append((cf.wall, cf.cpu))
        for _ in range(args.repeats if k < len(KINDS) else 1):
            with torch.no_grad():
                with Clock() as cc:
                    gs = simulate_grasps(
                        task.hand, f, a, task.grid, task.closing_steps, task.contact_tolerance
                    )
                with Clock() as cr:
                    raw = ray_features(task.hand, f, gs, task.rays, task.ray_scale, task.max_range)
                with Clock() as cx:
                    contact_features(gs)
            if k < len(KINDS):
                rows["controller"].append((cc.wall, cc.cpu))
                rows["features"].append((cr.wall, cr.cpu))
                rows["contact_features"].append((cx.wall, cx.cpu))
        if k < len(KINDS):
            with Clock() as ce:
                task.choose(gs, obj)
            rows["expert"].append((ce.wall, ce.cpu))
        # a random demonstration is enough for timing the learner
        info = {"record": obj.name, "grasp": 0, "demo_index": int(rng.integers(task.num_cells)), "obj": obj}
        info["approach"] = a
        items.append((_Simulation(f, gs, raw), info))
    pca = PCAProjection.fit(torch.cat([s.raw for s, _ in items]), task.pca_dim)
    train = task.build_examples(items, pca)
    learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(hidden=3, members=8), novelty=0.0)
    times = []
    cpu = []

    def tick(t, row):
        times.append(row)
        cpu.append(time.process_time())

    c0 = time.process_time()
    Trainer(iterations=6, checkpoint_dir="", progress=False, train_metrics=False).fit(
        learner, train, [], on_iteration=tick
    )
    keys = ("time/cost_eval", "time/planning", "time/fitting")
    it = {k: float(np.median([r[k] for r in times[1:]])) for k in keys}
    it["wall_total"] = float(np.median([sum(r[k] for k in keys) for r in times[1:]]))
    it["cpu_total"] = float(np.median(np.diff([c0, *cpu])[1:]))
    med = {
        k: {"wall": float(np.median([w for w, _ in v])), "cpu": float(np.median([c for _, c in v]))}
        for k, v in rows.items()
    }
    out = {
        "threads": args.threads,
        "cpu_cores": os.cpu_count(),
        "load_average_1min": [load0, os.getloadavg()[0]],
        "cells": task.num_cells,
        "rays_per_cell": task.rays.size,
        "features_per_cell": task.pca_dim + (20 if args.contact_features else 0),
        "seconds_per_example": {
            **med,
            "cells_total": {
                k: med["controller"][k] + med["features"][k] + med["contact_features"][k]
                for k in ("wall", "cpu")
            },
        },
        "seconds_per_iteration_22_examples": it,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
