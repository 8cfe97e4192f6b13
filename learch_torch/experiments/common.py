"""Shared pieces of the reproduction studies (``learch_torch.experiments``, run by ``scripts/repro_*.py``):
navigation data with the thesis's grayscale features, an extra held-out metric, output folders, tables and
timing."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
import yaml
from omegaconf import OmegaConf

from learch_torch.core import Example
from learch_torch.planning import ElementPlan, plan_many
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.metrics import path_match

REPO_ROOT = Path(__file__).resolve().parents[2]  # the checkout: conf/, data/ and scripts/ sit here
CONF_DIR = REPO_ROOT / "conf"
GRAY_SIGMAS = (1.0, 3.0, 5.0, 7.0, 9.0)


def grayscale_features(image: np.ndarray, sigmas: Sequence[float] = GRAY_SIGMAS) -> torch.Tensor:
    """(H*W, 2 + len(sigmas)) features of thesis 6.4.2 / 6.6.1: grayscale, its Gaussian blurs, a constant."""
    gray = cv2.cvtColor(np.asarray(image), cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    chans = [gray] + [cv2.GaussianBlur(gray, (0, 0), s, borderType=cv2.BORDER_REFLECT) for s in sigmas]
    chans.append(np.ones_like(gray))
    return torch.from_numpy(np.stack(chans, -1).reshape(-1, len(chans)))


class ReproNavigation(NavigationTask):
    """The navigation task with an optional grayscale-only feature set and one more held-out metric:
    ``plan_loss``, the loss field along the learned plan per unit length (the "loss on a hold out set" of
    Fig. 6.8), and ``straight_match``, the share of the learned path within ``match_radius`` of the
    straight-line (uniform-cost) path."""

    def __init__(self, *args: Any, grayscale: bool = False, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.grayscale = grayscale

    def featurize(self, image: np.ndarray) -> torch.Tensor:
        return grayscale_features(image) if self.grayscale else super().featurize(image)

    def metrics(
        self, examples: Sequence[Example], costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        out = super().metrics(examples, costs, plans)
        loss = [
            ex.loss[p.visitation.indices] @ p.visitation.weights / p.visitation.total
            for ex, p in zip(examples, plans, strict=True)
        ]
        out["plan_loss"] = float(np.mean(loss))
        straight = self._straight_plans(examples)
        out["straight_match"] = float(
            np.mean(
                [
                    path_match(p.path, s, ex.info["shape"], self.match_radius)
                    for ex, p, s in zip(examples, plans, straight, strict=True)
                ]
            )
        )
        return out

    def _straight_plans(self, examples: Sequence[Example]) -> list[np.ndarray]:
        """Uniform-cost (straight-line) paths, cached by example name."""
        cache = self.__dict__.setdefault("_straight", {})
        todo = [ex for ex in examples if ex.name not in cache]
        if todo:
            plans = plan_many([e.planner for e in todo], [np.ones(e.num_elements) for e in todo])
            cache.update({ex.name: p.path for ex, p in zip(todo, plans, strict=True)})
        return [cache[ex.name] for ex in examples]


def dynamic_range(costs: Sequence[np.ndarray]) -> float:
    """Median over maps of the 95th / 5th percentile cost ratio (how much the cost map varies)."""
    return float(np.median([np.percentile(c, 95) / np.percentile(c, 5) for c in costs]))


def configured_learner(
    name: str, regressor: Any = None, sets: Sequence[str] = (), *, regressor_name: str | None = None
) -> Any:
    """A learner as ``learner=NAME`` gives it: ``conf/learner/NAME.yaml`` (with ``learner.KEY=VALUE`` /
    ``regressor.KEY=VALUE`` overrides in ``sets``), its regressor from ``conf/regressor/REGRESSOR_NAME.yaml``
    (default ``mlp_ensemble``) unless ``regressor`` passes one built already."""
    from hydra.utils import instantiate

    root = CONF_DIR
    cfg = OmegaConf.create(
        {
            "learner": OmegaConf.load(root / "learner" / f"{name}.yaml"),
            "regressor": OmegaConf.load(root / "regressor" / f"{regressor_name or 'mlp_ensemble'}.yaml"),
            "device": "cpu",
        }
    )
    for s in sets:
        key, value = s.split("=", 1)
        if key.startswith(("learner.", "regressor.")):
            OmegaConf.update(cfg, key, yaml.safe_load(value), force_add=True)
    reg = regressor if regressor is not None else instantiate(cfg.regressor)
    return instantiate(cfg.learner, _partial_=True)(regressor=reg)


def set_threads(n: int) -> None:
    """Torch intra-op and BLAS threads (1 by default in the scripts: the small fits and matrices here run far
    faster single-threaded on a shared 2-core machine, and timings compare like with like). Planner threads are
    separate (the C planner uses every core)."""
    torch.set_num_threads(n)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # threadpoolctl comes with scikit-learn; without it BLAS keeps its default
        return
    threadpool_limits(n)


def navigation(
    *,
    train: int,
    val: int,
    test: int,
    size: int,
    paths: int = 3,
    seed: int = 0,
    grayscale: bool = False,
    expert: str = "road",
) -> ReproNavigation:
    """Generated navigation worlds, with the loss settings of the shipped task config (conf/task/navigation.yaml)."""
    conf = OmegaConf.load(CONF_DIR / "task" / "navigation.yaml")
    return ReproNavigation(
        data={
            "generated": {
                "num_train": train,
                "num_val": val,
                "num_test": test,
                "size": size,
                "paths_per_map": paths,
                "seed": seed,
                "expert": expert,
            }
        },
        loss_scale=float(conf.loss_scale),
        loss_radius=float(conf.loss_radius),
        grayscale=grayscale,
    )


def quick_parser(doc: str, out: str, threads: str | None = None) -> argparse.ArgumentParser:
    """A reproduction's command line so far: described by the first line of its ``doc``, ``--quick`` (the
    tiny version the tests run), ``--out`` (default ``out``) and, where ``threads`` gives its help,
    ``--threads`` (default 1, see :func:`set_threads`)."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a tiny version (seconds), for tests")
    p.add_argument("--out", default=out)
    if threads is not None:
        p.add_argument("--threads", type=int, default=1, help=threads)
    return p


