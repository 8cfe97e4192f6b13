"""A cheap scan of the novelty prior's settings on models already trained (docs/learners.md).

Loads the best models saved by ``scripts/sweep_rare_terrain.py --save-models DIR`` (trained without the prior),
fits :func:`~learch_torch.core.regressors.fit_novelty` to each seed's demonstrated training features, adds
``weight * novelty(x)`` to the learned score and reports the held-out cost ratio per setting (mean, worst seed,
worst path). Training with the prior (``learner.novelty``) lets the steps correct it where plans show it wrong,
so this is a proxy to narrow the grid, not the measurement; use selection seeds only (not 10-14).

    python scripts/sweep_novelty.py --models /tmp/models --seeds 3 4 5 --out scan.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from learch_torch.core import CostFunction
from learch_torch.core.regressors import fit_novelty
from learch_torch.experiments.common import REPO_ROOT
from learch_torch.planning import plan_many
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.metrics import cost_ratio

ROOT = REPO_ROOT


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/sweep_novelty.py``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", required=True)
    p.add_argument("--learner", default="exp_learch")
    p.add_argument("--seeds", type=int, nargs="+", default=[3, 4, 5])
    p.add_argument("--split", default="test")
    p.add_argument("--quantiles", type=float, nargs="+", default=[0.5, 0.75, 0.9, 0.97])
    p.add_argument("--weights", type=float, nargs="+", default=[0.0, 0.5, 1.0, 2.0, 4.0])
    p.add_argument("--clusters", type=int, nargs="+", default=[32])
    p.add_argument("--out", required=True)
    return p


def run(a: argparse.Namespace) -> None:
    """Score every novelty-prior setting on the saved models of every seed; write the results to ``--out``."""
    torch.set_num_threads(1)
    tcfg = OmegaConf.load(ROOT / "conf" / "task" / "navigation.yaml")
    gen = dict(OmegaConf.to_container(tcfg.data.generated))
    res: dict[str, dict[int, list[float]]] = {}
    for seed in a.seeds:
        path = Path(a.models) / f"{a.learner}_{seed}.pt"
        if not path.exists():
            print(f"skip seed {seed}: no {path}")
            continue
        model = CostFunction.from_state_dict(torch.load(path, weights_only=True))
        task = NavigationTask(
            data={"generated": {**gen, "seed": seed}},
            loss_scale=float(tcfg.loss_scale),
            loss_radius=float(tcfg.loss_radius),
        )
        train, test = task.examples("train"), task.examples(a.split)
        rows = torch.cat([model.standardizer(ex.features[torch.as_tensor(ex.demo.indices)]) for ex in train])
        scores = [model.score(b) for b in test.blocks]
        for q, k in itertools.product(a.quantiles, a.clusters):
            nov = fit_novelty(rows, torch.Generator().manual_seed(seed), clusters=k, quantile=q, cap=4.0)
            h = [model.evaluate(nov, b) for b in test.blocks]
            for w in a.weights:
                costs = test.split(
                    [model.costs_from_score(s + w * hb).numpy() for s, hb in zip(scores, h, strict=True)]
                )
                plans = plan_many([ex.planner for ex in test], costs)
                ratios = [
                    cost_ratio(ex.info["hidden_costs"], pl.path, ex.info["path"])
                    for ex, pl in zip(test, plans, strict=True)
                ]
                res.setdefault(f"q={q} k={k} w={w}", {})[seed] = ratios
        print(f"seed {seed} done", flush=True)
    summary = {}
    for key, per in res.items():
        means = [float(np.mean(r)) for r in per.values()]
        summary[key] = {
            "mean": float(np.mean(means)),
            "worst_seed": float(max(means)),
            "worst_path": float(max(max(r) for r in per.values())),
            "per_seed": means,
        }
    for key, s in sorted(summary.items(), key=lambda kv: kv[1]["mean"]):
        print(
            f"{key:22s} mean {s['mean']:.3f} worst seed {s['worst_seed']:.3f} worst path {s['worst_path']:.2f}"
        )
    Path(a.out).write_text(json.dumps({"summary": summary, "ratios": res}, indent=1))


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
