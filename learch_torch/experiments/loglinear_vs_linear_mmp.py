"""Reproduction (a), thesis Fig. 6.1 and 6.2 (6.4.2): log-linear LEARCH against linear MMP on navigation.

Fig. 6.1 used grayscale Gaussian-smoothing features only (here: grayscale, its blurs at sigma 1, 3, 5, 7, 9, a
constant); Fig. 6.2 "a stronger feature set" (here: the task's full colour/HSV/blur/texture features). Claims
checked: log-linear LEARCH reaches, within 20 iterations, an MMP objective below linear MMP's value after 300
iterations (Fig. 6.2); it converges within about 6 iterations; linear MMP's best linear cost has a small
dynamic range and plans close to the straight line (Fig. 6.1). Linear MMP is run both ways the thesis ran it:
the subgradient method with Algorithm 10's projection (Fig. 6.2's caption), and functional gradient boosting of
linear hypotheses with costs truncated at a minimum (6.4.2's text). Every learner's step size is tried from a
small grid and the run with the best final validation cost ratio is reported (all runs are in the table).

    python scripts/repro_loglinear_vs_linear_mmp.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from learch_torch.core import AdditiveLearch, StepSize, Trainer
from learch_torch.core.evaluation import evaluate, example_costs
from learch_torch.core.learners.linear_mmp import LinearMMP, SubgradientStep
from learch_torch.core.learners.loglinear import LogLinearLearch
from learch_torch.core.regressors import LinearRegressor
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
from learch_torch.tasks.navigation.metrics import path_match

LOGLIN, LINEAR, BOOST = (
    "log-linear LEARCH",
    "linear MMP (subgradient + Alg. 10)",
    "linear MMP (linear boosting + truncation)",
)


def experiment(
    task: Any, its_log: int, its_lin: int, grid_log: Any, grid: Any
) -> tuple[dict[str, Any], str, dict[str, Any], list[Any]]:
    """All three learners with their step-size grids on one task; returns (results, table, selected runs)."""
    train, val, test = task.examples("train"), task.examples("val"), task.examples("test")
    runs, grid_rows = {}, []
    warm_up(train, val, task)

    def sweep(name, make, iterations, values, describe):
        best = None
        for v in values:
            with Timer() as t:
                res = Trainer(
                    iterations=iterations,
                    eval_every=max(1, iterations // 60),  # validation on about 60 iterations of each run
                    checkpoint_dir="",
                    progress=False,
                    train_metrics=False,
                ).fit(make(v), train, val, hooks=task)
            score = res.history[-1]["val/cost_ratio"]
            grid_rows.append([name, v, res.history[-1]["train/objective"], score])
            if best is None or score < best[3]:
                best = (res, t.seconds, describe(v), score)
        runs[name] = best[:3]

    sweep(
        LOGLIN,
        lambda eta: LogLinearLearch(step_size=StepSize("constant", eta)),
        its_log,
        grid_log,
        lambda eta: f"eta = {eta} (constant)",
    )
    sweep(
        LINEAR,
        lambda r: LinearMMP(step_size=SubgradientStep("sqrt", r), l2=1e-3),
        its_lin,
        grid,
        lambda r: f"r/sqrt(t), r = {r}; lambda = 1e-3; averaged iterate",
    )
    sweep(
        BOOST,
        lambda a0: AdditiveLearch(regressor=LinearRegressor(), step_size=StepSize("sqrt", a0), min_cost=0.01),
        its_lin,
        grid,
        lambda a0: f"alpha0/sqrt(t), alpha0 = {a0}; truncated at 0.01",
    )

    rows, results = [], {"runs": {}}
    for name, (res, seconds, setting) in runs.items():
        m = res.model
        costs = example_costs(test, m.score, m.costs_from_score)
        metrics, _, _ = evaluate(test, costs, 0.05, task)
        obj = [h["train/objective"] for h in res.history if "train/objective" in h]
        results["runs"][name] = {
            "setting": setting,
            "seconds": seconds,
            "objective": obj,
            "val_iterations": [h["iteration"] for h in res.history if "val/cost_ratio" in h],
            "val_cost_ratio": [h["val/cost_ratio"] for h in res.history if "val/cost_ratio" in h],
            "test": metrics,
            "dynamic_range": dynamic_range(costs),
        }
        rows.append(
            [
                name,
                len(obj),
                obj[-1],
                metrics["cost_ratio"],
                metrics["path_match"],
                metrics["straight_match"],
                dynamic_range(costs),
                seconds,
                setting,
            ]
        )
    base, _, _ = evaluate(test, [np.ones(ex.num_elements) for ex in test], 0.05, task)
    rows.append(
        ["uniform costs (straight line)", 0, "", base["cost_ratio"], base["path_match"], 1.0, 1.0, 0.0, ""]
    )
    straight = task._straight_plans(test)
    expert_straight = np.mean(
        [
            path_match(ex.info["path"], s, ex.info["shape"], task.match_radius)
            for ex, s in zip(test, straight, strict=True)
        ]
    )
    rows.append(
        ["expert (the demonstrations)", "", "", 1.0, 1.0, float(expert_straight), "", "", "hidden costs"]
    )

    log_obj = results["runs"][LOGLIN]["objective"]
    lin_final = results["runs"][LINEAR]["objective"][-1]
    below = [i + 1 for i, v in enumerate(log_obj) if v < lin_final]
    span = abs(log_obj[0] - log_obj[-1])
    conv = next(i + 1 for i in range(len(log_obj)) if abs(log_obj[i] - log_obj[-1]) <= 0.05 * span)
    results["claims"] = {
        "loglinear_below_linear_mmp_final": below[0] if below else None,
        "loglinear_within_5pct_of_final_at": conv,
        "straight_match": {k: v["test"]["straight_match"] for k, v in results["runs"].items()},
        "test_cost_ratio": {k: v["test"]["cost_ratio"] for k, v in results["runs"].items()},
    }
    results["grid"] = grid_rows
    table = markdown_table(
        [
            "learner",
            "iterations",
            "final train objective (Eq. 6.1)",
            "test cost ratio",
            "test path match",
            "match with straight line",
            "cost dynamic range (p95/p5)",
            "seconds",
            "setting",
        ],
        rows,
    )
    table += (
        f"\nLog-linear LEARCH first below linear MMP's {len(results['runs'][LINEAR]['objective'])}-iteration "
        f"objective ({lin_final:.4g}) at iteration {below[0] if below else 'never'}; within 5% of its own final "
        f"value from iteration {conv}.\n\nStep sizes tried (selected by the final validation cost ratio):\n\n"
    )
    table += markdown_table(
        ["learner", "step parameter", "final train objective", "final val cost ratio"], grid_rows
    )
    return results, table, runs, test


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_loglinear_vs_linear_mmp.py``."""
    return quick_parser(__doc__, "outputs/repro/loglinear_vs_linear_mmp", threads="torch threads")


