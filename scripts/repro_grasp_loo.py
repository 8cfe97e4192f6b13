"""Leave-one-out grasp prediction over 23 examples (thesis 6.5.2, Fig. 6.6), with baselines.

For each data seed: 23 generated objects (kinds cycling), one random approach direction each, demonstrations by
the hidden force-closure expert. Each fold holds one example out, fits the PCA (15 directions) on the other 22
examples' ray features, trains on them, and predicts the held-out preshape. Reported per learner: mean and median
Eq. 6.3 fingertip loss (cm), the fraction of predicted grasps that are force-closure, and their epsilon relative to
the expert's. Baselines: a fixed "average" preshape (circular mean roll, mean spread and standoff of the 22
demonstrations, snapped to the grid), the nearest-neighbour demonstration's preshape (nearest by the mean raw ray
feature vector over all cells, a descriptor of object and approach), and log-linear LEARCH.

    python scripts/repro_grasp_loo.py --seeds 0 1 2 --iterations 20 --out outputs/grasp_loo
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from learch_torch.core.learners import ExponentiatedLearch, LogLinearLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.trainer import Trainer
from learch_torch.tasks.grasp import GraspTask, PCAProjection, fingertip_loss
from learch_torch.tasks.grasp.render import GREEN, RED, stack_rows


def fold_metrics(task, ex, cell):
    loss = 100 * float(ex.info["tip_loss"][cell])
    eps = task.epsilon(ex, cell)
    ref = task.epsilon(ex, ex.info["demo_index"])
    return {"loss_cm": loss, "fc": float(eps > 0), "ratio": (eps / ref) if ref > 0 else float("nan")}


def summarise(rows):
    loss = np.array([r["loss_cm"] for r in rows])
    ratio = np.array([r["ratio"] for r in rows])
    return {
        "mean_loss_cm": float(loss.mean()),
        "median_loss_cm": float(np.median(loss)),
        "force_closure": float(np.mean([r["fc"] for r in rows])),
        "quality_ratio": float(np.nanmean(ratio)),
    }


def run_seed(seed, args, out):
    t0 = time.perf_counter()
    task = GraspTask(
        data={
            "generated": {
                "num_train": 23,
                "num_val": 0,
                "num_test": 0,
                "approaches_per_object": 1,
                "seed": seed,
            }
        }
    )
    items = task.items("train")
    print(
        f"seed {seed}: 23 examples simulated with the expert in {time.perf_counter() - t0:.0f} s", flush=True
    )
    grid = task.grid.values()
    rows = {k: [] for k in ("exp_learch", "loglinear", "fixed_average", "nearest_neighbour")}
    pictures = []
    for i in range(len(items)):
        train_items = [it for j, it in enumerate(items) if j != i]
        pca = PCAProjection.fit(torch.cat([s.raw for s, _ in train_items]), task.pca_dim)
        train = task.build_examples(train_items, pca)
        held = task.build_examples([items[i]], pca)[0]
        for name, learner in (
            (
                "exp_learch",
                ExponentiatedLearch(
                    regressor=MLPEnsembleRegressor(hidden=3, members=args.members, steps=args.steps)
                ),
            ),
            ("loglinear", LogLinearLearch()),
        ):
            res = Trainer(
                iterations=args.iterations, checkpoint_dir="", progress=False, train_metrics=False, seed=seed
            ).fit(learner, train, [])
            cell = int(np.argmin(res.model.costs(held.features).cpu().numpy()))
            rows[name].append(fold_metrics(task, held, cell))
            if name == "exp_learch" and len(pictures) < 10:
                g = held.info["grasps"]
                pictures.append(
                    stack_rows(
                        [
                            task.picture(
                                held.info["obj"], [(g, held.info["demo_index"], RED)], f"{held.name} demo"
                            ),
                            task.picture(held.info["obj"], [(g, cell, GREEN)], "predicted (held out)"),
                        ]
                    )
                )
        # fixed average preshape of the training demonstrations
        demo = grid[[info["demo_index"] for _, info in train_items]]
        roll = float(np.arctan2(np.sin(demo[:, 0]).mean(), np.cos(demo[:, 0]).mean()))
        cell = task.grid.nearest(roll, float(demo[:, 1].mean()), float(demo[:, 2].mean()))
        rows["fixed_average"].append(fold_metrics(task, held, cell))
        # nearest neighbour by the mean raw ray features
        desc = torch.stack([s.raw.double().mean(0) for s, _ in train_items])
        j = int(torch.argmin((desc - items[i][0].raw.double().mean(0)).norm(dim=1)))
        r, s, d = grid[train_items[j][1]["demo_index"]]
        rows["nearest_neighbour"].append(fold_metrics(task, held, task.grid.nearest(r, s, d)))
        print(f"  fold {i}: " + ", ".join(f"{k} {v[-1]['loss_cm']:.1f}" for k, v in rows.items()), flush=True)
    summary = {k: summarise(v) for k, v in rows.items()}
    summary["seconds"] = time.perf_counter() - t0
    (out / f"seed{seed}.json").write_text(json.dumps({"summary": summary, "folds": rows}, indent=1))
    if pictures:
        half = (len(pictures) + 1) // 2
        cols = [stack_rows(pictures[:half]), stack_rows(pictures[half:] or pictures[:1])]
        h = max(c.shape[0] for c in cols)
        cols = [np.pad(c, ((0, h - c.shape[0]), (0, 6), (0, 0)), constant_values=255) for c in cols]
        cv2.imwrite(
            str(out / f"fig6_6_seed{seed}.png"), cv2.cvtColor(np.concatenate(cols, 1), cv2.COLOR_RGB2BGR)
        )
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--iterations", type=int, default=20)
    ap.add_argument("--members", type=int, default=8)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default="outputs/grasp_loo")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summaries = {s: run_seed(s, args, out) for s in args.seeds}
    table = {}
    for name in ("exp_learch", "loglinear", "fixed_average", "nearest_neighbour"):
        vals = {k: [summaries[s][name][k] for s in summaries] for k in summaries[args.seeds[0]][name]}
        table[name] = {
            k: {"mean": float(np.mean(v)), "worst": float(max(v) if "loss" in k else min(v))}
            for k, v in vals.items()
        }
    (out / "summary.json").write_text(json.dumps({"seeds": args.seeds, "table": table}, indent=1))
    print(json.dumps(table, indent=1))


if __name__ == "__main__":
    del fingertip_loss
    main()
