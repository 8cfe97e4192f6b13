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
    "per-seed mean", "worst seed", "favours learned (SEs)", "learned wins by >= 2 SE", "seed SE",
    "favours learned (seed SEs)", "seeds learned wins",
]  # fmt: skip


def paired(per_seed: PerSeed, a: str, b: str, metric: str, sign: int) -> dict[str, float]:
    """Paired difference ``a - b`` of ``metric``, item-pooled and per seed.

    Item-pooled: with ``d`` the per-item differences of every seed concatenated (N items), ``mean`` = mean(d),
    ``se`` = std(d, ddof=1) / sqrt(N) and ``z`` = sign * mean / se. Seed level: with ``m_s`` the mean of seed s's
    differences (S seeds), ``seed_mean`` = mean(m), ``seed_se`` = std(m, ddof=1) / sqrt(S), ``seed_z`` =
    sign * seed_mean / seed_se, ``seed_worst`` the seed least favourable to ``a`` and ``seed_wins`` the number of
    seeds with sign * m_s > 0 (``a`` strictly better). ``sign`` is +1 where higher is better, -1 where lower
    is, so that positive ``z`` favours ``a``; a zero or undefined SE gives a NaN z."""
    diffs = [s[a][metric] - s[b][metric] for s in per_seed]
    d = np.concatenate(diffs)
    seeds = np.array([x.mean() for x in diffs])
    se, seed_se = _se(d), _se(seeds)
    return {
        "mean": float(d.mean()),
        "se": se,
        "z": _z(sign * float(d.mean()), se),
        "seed_mean": float(seeds.mean()),
        "seed_worst": float(seeds.min() if sign > 0 else seeds.max()),
        "seed_se": seed_se,
        "seed_z": _z(sign * float(seeds.mean()), seed_se),
        "seed_wins": int((sign * seeds > 0).sum()),
        "seeds": len(seeds),
    }


def _se(x: np.ndarray) -> float:
    """The standard error of the mean of ``x`` (ddof 1); NaN for fewer than two values."""
    return float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else float("nan")


def _z(signed_mean: float, se: float) -> float:
    """``signed_mean / se``, NaN where the SE is zero or undefined."""
    return signed_mean / se if se > 0 else float("nan")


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
                     p["z"], wins, p["seed_se"], p["seed_z"], f"{p['seed_wins']} / {p['seeds']}"]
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
    _save_figure(plt, fig, ax, out / "plot.png")
    results.update(
        fields,
        items=[len(s[learned[0]][first]) for s in per_seed],
        per_item=per_item_lists(per_seed),
        **provenance(),
    )
    save(out, title, results, table)


def per_item_lists(per_seed: PerSeed) -> list[dict[str, dict[str, list[float]]]]:
    """``per_seed`` as JSON-ready lists, saved in results.json so a table can be recomputed without rerunning."""
    return [{name: {m: v.tolist() for m, v in ms.items()} for name, ms in s.items()} for s in per_seed]


CURVE_HEADER = [
    "training size", "baseline", "learned mean", "baseline mean", "learned - baseline (mean over seeds)",
    "seed SE", "worst seed", "seeds learned wins", "favours learned (seed SEs)", "paired SE (items)",
    "favours learned (item SEs)",
]  # fmt: skip


def curve_table(
    per_size: Mapping[int, PerSeed], learned: str, baselines: Sequence[str], metric: str, sign: int
) -> tuple[dict[str, Any], str]:
    """A learning curve: for every training-set size (``per_size``: size -> its :data:`PerSeed`, the same test
    items per seed at every size) and baseline, :func:`paired` ``learned - baseline`` of ``metric`` (``sign``
    as there). Returns the results keyed ``SIZE/BASELINE`` and the markdown table, one row per size and
    baseline: the methods' means over the pooled items, the seed-level mean difference, its SE, worst seed and
    wins, and the item-pooled SE."""
    res, rows = {}, []
    for size, per_seed in per_size.items():
        means = pooled_means(per_seed, [metric])
        for b in baselines:
            p = paired(per_seed, learned, b, metric, sign)
            res[f"{size}/{b}"] = p
            rows.append(
                [size, b, means[learned][metric], means[b][metric], p["seed_mean"], p["seed_se"],
                 p["seed_worst"], f"{p['seed_wins']} / {p['seeds']}", p["seed_z"], p["se"], p["z"]]
            )  # fmt: skip
    return res, markdown_table(CURVE_HEADER, rows)


