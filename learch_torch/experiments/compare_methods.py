"""Every learner on both navigation benchmarks, in one table: held-out cost ratio (mean and worst over data
seeds), path match within 2 cells, training time to the best validation, inference time per map, and a learning
curve of exponentiated LEARCH over the number of training maps.

A method is one entry of :data:`METHODS`: a name and the ``learch-train`` overrides that make it (``learner=``,
``regressor=``, ``task.features=``, ...); a benchmark is one entry of :data:`BENCHMARKS`. Each run is composed
from the shipped config (``conf/train.yaml``) with those overrides, trained by the same Trainer as
``learch-train``, and its ``best.pt`` (selected on the validation maps by ``trainer.monitor``) is evaluated on
the held-out maps of its data seed.

    python scripts/compare_methods.py [--scale quick|default|medium|full] [--seeds 101 102 103] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.experiments import common

# (name, learch-train overrides): one line per method; the deep ones see the raw image bands (task.features=pixels).
METHODS: list[tuple[str, list[str]]] = [
    ("exp_learch", ["learner=exp_learch"]),
    ("additive", ["learner=additive"]),
    ("loglinear", ["learner=loglinear"]),
    ("linear_mmp", ["learner=linear_mmp"]),
    ("mmpboost", ["learner=mmpboost"]),
    ("bundle", ["learner=bundle"]),
    ("deep exp_learch (cnn, pixels)", ["learner=exp_learch", "regressor=cnn", "task.features=pixels"]),
    ("maxent_deep (cnn, pixels)", ["learner=maxent_deep", "regressor=cnn", "task.features=pixels"]),
    ("direct_mmp (cnn, pixels)", ["learner=direct_mmp", "regressor=cnn", "task.features=pixels"]),
    ("blackbox (cnn, pixels)", ["learner=blackbox", "regressor=cnn", "task.features=pixels"]),
    ("bc", ["learner=bc"]),  # behavioural cloning: a next-move classifier, rolled out (no cost function)
    ("bc (avoid revisits)", ["learner=bc", "learner.revisits=avoid"]),
]
# (name, overrides): the generated navigation worlds, each with the task's default engineered features.
BENCHMARKS: list[tuple[str, list[str]]] = [
    ("classic", ["task.data.generated.world=classic"]),
    ("aerial", ["task.data.generated.world=aerial"]),
]
CURVE_METHOD = "exp_learch"  # the method whose learning curve over training maps is drawn
REPORT_SEEDS = (101, 102, 103)  # disjoint from seeds 0-3, on which the shipped defaults were chosen
MATCH_RADIUS = 2.0  # cells: the path-match column counts planned cells within this of the demonstration


@dataclass(frozen=True)
class Scale:
    """The size of a comparison.

    Attributes:
        size: side of every generated training, validation and test map (cells).
        train, val, test: maps per split (per data seed).
        paths: demonstrations per map.
        iterations: training iterations of every method.
        curve: training-map counts of the learning curve.
        infer_size: side of the map the inference time is measured on.
        extra: further overrides for every run (e.g. a smaller regressor for the quick scale).
    """

    size: int
    train: int
    val: int
    test: int
    paths: int
    iterations: int
    curve: tuple[int, ...]
    infer_size: int
    extra: tuple[str, ...] = ()


SCALES = {
    "quick": Scale(32, 2, 1, 2, 2, 2, (1, 3), 64, ("regressor.members=2", "regressor.steps=20")),
    "default": Scale(64, 6, 2, 6, 3, 10, (1, 3, 10, 30), 512),
    "medium": Scale(128, 6, 2, 6, 3, 10, (1, 3, 10, 30), 512),
    "full": Scale(128, 16, 4, 16, 3, 30, (1, 3, 10, 30), 512),
}


def run_overrides(benchmark: Sequence[str], method: Sequence[str], seed: int, scale: Scale) -> list[str]:
    """The ``learch-train`` overrides of one run: the benchmark's, the method's, the data seed (of the worlds
    and of the regressor fits), the scale's sizes and iterations, and no logger."""
    g = "task.data.generated"
    return [
        *benchmark,
        *method,
        f"{g}.seed={seed}",
        f"{g}.size={scale.size}",
        f"{g}.num_train={scale.train}",
        f"{g}.num_val={scale.val}",
        f"{g}.num_test={scale.test}",
        f"{g}.paths_per_map={scale.paths}",
        f"task.match_radius={MATCH_RADIUS}",
        f"seed={seed}",
        f"trainer.iterations={scale.iterations}",
        "trainer.save_every=1000000",
        "trainer.progress=false",
        "trainer.train_metrics=false",
        "trainer.torch_threads=1",
        "logger=none",
        *scale.extra,
    ]


