"""Reproduction (e): exponentiated against additive LEARCH on navigation, and every learner side by side on the
same held-out maps: cost ratio, path match, training time, model size, inference time.

Data: generated navigation worlds (road expert) with the task's full features. Every learner is built from its Hydra
option (conf/learner/NAME.yaml) with its shipped defaults, except where noted in the table (iterations, stages); the distilled
row compresses the exponentiated model into one network (thesis 11.2).

    python scripts/repro_learners_navigation.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
import torch

from learch_torch.core import MLPEnsembleRegressor, Trainer
from learch_torch.core.distill import distill, parameter_count
from learch_torch.core.evaluation import evaluate, example_costs
from learch_torch.core.regressors import LinearCombination
from learch_torch.experiments.common import (
    Timer,
    configured_learner,
    markdown_table,
    navigation,
    pyplot,
    quick_parser,
    save,
    start,
    warm_up,
)


def size_of(model: Any) -> tuple[int, int]:
    """(parameters, functions evaluated per cost query)."""
    fns = 0
    for term in model.terms:
        if isinstance(term.fn, LinearCombination):
            fns += len(term.fn.components) + int(term.fn.linear)
        else:
            fns += 1
    return parameter_count(model), fns


def inference_seconds(model: Any, blocks: list[torch.Tensor]) -> float:
    """Mean seconds of one ``model.costs`` call over the feature ``blocks``."""
    t0 = time.perf_counter()
    for b in blocks:
        model.costs(b)
    return (time.perf_counter() - t0) / len(blocks)


def learner_table(
    its: int, lin_its: int, stages: int, inner: int, reg: Any
) -> dict[str, tuple[Any, int, str]]:
    """name -> (factory of a fresh learner, iterations, setting): each learner as its Hydra option
    (``conf/learner/NAME.yaml``) gives it, with ``reg`` as the regressor of the MLP-based ones."""
    return {
        "exp_learch (MLP ensemble)": (
            lambda: configured_learner("exp_learch", reg),
            its,
            f"{its} its, shipped defaults (alpha0/sqrt(t), alpha0 = 1, novelty prior 1.0)",
        ),
        "additive (MLP ensemble, truncated)": (
            lambda: configured_learner("additive", reg),
            its,
            f"{its} its, shipped defaults (alpha0/sqrt(t), alpha0 = 0.5, min cost 0.01)",
        ),
        "loglinear": (
            lambda: configured_learner("loglinear", reg),
            its,
            f"{its} its, shipped defaults (eta = 0.5/sqrt(t))",
        ),
        "linear_mmp": (
            lambda: configured_learner("linear_mmp", reg),
            lin_its,
            f"{lin_its} its, shipped defaults (r/sqrt(t), r = 0.3, averaged)",
        ),
        "mmpboost (trees, 10 leaves)": (
            lambda: configured_learner(
                "mmpboost", sets=[f"learner.inner_iterations={inner}"], regressor_name="tree"
            ),
            stages,
            f"{stages} stages x {inner} steps",
        ),
        "bundle (MLP ensemble)": (
            lambda: configured_learner("bundle", reg),
            its,
            f"{its} its, shipped defaults (lambda = 0.5)",
        ),
        "bundle, function values (11.2)": (
            lambda: configured_learner("bundle", reg, ["learner.variant=values", "learner.l2=50"]),
            its,
            f"{its} its, lambda = 50",
        ),
    }


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_learners_navigation.py``."""
    p = quick_parser(__doc__, "outputs/repro/learners_navigation", threads="torch threads")
    p.add_argument("--seeds", type=int, default=None, help="data seeds (worlds) to repeat on (3; quick: 1)")
    return p