def run(a: argparse.Namespace) -> None:
    """Run the study; write ``results.json``, ``table.md`` and the plots into ``--out``."""
    out = start(a)
    if a.quick:
        size = {"train": 2, "val": 1, "test": 2, "size": 32}
        its = {"its_log": 4, "its_lin": 12, "grid_log": (1.0,), "grid": (0.3,)}
    else:
        size = {"train": 8, "val": 4, "test": 8, "size": 96}
        its = {"its_log": 20, "its_lin": 300, "grid_log": (0.5, 1.0, 2.0), "grid": (0.1, 0.3, 1.0)}
    settings = {"grayscale features (Fig. 6.1)": True, "full features (Fig. 6.2)": False}
    all_results, text, selected = {}, "", {}
    for title, gray in settings.items():
        task = navigation(**size, grayscale=gray)
        results, table, runs, test = experiment(task, **its)
        all_results[title] = results
        selected[title] = (runs, test)
        text += f"## {title}\n\n{table}\n"
    save(out, "Log-linear LEARCH vs linear MMP (Fig. 6.1, 6.2)", all_results, text)

    plt = pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    for row, (title, results) in enumerate(all_results.items()):
        for name, r in results["runs"].items():
            ax[row, 0].plot(np.arange(1, len(r["objective"]) + 1), r["objective"], label=name)
            ax[row, 1].plot(r["val_iterations"], r["val_cost_ratio"], label=name)
        ax[row, 0].axhline(results["runs"][LINEAR]["objective"][-1], ls="--", c="gray", lw=0.8)
        ax[row, 0].set(xscale="log", xlabel="iteration", ylabel="train objective (Eq. 6.1)", title=title)
        ax[row, 1].set(xscale="symlog", xlabel="iteration", ylabel="validation cost ratio", title=title)
        ax[row, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=110)

    fig, ax = plt.subplots(2, 3, figsize=(18, 7))
    for row, (title, (runs, test)) in enumerate(selected.items()):
        ex = test[0]
        for k, name in enumerate((LOGLIN, LINEAR, BOOST)):
            draw_costmap(
                ax[row, k],
                runs[name][0].model,
                ex,
                f"{title}: {name}\n(held-out map; red: expert, green: learned)",
            )
    fig.tight_layout()
    fig.savefig(out / "costmaps.png", dpi=90)


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
