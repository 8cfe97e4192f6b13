"""Footstep prediction against the baselines a user tries first, with paired standard errors per decision.

For each data seed the task's documented default (``experiment=footstep``: conf/task/footstep.yaml, 8 training,
2 validation and 4 test boards, squared loss at scale 0.3; conf/learner/exp_learch.yaml with
conf/regressor/mlp_ensemble.yaml, novelty 1.0) is trained for ``--iterations`` iterations (15 by default, as the
table of docs/footstep.md; the final model) and scored per test decision against three rules fitted on the
training boards only (:mod:`learch_torch.tasks.footstep.baselines`): the nominal foothold, the best fixed offset
and the nearest training decision. Nothing is chosen here: every setting is the shipped default (its loss scale
was chosen on validation seed 100), and the reported seeds 0, 1, 2 are disjoint from it.

Per metric the table gives each method's mean over all test decisions pooled across seeds, and per baseline the
paired difference learned - baseline per decision: its mean, its standard error over the pooled decisions, and
the per-seed mean differences (mean and worst seed).

    python scripts/repro_footstep_baselines.py                 # seeds 0 1 2, the docs/results table
    python scripts/repro_footstep_baselines.py --quick         # tiny boards, 2 iterations (the test)
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
from typing import Any

import numpy as np
import torch

from learch_torch.core import Example, Trainer
from learch_torch.experiments.common import configured_learner, markdown_table, quick_parser, save, start
from learch_torch.experiments.common_baselines import paired as paired_difference
from learch_torch.tasks.footstep import FootstepTask

BASELINES = ("nominal", "fixed_offset", "nearest_neighbour")
# metric -> +1 where higher is better (within 2 cm), -1 where lower is better
METRICS = {"foothold_error_cm": -1, "within_2cm": 1, "regret": -1, "cost_ratio": -1}
# the final model, quiet, one torch thread and a fixed regressor seed (bitwise-repeatable under load)
TRAINER = {"checkpoint_dir": "", "progress": False, "train_metrics": False, "seed": 0, "torch_threads": 1}
WHERE = "where"  # the per-decision grouping of run_seed, not a method
QUICK = {"num_train": 2, "num_val": 1, "num_test": 1, "length": 1.2, "width": 0.8, "sequences_per_board": 1}


def decision_metrics(examples: list[Example], picks: np.ndarray, within: float) -> dict[str, np.ndarray]:
    """Per decision: foothold error (cm), within ``within`` (0/1), regret and cost ratio of the candidates
    ``picks`` in the expert's hidden cost (the task's metrics, not averaged)."""
    pred = np.stack([ex.info["candidates"][int(k)] for ex, k in zip(examples, picks, strict=True)])
    err = np.linalg.norm(pred - np.stack([ex.info["chosen"] for ex in examples]), axis=1)
    got = np.array([ex.info["hidden_costs"][int(k)] for ex, k in zip(examples, picks, strict=True)])
    ref = np.array([ex.info["hidden_costs"][ex.info["demo_index"]] for ex in examples])
    return {
        "foothold_error_cm": 100 * err,
        "within_2cm": (err <= within + 1e-9).astype(float),
        "regret": got - ref,
        "cost_ratio": got / ref,
    }


def run_seed(seed: int, iterations: int, generated: dict[str, Any]) -> dict[str, dict[str, np.ndarray]]:
    """Train the default learner on one data seed; per method the per-decision test metrics."""
    task = FootstepTask(data={"generated": {**generated, "seed": seed}})
    train, test = task.examples("train"), task.examples("test")
    trainer = Trainer(iterations=iterations, eval_every=max(iterations, 1), **TRAINER)
    model = trainer.fit(configured_learner("exp_learch"), train, task.examples("val"), hooks=task).model
    with torch.no_grad():
        costs = test.split([model.costs(test.blocks[0]).cpu().numpy()])
    picks = {"learned": np.array([int(np.argmin(c)) for c in costs])}
    for name, rule in task.baselines(train, test).items():
        picks[name] = np.array([int(np.argmin(c)) for c in rule])
    out = {name: decision_metrics(list(test), k, task.within) for name, k in picks.items()}
    # where the kinematic default is as cheap as the expert's own choice in the hidden cost (flat ground)
    out[WHERE] = {"nominal_free": (out["nominal"]["regret"] <= 1e-9).astype(float)}
    return out


def methods(per_seed: list[dict[str, dict[str, np.ndarray]]]) -> list[str]:
    """The methods scored (learned first, then the baselines), without the per-decision grouping."""
    return [k for k in per_seed[0] if k != WHERE]


def breakdown(per_seed: list[dict[str, dict[str, np.ndarray]]]) -> tuple[dict[str, Any], str]:
    """Learned against the nominal foothold on the decisions where the nominal foothold costs no more than the
    expert's choice in the hidden cost (regret <= 0: flat ground) and on the rest: share of decisions, mean foothold error and regret of each, and the paired regret difference."""
    at = np.concatenate([s[WHERE]["nominal_free"] for s in per_seed]) > 0.5
    res, rows = {}, []
    for label, mask in (("nominal regret <= 0", at), ("nominal regret > 0", ~at)):
        cell: dict[str, float] = {"share": float(mask.mean())}
        for name in ("learned", "nominal"):
            for m in ("foothold_error_cm", "regret"):
                cell[f"{name}/{m}"] = float(np.concatenate([s[name][m] for s in per_seed])[mask].mean())
        d = np.concatenate([s["learned"]["regret"] - s["nominal"]["regret"] for s in per_seed])[mask]
        cell["regret_diff"], cell["regret_diff_se"] = float(d.mean()), float(d.std(ddof=1) / np.sqrt(len(d)))
        res[label] = cell
        rows.append([label, *cell.values()])
    header = ["decisions", "share", "learned error (cm)", "learned regret", "nominal error (cm)",
              "nominal regret", "regret learned - nominal", "paired SE"]  # fmt: skip
    return res, markdown_table(header, rows)


