"""Thesis Fig. 8.1 and the MMSR rows of the footstep-heuristic table: regressed MMP vs MMSR vs MMSR + value
features on the learned footstep heuristic (``task=footstep_heuristic``, docs/footstep_heuristic.md).

Per data seed one :class:`~learch_torch.tasks.footstep_heuristic.FootstepHeuristicTask` (generated boards of the
default family: 16 training, 4 validation, 16 test boards, the task table's setting) trains each method through
its own ``fit_steps`` (what ``learch-train`` runs), sharing the boards' optimal plans. After every iteration the
RMS error of the heuristic against the true footstep cost-to-go over every state of the optimal plans is measured
on the training and the held-out test boards (Fig. 8.1); the iterate ``best.pt`` would hold (the largest
validation mean uninflated expansion ratio, the task's ``trainer_defaults``, first of ties) is then evaluated on
the test boards as ``learch-evaluate`` does (expansion ratio over Euclidean, uninflated and best-first; cost
excess over the optimum).

    python scripts/repro_mmsr.py --seeds 1 2 3 --out outputs/mmsr            # the reported seeds
    python scripts/repro_mmsr.py --seeds 11 12 --alpha0 0.1 0.2 0.5 --out outputs/mmsr_tune  # the tuning seeds
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.core.task import FitRun
from learch_torch.engine.selection import improves
from learch_torch.tasks.footstep_heuristic import FootstepHeuristicTask, NavigationHeuristic
from learch_torch.tasks.footstep_heuristic.evaluation import rms_error
from learch_torch.tasks.footstep_heuristic.mmsr import METHODS

MONITOR = "val/uninflated/expansion_ratio_mean"


def heuristic_rms(heuristic: NavigationHeuristic, task: FootstepHeuristicTask, split: str) -> float:
    """RMS error of ``heuristic`` against the true cost-to-go over the plan states of a split's boards."""
    return rms_error(
        lambda d: heuristic(d.heights, d.cell_size, d.lattice, d.query.goal), task.demonstrations(split)
    )


def run_method(
    task: FootstepHeuristicTask, method: str, iterations: int, seed: int = 0, evaluate: bool = True
) -> dict[str, Any]:
    """Train ``method`` on ``task``'s boards for ``iterations`` iterations of its fit.

    Returns:
        ``{"train_rms": [...], "test_rms": [...], "monitor": [...]}`` per iteration 0..iterations, ``best`` (the
        selected iteration) and, with ``evaluate``, ``test`` (:meth:`FootstepHeuristicTask.evaluate_fitted` of
        the selected iterate on the test boards), ``test_last`` (the same of the last iterate) and ``seconds``
        (the fit's wall time).
    """
    task.method = method  # one task per seed: every method reads the same boards' plans
    out: dict[str, Any] = {"train_rms": [], "test_rms": [], "monitor": []}
    best, best_model, start = None, None, time.perf_counter()
    for rep in task.fit_steps(FitRun(iterations, seed, 1)):
        h = rep.model
        assert isinstance(h, NavigationHeuristic)
        out["train_rms"].append(heuristic_rms(h, task, "train"))
        out["test_rms"].append(heuristic_rms(h, task, "test"))
        value = rep.row.get(MONITOR, float("nan"))
        out["monitor"].append(value)
        if np.isfinite(value) and improves(value, best, "max"):  # a copy: the fit goes on changing its model
            best, best_model, out["best"] = value, NavigationHeuristic.from_state_dict(h.state_dict()), rep.t
    out["seconds"] = time.perf_counter() - start
    if evaluate and best_model is not None:
        out["test"] = task.evaluate_fitted(best_model, "test")
        out["test_last"] = task.evaluate_fitted(h, "test")  # last.pt: the final iterate
    return out


def run_seed(
    seed: int, methods: Sequence[str], iterations: int, counts: tuple[int, int, int], **task_kwargs: Any
) -> dict[str, Any]:
    """Every method on one data seed's boards (``counts``: training, validation, test boards)."""
    n_train, n_val, n_test = counts
    data = {"generated": {"num_train": n_train, "num_val": n_val, "num_test": n_test, "seed": seed}}
    task = FootstepHeuristicTask(data=data, **task_kwargs)
    return {m: run_method(task, m, iterations) for m in methods}


