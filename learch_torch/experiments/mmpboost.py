"""Reproduction (b), thesis Fig. 6.8 (6.6.1): MmpBoost against linear MMP on navigation with the base features
of the thesis: the grayscale image, 5 Gaussian blurs of it (sigma 1, 3, 5, 7, 9) and a constant.

MmpBoost (Algorithm 12) with regression trees of 10 leaves (and, as a variant, the MLP ensemble) against linear MMP
(the subgradient method with Algorithm 10's projection), both with the same inner optimiser. Per iteration: the
training objective (Eq. 6.1) and the loss on held-out maps (the loss field along the learned plan per unit
length, and the held-out MMP objective). The x axis counts linear-MMP subgradient steps, so both methods are
compared at equal optimisation effort (one MmpBoost stage = ``inner_iterations`` steps). The thesis also reports
MmpBoost beating linear MMP given hand-engineered features; the same comparison runs on the task's full features.

    python scripts/repro_mmpboost.py [--quick] [--seeds 3] [--expert road|stealthy] [--out DIR]
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from learch_torch.core import MLPEnsembleRegressor, Trainer
from learch_torch.core.evaluation import evaluate, example_costs
from learch_torch.core.learners.linear_mmp import LinearMMP, SubgradientStep
from learch_torch.core.learners.mmpboost import MmpBoost
from learch_torch.core.regressors import TreeRegressor
from learch_torch.experiments.common import (
    Timer,
    draw_costmap,
    dynamic_range,
    markdown_table,
    navigation,
    pyplot,
    quick_parser,
    save,
    start,
    warm_up,
)

HEADER = [
    "learner",
    "iterations",
    "final train objective",
    "final val objective",
    "final val loss",
    "test cost ratio",
    "test path match",
    "test loss",
    "cost dynamic range",
    "learned features",
    "seconds",
]


def experiment(
    task: Any, stages: int, inner: int, with_mlp: bool
) -> tuple[dict[str, Any], str, dict[str, Any], list[Any]]:
    """MmpBoost (trees; with ``with_mlp`` also the MLP ensemble) and linear MMP on one task: returns (results,
    table, trained models, test examples)."""
    train, val, test = task.examples("train"), task.examples("val"), task.examples("test")
    warm_up(train, val, task)
    step = SubgradientStep("sqrt", 0.3)
    learners = {
        "linear MMP": (LinearMMP(step_size=step, l2=1e-3), stages * inner, 1),
        "MmpBoost (trees, 10 leaves)": (
            MmpBoost(regressor=TreeRegressor(max_leaf_nodes=10), inner_iterations=inner, step_size=step),
            stages,
            inner,
        ),
    }
    if with_mlp:
        learners["MmpBoost (MLP ensemble)"] = (
            MmpBoost(regressor=MLPEnsembleRegressor(), inner_iterations=inner, step_size=step),
            stages,
            inner,
        )
    results, rows, models = {}, [], {}
    for name, (learner, iterations, steps_per_iteration) in learners.items():
        with Timer() as t:
            res = Trainer(iterations=iterations, checkpoint_dir="", progress=False, train_metrics=False).fit(
                learner, train, val, hooks=task
            )
        models[name] = res.model
        h = res.history
        costs = example_costs(test, res.model.score, res.model.costs_from_score)
        metrics, _, _ = evaluate(test, costs, 0.05, task)
        results[name] = {
            "steps": [r["iteration"] * steps_per_iteration for r in h],
            "train_objective": [r.get("train/objective", np.nan) for r in h],
            "val_objective": [r["val/objective"] for r in h],
            "val_plan_loss": [r["val/plan_loss"] for r in h],
            "val_cost_ratio": [r["val/cost_ratio"] for r in h],
            "test": metrics,
            "seconds": t.seconds,
        }
        rows.append(
            [
                name,
                iterations,
                h[-1]["train/objective"],
                h[-1]["val/objective"],
                h[-1]["val/plan_loss"],
                metrics["cost_ratio"],
                metrics["path_match"],
                metrics["plan_loss"],
                dynamic_range(costs),
                len(getattr(res.model.terms[-1].fn, "components", [])),
                t.seconds,
            ]
        )
    base, _, _ = evaluate(test, [np.ones(ex.num_elements) for ex in test], 0.05, task)
    rows.append(
        [
            "uniform costs",
            0,
            "",
            "",
            "",
            base["cost_ratio"],
            base["path_match"],
            base["plan_loss"],
            1.0,
            0,
            0.0,
        ]
    )
    return results, markdown_table(HEADER, rows), models, test


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_mmpboost.py``."""
    p = quick_parser(__doc__, "outputs/repro/mmpboost")
    p.add_argument("--expert", default="road", choices=("road", "stealthy"))
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--seeds", type=int, default=None, help="data seeds (worlds) to repeat on (3; quick: 1)")
    return p


