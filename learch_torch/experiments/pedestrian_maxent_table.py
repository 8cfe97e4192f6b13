"""The nonlinear MaxEnt pedestrian model (``learch-train task=pedestrian learner=exp_learch
learner.objective_kind=nll``, the MLP ensemble fitted to the functional gradient of the tracks' NLL) on several
data sets: train, then ``learch-evaluate split=test`` of ``best.pt``; prints the docs/pedestrian.md table.

    python scripts/repro_pedestrian_maxent.py --roots data/pedestrian_example DIR1 DIR2 DIR3 --out OUT \\
        [--temperature 2.0 --floor 2.0 --alpha0 1.0 --iterations 15 --novelty 0]

Per data set: the best iteration (lowest validation objective = T x NLL), its validation NLL per step, the
test ``nll_per_step``, ``next_step_accuracy`` and ``coverage`` (with the uniform-cost baseline), and wall and CPU
seconds per training iteration (the training process's own CPU time, children included, over its iterations).
``OUT/results.json`` keeps everything; finished data sets are not rerun.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from learch_torch.experiments.pedestrian_maxent import ROOT, maxent_train_command

KEYS = ("nll_per_step", "next_step_accuracy", "coverage")


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def one(root: str, args: argparse.Namespace, run_dir: Path) -> dict:
    """Train on the data set ``root`` in ``run_dir`` and evaluate ``best.pt`` on its test split (or read the
    result of a finished run)."""
    done = run_dir / "result.json"
    if done.is_file():
        return json.loads(done.read_text())
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    extra = [] if args.novelty is None else [f"learner.novelty={args.novelty}"]
    train = maxent_train_command(
        root,
        temperature=args.temperature,
        floor=args.floor,
        alpha0=args.alpha0,
        iterations=args.iterations,
        run_dir=run_dir,
        extra=[*extra, "trainer.torch_threads=1"],
    )
    cpu0, t0 = _child_cpu(), time.perf_counter()
    subprocess.run(train, check=True, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _child_cpu() - cpu0
    last = torch.load(run_dir / "checkpoints" / "last.pt", weights_only=True)
    hist = last["history"]
    best = min((h for h in hist if "val/objective" in h), key=lambda h: h["val/objective"])
    ev = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "evaluate.py"),
            f"checkpoint={run_dir / 'checkpoints' / 'best.pt'}",
            "split=test",
        ],
        check=True,
        env=env,
        capture_output=True,
        text=True,
    )
    metrics = json.loads(ev.stdout)
    out = {
        "best_iteration": int(best["iteration"]),
        "val_nll_per_step": float(best["val/nll_per_step"]),
        "val_curve": [float(h.get("val/nll_per_step", np.nan)) for h in hist],
        "test": {k: float(metrics[k]) for k in KEYS},
        "uniform": {k: float(metrics["baseline_uniform"][k]) for k in KEYS},
        "wall_per_iteration": wall / args.iterations,
        "cpu_per_iteration": cpu / args.iterations,
        "iteration_times": {
            k: float(np.mean([h[k] for h in hist if k in h]))
            for k in ("time/planning", "time/fitting", "time/validation")
        },
    }
    done.write_text(json.dumps(out, indent=1))
    return out


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_pedestrian_maxent.py``."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--roots", nargs="+", required=True)
    ap.add_argument("--temperature", type=float, default=2.0)
    ap.add_argument("--floor", type=float, default=2.0)
    ap.add_argument("--alpha0", type=float, default=1.0)
    ap.add_argument("--iterations", type=int, default=15)
    ap.add_argument("--novelty", type=float, default=None, help="learner.novelty (default: the learner's)")
    ap.add_argument("--out", type=Path, required=True)
    return ap


def run(args: argparse.Namespace) -> None:
    """Train and evaluate on every data set (finished ones are not rerun); print the table, write ``results.json`` and ``table.md``."""
    args.out.mkdir(parents=True, exist_ok=True)
    res = {}
    for root in args.roots:
        name = Path(root).name
        res[name] = r = one(root, args, args.out / name)
        t, u = r["test"], r["uniform"]
        print(
            f"{name}: best it {r['best_iteration']}, val {r['val_nll_per_step']:.3f}, test "
            + " / ".join(f"{t[k]:.3f}" for k in KEYS)
            + " (uniform "
            + " / ".join(f"{u[k]:.3f}" for k in KEYS)
            + f"), {r['wall_per_iteration']:.1f} s wall, {r['cpu_per_iteration']:.1f} s CPU per iteration",
            flush=True,
        )
    lines = [
        "| data | best it. | val NLL/step | test NLL/step | next-step acc. | 90% coverage | "
        "uniform: NLL / acc. / cov. | s / it. wall (CPU) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in res.items():
        t, u = r["test"], r["uniform"]
        lines.append(
            f"| {name} | {r['best_iteration']} | {r['val_nll_per_step']:.3f} | {t['nll_per_step']:.3f} | "
            f"{t['next_step_accuracy']:.3f} | {t['coverage']:.3f} | {u['nll_per_step']:.3f} / "
            f"{u['next_step_accuracy']:.3f} / {u['coverage']:.3f} | {r['wall_per_iteration']:.1f} "
            f"({r['cpu_per_iteration']:.1f}) |"
        )
    vals = {k: [r["test"][k] for r in res.values()] for k in KEYS}
    val = [r["val_nll_per_step"] for r in res.values()]
    lines.append(
        f"| **mean (worst)** | | {np.mean(val):.3f} ({max(val):.3f}) | {np.mean(vals['nll_per_step']):.3f} "
        f"({max(vals['nll_per_step']):.3f}) | {np.mean(vals['next_step_accuracy']):.3f} "
        f"({min(vals['next_step_accuracy']):.3f}) | {np.mean(vals['coverage']):.3f} "
        f"({min(vals['coverage']):.3f}) | | |"
    )
    table = "\n".join(lines)
    print(table)
    (args.out / "results.json").write_text(
        json.dumps({"args": vars(args) | {"out": str(args.out)}, **res}, indent=1)
    )
    (args.out / "table.md").write_text(table + "\n")


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