def out_dir(path: str) -> Path:
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p


def start(a: argparse.Namespace) -> Path:
    """A reproduction's set-up from its command line ``a``: :func:`set_threads` to ``a.threads``, then
    :func:`out_dir` of ``a.out``, returned."""
    set_threads(a.threads)
    return out_dir(a.out)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def save(out: Path, name: str, results: dict[str, Any], table: str) -> None:
    """Write results.json and table.md (headed by the command line that produced them) into ``out``."""
    command = " ".join(["python", *sys.argv])
    (out / "results.json").write_text(json.dumps(results, indent=1, default=float))
    (out / "table.md").write_text(f"# {name}\n\n`{command}`\n\n{table}")
    print(table)
    print(f"wrote {out / 'table.md'}, {out / 'results.json'} and the plot in {out}")


def draw_costmap(ax: Any, model: Any, example: Example, title: str) -> None:
    """Show ``model``'s cost map of a held-out ``example`` on a matplotlib axis: expert path red, learned green."""
    from learch_torch.tasks.navigation.render import overlay

    costs = model.costs(example.features).numpy()
    plan = plan_many([example.planner], [costs])[0]
    shape = example.info["shape"]
    ax.imshow(overlay(example.info["image"], costs.reshape(shape), example.info["path"], None, plan.path))
    ax.set_title(title, fontsize=8)
    ax.axis("off")


def warm_up(train: Sequence[Example], val: Sequence[Example], task: Any) -> None:
    """One tiny training run, so that one-time start-up costs (thread pools, first kernels) are not charged to
    the first learner timed."""
    from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, Trainer

    learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=1, hidden=2, steps=2), novelty=0.0)
    Trainer(iterations=1, checkpoint_dir="", progress=False).fit(learner, train[:1], val[:1], hooks=task)


def median_time(fn: Callable[[], Any], reps: int) -> tuple[float, Any]:
    """Call ``fn`` ``reps`` times; the median wall seconds of a call and the last call's result."""
    out, times = None, []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


class Timer:
    def __enter__(self) -> Timer:
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.seconds = time.perf_counter() - self.t0


class Competitor:
    """One CPU-bound process (a Python busy loop) running for the duration of a ``with`` block."""

    def __enter__(self) -> Competitor:
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.5)
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.kill()
        self.proc.wait()


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (imported when a study draws, not before)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
