"""Reproduction (e): exponentiated against additive LEARCH on navigation, and every learner side by side on the
same held-out maps: cost ratio, path match, training time, model size, inference time.

Data: generated navigation worlds (road expert) with the task's full features. Every learner is the Hydra
option's class with its shipped defaults, except where noted in the table (iterations, steps); the distilled
row compresses the exponentiated model into one network (thesis 11.2).

    python scripts/repro_learners_navigation.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from _repro import Timer, markdown_table, navigation, out_dir, save, set_threads, warm_up  # noqa: E402

from learch_torch.core import (  # noqa: E402
    AdditiveLearch,
    ExponentiatedLearch,
    MLPEnsembleRegressor,
    StepSize,
    Trainer,
)
from learch_torch.core.bundle import FunctionalBundle  # noqa: E402
from learch_torch.core.distill import distill, parameter_count  # noqa: E402
from learch_torch.core.evaluation import evaluate, example_costs  # noqa: E402
from learch_torch.core.linear_mmp import LinearMMP, SubgradientStep  # noqa: E402
from learch_torch.core.loglinear import LogLinearLearch  # noqa: E402
from learch_torch.core.mmpboost import MmpBoost  # noqa: E402
from learch_torch.core.regressors import LinearCombination, TreeRegressor  # noqa: E402


def size_of(model) -> tuple[int, int]:
    """(parameters, functions evaluated per cost query)."""
    fns = 0
    for term in model.terms:
        if isinstance(term.fn, LinearCombination):
            fns += len(term.fn.components) + int(term.fn.linear)
        else:
            fns += 1
    return parameter_count(model), fns


def inference_seconds(model, blocks) -> float:
    t0 = time.perf_counter()
    for b in blocks:
        model.costs(b)
    return (time.perf_counter() - t0) / len(blocks)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a tiny version (seconds), for tests")
    p.add_argument("--out", default="outputs/repro/learners_navigation")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--seeds", type=int, default=None, help="worlds for exp vs additive (3; quick: 1)")
    a = p.parse_args()
    a.seeds = a.seeds or (1 if a.quick else 3)
    set_threads(a.threads)
    out = out_dir(a.out)
    if a.quick:
        size = {"train": 2, "val": 1, "test": 2, "size": 32}
        its, lin_its, stages, reg = 2, 6, 2, MLPEnsembleRegressor(members=2, hidden=4, steps=20)
        distill_kw = {"hidden": 16, "steps": 50, "samples": 2000}
    else:
        size = {"train": 8, "val": 4, "test": 8, "size": 96}
        its, lin_its, stages, reg = 20, 100, 10, MLPEnsembleRegressor()
        distill_kw = {"hidden": 64, "steps": 1500, "samples": 20000}
    task = navigation(**size)
    train, val, test = task.examples("train"), task.examples("val"), task.examples("test")
    inner = 10 if not a.quick else 3
    learners = {
        "exp_learch (MLP ensemble)": (
            ExponentiatedLearch(regressor=reg, step_size=StepSize("sqrt", 1.0)),
            its,
            f"{its} its, alpha0/sqrt(t), alpha0 = 1",
        ),
        "additive (MLP ensemble, truncated)": (
            AdditiveLearch(regressor=reg, step_size=StepSize("sqrt", 0.5), min_cost=0.01),
            its,
            f"{its} its, alpha0 = 0.5, min cost 0.01",
        ),
        "loglinear": (LogLinearLearch(step_size=StepSize("constant", 0.5)), its, f"{its} its, eta = 0.5"),
        "linear_mmp": (
            LinearMMP(step_size=SubgradientStep("sqrt", 0.3), l2=1e-3),
            lin_its,
            f"{lin_its} its, r = 0.3, averaged",
        ),
        "mmpboost (trees, 10 leaves)": (
            MmpBoost(
                regressor=TreeRegressor(), inner_iterations=inner, step_size=SubgradientStep("sqrt", 0.3)
            ),
            stages,
            f"{stages} stages x {inner} steps",
        ),
        "mmpboost (MLP ensemble)": (
            MmpBoost(regressor=reg, inner_iterations=inner, step_size=SubgradientStep("sqrt", 0.3)),
            stages,
            f"{stages} stages x {inner} steps",
        ),
        "bundle (MLP ensemble)": (FunctionalBundle(regressor=reg, l2=2.0), its, f"{its} its, lambda = 2"),
        "bundle, function values (11.2)": (
            FunctionalBundle(regressor=reg, l2=50.0, variant="values"),
            its,
            f"{its} its, lambda = 50",
        ),
    }
    warm_up(train, val, task)
    blocks = list({id(ex.features): ex.features for ex in test}.values())
    rows, results, curves, models = [], {}, {}, {}

    def report(name, model, seconds, setting, history=None):
        costs = example_costs(test, model.score, model.costs_from_score)
        m, _, _ = evaluate(test, costs, 0.05, task)
        params, fns = size_of(model)
        inf = inference_seconds(model, blocks)
        results[name] = {**m, "seconds": seconds, "parameters": params, "functions": fns, "inference": inf}
        rows.append(
            [name, m["cost_ratio"], m["path_match"], m["objective"], seconds, params, fns, inf * 1e3, setting]
        )
        if history is not None:
            curves[name] = [r["val/cost_ratio"] for r in history]
            results[name]["val_cost_ratio"] = curves[name]

    for name, (learner, iterations, setting) in learners.items():
        with Timer() as t:
            res = Trainer(iterations=iterations, checkpoint_dir="", progress=False, train_metrics=False).fit(
                learner, train, val, hooks=task
            )
        models[name] = res.model
        report(name, res.model, t.seconds, setting, res.history)
    teacher = models["exp_learch (MLP ensemble)"]
    with Timer() as t:
        student, drep = distill(
            teacher,
            [ex.features for ex in train],
            [ex.features for ex in val],
            generator=torch.Generator().manual_seed(0),
            **distill_kw,
        )
    report(
        "exp_learch distilled (one network)",
        student,
        t.seconds,
        f"{distill_kw['hidden']} tanh units; log-cost RMSE {drep.rmse_heldout:.3f} held out (std {drep.score_std:.3f})",
    )
    results["distillation"] = drep.as_dict()
    uniform = [np.ones(ex.num_elements) for ex in test]
    base, _, _ = evaluate(test, uniform, 0.05, task)
    rows.append(
        [
            "uniform costs (straight line)",
            base["cost_ratio"],
            base["path_match"],
            base["objective"],
            0,
            0,
            0,
            0,
            "",
        ]
    )
    table = markdown_table(
        [
            "learner",
            "test cost ratio",
            "test path match",
            "test objective",
            "training seconds",
            "parameters",
            "functions per query",
            "inference ms per map",
            "setting",
        ],
        rows,
    )
    table += (
        f"\n{len(train)} training demonstrations on {len(train) // 3} maps, {len(test)} held-out demonstrations "
        f"on {len(blocks)} maps of {int(np.sqrt(blocks[0].shape[0]))}^2 cells; torch threads {torch.get_num_threads()}.\n"
    )
    # Exponentiated vs additive on more worlds (the single split above is small).
    seed_rows = []
    for seed in range(1, a.seeds):
        stask = navigation(**size, seed=seed)
        s_train, s_val, s_test = stask.examples("train"), stask.examples("val"), stask.examples("test")
        row = [seed]
        for name in ("exp_learch (MLP ensemble)", "additive (MLP ensemble, truncated)"):
            learner = learners[name][0]  # stateless between fits
            res = Trainer(iterations=its, checkpoint_dir="", progress=False, train_metrics=False).fit(
                learner, s_train, s_val, hooks=stask
            )
            costs = example_costs(s_test, res.model.score, res.model.costs_from_score)
            row.append(evaluate(s_test, costs, 0.05, stask)[0]["cost_ratio"])
        seed_rows.append(row)
    if seed_rows:
        first = [
            0,
            results["exp_learch (MLP ensemble)"]["cost_ratio"],
            results["additive (MLP ensemble, truncated)"]["cost_ratio"],
        ]
        seed_rows = [first, *seed_rows]
        seed_rows.append(["mean", *np.mean([r[1:] for r in seed_rows], axis=0).tolist()])
        table += (
            "\nExponentiated vs additive LEARCH, test cost ratio per data seed (worlds):\n\n"
            + markdown_table(["data seed", "exp_learch", "additive"], seed_rows)
        )
        results["exp_vs_additive_seeds"] = seed_rows
    save(
        out,
        "Every learner on the same held-out navigation maps",
        results,
        table,
        " ".join(["python", *sys.argv]),
    )

    fig, ax = plt.subplots(1, 2, figsize=(13, 4.5))
    for name in ("exp_learch (MLP ensemble)", "additive (MLP ensemble, truncated)"):
        ax[0].plot(curves[name], label=name)
    ax[0].set(xlabel="iteration", ylabel="validation cost ratio", title="exponentiated vs additive LEARCH")
    ax[0].legend(fontsize=8)
    names = [r[0] for r in rows[:-1]]
    ax[1].barh(names, [results[n]["cost_ratio"] for n in names], color="tab:blue")
    ax[1].axvline(base["cost_ratio"], color="gray", ls="--", label="uniform costs")
    ax[1].axvline(1.0, color="k", lw=0.8)
    ax[1].set(xlabel="held-out cost ratio (lower is better)", title="all learners")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=110)


if __name__ == "__main__":
    main()
