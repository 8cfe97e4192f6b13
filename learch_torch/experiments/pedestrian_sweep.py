"""Choose the pedestrian models' temperature and step sizes on validation tracks of tuning seeds (never the
reported ones), and print the table docs/pedestrian.md quotes.

* ``--kind linear``: the Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) models by Algorithm 15. Their energy is
  ``w . F / T``, so a temperature only rescales the weights; what it changes is the start of the exponentiated
  gradient, ``w_0 = 1 / T`` (Algorithm 15 starts at ``w_0 = 1``, T = 1). Swept: T at alpha_0 = 0.5, then alpha_0 at
  T = 1; score: the lowest
  validation NLL per step over the iterations (the iterate learch-train keeps as ``best.pt``).
* ``--kind maxent``: the nonlinear MaxEnt model (``learch-train task=pedestrian learner=exp_learch
  learner.objective_kind=nll``, the MLP ensemble). Swept: ``task.temperature`` at ``alpha0 = 1`` and the first
  ``--floors`` value (``task.floor``, the cost floor in units of T), then the other floors at the best
  temperature, then ``learner.step_size.alpha0`` at the best temperature and floor; score: mean validation NLL
  per step of ``best.pt`` over the roots (a setting that fails on any root is not eligible).

    python scripts/sweep_pedestrian.py --kind linear --roots DIR4 DIR5 --out OUT
    python scripts/sweep_pedestrian.py --kind maxent --roots DIR4 DIR5 --out OUT

DIRs are data folders of ``scripts/make_pedestrian_data.py --seed S``; OUT gets ``sweep_KIND.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import torch

from learch_torch.experiments.pedestrian_maxent import maxent_train_command
from learch_torch.iohc import GibbsModel, algorithm15
from learch_torch.tasks.pedestrian import PedestrianTask


def linear(roots: list[str], temps: list[float], steps: list[float], iterations: int) -> dict:
    """T over ``temps`` at alpha_0 = 0.5, then alpha_0 over ``steps`` at T = 1, for both models."""
    out: dict = {}
    grid = [(T, 0.5) for T in temps] + [(1.0, a) for a in steps if a != 0.5]
    for root in roots:
        task = PedestrianTask(model="iohc", data={"root": root})
        train, val = task.grid_demos("train"), task.grid_demos("val")
        L, d = train.dims
        for kind in ("gibbs", "iohc"):
            for T, step in grid:
                t0 = time.process_time()
                init = GibbsModel(kind, np.full(d, 1.0 / T), np.full(L, 1.0 / T), tuple(train.lags))
                fit = algorithm15(train, model=kind, iterations=iterations, step=step, val=val, init=init)
                v = [h["val_nll_per_step"] for h in fit.history]
                key = f"{kind} T={T} step={step}"
                out.setdefault(key, {})[root] = {"best_val": min(v), "final_val": v[-1]}
                print(
                    f"{Path(root).name} {key}: best val NLL/step {min(v):.4f} (it {int(np.argmin(v)) + 1}), "
                    f"final {v[-1]:.4f}, {time.process_time() - t0:.0f} s CPU",
                    flush=True,
                )
    return out


def maxent_run(root: str, T: float, alpha0: float, iterations: int, run_dir: Path, floor: float) -> dict:
    """One learch-train run; ``{"best_val", "diverged", "iterations"}`` (also kept in ``run_dir/result.json``).
    A run whose soft planner diverged (costs fell below what T allows) stops with an error; its best
    validation NLL so far is recorded, and the setting is not eligible."""
    done = run_dir / "result.json"
    if done.is_file():
        return json.loads(done.read_text())
    if run_dir.exists():
        shutil.rmtree(run_dir)
    args = maxent_train_command(
        root,
        temperature=T,
        floor=floor,
        alpha0=alpha0,
        iterations=iterations,
        run_dir=run_dir,
        extra=["task.samples=20"],
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(args, capture_output=True, text=True, env=env)
    best = run_dir / "checkpoints" / "best.pt"
    out = {"best_val": float("nan"), "diverged": proc.returncode != 0, "iterations": 0}
    if proc.returncode != 0:
        print(proc.stderr[-600:], flush=True)
    if best.is_file():
        ck = torch.load(best, weights_only=True)
        last = torch.load(run_dir / "checkpoints" / "last.pt", weights_only=True)
        out.update(
            best_val=float(ck["best"].get("val/nll_per_step", float("nan"))),
            iterations=int(last["iteration"]),
        )
    done.write_text(json.dumps(out))
    return out


def maxent(
    roots: list[str],
    temps: list[float],
    alphas: list[float],
    floors: list[float],
    iterations: int,
    out_dir: Path,
) -> dict:
    """The MaxEnt sweep over temperatures, step sizes and floors on the validation tracks of ``roots``."""
    out: dict = {}

    def score(T: float, a: float, f: float) -> float:
        key = f"maxent T={T} floor={f} alpha0={a}"
        if key not in out:
            out[key] = {}
            for root in roots:
                t0 = time.perf_counter()
                run = out_dir / "runs" / f"{Path(root).name}_T{T}_f{f}_a{a}"
                r = maxent_run(root, T, a, iterations, run, f)
                out[key][root] = r
                print(
                    f"{Path(root).name} {key}: best val NLL/step {r['best_val']:.4f}"
                    + (f" (diverged after iteration {r['iterations']})" if r["diverged"] else "")
                    + f" ({time.perf_counter() - t0:.0f} s wall)",
                    flush=True,
                )
        if any(r["diverged"] for r in out[key].values()):
            return float("inf")  # not eligible: training fails
        return float(np.mean([r["best_val"] for r in out[key].values()]))

    best_T = min(temps, key=lambda T: score(T, 1.0, floors[0]))
    best_f = min(floors, key=lambda f: score(best_T, 1.0, f))
    for a in alphas:
        score(best_T, a, best_f)
    return out


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/sweep_pedestrian.py``."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=["linear", "maxent"], required=True)
    ap.add_argument("--roots", nargs="+", required=True)
    ap.add_argument("--temps", type=float, nargs="+", default=None)
    ap.add_argument("--steps", type=float, nargs="+", default=None, help="alpha_0 values")
    ap.add_argument("--floors", type=float, nargs="+", default=[2.5], help="task.floor values (maxent)")
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    return ap


def run(args: argparse.Namespace) -> None:
    """Run the chosen sweep on every tuning data set; print the table and write the results to ``--out``."""
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    if args.kind == "linear":
        res = linear(
            args.roots, args.temps or [0.5, 1.0, 2.0], args.steps or [0.25, 1.0, 2.0], args.iterations or 60
        )
    else:
        res = maxent(
            args.roots,
            args.temps or [0.125, 0.25, 0.4],
            args.steps or [0.5, 2.0],
            args.floors,
            args.iterations or 15,
            args.out,
        )
    lines = [
        "| setting | " + " | ".join(Path(r).name for r in args.roots) + " | mean |",
        "|---" * (len(args.roots) + 2) + "|",
    ]
    for key, per in res.items():
        v = [per[r]["best_val"] for r in args.roots]
        lines.append(f"| {key} | " + " | ".join(f"{x:.4f}" for x in v) + f" | {np.mean(v):.4f} |")
    print("\n".join(lines))
    for kind in {k.split()[0] for k in res}:
        best = min(
            (k for k in res if k.startswith(kind + " ")),
            key=lambda k: (
                np.inf
                if any(x.get("diverged") for x in res[k].values())
                else np.mean([x["best_val"] for x in res[k].values()])
            ),
        )
        print(f"chosen for {kind}: {best}")
    (args.out / f"sweep_{args.kind}.json").write_text(json.dumps(res, indent=1))


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