def summarise(results: dict[str, dict[str, Any]]) -> str:
    """The Markdown table (per method and seed, then mean and worst over the seeds) and the Fig. 8.1 curves'
    summary (test RMS at iterations 0, 5, 10, ..., mean over the seeds)."""
    cols = (
        "uninflated/expansion_ratio_mean",
        "uninflated/expansion_ratio_median",
        "uninflated/expansion_ratio_worst",
        "uninflated/cost_excess_pct_mean",
        "uninflated/cost_excess_pct_worst",
        "best_first/expansion_ratio_mean",
        "best_first/expansion_ratio_worst",
        "best_first/cost_excess_pct_mean",
        "best_first/cost_excess_pct_worst",
    )
    lines = [
        "| method | data seed | best.pt iteration | test RMS at best | "
        + " | ".join(c.replace("/", " ") for c in cols)
        + " |",
        "|" + "---|" * (len(cols) + 4),
    ]
    methods = [m for m in METHODS if any(m in r for r in results.values())]
    for m in methods:
        for seed, r in sorted(results.items()):
            x = r[m]
            vals = " | ".join(f"{x['test'][c]:.2f}" for c in cols)
            lines.append(f"| {m} | {seed} | {x['best']} | {x['test_rms'][x['best']]:.3f} | {vals} |")
    lines.append("")
    for m in methods:
        rs = [r[m] for r in results.values()]
        ratio = [x["test"]["uninflated/expansion_ratio_mean"] for x in rs]
        worst = [x["test"]["uninflated/expansion_ratio_worst"] for x in rs]
        excess = [x["test"]["uninflated/cost_excess_pct_mean"] for x in rs]
        excess_w = [x["test"]["uninflated/cost_excess_pct_worst"] for x in rs]
        final = [x["test_rms"][-1] for x in rs]
        last = [x["test_last"]["uninflated/expansion_ratio_mean"] for x in rs if "test_last" in x]
        last_excess = [x["test_last"]["uninflated/cost_excess_pct_mean"] for x in rs if "test_last" in x]
        lines.append(
            f"{m}: uninflated ratio mean over seeds {np.mean(ratio):.2f} (seed means {min(ratio):.2f}-"
            f"{max(ratio):.2f}, worst board {min(worst):.2f}); excess {np.mean(excess):.2f} % (worst board "
            f"{max(excess_w):.2f} %); final test RMS {np.mean(final):.3f} (worst seed {max(final):.3f})"
        )
        if last:
            lines.append(
                f"{m} last iterate: uninflated ratio mean {np.mean(last):.2f} (seed means "
                + ", ".join(f"{x:.2f}" for x in last)
                + f"); excess {np.mean(last_excess):.2f} %"
            )
    lines.append("")
    n = len(next(iter(results.values()))[methods[0]]["test_rms"])
    marks = list(range(0, n, 5)) + ([n - 1] if (n - 1) % 5 else [])
    lines.append("test RMS (mean over seeds) at iterations " + ", ".join(map(str, marks)))
    for m in methods:
        curve = np.mean([r[m]["test_rms"] for r in results.values()], axis=0)
        lines.append(f"{m}: " + ", ".join(f"{curve[i]:.3f}" for i in marks))
    return "\n".join(lines)


def plot(results: dict[str, dict[str, Any]], path: Path) -> None:
    """Fig. 8.1: RMS error per iteration, mean over the seeds (band: min-max), train dashed, test solid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    colours = {"regressed_mmp": "tab:blue", "mmsr": "tab:red", "mmsr_value": "tab:green"}
    for m, colour in colours.items():
        if not all(m in r for r in results.values()):
            continue
        for split, style in (("test_rms", "-"), ("train_rms", "--")):
            curves = np.array([r[m][split] for r in results.values()])
            t = np.arange(curves.shape[1])
            label = f"{m} ({split.split('_')[0]})"
            ax.plot(t, curves.mean(0), style, color=colour, label=label)
            if split == "test_rms":
                ax.fill_between(t, curves.min(0), curves.max(0), color=colour, alpha=0.15)
    ax.set_xlabel("iteration")
    ax.set_ylabel("RMS error of the heuristic (footstep cost)")
    ax.set_title(f"Fig. 8.1: seeds {', '.join(map(str, results))}")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def collect(files: Sequence[Path], out: Path) -> int:
    """Merge the per-seed, per-method results of several runs (e.g. one per method) into one table and figure."""
    results: dict[str, dict[str, Any]] = {}
    for f in files:
        if not f.is_file():
            raise SystemExit(f"error: {f} does not exist (a results.json of this script)")
        for seed, methods in json.loads(f.read_text()).items():
            results.setdefault(seed, {}).update(methods)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    text = summarise(results)
    (out / "table.md").write_text(text + "\n")
    plot(results, out / "fig8_1.png")
    print(text)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="data seeds (default 1 2 3)")
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS, help="methods compared")
    p.add_argument("--iterations", type=int, default=20, help="iterations of each fit (20)")
    p.add_argument(
        "--boards", type=int, nargs=3, default=[16, 4, 16], help="train, val, test boards (16 4 16)"
    )
    p.add_argument("--robot", default="biped", choices=("biped", "quadruped"), help="the footstep robot")
    p.add_argument("--alpha0", type=float, nargs="+", default=None, help="task.mmsr.alpha0 values to compare")
    p.add_argument("--epsilon", type=float, default=None, help="task.mmsr.epsilon (default: the task's)")
    p.add_argument("--out", type=Path, default=Path("outputs/mmsr"), help="output folder")
    p.add_argument("--collect", type=Path, nargs="+", help="merge these results.json files (no training)")
    args = p.parse_args(argv)
    if args.collect:
        return collect(args.collect, args.out)
    if args.iterations < 1:
        p.error(f"--iterations must be >= 1, got {args.iterations}")
    args.out.mkdir(parents=True, exist_ok=True)
    for alpha0 in args.alpha0 or [None]:
        mmsr = {k: v for k, v in (("alpha0", alpha0), ("epsilon", args.epsilon)) if v is not None}
        tag = "" if alpha0 is None else f"_alpha{alpha0:g}"
        results = {}
        for seed in args.seeds:
            results[seed] = run_seed(
                seed, args.methods, args.iterations, tuple(args.boards), robot=args.robot, mmsr=mmsr
            )
            print(f"seed {seed}{tag} done", flush=True)
        (args.out / f"results{tag}.json").write_text(json.dumps(results, indent=1, default=float))
        text = summarise(results)
        (args.out / f"table{tag}.md").write_text(text + "\n")
        plot(results, args.out / f"fig8_1{tag}.png")
        print(f"{mmsr or 'task defaults'}\n{text}\n", flush=True)
    return 0