def plot_curve(out: Path, per_size: Mapping[int, PerSeed], metric: str) -> None:
    """``curve.png``: every method's mean ``metric`` against the training-set size, with the seed range."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    sizes = list(per_size)
    for name in next(iter(per_size.values()))[0]:
        seed_means = np.array([[s[name][metric].mean() for s in per_size[n]] for n in sizes])  # (sizes, S)
        mid = seed_means.mean(1)
        err = np.stack([mid - seed_means.min(1), seed_means.max(1) - mid])
        ax.errorbar(sizes, mid, yerr=err, marker="o", capsize=3, label=name)
    ax.set_xscale("log")
    ax.minorticks_off()
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.set_xlabel("training-set size")
    ax.set_ylabel(f"test {metric}")
    ax.set_title("mean over seeds; bars: the seeds' range", fontsize=9)
    _save_figure(plt, fig, ax, out / "curve.png")


def _save_figure(plt: Any, fig: Any, ax: Any, path: Path) -> None:
    """Legend, tight layout, ``path`` at 100 dpi, and the figure closed."""
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def provenance() -> dict[str, str]:
    """The ``commit`` (short hash of HEAD) and ``machine`` (host name) a result was measured on."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout
    return {"commit": commit.strip(), "machine": platform.node()}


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

    def curve(
        self,
        out: Path,
        seeds: Sequence[int],
        sizes: Mapping[int, list[str]],
        overrides: list[str],
        **fields: Any,
    ) -> None:
        """A learning curve: every size (``sizes``: training-set size -> the overrides that set it) and seed in
        turn (a JSON line each), the same ``seeds`` (hence the same test items) at every size; after each size
        (so a cut-short run keeps the sizes done) results.json (every metric's :func:`compare` per size, the
        headline's :func:`curve_table`, the per-item scores), table.md and curve.png in ``out``."""
        first = next(iter(self.metrics))
        per_size: dict[int, PerSeed] = {}
        for size, size_overrides in sizes.items():
            per_size[size] = []
            for seed in seeds:
                per_size[size].append(self.run_seed(seed, [*overrides, *size_overrides]))
                items = len(per_size[size][-1][self.learned[0]][first])
                print(json.dumps({"size": size, "seed": seed, "test_items": items}), flush=True)
            self._write_curve(out, per_size, seeds=list(seeds), **fields)

    def _write_curve(self, out: Path, per_size: Mapping[int, PerSeed], **fields: Any) -> None:
        """The files of :meth:`curve` for the sizes done so far."""
        first = next(iter(self.metrics))
        results: dict[str, Any] = {"sizes": list(per_size), **fields}
        table = ""
        for learned in self.learned:
            res, t = curve_table(per_size, learned, self.baselines, first, self.metrics[first])
            results[f"curve/{learned}"] = res
            table += f"{learned}, {first}:\n\n{t}\n"
        for size, per_seed in per_size.items():
            res, t = compare(per_seed, self.learned, self.baselines, self.metrics)
            results[f"size/{size}"] = {**res, "per_item": per_item_lists(per_seed)}
            table += f"Training size {size}, every metric:\n\n{t}\n"
        plot_curve(out, per_size, first)
        results.update(provenance())
        save(out, f"{self.title}: learning curve", results, table)


def curve_sizes(
    counts: Sequence[int], key: str, overrides: Sequence[str]
) -> tuple[dict[int, list[str]], list[str]]:
    """The sizes of a :meth:`Study.curve`: each of ``counts`` (sorted, once) -> ``[KEY=count]``, and
    ``overrides`` without any ``KEY=`` of their own (a quick run's), so that the size alone sets it."""
    sizes = {n: [f"{key}={n}"] for n in sorted(set(counts))}
    return sizes, [o for o in overrides if not o.startswith(f"{key}=")]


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
    "CURVE_HEADER",
    "compare",
    "curve_sizes",
    "curve_table",
    "finish",
    "paired",
    "per_item_lists",
    "plot_curve",
    "provenance",
    "pooled_means",
    "scratch",
    "train_run",
]
