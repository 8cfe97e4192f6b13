"""Leave-one-out grasp prediction over 23 examples (thesis 6.5.2, Fig. 6.6), with baselines.

For each data seed: 23 generated objects (kinds cycling), one random approach direction each, demonstrations by
the hidden force-closure expert. Each fold holds one example out, fits the PCA (15 directions) on the other 22
examples' ray features, trains on them, and predicts the held-out preshape. Reported per predictor: mean, median
and worst-fold Eq. 6.3 fingertip loss (cm), the fraction of predicted grasps that are force-closure, and their
epsilon relative to the expert's (over folds whose demonstration is force-closure). Predictors: exponentiated
LEARCH (ensembles of 3-sigmoid-unit networks), log-linear LEARCH, a fixed "average" preshape (circular mean roll,
mean spread and standoff of the 22 demonstrations, snapped to the grid), the best fixed cell (the one cell of
least mean Eq. 6.3 loss over the 22 training examples) and the nearest-neighbour
demonstration's preshape (nearest by the mean raw ray feature vector over all cells, a descriptor of object and
approach). ``train_loss_cm`` is the exponentiated learner's loss on its own 22 training examples (a fit check).

Features: the 54 rays' PCA 15 plus the 20 contact features (``--contact-features``, the default since the
diagnosis on validation seed 5, docs/grasp.md; ``--no-contact-features`` gives the thesis's rays alone). The
summary adds paired differences (exponentiated LEARCH minus each baseline, with standard errors over folds) and,
with ``--curve``, the held-out loss after fewer iterations.

Simulations and expert choices are cached on disk (``--cache``), so reruns skip them; each fold's result is
appended to ``OUT/seedS.jsonl`` as it finishes and a rerun resumes after the last finished fold (use a new
``--out`` for new settings). Settings are chosen on validation seeds (100, 101: step size; 5, 6: features) and
reported on others (0, 1, 2): never tune on the reported seeds.

    python scripts/repro_grasp_loo.py --seeds 0 1 2 --curve 5 10 20 30 --out outputs/grasp_loo_ferrari_canny_contacts
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from learch_torch.core.learners import ExponentiatedLearch, LogLinearLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.step_sizes import StepSize
from learch_torch.core.trainer import Trainer
from learch_torch.tasks.grasp import GraspTask, PCAProjection
from learch_torch.tasks.grasp.render import GREEN, RED, stack_rows

PREDICTORS = ("exp_learch", "loglinear", "fixed_average", "fixed_best", "nearest_neighbour")


def fold_metrics(task: GraspTask, ex: Any, cell: int) -> dict[str, Any]:
    """One predictor's result on a held-out example: its cell, Eq. 6.3 loss (cm) and grasp quality."""
    loss = 100 * float(ex.info["tip_loss"][cell])
    eps = task.epsilon(ex, cell)
    ref = task.epsilon(ex, ex.info["demo_index"])
    return {
        "cell": int(cell),
        "loss_cm": loss,
        "fc": float(eps > 0),
        "ratio": (eps / ref) if ref > 0 else None,
    }


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean, median and worst-fold loss and the grasp-quality fractions of one predictor's fold results."""
    loss = np.array([r["loss_cm"] for r in rows])
    ratio = np.array([r["ratio"] for r in rows if r["ratio"] is not None])
    return {
        "folds": len(rows),
        "mean_loss_cm": float(loss.mean()),
        "median_loss_cm": float(np.median(loss)),
        "worst_loss_cm": float(loss.max()),
        "force_closure": float(np.mean([r["fc"] for r in rows])),
        "quality_ratio": float(ratio.mean()) if len(ratio) else float("nan"),
    }


def make_task(seed: int, args: argparse.Namespace) -> GraspTask:
    """The 23 generated examples of one data seed with the settings of ``args``."""
    gen = {"num_train": 23, "num_val": 0, "num_test": 0, "approaches_per_object": 1, "seed": seed}
    rays = dict(zip(("tip_rings", "tip_ring_size", "palm_grid", "palm_cone"), args.rays, strict=True))
    return GraspTask(
        data={"generated": gen},
        cache_dir=args.cache,
        loss_scale=args.loss_scale,
        rays=rays,
        ray_scale=args.ray_scale,
        pca_dim=args.pca_dim,
        contact_features=args.contact_features,
        expert={"kind": args.expert},
    )


def exp_learner(args: argparse.Namespace) -> ExponentiatedLearch:
    """Exponentiated LEARCH with the ensemble and step settings of ``args``."""
    return ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(hidden=args.hidden, members=args.members, steps=args.steps),
        step_size=StepSize(args.schedule, args.alpha0),
        loss_floor=args.loss_floor,
        novelty=args.novelty,
        novelty_clusters=args.novelty_clusters,
    )