def compose(overrides: Sequence[str]) -> Any:
    """``conf/train.yaml`` with ``overrides``, as ``learch-train`` composes it."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(common.CONF_DIR), version_base="1.3"):
        return hydra_compose("train", overrides=list(overrides))


def best_model(ckdir: Path, task: Any) -> tuple[Any, Any]:
    """The cost function and objective of ``ckdir/best.pt`` (the task takes back what it fitted, if anything)."""
    from learch_torch.core.cost_function import CostFunction
    from learch_torch.core.objective import objective_from_state
    from learch_torch.io.checkpoint import load_checkpoint

    ck = load_checkpoint(ckdir / "best.pt")
    if "task_state" in ck and hasattr(task, "load_state_dict"):
        task.load_state_dict(ck["task_state"])
    return CostFunction.from_state_dict(ck["model"], "cpu"), objective_from_state(ck["objective"])


def train_and_test(overrides: Sequence[str], infer_size: int | None) -> dict[str, Any]:
    """Train one run, evaluate its best checkpoint on the test split; its metrics, the seconds to the best
    validation, the inference seconds per ``infer_size``^2 map (None: not measured) and the model."""
    from hydra.utils import instantiate

    from learch_torch.core.evaluation import evaluate
    from learch_torch.core.task import build_task

    with tempfile.TemporaryDirectory(prefix="compare_") as tmp:
        cfg = compose([*overrides, f"trainer.checkpoint_dir={tmp}"])
        task = build_task(cfg.task, "task=navigation")
        trainer = instantiate(cfg.trainer)
        learner = instantiate(cfg.learner, _partial_=True)(regressor=instantiate(cfg.regressor))
        train, val, test = (task.examples(s) for s in ("train", "val", "test"))
        stamps: dict[int, float] = {}
        t0 = time.perf_counter()
        res = trainer.fit(
            learner,
            train,
            val,
            hooks=task,
            on_iteration=lambda t, _row: stamps.setdefault(t, time.perf_counter()),
        )
        best_it = int(res.best["iteration"])
        model, objective = best_model(Path(tmp), task)
    costs = test.costs(lambda b, block: model.score(block, test.shapes[b]), model.costs_from_score)
    metrics, _, plans = evaluate(test, costs, objective, task, model=model)
    out = {  # a policy's (bc) cost ratio and path match are of its rollouts that reach the goal
        "cost_ratio": metrics.get("cost_ratio", float("nan")),
        "path_match": metrics.get("path_match", float("nan")),
        "rollout_failures": metrics.get("rollout_failures"),
        "best_iteration": best_it,
        "seconds_to_best": stamps.get(best_it, t0) - t0,
        "seconds_total": time.perf_counter() - t0,
        "model": model,
        "task": task,
        "test": test,
        "plans": plans,
    }
    out["inference_seconds"] = None if infer_size is None else inference_seconds(task, model, infer_size)
    return out


def inference_seconds(task: Any, model: Any, size: int) -> float:
    """Seconds to answer one query (the cost map of a ``size``^2 map of the task's world, then the plan),
    the best of two calls."""
    from learch_torch.tasks.navigation.experts import sample_endpoints
    from learch_torch.tasks.navigation.world import make_world

    rng = np.random.default_rng([task.generated.seed, 99])
    world = make_world(task.generated.world, size, rng)
    start, goal = sample_endpoints(world.classes, rng, 0.5 * size)
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        task.plan_image(model, world.image, start, goal)
        best = min(best, time.perf_counter() - t0)
    return float(best)


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """A table row's numbers from the runs of one method on one benchmark (one run per data seed)."""
    ratio = [r["cost_ratio"] for r in runs]
    infer = [r["inference_seconds"] for r in runs if r["inference_seconds"] is not None]
    return {
        "cost_ratio_mean": float(np.mean(ratio)),
        "cost_ratio_worst": float(np.max(ratio)),
        "cost_ratio_std": float(np.std(ratio)),
        "cost_ratio_per_seed": ratio,
        "path_match_mean": float(np.mean([r["path_match"] for r in runs])),
        "seconds_to_best_mean": float(np.mean([r["seconds_to_best"] for r in runs])),
        "seconds_total_mean": float(np.mean([r["seconds_total"] for r in runs])),
        "inference_seconds_median": float(np.median(infer)) if infer else None,
        "rollout_failures_mean": _mean_or_none([r.get("rollout_failures") for r in runs]),
    }


def _mean_or_none(values: Sequence[float | None]) -> float | None:
    """The mean of the values that are not None (None: all are)."""
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None


def table(summary: dict[str, dict[str, dict[str, Any]]], seeds: Sequence[int], scale: Scale) -> str:
    """The markdown table: one row per benchmark and method; against the benchmark's best mean, the relative
    difference of the means and the paired per-seed difference (mean +- std over seeds)."""
    rows = []
    for bench, methods in summary.items():
        # the best of the methods scored on every test example (a policy's cost ratio is over its reached
        # rollouts only: it may not set the reference)
        scored = [s for s in methods.values() if not s.get("rollout_failures_mean")] or list(methods.values())
        best = min(scored, key=lambda s: s["cost_ratio_mean"])
        for name, s in methods.items():
            diff = np.subtract(s["cost_ratio_per_seed"], best["cost_ratio_per_seed"])
            rows.append(
                [
                    bench,
                    name,
                    s["cost_ratio_mean"],
                    s["cost_ratio_worst"],
                    s["cost_ratio_std"],
                    f"{100 * (s['cost_ratio_mean'] / best['cost_ratio_mean'] - 1):+.1f} %",
                    f"{diff.mean():+.3f} +- {diff.std():.3f}",
                    s["path_match_mean"],
                    "-" if s.get("rollout_failures_mean") is None else s["rollout_failures_mean"],
                    s["seconds_to_best_mean"],
                    s["seconds_total_mean"],
                    s["inference_seconds_median"],
                ]
            )
    header = [
        "benchmark",
        "method",
        "held-out cost ratio (mean)",
        "worst seed",
        "std over seeds",
        "vs best mean",
        "paired diff vs best",
        f"path within {MATCH_RADIUS:g} cells",
        "rollout failures (bc)",
        "s to best val",
        "s training",
        f"inference s per {scale.infer_size}^2 map",
    ]
    note = (
        f"\nData seeds {', '.join(map(str, seeds))}; per seed {scale.train} training maps x {scale.paths} "
        f"demonstrations, {scale.val} validation and {scale.test} held-out maps of {scale.size}^2 cells (road "
        f"expert), {scale.iterations} iterations, the model of the best validation objective; torch threads 1; "
        f"inference (cost map and A* plan) timed on seed {seeds[0]}'s model, the best of two calls. bc is rolled "
        "out, not planned: its cost ratio and path match are of the rollouts that reach the goal, its rollout "
        "failures (loops, step cap) the fraction of held-out demonstrations whose rollout does not.\n"
    )
    return common.markdown_table(header, rows) + note


def curve_table(curves: dict[str, dict[int, list[float]]]) -> str:
    """The learning curve: held-out cost ratio (mean and worst over seeds) per number of training maps."""
    rows = [
        [bench, n, float(np.mean(v)), float(np.max(v))]
        for bench, by_n in curves.items()
        for n, v in sorted(by_n.items())
    ]
    return common.markdown_table(
        ["benchmark", f"{CURVE_METHOD}: training maps", "held-out cost ratio (mean)", "worst seed"], rows
    )


def _pad(img: np.ndarray, h: int, w: int) -> np.ndarray:
    out = np.full((h, w, 3), 250, np.uint8)
    out[: img.shape[0], : img.shape[1]] = img
    return out


def picture_grid(panels: Sequence[np.ndarray], cols: int) -> np.ndarray:
    """(h, w, 3) uint8 RGB: ``panels`` (RGB pictures of any sizes) in rows of ``cols``, padded to the largest."""
    h, w = max(p.shape[0] for p in panels), max(p.shape[1] for p in panels)
    padded = [_pad(p, h, w) for p in panels]
    padded += [_pad(np.zeros((0, 0, 3), np.uint8), h, w)] * (-len(padded) % cols)
    return np.concatenate([np.concatenate(padded[i : i + cols], axis=1) for i in range(0, len(padded), cols)])


def cost_pictures(bench: str, runs: dict[str, dict[str, Any]], index: int = 0) -> np.ndarray:
    """One held-out map (test example ``index`` of the runs' seed) side by side: the image with the
    demonstration, the hidden costs, and every method's learned cost map with its plan."""
    from learch_torch.tasks.navigation.metrics import cost_ratio
    from learch_torch.tasks.navigation.render import costmap_picture, overlay

    first = next(iter(runs.values()))
    ex = first["test"][index]
    shape, demo, hidden = ex.info["shape"], ex.info["path"], ex.info["hidden_costs"]
    panels = [
        overlay(
            ex.info["image"], hidden, demo=demo, title=f"{bench} held-out map {ex.name}: image | hidden costs"
        )
    ]
    for name, r in runs.items():
        ex_r = r["test"][index]
        costs = r["model"].costs(ex_r.features, ex_r.grid_shape).cpu().numpy().reshape(shape)
        plan = r["plans"][index].path
        title = f"{name}: learned costs, cost ratio {cost_ratio(hidden, plan, demo):.3f}"
        panels.append(costmap_picture(costs, plan, demo=demo, title=title))
    grid = picture_grid(panels[1:], 3)
    w = max(grid.shape[1], panels[0].shape[1])
    return np.concatenate([_pad(panels[0], panels[0].shape[0], w), _pad(grid, grid.shape[0], w)], axis=0)


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/compare_methods.py``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--scale",
        choices=sorted(SCALES),
        default="default",
        help="quick (tests), default (64^2 maps), medium (128^2), full",
    )
    p.add_argument("--quick", action="store_true", help="the same as --scale quick")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help=f"data seeds (default {REPORT_SEEDS})")
    p.add_argument("--methods", nargs="+", default=None, help="names of METHODS to run (default: all)")
    p.add_argument("--benchmarks", nargs="+", default=None, help="names of BENCHMARKS (default: all)")
    p.add_argument(
        "--curve-benchmarks", nargs="*", default=["aerial"], help="benchmarks of the learning curve"
    )
    p.add_argument("--out", default="outputs/compare_methods")
    p.add_argument("--pictures", default=None, help="folder for compare_BENCHMARK.png (default: --out)")
    return p


