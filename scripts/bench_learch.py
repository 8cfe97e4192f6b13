"""Benchmark one LEARCH iteration, split into phases, early (iteration 2) and late (iteration 30).

16 generated maps of 256^2 with 3 demonstrations each, exponentiated LEARCH with the default 8-member MLP
ensemble. If the score cache works, iteration 30 costs about what iteration 2 does: only the newest regressor is
evaluated. For contrast it also times re-evaluating the whole ensemble history at iteration 30 (what a model
without the cache would pay per iteration).

    python scripts/bench_learch.py [--maps 16] [--size 256] [--iterations 30]
    python scripts/bench_learch.py --load [--load-iterations 8]

``--load`` measures the thread policy (docs/learners.md#thread-policy): the median time per iteration with ``trainer.torch_threads``
``auto`` (the default: the cores other processes left free), 1 and 2 (torch's own default on a 2-core machine),
each on the machine as it is and with one competing CPU-bound process (a busy loop in a subprocess) for the whole
run, and the thread counts ``auto`` chose.
"""

from __future__ import annotations

import argparse
import os
import time

import torch

from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.experiments.common import Competitor
from learch_torch.tasks.navigation import NavigationTask

PHASES = ("time/cost_eval", "time/planning", "time/fitting")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--maps", type=int, default=16)
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--paths", type=int, default=3)
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--load", action="store_true", help="time iterations idle and with a competing process")
    p.add_argument("--load-iterations", type=int, default=8)
    p.add_argument(
        "--torch-threads",
        nargs="+",
        default=["auto", "1", "2"],
        help="trainer.torch_threads values: auto or N",
    )
    a = p.parse_args()
    t0 = time.perf_counter()
    task = NavigationTask(
        data={
            "generated": {
                "num_train": a.maps,
                "num_val": 0,
                "num_test": 0,
                "size": a.size,
                "paths_per_map": a.paths,
            }
        },
        loss_scale=0.3,
    )
    train = task.examples("train")
    print(
        f"{a.maps} maps of {a.size}^2, {len(train)} demonstrations, "
        f"{train[0].features.shape[1]} features; data in {time.perf_counter() - t0:.1f} s; "
        f"torch threads outside training {torch.get_num_threads()}"
    )
    if a.load:
        load_table(train, a.load_iterations, [v if v == "auto" else int(v) for v in a.torch_threads])
        return
    rows: dict[int, dict[str, float]] = {}
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(), step_size=StepSize("sqrt", 1.0), novelty=0.0
    )
    trainer = Trainer(iterations=a.iterations, checkpoint_dir="", progress=False, train_metrics=False)
    print(f"trainer.torch_threads={trainer.torch_threads}, planner threads {trainer.thread_budget}")
    result = trainer.fit(learner, train, on_iteration=lambda t, row: rows.__setitem__(t, row))
    print(f"\n{'iteration':>9} {'cost eval':>10} {'planning':>9} {'fitting':>8} {'total':>7}  (seconds)")
    for t in (2, a.iterations):
        r = rows[t]
        total = sum(r[k] for k in PHASES)
        print(
            f"{t:>9} {r['time/cost_eval']:10.3f} {r['time/planning']:9.3f} {r['time/fitting']:8.3f} {total:7.3f}"
        )
    tot = {t: sum(rows[t][k] for k in PHASES) for t in rows}
    later = sorted(tot[t] for t in tot if t >= 2)
    print(
        f"\niteration {a.iterations} / iteration 2: {tot[a.iterations] / tot[2]:.2f}x (goal <= 1.2x); "
        f"iterations 2..{a.iterations}: median {later[len(later) // 2]:.3f} s, max {later[-1]:.3f} s"
    )
    t1 = time.perf_counter()
    for block in {id(ex.features): ex.features for ex in train}.values():
        result.model.score(block)
    print(
        f"without the cache, re-evaluating all {len(result.model.terms)} terms would cost "
        f"{time.perf_counter() - t1:.2f} s per iteration at iteration {a.iterations}"
    )


def iteration_seconds(train, iterations: int, torch_threads: int | str) -> tuple[list[float], list[int]]:
    """Per-iteration seconds (cost evaluation + planning + fitting) of a fresh exponentiated-LEARCH run, and the
    torch thread count of each iteration."""
    rows: dict[int, dict[str, float]] = {}
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(), step_size=StepSize("sqrt", 1.0), novelty=0.0
    )
    trainer = Trainer(
        iterations=iterations,
        checkpoint_dir="",
        progress=False,
        train_metrics=False,
        torch_threads=torch_threads,
    )
    trainer.fit(learner, train, on_iteration=lambda t, row: rows.__setitem__(t, row))
    seconds = [sum(rows[t][k] for k in PHASES) for t in sorted(rows)]
    return seconds, [int(rows[t]["time/torch_threads"]) for t in sorted(rows)]


def load_table(train, iterations: int, thread_counts: list[int | str]) -> None:
    """Median iteration time (iterations 2..N) per torch thread count, without and with a competitor."""
    print(
        f"\nCPUs available: {len(os.sched_getaffinity(0))}; {iterations} iterations per run; medians of 2..N; "
        f"load average before: {os.getloadavg()[0]:.1f}"
    )
    print(
        f"{'torch threads':>13} {'as is (s)':>10} {'+1 busy process (s)':>20} {'slowdown':>9}  threads used"
    )
    for n in thread_counts:
        quiet, used_quiet = iteration_seconds(train, iterations, n)
        with Competitor():
            busy, used_busy = iteration_seconds(train, iterations, n)
        mq, mb = _median(quiet[1:]), _median(busy[1:])
        used = f"{_counts(used_quiet)} / {_counts(used_busy)}"
        print(f"{n!s:>13} {mq:10.3f} {mb:20.3f} {mb / mq:8.2f}x  {used}", flush=True)


def _median(values: list[float]) -> float:
    return sorted(values)[len(values) // 2]


def _counts(threads: list[int]) -> str:
    """e.g. '2x7 1x1': how many iterations ran on each thread count."""
    return " ".join(f"{n}x{threads.count(n)}" for n in sorted(set(threads), reverse=True))


if __name__ == "__main__":
    main()