def curve(task: GraspTask, model: Any, held: Any, iterations: list[int]) -> dict[str, float]:
    """Held-out loss (cm) after each of ``iterations`` (the model's first t terms: the same as a run of t
    iterations, since no step depends on the number of iterations still to come)."""
    s = model.init_score(held.features.shape[0], held.features.device)
    prior = model.prior_score(held.features)
    out = {}
    for t, term in enumerate(model.terms, start=1):
        s = model.apply_term(term, s, held.features)
        if t in iterations:
            total = s if prior is None else s + prior
            out[str(t)] = 100 * float(held.info["tip_loss"][int(torch.argmin(total))])
    return out


def run_fold(
    task: GraspTask, items: list[Any], i: int, args: argparse.Namespace, seed: int
) -> dict[str, Any]:
    """Hold example ``i`` out, train on the other 22 and score every predictor on it."""
    grid = task.grid.values()
    train_items = [it for j, it in enumerate(items) if j != i]
    pca = PCAProjection.fit(torch.cat([s.raw for s, _ in train_items]), task.pca_dim)
    train = task.build_examples(train_items, pca)
    held = task.build_examples([items[i]], pca)[0]
    row = {"fold": i, "name": held.name}
    for name in ("exp_learch", "loglinear"):
        if name not in args.learners:
            continue
        learner = (
            exp_learner(args)
            if name == "exp_learch"
            else LogLinearLearch(step_size=StepSize("constant", 0.5))
        )
        res = Trainer(
            iterations=args.iterations, checkpoint_dir="", progress=False, train_metrics=False, seed=seed
        ).fit(learner, train, [])
        row[name] = fold_metrics(task, held, int(np.argmin(res.model.costs(held.features).cpu().numpy())))
        if args.curve:
            row[name]["curve"] = curve(task, res.model, held, args.curve)
        if name == "exp_learch":
            costs = res.model.costs(train.blocks[0]).cpu().numpy().reshape(len(train), -1)
            row[name]["train_loss_cm"] = float(
                np.mean(
                    [100 * ex.info["tip_loss"][int(np.argmin(c))] for ex, c in zip(train, costs, strict=True)]
                )
            )
    demo = grid[[info["demo_index"] for _, info in train_items]]
    roll = float(np.arctan2(np.sin(demo[:, 0]).mean(), np.cos(demo[:, 0]).mean()))
    row["fixed_average"] = fold_metrics(
        task, held, task.grid.nearest(roll, float(demo[:, 1].mean()), float(demo[:, 2].mean()))
    )
    # the single cell with the least mean loss over the 22 training examples (a stronger fixed baseline)
    row["fixed_best"] = fold_metrics(
        task, held, int(np.argmin(np.mean([ex.info["tip_loss"] for ex in train], 0)))
    )
    desc = torch.stack([s.raw.double().mean(0) for s, _ in train_items])
    j = int(torch.argmin((desc - items[i][0].raw.double().mean(0)).norm(dim=1)))
    r, s, d = grid[train_items[j][1]["demo_index"]]
    row["nearest_neighbour"] = fold_metrics(task, held, task.grid.nearest(r, s, d))
    return row


def figure(
    task: GraspTask, items: list[Any], rows: list[dict[str, Any]], path: Path, count: int = 10
) -> None:
    """Fig. 6.6: held-out demonstrations (red) above the learner's predictions (green), two columns."""
    panels = []
    for row in rows[:count]:
        sim, info = items[row["fold"]]
        obj, g = info["obj"], sim.grasps
        panels.append(
            stack_rows(
                [
                    task.picture(obj, [(g, info["demo_index"], RED)], f"{row['name']} demonstrated"),
                    task.picture(
                        obj,
                        [(g, row["exp_learch"]["cell"], GREEN)],
                        f"predicted (held out): {row['exp_learch']['loss_cm']:.1f} cm",
                    ),
                ]
            )
        )
    half = (len(panels) + 1) // 2
    cols = [stack_rows(panels[:half]), stack_rows(panels[half:] or panels[:1])]
    h = max(c.shape[0] for c in cols)
    cols = [np.pad(c, ((0, h - c.shape[0]), (0, 6), (0, 0)), constant_values=255) for c in cols]
    img = np.concatenate(cols, 1)
    scale = min(1.0, 1600 / img.shape[1])
    if scale < 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def run_seed(seed: int, args: argparse.Namespace, out: Path) -> dict[str, Any]:
    """Every fold of one data seed (resuming after the last finished one); the per-predictor summaries."""
    t0, c0 = time.perf_counter(), time.process_time()
    task = make_task(seed, args)
    items = task.items("train")
    print(
        f"seed {seed}: 23 examples ready in {time.perf_counter() - t0:.0f} s wall "
        f"({time.process_time() - c0:.0f} s CPU)",
        flush=True,
    )
    log = out / f"seed{seed}.jsonl"
    rows = [json.loads(line) for line in log.read_text().splitlines()] if log.is_file() else []
    done = {r["fold"] for r in rows}
    folds = range(len(items)) if args.folds is None else args.folds
    for i in folds:
        if i in done:
            continue
        tf = time.perf_counter()
        row = run_fold(task, items, i, args, seed)
        row["seconds"] = time.perf_counter() - tf
        with log.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        rows.append(row)
        print(
            f"  fold {i} ({row['seconds']:.0f} s): "
            + ", ".join(f"{k} {row[k]['loss_cm']:.1f}" for k in PREDICTORS if k in row),
            flush=True,
        )
    rows = sorted((r for r in rows if r["fold"] in set(folds)), key=lambda r: r["fold"])
    summary = {k: summarise([r[k] for r in rows]) for k in PREDICTORS if all(k in r for r in rows)}
    for k in ("exp_learch", "loglinear"):
        if k in summary and all("curve" in r[k] for r in rows):
            ts = rows[0][k]["curve"]
            summary[k]["curve"] = {t: float(np.mean([r[k]["curve"][t] for r in rows])) for t in ts}
    if "exp_learch" in summary:
        summary["exp_learch"]["train_loss_cm"] = float(
            np.mean([r["exp_learch"]["train_loss_cm"] for r in rows])
        )
        figure(task, items, rows, out / f"fig6_6_seed{seed}.png")
    (out / f"seed{seed}.json").write_text(json.dumps({"args": vars(args), "summary": summary}, indent=1))
    return summary


