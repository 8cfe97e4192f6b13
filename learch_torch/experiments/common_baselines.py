"""What the per-task baseline studies share (``learch_torch.experiments.*_baselines``): the learned model
against each baseline, paired per test decision (or per demonstration) and pooled over data seeds, and the
markdown table of the comparison and the ``learch-train`` run a study trains through.

``per_seed`` is a list (one entry per data seed) of ``{method: {metric: (N_s,) per-item scores}}``, every method
of a seed scored on the same N_s items in the same order.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.experiments.common import markdown_table, pyplot, quick_parser, save

PerSeed = list[dict[str, dict[str, np.ndarray]]]
HEADER = [
    "learned", "baseline", "metric", "learned mean", "baseline mean", "learned - baseline", "paired SE",
    "per-seed mean", "worst seed", "favours learned (SEs)", "learned wins by >= 2 SE",
]  # fmt: skip


def paired(per_seed: PerSeed, a: str, b: str, metric: str, sign: int) -> dict[str, float]:
    """Paired difference ``a - b`` of ``metric`` per item: its mean and standard error over the items pooled
    across seeds, the per-seed mean differences (their mean and the seed least favourable to ``a``), and the
    mean over its standard error signed by ``sign`` (+1: higher is better, -1: lower is better), so that
    positive favours ``a``."""
    diffs = [s[a][metric] - s[b][metric] for s in per_seed]
    d = np.concatenate(diffs)
    se = float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("nan")
    seeds = np.array([x.mean() for x in diffs])
    worst = float(seeds.min() if sign > 0 else seeds.max())
    z = float(sign * d.mean() / se) if se > 0 else float("nan")
    return {"mean": float(d.mean()), "se": se, "seed_mean": float(seeds.mean()), "seed_worst": worst, "z": z}


def pooled_means(per_seed: PerSeed, metrics: Sequence[str]) -> dict[str, dict[str, float]]:
    """Per method and metric, the mean over the items of every seed pooled."""
    return {
        name: {m: float(np.concatenate([s[name][m] for s in per_seed]).mean()) for m in metrics}
        for name in per_seed[0]
    }


def compare(
    per_seed: PerSeed, learned: Sequence[str], baselines: Sequence[str], metrics: Mapping[str, int]
) -> tuple[dict[str, Any], str]:
    """Every learned model against every baseline on every metric (``metrics``: name -> +1 where higher is
    better, -1 where lower is): the results dict (``means``, ``paired`` keyed ``LEARNED/BASELINE/METRIC``) and
    the markdown table, one row per pair and metric, "yes" where the learned model wins by two paired SEs."""
    means = pooled_means(per_seed, list(metrics))
    res, rows = {}, []
    for a in learned:
        for b in baselines:
            for m, sign in metrics.items():
                p = paired(per_seed, a, b, m, sign)
                res[f"{a}/{b}/{m}"] = p
                wins = "yes" if p["z"] >= 2 else "no"
                rows.append(
                    [a, b, m, means[a][m], means[b][m], p["mean"], p["se"], p["seed_mean"], p["seed_worst"],
                     p["z"], wins]
                )  # fmt: skip
    return {"means": means, "paired": res}, markdown_table(HEADER, rows)


def finish(
    out: Path,
    title: str,
    per_seed: PerSeed,
    methods: tuple[Sequence[str], Sequence[str]],
    metrics: Mapping[str, int],
    **fields: Any,
) -> None:
    """:func:`compare` the ``(learned, baselines)`` methods, draw ``plot.png`` (the sorted per-item differences
    learned - baseline of the first metric, pooled over seeds) and write ``results.json`` (with ``fields``, the
    items per seed, the commit and the machine) and ``table.md`` into ``out``."""
    learned, baselines = methods
    results, table = compare(per_seed, learned, baselines, metrics)
    first = next(iter(metrics))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for a in learned:
        for b in baselines:
            d = np.sort(np.concatenate([s[a][first] - s[b][first] for s in per_seed]))
            ax.plot(np.linspace(0, 1, len(d)), d, label=f"{a} - {b}")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("fraction of test items (sorted)")
    ax.set_ylabel(f"{first}: learned - baseline")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=100)
    plt.close(fig)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout
    results.update(
        fields,
        items=[len(s[learned[0]][first]) for s in per_seed],
        commit=commit.strip(),
        machine=platform.node(),
    )
    save(out, title, results, table)


@dataclass(frozen=True)
class Study:
    """One task's baseline study: its ``title``, the ``learned`` and ``baselines`` methods, the ``metrics``
    (name -> +1 where higher is better, -1 where lower is) and ``run_seed(seed, overrides)``, which trains on one
    data seed and returns ``{method: {metric: (N,) per-item scores}}``."""

    title: str
    learned: tuple[str, ...]
    baselines: tuple[str, ...]
    metrics: Mapping[str, int]
    run_seed: Callable[[int, list[str]], dict[str, dict[str, np.ndarray]]]

    def run(self, out: Path, seeds: Sequence[int], overrides: list[str], **fields: Any) -> None:
        """Every seed in turn (a JSON line each), then :func:`finish` into ``out`` with ``seeds`` and ``fields``."""
        first = next(iter(self.metrics))
        per_seed: PerSeed = []
        for seed in seeds:
            per_seed.append(self.run_seed(seed, overrides))
            print(
                json.dumps({"seed": seed, "test_items": len(per_seed[-1][self.learned[0]][first])}),
                flush=True,
            )
        finish(
            out,
            self.title,
            per_seed,
            (self.learned, self.baselines),
            self.metrics,
            seeds=list(seeds),
            **fields,
        )


def study_parser(
    doc: str, name: str, seeds: Sequence[int], iterations: int | None = None
) -> argparse.ArgumentParser:
    """The command line of ``scripts/repro_NAME_baselines.py``: :func:`~learch_torch.experiments.common.quick_parser`
    (``--quick``, ``--out`` default ``outputs/repro_NAME_baselines``, ``--threads``), ``--seeds`` (default
    ``seeds``) and, where ``iterations`` is given, ``--iterations`` (its default)."""
    p = quick_parser(doc, f"outputs/repro_{name}_baselines", threads="torch threads (default 1)")
    p.add_argument("--seeds", type=int, nargs="+", default=list(seeds))
    if iterations is not None:
        p.add_argument("--iterations", type=int, default=iterations, help="trainer.iterations (quick: 2)")
    return p


def train_run(overrides: Sequence[str], run_dir: Path) -> Path:
    """``learch-train OVERRIDES`` into ``run_dir`` (quiet, no logger, one torch thread: repeatable); the path of
    its ``checkpoints/best.pt``."""
    from hydra import compose, initialize_config_dir

    from learch_torch.apps.train import train
    from learch_torch.cli import CONFIG_DIR

    quiet = ["logger=none", "trainer.progress=false", "trainer.torch_threads=1"]
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "train", overrides=[*overrides, *quiet, f"trainer.checkpoint_dir={run_dir}/checkpoints"]
        )
    train(cfg, run_dir=run_dir)
    return run_dir / "checkpoints" / "best.pt"


def scratch() -> tempfile.TemporaryDirectory[str]:
    """A temporary folder for the study's training runs (removed afterwards)."""
    return tempfile.TemporaryDirectory(prefix="learch_baselines_")


__all__ = [
    "HEADER",
    "PerSeed",
    "Study",
    "compare",
    "finish",
    "paired",
    "pooled_means",
    "scratch",
    "train_run",
]