def _pick(
    table: list[tuple[str, list[str]]], names: Sequence[str] | None, what: str
) -> list[tuple[str, list[str]]]:
    if names is None:
        return list(table)
    known = [n for n, _ in table]
    bad = [n for n in names if n not in known]
    if bad:
        raise SystemExit(f"error: unknown {what} {bad}; known: {known}")
    return [(n, o) for n, o in table if n in names]


def run(a: argparse.Namespace) -> dict[str, Any]:
    """Run the comparison; write ``table.md`` and ``results.json`` into ``--out``, ``compare_BENCHMARK.png`` (the
    cost maps) and ``compare_curve.png`` (the learning curve) into ``--pictures``."""
    import cv2

    scale = SCALES["quick" if a.quick else a.scale]
    seeds = list(a.seeds or (REPORT_SEEDS[:1] if a.quick else REPORT_SEEDS))
    methods, benchmarks = _pick(METHODS, a.methods, "methods"), _pick(BENCHMARKS, a.benchmarks, "benchmarks")
    curve_benches = _pick(BENCHMARKS, a.curve_benchmarks, "benchmarks") if a.curve_benchmarks else []
    common.set_threads(1)
    out = common.out_dir(a.out)
    pictures = common.out_dir(a.pictures or a.out)
    summary: dict[str, dict[str, dict[str, Any]]] = {}
    # one tiny run first, so that one-time start-up costs (imports, thread pools) are charged to no method
    train_and_test(run_overrides(benchmarks[0][1], methods[0][1], seeds[0], SCALES["quick"]), None)
    for bench, b_over in benchmarks:
        shown: dict[str, dict[str, Any]] = {}
        summary[bench] = {}
        for name, m_over in methods:
            runs = []
            for seed in seeds:
                infer = scale.infer_size if seed == seeds[0] else None  # timed on the first seed's model
                r = train_and_test(run_overrides(b_over, m_over, seed, scale), infer)
                print(f"{bench} {name} seed {seed}: cost ratio {r['cost_ratio']:.3f}", flush=True)
                runs.append(r)
            shown[name] = runs[0]
            summary[bench][name] = summarise(runs)
        img = cost_pictures(bench, shown)
        cv2.imwrite(str(pictures / f"compare_{bench}.png"), np.ascontiguousarray(img[..., ::-1]))
    curve_over = dict(METHODS)[CURVE_METHOD]
    curves: dict[str, dict[int, list[float]]] = {}
    for bench, b_over in curve_benches:
        curves[bench] = {}
        for n in scale.curve:
            sized = replace(scale, train=n)
            curves[bench][n] = [
                train_and_test(run_overrides(b_over, curve_over, seed, sized), None)["cost_ratio"]
                for seed in seeds
            ]
            print(f"{bench} curve {n} maps: {np.mean(curves[bench][n]):.3f}", flush=True)
    text = table(summary, seeds, scale) + ("\n" + curve_table(curves) if curves else "")
    results = {"seeds": seeds, "scale": scale.__dict__, "summary": summary, "curves": curves}
    common.save(out, "Every learner on both navigation benchmarks", results, text)
    if curves:
        _plot_curves(curves, pictures / "compare_curve.png")
    return results


def _plot_curves(curves: dict[str, dict[int, list[float]]], target: Path) -> None:
    plt = common.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for bench, by_n in curves.items():
        ns = sorted(by_n)
        ax.errorbar(
            ns, [np.mean(by_n[n]) for n in ns], yerr=[np.std(by_n[n]) for n in ns], marker="o", label=bench
        )
    ax.set(xscale="log", xlabel="training maps", ylabel="held-out cost ratio", title=f"{CURVE_METHOD}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(target, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: the command line) and run the comparison."""
    torch.set_num_threads(1)
    run(parser().parse_args(argv))
