"""LEARCH through CHOMP (task=arm): how much closer the learned planner's trajectories come to held-out
demonstrations than plain CHOMP's (docs/arm.md).

For every data seed: generate the arm task's data (household scenes with their furniture moved, a hidden
preference expert = CHOMP with that cost field), train exponentiated LEARCH with the MLP ensemble on the train
split (best iteration by ``val/path_distance_cm``), then plan the held-out test problems with

- ``plain``: CHOMP without a learned cost (what a user gets without demonstrations);
- ``uniform``: CHOMP with the initial model, a uniform cost of 1 per metre of body-point motion;
- ``learned``: CHOMP with the learned cost field;

and report the mean body-path distance to the demonstrations (cm), the hidden preference's cost of the plans
over the demonstrations' (``pref``), the expert's whole objective of the plans minus the demonstrations'
(``excess``; 0 = as good as the expert) and the dense check's success rate.

    python scripts/repro_arm_learch.py --seeds 10 11 12 --out results.json       # one process per seed list
    python scripts/repro_arm_learch.py --collect r10.json r11.json r12.json       # the table

The step size ``--alpha0`` (default 0.5) was chosen on validation seeds 1 and 2, disjoint from the reported ones
(0.5 against 1.0); the other settings were fixed beforehand.
Wall times on a loaded machine are inflated; CPU time (``time.process_time``) is printed beside them.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.evaluation import example_costs
from learch_torch.core.learners import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.trainer import Trainer
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.arm import ArmTask, ChompElementPlanner

METRICS = ("path_distance_cm", "preference_ratio", "expert_objective_excess", "success")


def run_seed(seed: int, args: argparse.Namespace) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    gen = {
        "num_train": args.train_scenes,
        "num_val": args.val_scenes,
        "num_test": args.test_scenes,
        "problems_per_scene": args.problems,
        "seed": seed,
    }
    task = ArmTask(data={"generated": gen}, preference=args.preference)
    train, val, test = task.examples("train"), task.examples("val"), task.examples("test")
    t_data = time.process_time() - c0
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(),
        step_size=StepSize(schedule="sqrt", alpha0=args.alpha0),
        novelty=0.0,
    )
    with tempfile.TemporaryDirectory() as ckdir:
        trainer = Trainer(
            iterations=args.iterations,
            monitor="val/path_distance_cm",
            checkpoint_dir=ckdir,
            train_metrics=False,
            progress=False,
            torch_threads=1,
            seed=seed,
        )
        result = trainer.fit(learner, train, val, hooks=task)
        best = load_checkpoint(Path(ckdir) / "best.pt")
    model = CostFunction.from_state_dict(best["model"], train.device)
    learned = example_costs(test, model.score, model.costs_from_score)
    planners = [ex.planner for ex in test]
    out: dict = {"seed": seed, "problems": len(test), "best_iteration": int(best["iteration"])}
    rows = {
        "plain": (ChompElementPlanner.plan_batch(planners, None), [np.zeros(ex.num_elements) for ex in test]),
        "uniform": (None, [np.ones(ex.num_elements) for ex in test]),
        "learned": (None, learned),
    }
    for name, (plans, costs) in rows.items():
        if plans is None:
            plans = ChompElementPlanner.plan_batch(planners, costs)
        m = task.metrics(test, costs, plans)
        out[name] = {k: m[k] for k in METRICS}
        out[name]["per_problem_cm"] = [
            100 * task.path_distance(ex, p.path) for ex, p in zip(test, plans, strict=True)
        ]
    out["history"] = [
        {k: v for k, v in r.items() if k.startswith("val/") or k == "iteration"} for r in result.history
    ]
    out["wall_s"], out["cpu_s"], out["data_cpu_s"] = (
        time.perf_counter() - t0,
        time.process_time() - c0,
        t_data,
    )
    out["settings"] = {k: v for k, v in vars(args).items() if k not in ("out", "collect", "seeds")}
    return out


def collect(files: list[str]) -> None:
    runs = [r for f in files for r in json.loads(Path(f).read_text())]
    print(f"{len(runs)} seeds: {[r['seed'] for r in runs]}; settings {runs[0]['settings']}")
    print("| planner | " + " | ".join(f"seed {r['seed']}" for r in runs) + " | mean | worst |")
    print("|---|" + "---|" * (len(runs) + 2))
    for name in ("plain", "uniform", "learned"):
        for key, worst in (
            ("path_distance_cm", max),
            ("preference_ratio", max),
            ("expert_objective_excess", max),
            ("success", min),
        ):
            vals = [r[name][key] for r in runs]
            cells = " | ".join(f"{v:.3g}" for v in vals)
            print(f"| {name} {key} | {cells} | {np.mean(vals):.3g} | {worst(vals):.3g} |")
    gain = [r["plain"]["path_distance_cm"] - r["learned"]["path_distance_cm"] for r in runs]
    better = [
        int(np.sum(np.array(r["learned"]["per_problem_cm"]) < np.array(r["plain"]["per_problem_cm"])))
        for r in runs
    ]
    print(
        f"plain - learned path distance (cm) per seed: {np.round(gain, 2).tolist()}; problems closer with the "
        f"learned cost: {better} of {[r['problems'] for r in runs]}"
    )
    print("best iterations:", [r["best_iteration"] for r in runs])
    print("wall / CPU s per seed:", [(round(r["wall_s"]), round(r["cpu_s"])) for r in runs])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12])
    p.add_argument("--out", type=str, default=None, help="write the per-seed results as JSON")
    p.add_argument("--collect", nargs="+", default=None, help="JSON files of earlier runs: print the table")
    p.add_argument("--preference", default="above")
    p.add_argument("--iterations", type=int, default=6)
    p.add_argument("--alpha0", type=float, default=0.5, help="chosen on validation seeds 1-2 (docs/arm.md)")
    p.add_argument("--train-scenes", type=int, default=3)
    p.add_argument("--val-scenes", type=int, default=1)
    p.add_argument("--test-scenes", type=int, default=2)
    p.add_argument("--problems", type=int, default=3)
    args = p.parse_args(argv)
    if args.collect:
        collect(args.collect)
        return 0
    torch.set_num_threads(1)
    runs = []
    for s in args.seeds:
        r = run_seed(s, args)
        runs.append(r)
        print(
            json.dumps({k: r[k] for k in ("seed", "plain", "uniform", "learned", "best_iteration", "cpu_s")}),
            flush=True,
        )
    if args.out:
        Path(args.out).write_text(json.dumps(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
