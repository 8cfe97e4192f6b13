"""Footstep prediction (thesis 6.5.1): every learner on held-out boards, and the exponentiated-vs-additive claim.

For each data seed the default generated benchmark (8 training boards, 2 validation, 4 test; about 1,400
training decisions of 961 candidates) is built; each learner trains for ``--iterations`` iterations and is
scored on the test boards: mean foothold error (cm), fraction within 2 cm of the expert's choice, regret (the
hidden expert cost of the prediction minus that of the expert's choice) and 20-step closed-loop rollouts
(distance to the expert's own rollout, fraction of steps within the expert's reach and support limits).

Settings (the loss scale and step size of each learner x loss pair) are chosen with ``--sweep`` on validation
seeds (100, 101) that share nothing with the reported test seeds (0, 1, 2); ``--steps`` sweeps the step size of
additive and log-linear LEARCH (the thesis's claim that additive LEARCH works once the loss lies in [0, 1] is
only fair to test with the additive step chosen for each loss).

    python scripts/repro_footstep.py --sweep --seeds 100 --steps 0.1 0.3 1.0   # choose settings on validation
    python scripts/repro_footstep.py --seeds 0 1 2                              # the reported table (test boards)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core import (
    AdditiveLearch,
    ExponentiatedLearch,
    LogLinearLearch,
    MLPEnsembleRegressor,
    MmpBoost,
    StepSize,
    Trainer,
    TreeRegressor,
)
from learch_torch.core.step_sizes import SubgradientStep
from learch_torch.planning.elements import ArgminPlanner
from learch_torch.tasks.footstep import FootstepTask

# (loss scale, step size) per (learner, loss), chosen by --sweep on validation seed 100 (docs/footstep.md):
# exp/squared scale 0.3 beat 1.0 on validation regret; additive step 0.1 beat 0.3 and 1.0 with either loss and
# log-linear's constant step 0.3 beat 0.05 and 0.1 (--steps 0.1 0.3 1.0 / 0.05 0.1 0.3, 15 iterations)
CHOSEN = {
    ("exp", "squared"): (0.3, 1.0),
    ("exp", "bounded"): (1.0, 1.0),
    ("additive", "squared"): (1.0, 0.1),
    ("additive", "bounded"): (1.0, 0.1),
    ("loglinear", "squared"): (1.0, 0.3),
    ("mmpboost", "squared"): (1.0, 1.0),
}
DEFAULT_STEP = {"exp": 1.0, "additive": 0.5, "loglinear": 0.5, "mmpboost": 1.0, "nominal": 1.0}


def make_learner(kind: str, step: float | None = None) -> Any:
    """The learner ``kind`` with its step-size scale ``step`` (None: the default of :data:`DEFAULT_STEP`)."""
    eta = DEFAULT_STEP[kind] if step is None else step
    mlp = MLPEnsembleRegressor(
        members=8, hidden=15, activation="sigmoid", steps=150, lr=0.03, max_samples=4096
    )
    if kind == "exp":
        return ExponentiatedLearch(regressor=mlp, step_size=StepSize("sqrt", eta), novelty=0.0)
    if kind == "additive":
        return AdditiveLearch(regressor=mlp, step_size=StepSize("sqrt", eta), min_cost=0.01)
    if kind == "loglinear":
        return LogLinearLearch(step_size=StepSize("constant", eta))
    if kind == "mmpboost":
        return MmpBoost(regressor=TreeRegressor(max_leaf_nodes=10), step_size=SubgradientStep(alpha0=0.1))
    raise ValueError(kind)


class Nominal:
    """The kinematic default: always the centre of the candidate square (no terrain)."""

    def __init__(self, m: int) -> None:
        self.m = m

    def costs(self, features: torch.Tensor) -> torch.Tensor:
        n = features.shape[0] // self.m
        c = torch.full((n, self.m), 2.0, dtype=torch.float64)
        c[:, self.m // 2] = 1.0
        return c.reshape(-1)


def score(task: FootstepTask, model: Any, split: str) -> dict[str, float]:
    """Decision metrics and rollouts of ``model`` on one split."""
    examples = task.examples(split)
    with torch.no_grad():
        costs = examples.split([model.costs(examples.blocks[0]).cpu().numpy()])
    plans = [ArgminPlanner(len(c)).plan(c) for c in costs]
    out = task.metrics(examples, costs, plans)
    out.update(task.rollouts(model, split))
    return out


def run_learner(
    seed: int,
    kind: str,
    loss: str,
    scale: float,
    iterations: int,
    split: str,
    boards: int,
    step: float | None = None,
) -> dict[str, float]:
    """Train one learner on one data seed and score it on ``split`` (val for sweeps, test for the table)."""
    task = FootstepTask(data={"generated": {"seed": seed, "num_train": boards}}, loss=loss, loss_scale=scale)
    t0 = time.perf_counter()
    if kind == "nominal":
        model = Nominal(task.robot.num_candidates)
    else:
        trainer = Trainer(
            iterations=iterations,
            eval_every=max(iterations, 1),
            checkpoint_dir="",
            progress=False,
            train_metrics=False,
        )
        model = trainer.fit(
            make_learner(kind, step), task.examples("train"), task.examples("val"), hooks=task
        ).model
    out = {
        "seed": seed,
        "learner": kind,
        "loss": loss,
        "loss_scale": scale,
        "step": DEFAULT_STEP[kind] if step is None else step,
        "split": split,
        "train_s": time.perf_counter() - t0,
    }
    out.update(score(task, model, split))
    return out


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_footstep.py``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--iterations", type=int, default=25)
    p.add_argument("--train-boards", type=int, default=8)
    p.add_argument("--sweep", action="store_true", help="loss-scale sweep, scored on the validation boards")
    p.add_argument("--scales", type=float, nargs="+", default=[0.3, 1.0, 3.0])
    p.add_argument(
        "--steps",
        type=float,
        nargs="+",
        default=None,
        help="with --sweep: step sizes of additive (both losses, scale 1) and log-linear LEARCH instead of scales",
    )
    p.add_argument(
        "--learners", nargs="+", default=None, help="only these learners (nominal exp additive ...)"
    )
    p.add_argument("--out", default="outputs/repro_footstep")
    return p


def run(a: argparse.Namespace) -> None:
    """Train and score every configured learner on every seed; print one JSON line each and the markdown table."""
    torch.set_num_threads(1)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    configs: list[tuple[str, str, float, float | None]]
    if a.sweep and a.steps:
        configs = [("additive", lo, 1.0, st) for lo in ("squared", "bounded") for st in a.steps]
        configs += [("loglinear", "squared", 1.0, st) for st in a.steps]
    elif a.sweep:
        configs = [
            (k, lo, s, None) for k in ("exp", "additive") for lo in ("squared", "bounded") for s in a.scales
        ]
        configs += [("loglinear", "squared", s, None) for s in a.scales]
        configs += [("mmpboost", "squared", s, None) for s in a.scales]
    else:
        configs = [("nominal", "squared", 1.0, None)]
        configs += [(k, lo, *CHOSEN[(k, lo)]) for k, lo in CHOSEN]
    if a.learners:
        configs = [c for c in configs if c[0] in a.learners]
    for seed in a.seeds:
        for kind, loss, scale, step in configs:
            split = "val" if a.sweep else "test"
            row = run_learner(seed, kind, loss, scale, a.iterations, split, a.train_boards, step)
            rows.append(row)
            print(
                json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}),
                flush=True,
            )
            (out / ("sweep.json" if a.sweep else "results.json")).write_text(json.dumps(rows, indent=1))
    keys = [
        "foothold_error_cm",
        "within_2cm",
        "regret",
        "cost_ratio",
        "rollout_distance_cm",
        "rollout_within_limits",
    ]
    print("| learner | loss | scale | step | " + " | ".join(f"{k} mean (worst)" for k in keys) + " |")
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["learner"], r["loss"], r["loss_scale"], r["step"]), []).append(r)
    for (kind, loss, scale, step), rs in groups.items():
        cells = []
        for k in keys:
            v = np.array([r.get(k, np.nan) for r in rs], dtype=float)
            worst = v.min() if k in ("within_2cm", "rollout_within_limits") else v.max()
            cells.append(f"{np.nanmean(v):.3f} ({worst:.3f})")
        print(f"| {kind} | {loss} | {scale:g} | {step:g} | " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