def table(summaries: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """Across seeds: mean of the per-seed values and the worst seed (largest loss, smallest fraction)."""
    out = {}
    first = next(iter(summaries.values()))
    for name in first:
        vals = {
            k: [summaries[s][name][k] for s in summaries] for k in first[name] if k not in ("folds", "curve")
        }
        out[name] = {
            k: {"mean": float(np.mean(v)), "worst": float(max(v) if "loss" in k else min(v))}
            for k, v in vals.items()
        }
    return out


def paired(
    rows_by_seed: list[list[dict[str, Any]]],
    a: str = "exp_learch",
    baselines: tuple[str, ...] = ("fixed_average", "fixed_best", "nearest_neighbour", "loglinear"),
) -> dict[str, dict[str, Any]]:
    """Paired differences of the fold losses (cm) over every fold of every seed: ``a`` minus each baseline,
    mean, standard error (over folds), wins, losses and ties."""
    rows = [r for rows in rows_by_seed for r in rows if a in r]
    out = {}
    for b in baselines:
        d = np.array([r[a]["loss_cm"] - r[b]["loss_cm"] for r in rows if b in r])
        if len(d) == 0:
            continue
        se = float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("nan")
        out[f"{a}-{b}"] = {
            "folds": len(d),
            "mean_cm": float(d.mean()),
            "se_cm": se,
            "wins": int((d < -1e-9).sum()),
            "losses": int((d > 1e-9).sum()),
            "ties": int((np.abs(d) <= 1e-9).sum()),
        }
    return out


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_grasp_loo.py``."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--folds", type=int, nargs="+", default=None, help="a subset of folds (default: all 23)")
    ap.add_argument("--learners", nargs="*", default=["exp_learch", "loglinear"])
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument(
        "--curve",
        type=int,
        nargs="*",
        default=[],
        help="also record the held-out loss after these iterations (for choosing the number on other seeds)",
    )
    ap.add_argument("--members", type=int, default=8)
    ap.add_argument("--hidden", type=int, default=3)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--schedule", default="sqrt")
    ap.add_argument("--alpha0", type=float, default=0.3)
    ap.add_argument("--loss-scale", type=float, default=2.0)
    ap.add_argument("--loss-floor", type=float, default=0.05)
    ap.add_argument(
        "--novelty", type=float, default=0.0, help="weight of the learner's novelty prior (0: off)"
    )
    ap.add_argument("--novelty-clusters", type=int, default=8)
    ap.add_argument(
        "--rays", type=int, nargs=4, default=[2, 6, 3, 6], help="tip_rings tip_ring_size palm_grid palm_cone"
    )
    ap.add_argument("--ray-scale", type=float, default=0.02)
    ap.add_argument("--pca-dim", type=int, default=15)
    ap.add_argument(
        "--contact-features",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="append the 20 contact features (task.contact_features) to the PCA-projected rays",
    )
    ap.add_argument(
        "--expert",
        default="ferrari_canny",
        choices=["ferrari_canny", "teleoperator"],
        help="the hidden expert (task.expert.kind)",
    )
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cache", default="outputs/grasp_cache")
    ap.add_argument("--out", default="outputs/grasp_loo")
    return ap


def run(args: argparse.Namespace) -> None:
    """Run the folds of every seed (resuming finished ones); write ``OUT/summary.json`` and print its table."""
    torch.set_num_threads(args.threads)
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summaries = {s: run_seed(s, args, out) for s in args.seeds}
    rows = [[json.loads(x) for x in (out / f"seed{s}.jsonl").read_text().splitlines()] for s in args.seeds]
    if args.folds is not None:
        rows = [[r for r in rs if r["fold"] in args.folds] for rs in rows]
    result = {
        "seeds": args.seeds,
        "args": vars(args),
        "per_seed": summaries,
        "table": table(summaries),
        "paired": paired(rows),
    }
    (out / "summary.json").write_text(json.dumps(result, indent=1))
    print(json.dumps({"table": result["table"], "paired": result["paired"]}, indent=1))


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the study."""
    run(parser().parse_args(argv))
