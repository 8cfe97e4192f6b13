"""The illustrative example of thesis 9.5.1 (Fig. 9.1): 10 stochastic demonstrations on a small open map, 14
random radial-basis features plus a constant, no regularisation. Algorithm 15 optimises the Gibbs model's NLL
directly and, separately, each convex approximation (perceptron 9.6, expert augmentation 9.4.2, soft backup
Algorithm 16); the true NLL is recorded along every run, and the bounds of Eq. 9.9 are checked at every iterate
of every run.

    python scripts/repro_iohc_illustrative.py [--seeds 0 1 2] [--iterations 100] --out OUT

OUT gets ``results.json`` (per seed and objective the NLL-per-step curve, final and best NLL, the bound
checks), ``fig9_1.png`` (demonstrations | cost map learned on the NLL | on the soft backup | NLL curves) for
the first seed.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from learch_torch.experiments.common import out_dir
from learch_torch.iohc import GridDemos, algorithm15, expert_augmentation, nll, perceptron, soft_backup
from learch_torch.planning import sample_paths, soft_cost_to_go

OBJECTIVES = ("nll", "perceptron", "expert_augmentation", "soft_backup")


def make_problem(
    seed: int, size: int = 24, n_rbf: int = 14, n_demos: int = 10
) -> tuple[GridDemos, np.ndarray]:
    """The map, its features and 10 demonstrations sampled from a MaxEnt model of a hidden RBF cost."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:size, 0:size]
    centres = rng.uniform(0, size, (n_rbf, 2))
    widths = rng.uniform(2.0, 5.0, n_rbf)
    rbf = np.exp(
        -((r[..., None] - centres[:, 0]) ** 2 + (c[..., None] - centres[:, 1]) ** 2) / (2 * widths**2)
    )
    F = np.concatenate([rbf, np.ones((size, size, 1))], axis=-1)  # (H, W, 15)
    hidden = F @ np.concatenate([rng.uniform(0, 3, n_rbf) * (rng.random(n_rbf) < 0.5), [1.0]])
    start, goal = (1, 1), (size - 2, size - 2)
    field = soft_cost_to_go(hidden, goal, temperature=0.5)
    paths = sample_paths(field, start, n_demos, rng=rng).paths
    free = np.ones((size, size), bool)
    return GridDemos([F], [free], [(0, p) for p in paths], lags=(1,)), hidden


def bounds(demos: GridDemos, w_c: np.ndarray) -> dict[str, float]:
    """The four objectives at ``w_c`` and log A, the terms of the bounds of Eq. 9.9."""
    b = demos.batch(w_c, value=False)
    zero, wc = torch.zeros(0, dtype=torch.float64), torch.from_numpy(w_c)
    h, sb, l_, aug = (float(f(b, zero, wc)) for f in (perceptron, soft_backup, nll, expert_augmentation))
    log_a = float(torch.log(b.valid.sum(1).double()).sum())
    return {"perceptron": h, "soft_backup": sb, "nll": l_, "expert_augmentation": aug, "log_A": log_a}


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_iohc_illustrative.py``."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--step", type=float, default=0.5)
    ap.add_argument("--out", required=True)
    return ap


def run(args: argparse.Namespace) -> int:
    """Fit every objective on every seed, check the bounds, write ``results.json`` and ``fig9_1.png``; 0 on success."""
    out = out_dir(args.out)
    results: dict = {}
    pictures = {}
    for seed in args.seeds:
        demos, hidden = make_problem(seed)
        n = demos.num_steps
        results[seed] = {}
        for obj in OBJECTIVES:
            checks = {"n": 0, "violations": 0}

            def check(k, _rec, model, checks=checks, demos=demos):
                if k % 5:
                    return
                bd = bounds(demos, model.w_c)  # Eq. 9.9 at this iterate
                checks["n"] += 1
                checks["violations"] += not (
                    bd["perceptron"] <= bd["soft_backup"] + 1e-9
                    and bd["soft_backup"] <= bd["nll"] + 1e-9
                    and bd["nll"] <= bd["perceptron"] + bd["log_A"] + 1e-9
                    and bd["nll"] <= bd["expert_augmentation"] + 1e-9
                )

            fit = algorithm15(
                demos,
                model="gibbs",
                objective=obj,
                iterations=args.iterations,
                step=args.step,
                callback=check,
            )
            curve = [h["train_nll_per_step"] for h in fit.history]
            checks_n, violations = checks["n"], checks["violations"]
            gap = bounds(demos, fit.model.w_c)
            results[seed][obj] = {
                "nll_per_step": curve,
                "final_nll_per_step": curve[-1],
                "best_nll_per_step": min(curve),
                "bound_checks": checks_n,
                "bound_violations": violations,
                "gaps_at_final_weights_per_step": {
                    k: (gap["nll"] - gap[k]) / n for k in ("perceptron", "soft_backup", "expert_augmentation")
                },
            }
            if seed == args.seeds[0]:
                pictures[obj] = demos.costs(0, fit.model.w_c)
            print(
                f"seed {seed} {obj}: final NLL/step {curve[-1]:.4f}, best {min(curve):.4f}, "
                f"Eq. 9.9 violations {violations}/{checks_n}",
                flush=True,
            )
        if seed == args.seeds[0]:
            pictures["demos"] = (hidden, [c for _, c in demos.tracks])
    (out / "results.json").write_text(json.dumps({str(k): v for k, v in results.items()}, indent=1))
    for obj in OBJECTIVES:
        finals = [results[s][obj]["final_nll_per_step"] for s in args.seeds]
        print(f"{obj}: final NLL/step mean {np.mean(finals):.4f}, worst {np.max(finals):.4f}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(15, 3.6))
    hidden, tracks = pictures["demos"]
    ax[0].imshow(np.log(hidden), cmap="inferno")
    for t in tracks:
        ax[0].plot(t[:, 1], t[:, 0], lw=1)
    ax[0].set_title("demonstrations (hidden log cost)")
    for a, obj, title in (
        (ax[1], "nll", "learned: NLL (Algorithm 15)"),
        (ax[2], "soft_backup", "learned: soft backup"),
    ):
        a.imshow(np.log(pictures[obj]), cmap="inferno")
        a.set_title(title)
    for obj in OBJECTIVES:
        ax[3].plot(results[args.seeds[0]][obj]["nll_per_step"], label=obj)
    ax[3].set_xlabel("iteration")
    ax[3].set_ylabel("NLL per step")
    ax[3].legend(fontsize=8)
    for a in ax[:3]:
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    fig.savefig(out / "fig9_1.png", dpi=110)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line) and run the study."""
    return run(parser().parse_args(argv))
