"""Reproduce Fig. 7.2 of thesis 7.4.2 on generated LADAR scans: the objective per iteration of the subgradient
method and the approximate Newton step against the relaxed QP's optimum on a training subset small enough for
the QP (cvxpy), and the per-point accuracy of both fitted on whole training scenes, on held-out scenes.

    python scripts/repro_ladar.py [--seeds 1 2 3] [--points 20000] [--train-scenes 2] [--test-scenes 2]
        [--subset 300] [--qp-iterations 3000] [--iterations 60] [--out OUT/ladar.md]

Writes the markdown table, a picture beside it (the objective curves of every seed against the QP) and
OUT_scene.png (the first seed's first test scene labelled by the Newton step's model, Fig. 7.2 left)
and prints it.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

from learch_torch.tasks.ladar.study import SETTINGS, SeedRun, study

ROOT = Path(__file__).resolve().parents[1]


def _cell(values: list[float]) -> str:
    return f"{np.mean(values):.3f} (worst {np.min(values):.3f})"


def _table(runs: list[SeedRun], args: argparse.Namespace, seconds: float) -> str:
    cmd = " ".join(["python scripts/repro_ladar.py", *sys.argv[1:]])
    lines = [
        f"Command: `{cmd}` ({seconds:.0f} s on {platform.processor() or platform.machine()}, one thread).",
        "",
        "| seed | subset nodes / edges | QP optimum (solve s) | method | first iteration within 5% of / at or below the QP | "
        f"objective at {args.qp_iterations} | test accuracy (all points) | test accuracy (above ground) | fit s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        for m in SETTINGS:
            hit, near = r.first_below(m), r.first_below(m, 0.05)
            lines.append(
                f"| {r.seed} | {r.subset_nodes} / {r.subset_edges} | {r.qp_value:.4f} ({r.qp_seconds:.1f}) | {m} | "
                f"{'never' if near is None else near} / {'never' if hit is None else hit} | {r.objective[m][-1]:.4f} | {r.accuracy[m]:.3f} | "
                f"{r.amn_accuracy[m]:.3f} | {r.fit_seconds[m]:.0f} |"
            )
    lines += [
        "",
        "| method | test accuracy, all points: mean (worst) | above ground: mean (worst) |",
        "|---|---|---|",
    ]
    for m in SETTINGS:
        lines.append(
            f"| {m} | {_cell([r.accuracy[m] for r in runs])} | {_cell([r.amn_accuracy[m] for r in runs])} |"
        )
    return "\n".join(lines) + "\n"


def _picture(runs: list[SeedRun], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, len(runs), figsize=(4.5 * len(runs), 3.5), squeeze=False)
    for a, r in zip(ax[0], runs, strict=True):
        for m, colour in (("subgradient", "tab:blue"), ("newton", "tab:green")):
            a.plot(r.objective[m], color=colour, label=m)
        a.axhline(r.qp_value, color="black", label="relaxed QP optimum")
        a.set_ylim(0, 4 * max(r.qp_value, 1e-6))
        a.set_xlabel("iteration")
        a.set_title(f"seed {r.seed}: c(w) on {r.subset_nodes} points")
    ax[0][0].set_ylabel("objective (Eq. 7.4)")
    ax[0][0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--points", type=int, default=20000)
    p.add_argument("--train-scenes", type=int, default=2)
    p.add_argument("--test-scenes", type=int, default=2)
    p.add_argument("--subset", type=int, default=300)
    p.add_argument("--qp-iterations", type=int, default=3000)
    p.add_argument("--iterations", type=int, default=60)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    tic = time.perf_counter()
    runs = study(
        args.seeds,
        args.points,
        args.train_scenes,
        args.test_scenes,
        args.subset,
        args.qp_iterations,
        args.iterations,
    )
    text = _table(runs, args, time.perf_counter() - tic)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
        _picture(runs, args.out.with_suffix(".png"))
        if runs[0].picture is not None:
            import cv2

            scene = args.out.with_name(args.out.stem + "_scene.png")
            cv2.imwrite(str(scene), cv2.cvtColor(runs[0].picture, cv2.COLOR_RGB2BGR))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