def paired(per_seed: list[dict[str, dict[str, np.ndarray]]], base: str, metric: str) -> dict[str, float]:
    """Paired difference learned - ``base`` per decision
    (:func:`~learch_torch.experiments.common_baselines.paired`, signed by :data:`METRICS`)."""
    return paired_difference(per_seed, "learned", base, metric, METRICS[metric])


def summarise(per_seed: list[dict[str, dict[str, np.ndarray]]]) -> tuple[dict[str, Any], str]:
    """The results dict and the markdown table (one row per baseline x metric)."""
    means = {
        name: {m: float(np.concatenate([s[name][m] for s in per_seed]).mean()) for m in METRICS}
        for name in methods(per_seed)
    }
    medians = {
        name: float(np.median(np.concatenate([s[name]["regret"] for s in per_seed])))
        for name in methods(per_seed)
    }
    rows, res = [], {}
    for base in (b for b in BASELINES if b in per_seed[0]):
        for m in METRICS:
            p = paired(per_seed, base, m)
            res[f"{base}/{m}"] = p
            wins = "yes" if p["z"] >= 2 else "no"
            rows.append(
                [base, m, means["learned"][m], means[base][m], p["mean"], p["se"], p["seed_mean"],
                 p["seed_worst"], p["z"], wins]
            )  # fmt: skip
    header = [
        "baseline", "metric", "learned", "baseline", "learned - baseline", "paired SE", "per-seed mean",
        "worst seed", "favours learned (SEs)", "learned wins by >= 2 SE",
    ]  # fmt: skip
    table = markdown_table(header, rows)
    table += "\nmedian regret per decision: " + ", ".join(f"{k} {v:.3f}" for k, v in medians.items()) + "\n"
    where, where_table = breakdown(per_seed)
    table += "\n" + where_table
    return {"means": means, "median_regret": medians, "paired": res, "where": where}, table


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_footstep_baselines.py``."""
    p = quick_parser(__doc__, "outputs/repro_footstep_baselines", threads="torch threads (default 1)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--iterations", type=int, default=15)
    return p


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line), run every seed, write results.json, table.md and plot.png."""
    a = parser().parse_args(argv)
    out = start(a)
    seeds, iterations, generated = (a.seeds[:1], 2, QUICK) if a.quick else (a.seeds, a.iterations, {})
    per_seed = []
    for seed in seeds:
        per_seed.append(run_seed(seed, iterations, generated))
        print(json.dumps({"seed": seed, "decisions": len(per_seed[-1]["learned"]["regret"])}), flush=True)
    results, table = summarise(per_seed)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout
    results.update(
        seeds=seeds,
        iterations=iterations,
        decisions=[len(s["learned"]["regret"]) for s in per_seed],
        commit=commit.strip(),
        machine=platform.node(),
    )
    plot(out, per_seed)
    save(out, "Footstep: learned against the baselines (paired per test decision)", results, table)


def plot(out: Any, per_seed: list[dict[str, dict[str, np.ndarray]]]) -> None:
    """Sorted per-decision regret of every method (pooled over seeds): where the learner wins and loses."""
    from learch_torch.experiments.common import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for name in methods(per_seed):
        r = np.sort(np.concatenate([s[name]["regret"] for s in per_seed]))
        ax.plot(np.linspace(0, 1, len(r)), r, label=name)
    ax.set_yscale("symlog", linthresh=0.1)
    ax.set_xlabel("fraction of test decisions")
    ax.set_ylabel("regret (hidden expert cost)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=100)
    plt.close(fig)
