"""Train the linear Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) pedestrian models by Algorithm 15 and compare them
(thesis Fig. 9.3): validation NLL per step over the iterations, then next-step accuracy and the coverage of
the true future by the 90% mass of the predicted occupancy on the test split.

    learch-train-iohc [--root DIR] [--models gibbs iohc] [--iterations 60] [--step 2.0] --out OUT

(``learch-train task=pedestrian task.model=gibbs|iohc`` runs the same Algorithm 15 with checkpoints; this script
trains several models on one data set and draws Fig. 9.3.)

Without ``--root`` the shipped ``data/pedestrian_example`` is used. OUT gets ``results.json`` (per model the
history and the test metrics), ``fig9_3.png`` (validation NLL per step of each model), ``MODEL.json`` (weights)
and ``MODEL_costmap.png`` / ``MODEL_occupancy.png`` pictures on the first test track.
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np

from learch_torch import version_line
from learch_torch.experiments.common import out_dir
from learch_torch.iohc import GibbsModel, algorithm15, three_step
from learch_torch.tasks.pedestrian import PedestrianTask


def parser() -> argparse.ArgumentParser:
    """The command line of ``learch-train-iohc`` (``scripts/train_iohc.py``)."""
    ap = argparse.ArgumentParser(
        prog="learch-train-iohc", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--version", action="version", version=version_line("learch-train-iohc"))
    ap.add_argument("--root", default=None)
    ap.add_argument("--models", nargs="+", default=["gibbs", "iohc"], choices=["gibbs", "iohc", "iohc3"])
    ap.add_argument("--iterations", type=int, default=60)
    ap.add_argument("--step", type=float, default=2.0)
    ap.add_argument(
        "--temperature",
        type=float,
        default=1.0,
        help="T of w.F/T: Algorithm 15 starts at w_0 = 1/T (1: all 1)",
    )
    ap.add_argument("--eval-split", default="test")
    ap.add_argument("--out", required=True)
    return ap


def run(args: argparse.Namespace) -> int:
    """Train the chosen models, evaluate them on ``--eval-split`` and write the results and the figure into ``--out``; 0 on success."""
    out = out_dir(args.out)
    task = PedestrianTask(model="iohc", data={"root": args.root})
    train, val = task.grid_demos("train"), task.grid_demos("val")
    L, d = train.dims
    w0 = 1.0 / args.temperature
    results = {}
    for name in args.models:
        t0 = time.perf_counter()
        if name == "iohc3":  # the three-step strategy of 9.3
            k = args.iterations // 3
            fit = three_step(
                train, iterations=(k, k, args.iterations - 2 * k), step=args.step, val=val, w0=w0
            )
        else:
            init = GibbsModel(name, np.full(d, w0), np.full(L, w0), tuple(train.lags))
            fit = algorithm15(
                train, model=name, iterations=args.iterations, step=args.step, val=val, init=init
            )
        seconds = time.perf_counter() - t0
        pols, cells = task.fitted_policies(fit.model, args.eval_split)
        metrics = task.policy_metrics(pols, cells)
        results[name] = {
            "history": fit.history,
            args.eval_split: metrics,
            "seconds_per_iteration": seconds / max(len(fit.history), 1),
            "weights": fit.model.state_dict(),
        }
        (out / f"{name}.json").write_text(json.dumps(fit.model.state_dict()))
        rec = task.records(args.eval_split)[0]
        tr = rec.tracks[0]
        cut = min(len(tr.cells) - 2, 15)
        pred = task.answer(pols[0], rec.free, tr.cells[: cut + 1], task.horizon, rec.name)
        for pic, img in pred.pictures.items():
            cv2.imwrite(str(out / f"{name}_{pic}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        print(
            f"{name}: final val NLL/step {fit.history[-1]['val_nll_per_step']:.4f}, {args.eval_split} {metrics}, "
            f"{seconds / len(fit.history):.3f} s/iteration",
            flush=True,
        )
    (out / "results.json").write_text(json.dumps(results, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for name, r in results.items():
        ax.plot([h["val_nll_per_step"] for h in r["history"]], label=name)
    ax.set_xlabel("iteration (Algorithm 15)")
    ax.set_ylabel("validation NLL per step")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig9_3.png", dpi=120)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line) and run the study."""
    return run(parser().parse_args(argv))