def run(a: argparse.Namespace) -> None:
    """Run the study; write ``results.json``, ``table.md`` and the plots into ``--out``."""
    out = start(a)
    if a.quick:
        size, stages, inner = {"train": 2, "val": 1, "test": 2, "size": 32}, 3, 3
        a.seeds = a.seeds or 1
    else:
        size, stages, inner = {"train": 8, "val": 4, "test": 8, "size": 96}, 15, 10
        a.seeds = a.seeds or 3
    settings = {"grayscale + 5 blurs + constant (Fig. 6.8)": True, "full features": False}
    all_results, text, selected, seeds = {}, "", {}, list(range(a.seeds))
    for title, gray in settings.items():
        per_seed = {}
        for seed in seeds:
            task = navigation(**size, grayscale=gray, expert=a.expert, seed=seed)
            results, table, models, test = experiment(task, stages, inner, with_mlp=gray)
            per_seed[seed] = results
            if seed == seeds[0]:
                all_results[title], selected[title] = results, (models, test)
                text += f"## {title}\n\nData seed {seed}:\n\n{table}\n"
        if len(seeds) > 1:
            rows = []
            for name in per_seed[seeds[0]]:
                tr = [per_seed[s][name]["train_objective"][-1] for s in seeds]
                va = [per_seed[s][name]["val_objective"][-1] for s in seeds]
                te = [per_seed[s][name]["test"]["cost_ratio"] for s in seeds]
                rows.append([name, float(np.mean(tr)), float(np.mean(va)), float(np.mean(te)), *te])
            text += f"Over data seeds {seeds} (means, then the test cost ratio per seed):\n\n"
            text += markdown_table(
                [
                    "learner",
                    "train objective",
                    "val objective",
                    "test cost ratio",
                    *[f"seed {s}" for s in seeds],
                ],
                rows,
            )
            text += "\n"
            all_results[title + " (seeds)"] = {
                "seeds": seeds,
                "per_seed": {s: {k: v["test"] for k, v in per_seed[s].items()} for s in seeds},
            }
    text += (
        f"Expert: {a.expert}. Linear MMP ran {stages * inner} subgradient steps; each MmpBoost stage ran {inner} "
        "(r/sqrt(t), r = 0.3, restarted per stage; lambda = 1e-3; Algorithm 10's projection).\n"
    )
    save(out, "MmpBoost vs linear MMP (Fig. 6.8)", all_results, text)

    plt = pyplot()
    fig, ax = plt.subplots(len(settings), 3, figsize=(16, 4.5 * len(settings)), squeeze=False)
    for row, title in enumerate(settings):
        for name, r in all_results[title].items():
            ax[row, 0].plot(r["steps"][1:], r["train_objective"][1:], label=name)
            ax[row, 1].plot(r["steps"], r["val_plan_loss"], label=name)
            ax[row, 2].plot(r["steps"], r["val_objective"], label=name)
        ax[row, 0].set(
            xlabel="subgradient steps", ylabel="train objective (Eq. 6.1)", title=f"{title}: objective"
        )
        ax[row, 1].set(
            xlabel="subgradient steps", ylabel="loss along the learned plan", title="held-out loss"
        )
        ax[row, 2].set(xlabel="subgradient steps", ylabel="validation objective", title="held-out objective")
        ax[row, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=110)

    fig, ax = plt.subplots(len(settings), 2, figsize=(13, 4 * len(settings)), squeeze=False)
    for row, (title, (models, test)) in enumerate(selected.items()):
        ex = test[0]
        for k, name in enumerate(("linear MMP", "MmpBoost (trees, 10 leaves)")):
            draw_costmap(ax[row, k], models[name], ex, f"{title}: {name} (red: expert, green: learned)")
    fig.tight_layout()
    fig.savefig(out / "costmaps.png", dpi=90)


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