def run(a: argparse.Namespace) -> None:
    """Run the study; write ``results.json``, ``table.md`` and the plots into ``--out``."""
    seeds = list(range(a.seeds or (1 if a.quick else 3)))
    out = start(a)
    if a.quick:
        size = {"train": 2, "val": 1, "test": 2, "size": 32}
        learners = learner_table(2, 6, 2, 3, MLPEnsembleRegressor(members=2, hidden=4, steps=20))
        distill_kw = {"hidden": 16, "steps": 50, "samples": 2000}
    else:
        size = {"train": 8, "val": 4, "test": 8, "size": 96}
        learners = learner_table(20, 100, 10, 10, MLPEnsembleRegressor())
        distill_kw = {"hidden": 64, "steps": 1500, "samples": 20000}
    per_seed: dict[str, list[dict]] = {}
    curves, first = {}, {}
    for seed in seeds:
        task = navigation(**size, seed=seed)
        train, val, test = task.examples("train"), task.examples("val"), task.examples("test")
        blocks = list({id(ex.features): ex.features for ex in test}.values())
        warm_up(train, val, task)

        def measure(name, model, seconds, task=task, test=test, blocks=blocks):
            costs = example_costs(test, model.score, model.costs_from_score)
            m, _, _ = evaluate(test, costs, 0.05, task)
            params, fns = size_of(model)
            row = {**m, "seconds": seconds, "parameters": params, "functions": fns}
            row["inference_ms"] = inference_seconds(model, blocks) * 1e3
            per_seed.setdefault(name, []).append(row)

        for name, (make, iterations, _) in learners.items():
            with Timer() as t:
                res = Trainer(
                    iterations=iterations, checkpoint_dir="", progress=False, train_metrics=False
                ).fit(make(), train, val, hooks=task)
            measure(name, res.model, t.seconds)
            if seed == seeds[0]:
                curves[name] = [r["val/cost_ratio"] for r in res.history]
                first[name] = res.model
            if name == "exp_learch (MLP ensemble)":
                with Timer() as t:
                    student, drep = distill(
                        res.model,
                        [ex.features for ex in train],
                        [ex.features for ex in val],
                        generator=torch.Generator().manual_seed(0),
                        **distill_kw,
                    )
                measure("exp_learch distilled (one network)", student, t.seconds)
                per_seed["exp_learch distilled (one network)"][-1]["distill"] = drep.as_dict()
        uniform = [np.ones(ex.num_elements) for ex in test]
        base, _, _ = evaluate(test, uniform, 0.05, task)
        per_seed.setdefault("uniform costs (straight line)", []).append(
            {**base, "seconds": 0.0, "parameters": 0, "functions": 0, "inference_ms": 0.0}
        )

    settings = {name: setting for name, (_, _, setting) in learners.items()}
    d = per_seed["exp_learch distilled (one network)"]
    settings["exp_learch distilled (one network)"] = (
        f"{distill_kw['hidden']} tanh units, fitted to the exp_learch log-cost; held-out log-cost RMSE "
        + ", ".join(f"{r['distill']['rmse_heldout']:.3f}" for r in d)
        + " (std "
        + ", ".join(f"{r['distill']['score_std']:.3f}" for r in d)
        + ")"
    )
    rows = []
    for name, runs in per_seed.items():
        ratio = [r["cost_ratio"] for r in runs]
        rows.append(
            [
                name,
                float(np.mean(ratio)),
                float(np.mean([r["path_match"] for r in runs])),
                *ratio,
                float(np.mean([r["seconds"] for r in runs])),
                runs[0]["parameters"],
                runs[0]["functions"],
                float(np.mean([r["inference_ms"] for r in runs])),
                settings.get(name, ""),
            ]
        )
    table = markdown_table(
        [
            "learner",
            "test cost ratio (mean)",
            "test path match (mean)",
            *[f"cost ratio, seed {s}" for s in seeds],
            "training seconds",
            "parameters",
            "functions per query",
            "inference ms per map",
            "setting",
        ],
        rows,
    )
    table += (
        f"\nPer data seed: {size['train']} training maps x 3 demonstrations, {size['test']} held-out maps of "
        f"{size['size']}^2 cells (road expert, full features); torch threads {torch.get_num_threads()}. Sizes "
        "are of seed 0's model; times are means.\n"
    )
    results = {"seeds": seeds, "per_seed": per_seed, "val_cost_ratio_seed0": curves}
    save(out, "Every learner on the same held-out navigation maps", results, table)

    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.5))
    for name in ("exp_learch (MLP ensemble)", "additive (MLP ensemble, truncated)"):
        ax[0].plot(curves[name], label=name)
    ax[0].set(
        xlabel="iteration", ylabel="validation cost ratio (seed 0)", title="exponentiated vs additive LEARCH"
    )
    ax[0].legend(fontsize=8)
    names = [r[0] for r in rows if not r[0].startswith("uniform")]
    means = [r[1] for r in rows if not r[0].startswith("uniform")]
    ax[1].barh(names, means, color="tab:blue")
    ax[1].axvline(rows[-1][1], color="gray", ls="--", label="uniform costs")
    ax[1].axvline(1.0, color="k", lw=0.8)
    ax[1].set(
        xlabel=f"held-out cost ratio, mean over {len(seeds)} worlds (lower is better)", title="all learners"
    )
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=110)


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
