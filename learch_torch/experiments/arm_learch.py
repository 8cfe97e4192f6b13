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

The step size ``--alpha0`` (default 0.25) was re-chosen on validation seeds 1-3 with the RRT fallback (0.5 / 0.25
/ 0.5 with 6 training scenes; by the learned planner's mean test body-path distance there), the loss scale
``--loss-scale`` (default 0.1) earlier on validation seeds 1 and 2 (alpha0 0.5 / 1.0 at loss scale 1, then loss scale
0.1 at 0.5); all are disjoint from the reported seeds; the other settings were fixed beforehand. ``--novelty 1``
adds exp LEARCH's novelty prior and a row ``learned_no_prior`` (the same model without it) with where the prior acts.
``--method hmc`` plans with HMC (expert, learner and plain CHOMP alike; ``--expert-method covariant`` keeps a
descent expert).
Wall times on a loaded machine are inflated; CPU time (``time.process_time``) is printed beside them.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.evaluation import example_costs
from learch_torch.core.learners import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.trainer import Trainer
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.arm import ArmTask, ChompElementPlanner, occupancy

METRICS = ("path_distance_cm", "preference_ratio", "expert_objective_excess", "success", "rrt_starts")


def run_seed(seed: int, args: argparse.Namespace) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    gen = {
        "num_train": args.train_scenes,
        "num_val": args.val_scenes,
        "num_test": args.test_scenes,
        "problems_per_scene": args.problems,
        "seed": seed,
    }
    task = ArmTask(
        data={"generated": gen},
        preference=args.preference,
        chomp=chomp_settings(args),
        expert_chomp={} if args.expert_method is None else {"method": args.expert_method},
        loss_scale=args.loss_scale,
    )
    train, val, test = task.examples("train"), task.examples("val"), task.examples("test")
    t_data = time.process_time() - c0
    train_plans = count_training_plans(train)
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(),
        step_size=StepSize(schedule=args.schedule, alpha0=args.alpha0),
        novelty=args.novelty,
        novelty_in_training=args.novelty_in_training,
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
        try:
            result = trainer.fit(learner, train, val, hooks=task)
        finally:
            train_plans.restore()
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
    if model.prior is not None:  # the same learned model without its novelty prior (isolates the prior)
        rows["learned_no_prior"] = (None, example_costs(test, model.score_terms, model.costs_from_score))
        out["prior"] = prior_diagnosis(model, train, test)
    for name, (plans, costs) in rows.items():
        if plans is None:
            plans = ChompElementPlanner.plan_batch(planners, costs)
        m = task.metrics(test, costs, plans)
        out[name] = {k: m[k] for k in METRICS}
        out[name]["per_problem_cm"] = [
            100 * task.path_distance(ex, p.path) for ex, p in zip(test, plans, strict=True)
        ]
    # the loss-augmented training plans, one row per iteration: RRT starts, dense-check successes, problems
    out["train_plans"] = train_plans.rows
    out["history"] = [
        {k: v for k, v in r.items() if k.startswith(("val/", "train/")) or k == "iteration"}
        for r in result.history
    ]
    out["wall_s"], out["cpu_s"], out["data_cpu_s"] = (
        time.perf_counter() - t0,
        time.process_time() - c0,
        t_data,
    )
    out["settings"] = {k: v for k, v in vars(args).items() if k not in ("out", "collect", "seeds")}
    return out


def chomp_settings(args: argparse.Namespace) -> dict:
    """The task's CHOMP settings changed on the command line (the rest are the task's defaults, as
    conf/task/arm.yaml's)."""
    out = {} if args.method is None else {"method": args.method}
    if args.init is not None:
        out["init"] = args.init
    if args.rrt_fallback is not None:
        out["rrt_fallback"] = bool(args.rrt_fallback)
    if args.max_iterations is not None:
        out["max_iterations"] = args.max_iterations
    return out


class count_training_plans:  # noqa: N801 (used like a function)
    """Tally the training split's CHOMP batches (the loss-augmented plans of each iteration: the trainer runs
    with ``train_metrics=False``, so no other batch holds only training problems) while training runs:
    ``rows`` gets ``{"rrt": RRT starts, "success": dense-check successes, "problems": n}`` per batch.
    Call :meth:`restore` afterwards: it puts back the original ``plan_batch`` (its staticmethod, so that
    ``planner.plan_batch(...)`` stays unbound)."""

    def __init__(self, train: list[Any]) -> None:
        ids = {id(ex.planner) for ex in train}
        self.rows: list[dict] = []
        self._descriptor = ChompElementPlanner.__dict__["plan_batch"]
        original = ChompElementPlanner.plan_batch

        def plan_batch(planners, costs, threads=None):
            plans = original(planners, costs, threads)
            if planners and all(id(p) in ids for p in planners):
                self.rows.append(
                    {
                        "rrt": sum(bool(p.rrt) for p in plans),
                        "success": sum(bool(p.success) for p in plans),
                        "problems": len(plans),
                    }
                )
            return plans

        ChompElementPlanner.plan_batch = staticmethod(plan_batch)  # type: ignore[method-assign]

    def restore(self) -> None:
        """Put back the original ``ChompElementPlanner.plan_batch``."""
        ChompElementPlanner.plan_batch = self._descriptor  # type: ignore[method-assign]


def prior_diagnosis(model: CostFunction, train: list[Any], test: list[Any]) -> dict:
    """Where the novelty prior acts: its mean along the training and held-out demonstrations (visitation
    weighted), over the whole grid, and the fraction of held-out demonstrated weight where it is > 0."""

    def along(examples) -> tuple[float, float, float]:
        num = den = pos = 0.0
        grid = []
        for ex in examples:
            p = model.prior_score(ex.features).cpu().numpy()
            w = ex.demo.weights
            num += float(np.dot(w, p[ex.demo.indices]))
            pos += float(np.sum(w[p[ex.demo.indices] > 0]))
            den += float(w.sum())
            grid.append(p)
        return num / den, pos / den, float(np.mean(np.concatenate(grid)))

    tr, te = along(train), along(test)
    line_num = line_den = 0.0  # the same along the straight line each held-out problem's CHOMP starts from
    for ex in test:
        pl, planner = ex.info["context"].planner, ex.planner
        s = torch.linspace(0.0, 1.0, pl.objective.waypoints + 2, dtype=torch.float64)[:, None]
        q = torch.as_tensor(planner.start) * (1 - s) + torch.as_tensor(planner.goal) * s
        with torch.no_grad():
            x, _ = pl.robot.body_points_planar(q.unsqueeze(0).to(pl.dtype))
        v = occupancy(x, planner.grid, planner.weight)[0]
        line_num += v.dot(model.prior_score(ex.features).cpu().numpy())
        line_den += float(v.weights.sum())
    return {
        "test_line_mean": line_num / line_den,
        "train_demo_mean": tr[0],
        "train_demo_frac_pos": tr[1],
        "test_demo_mean": te[0],
        "test_demo_frac_pos": te[1],
        "grid_mean": te[2],
    }


def collect(files: list[str]) -> None:
    """Print the table of the per-seed results in the JSON ``files`` of earlier runs."""
    runs = [r for f in files for r in json.loads(Path(f).read_text())]
    print(f"{len(runs)} seeds: {[r['seed'] for r in runs]}; settings {runs[0]['settings']}")
    print("| planner | " + " | ".join(f"seed {r['seed']}" for r in runs) + " | mean | worst |")
    print("|---|" + "---|" * (len(runs) + 2))
    names = ["plain", "uniform", "learned"] + (["learned_no_prior"] if "learned_no_prior" in runs[0] else [])
    for name in names:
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
    if "prior" in runs[0]:
        for r in runs:
            print(f"seed {r['seed']} novelty prior (score):", {k: round(v, 3) for k, v in r["prior"].items()})
    print("best iterations:", [r["best_iteration"] for r in runs])
    for name in names:
        if "rrt_starts" in runs[0][name]:
            n = [round(r[name]["rrt_starts"] * r["problems"]) for r in runs]
            ok = [round(r[name]["success"] * r["problems"]) for r in runs]
            print(f"{name}: RRT starts {n}, successes {ok} of {[r['problems'] for r in runs]}")
    if "train_plans" in runs[0]:
        for r in runs:
            rows = r["train_plans"]
            print(
                f"seed {r['seed']} loss-augmented training plans: RRT starts per iteration "
                f"{[row['rrt'] for row in rows]}, in collision {[row['problems'] - row['success'] for row in rows]}"
                f" of {rows[0]['problems'] if rows else 0}"
            )
    per = [np.array(r["learned"]["per_problem_cm"]) - np.array(r["uniform"]["per_problem_cm"]) for r in runs]
    d = np.concatenate(per)
    print(
        f"learned - uniform path distance (cm), paired over {d.size} problems: {d.mean():.2f} (s.e. "
        f"{d.std(ddof=1) / np.sqrt(d.size):.2f}); closer on {int((d < 0).sum())}, farther on {int((d > 0).sum())}"
    )
    print("wall / CPU s per seed:", [(round(r["wall_s"]), round(r["cpu_s"])) for r in runs])


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_arm_learch.py``."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12])
    p.add_argument("--out", type=str, default=None, help="write the per-seed results as JSON")
    p.add_argument("--collect", nargs="+", default=None, help="JSON files of earlier runs: print the table")
    p.add_argument("--preference", default="above")
    p.add_argument("--iterations", type=int, default=15)
    p.add_argument("--alpha0", type=float, default=0.25, help="chosen on validation seeds 1-3 (docs/arm.md)")
    p.add_argument("--schedule", default="sqrt", help="exp LEARCH's step schedule: constant | sqrt | linear")
    p.add_argument("--init", default=None, help="task.chomp.init: line | auto | rrt (default: the task's)")
    p.add_argument("--max-iterations", type=int, default=None, help="task.chomp.max_iterations")
    p.add_argument("--rrt-fallback", type=int, choices=(0, 1), default=None, help="task.chomp.rrt_fallback")
    p.add_argument("--train-scenes", type=int, default=4)
    p.add_argument("--val-scenes", type=int, default=2)
    p.add_argument("--test-scenes", type=int, default=3)
    p.add_argument("--problems", type=int, default=4)
    p.add_argument("--loss-scale", type=float, default=0.1, help="task.loss_scale (chosen on seeds 1-2)")
    p.add_argument("--novelty", type=float, default=0.0, help="exp LEARCH's novelty prior weight")
    p.add_argument("--novelty-in-training", action="store_true", help="the training plans see the prior too")
    p.add_argument("--method", default=None, help="task.chomp.method: covariant | hmc (default: the task's)")
    p.add_argument("--expert-method", default=None, help="task.expert_chomp.method (default: as --method)")
    return p


def run(args: argparse.Namespace) -> int:
    """Print the table of earlier runs (``--collect``), or run every seed, print one JSON line each and write ``--out``; 0 on success."""
    if args.collect:
        collect(args.collect)
        return 0
    torch.set_num_threads(1)
    runs = []
    for s in args.seeds:
        r = run_seed(s, args)
        runs.append(r)
        print(
            json.dumps(
                {
                    k: r[k]
                    for k in ("seed", "plain", "uniform", "learned", "best_iteration", "cpu_s")
                    + (("learned_no_prior", "prior") if "prior" in r else ())
                }
            ),
            flush=True,
        )
    if args.out:
        Path(args.out).write_text(json.dumps(runs))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line) and run the study."""
    return run(parser().parse_args(argv))
