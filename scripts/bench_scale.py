"""Iteration time against data size: local threads vs Ray on a local cluster (docs/scale.md).

For each data size (generated navigation maps, 3 demonstrations each) the script trains exponentiated LEARCH
with the default 8 x 15 MLP ensemble for a few iterations twice on the same cores: the local trainer with
``threads=WORKERS`` planner threads, and :func:`~learch_torch.distributed.fit_ray` on a local Ray cluster of
``WORKERS`` one-CPU workers. It reports the median wall and CPU seconds per iteration (iterations 2..N; the
first carries start-up), the bytes that move per iteration, the memory of each worker, and a projection to more
machines from the measured per-shard time and traffic. Both runs share one torch thread (``torch_threads=1``).

CPU seconds per iteration are the driver's ``time.process_time`` plus, for Ray, the worker processes' whole CPU
time from ``/proc/PID/stat`` (their Ray threads included; ``worker_cpu_s`` is what the actors measure inside
their calls): on a machine that other jobs load, CPU seconds stay put where wall time does not. With three or
more sizes it fits ``seconds = a + b * maps`` by least squares to each column (local and Ray, wall and CPU) and
prints the fit and each point's residual (linearity in the data size).

With ``--modes ... cache`` it also trains locally on the out-of-core feature cache
(:mod:`learch_torch.core.feature_cache`, files in ``--cache-dir``) and reports the cache's size, its setup time
and the iteration time beside the in-memory run; ``--address auto`` runs the Ray mode on a running cluster
(``ray start --head`` / ``ray start --address=...``) instead of a local one. Memory is reported as the process's
private (anonymous) resident memory, which excludes the memory-mapped feature files.

    python scripts/bench_scale.py                       # 16 and 64 maps of 128^2, 2 workers
    python scripts/bench_scale.py --maps 16 64 256 --size 256 --iterations 5 --out scale.json
    python scripts/bench_scale.py --maps 16 --size 256 --modes local cache
    python scripts/bench_scale.py --maps 64 --modes ray --address auto   # after ray start (two "machines")
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.feature_cache import cache_bytes, cached_examples
from learch_torch.core.learners.functional_gradient import ExponentiatedLearch
from learch_torch.core.trainer import Trainer
from learch_torch.distributed import RayPool, fit_ray, require_ray
from learch_torch.tasks.navigation import NavigationTask


def task_config(maps: int, size: int) -> dict[str, Any]:
    gen = {"num_train": maps, "num_val": 0, "num_test": 0, "size": size, "paths_per_map": 3, "seed": 0}
    return {
        "_target_": "learch_torch.tasks.navigation.NavigationTask",
        "data": {"generated": gen},
        "loss_scale": 0.1,
    }


def rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def rss_anon(pid: int | str = "self") -> int:
    """Private resident memory (bytes) of process ``pid``: RSS without the file-backed (memory-mapped) pages
    (0 where it cannot be read)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("RssAnon:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return 0
    return rss() if pid == "self" else 0


def trainer(iterations: int, threads: int) -> Trainer:
    return Trainer(
        iterations=iterations, threads=threads, checkpoint_dir="", progress=False, train_metrics=False, seed=0
    )


def proc_cpu(pids: list[int]) -> float:
    """CPU seconds (user + system) of the processes ``pids`` so far, from ``/proc/PID/stat`` (0 for gone ones)."""
    total = 0.0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, IndexError, ValueError):
            pass
    return total


class Clock:
    """Wall and CPU seconds between iterations: the driver's CPU plus, for Ray, the worker processes' CPU
    (``/proc`` of ``pids``; the actors' own figure is kept in the rows as ``ray/worker_cpu``)."""

    def __init__(self, pids: list[int] | None = None) -> None:
        self.pids = list(pids or [])
        self.wall: list[float] = []
        self.cpu: list[float] = []
        self.rows: list[dict[str, float]] = []
        self.reset()

    def reset(self) -> None:
        self.t, self.c, self.w = time.perf_counter(), time.process_time(), proc_cpu(self.pids)

    def __call__(self, t: int, row: dict[str, float]) -> None:
        now, cpu, workers = time.perf_counter(), time.process_time(), proc_cpu(self.pids)
        self.wall.append(now - self.t)
        self.cpu.append(cpu - self.c + workers - self.w)
        self.rows.append({**row, "bench/worker_proc_cpu": workers - self.w})
        self.t, self.c, self.w = now, cpu, workers


def med(values: list[float]) -> float:
    return float(statistics.median(values[1:] if len(values) > 1 else values))


def run_local(
    maps: int, size: int, iterations: int, threads: int, cache_dir: Path | None = None
) -> dict[str, Any]:
    cfg = task_config(maps, size)
    task = NavigationTask(data=cfg["data"], loss_scale=0.1)
    task.records("train")  # generating the worlds is not featurisation: not timed
    t0 = time.perf_counter()
    train = (
        task.examples("train") if cache_dir is None else cached_examples(task, "train", cache_dir / "train")
    )
    setup = time.perf_counter() - t0
    anon_setup = rss_anon()
    clock = Clock()
    trainer(iterations, threads).fit(
        ExponentiatedLearch(novelty=0.0), train, (), hooks=task, on_iteration=clock
    )
    extra = {} if cache_dir is None else {"cache_bytes": cache_bytes(cache_dir)}
    return {
        **extra,
        "anon_rss_mb": rss_anon() / 2**20,
        "anon_rss_setup_mb": anon_setup / 2**20,
        "setup_s": setup,
        "iteration_s": med(clock.wall),
        "cpu_s": med(clock.cpu),
        "fitting_s": med([r["time/fitting"] for r in clock.rows]),
        "rss_mb": rss() / 2**20,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "cells": int(train.num_rows),
        "examples": len(train),
    }


def run_ray(
    maps: int, size: int, iterations: int, workers: int, cache_dir: Path | None = None
) -> dict[str, Any]:
    cfg = task_config(maps, size)
    t0 = time.perf_counter()
    pool = RayPool(cfg, workers, feature_cache=cache_dir)
    setup = time.perf_counter() - t0
    try:
        clock = Clock([int(i["pid"]) for i in pool.infos])
        fit_ray(
            trainer(iterations, workers),
            ExponentiatedLearch(novelty=0.0),
            cfg,
            hooks=None,
            pool=pool,
            on_iteration=clock,
        )
        memory = pool.memory()
        anon = [rss_anon(int(i["pid"])) for i in pool.infos]  # this host's workers: private memory
    finally:
        pool.close()
    rows = clock.rows[1:] or clock.rows
    shard = [r["time/cost_eval"] + r["time/planning"] for r in rows]
    return {
        "setup_s": setup,
        "iteration_s": med(clock.wall),
        "cpu_s": med(clock.cpu),
        "fitting_s": med([r["time/fitting"] for r in clock.rows]),
        "shard_s": float(statistics.median(shard)),
        "round_trip_s": float(statistics.median(r["time/ray"] for r in rows)),
        "worker_cpu_s": float(statistics.median(r["ray/worker_cpu"] for r in rows)),
        "worker_proc_cpu_s": float(statistics.median(r["bench/worker_proc_cpu"] for r in rows)),
        "bytes_out": float(statistics.median(r["ray/bytes_out"] for r in rows)),
        "bytes_in": float(statistics.median(r["ray/bytes_in"] for r in rows)),
        "worker_rss_mb": [m / 2**20 for m in memory],
        "worker_anon_rss_mb": [m / 2**20 for m in anon],
        "driver_rss_mb": rss() / 2**20,
    }


def fit_line(maps: list[float], seconds: list[float]) -> tuple[float, float, list[float]]:
    """Least-squares ``seconds = a + b * maps``: (a, b, each point's residual relative to its measurement)."""
    x, y = np.asarray(maps, np.float64), np.asarray(seconds, np.float64)
    b, a = np.polyfit(x, y, 1)
    return float(a), float(b), [float(r) for r in (y - (a + b * x)) / y]


def linearity(results: list[dict[str, Any]]) -> list[str]:
    """The line fit of each measured column against the number of maps, with residuals."""
    lines = ["| column | a (s) | b (s per map) | residuals (relative), by size |", "|---|---|---|---|"]
    for mode in ("local", "ray", "cache", "raycache"):
        for key, name in (("iteration_s", "wall"), ("cpu_s", "CPU")):
            pts = [(r["maps"], r[mode][key]) for r in results if mode in r]
            if len(pts) < 3:
                continue
            a, b, res = fit_line([m for m, _ in pts], [v for _, v in pts])
            cells = ", ".join(f"{m}: {e:+.1%}" for (m, _), e in zip(pts, res, strict=True))
            lines.append(f"| {mode} {name} | {a:.3f} | {b:.4f} | {cells} |")
    return lines


def project(results: list[dict[str, Any]], workers: int, bandwidth: float) -> list[str]:
    """Iteration time on M machines of ``workers`` cores from the largest measured size: per-map shard time
    (one core), the fit on the driver (measured) and the traffic over a ``bandwidth`` bytes/s link."""
    big = results[-1]
    maps, ray = big["maps"], big["ray"]
    # core-seconds per map per iteration: the workers' CPU seconds where measured (steady on a loaded machine),
    # else their wall time
    per_map = (ray["worker_cpu_s"] if "worker_cpu_s" in ray else ray["shard_s"] * workers) / maps
    bytes_per_map = ray["bytes_in"] / maps
    workers_cpu = ray.get("worker_proc_cpu_s", ray.get("worker_cpu_s"))
    fit = max(ray["cpu_s"] - workers_cpu, 0.0) if workers_cpu is not None else ray["fitting_s"]  # the driver
    lines = [
        "| maps | machines (2 cores) | shard time | fit | traffic | projected iteration |",
        "|---|---|---|---|---|---|",
    ]
    for total in (1024, 4096):
        for machines in (1, 4, 16, 64):
            shard = per_map * total / (machines * workers)
            traffic = bytes_per_map * total / bandwidth
            lines.append(
                f"| {total} | {machines} | {shard:.2f} s | {fit:.2f} s | {traffic:.3f} s "
                f"({bytes_per_map * total / 2**20:.0f} MB) | {shard + fit + traffic:.2f} s |"
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--iterations", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--bandwidth", type=float, default=125e6, help="bytes/s of the projected network (1 Gb/s)"
    )
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    ap.add_argument(
        "--modes", nargs="+", default=["local", "ray"], choices=["local", "cache", "ray", "raycache"]
    )
    ap.add_argument(
        "--cache-dir", default=None, help="feature cache folder (default: a temporary one, removed)"
    )
    ap.add_argument("--address", default=None, help="Ray address (auto: the cluster of ray start)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    uses_ray = "ray" in args.modes or "raycache" in args.modes
    if uses_ray:
        ray = require_ray()
        if args.address:
            ray.init(address=args.address, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
    results = []
    load0 = os.getloadavg()[0]
    try:
        for maps in args.maps:
            r: dict[str, Any] = {"maps": maps, "size": args.size}
            for mode in args.modes:
                if mode == "local":
                    r["local"] = run_local(maps, args.size, args.iterations, args.workers)
                elif mode == "cache":
                    root = Path(args.cache_dir or tempfile.mkdtemp(prefix="learch_cache_"))
                    try:
                        r["cache"] = run_local(maps, args.size, args.iterations, args.workers, root)
                    finally:
                        if args.cache_dir is None:
                            shutil.rmtree(root, ignore_errors=True)
                elif mode == "raycache":  # every worker memory-maps its shard in its own subfolder
                    root = Path(args.cache_dir or tempfile.mkdtemp(prefix="learch_cache_")) / "ray"
                    try:
                        r["raycache"] = run_ray(maps, args.size, args.iterations, args.workers, root)
                        r["raycache"]["cache_bytes"] = cache_bytes(root)
                    finally:
                        shutil.rmtree(root, ignore_errors=True)
                else:
                    r["ray"] = run_ray(maps, args.size, args.iterations, args.workers)
            results.append(r)
            print(json.dumps(results[-1]), file=sys.stderr, flush=True)
    finally:
        if uses_ray:
            ray.shutdown()
    print(
        f"\n{os.cpu_count()} CPUs (load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} now); "
        f"{args.workers} Ray workers{' on ' + args.address if args.address else ''}"
    )
    if "cache" in args.modes:
        print(
            "| maps | cells | mode | setup s | s/it (CPU s) | private RSS MB after setup / at the end | cache |"
        )
        print("|---|---|---|---|---|---|---|")
        for r in results:
            for mode in ("local", "cache"):
                if mode in r:
                    m = r[mode]
                    size = f"{m['cache_bytes'] / 2**20:.0f} MB" if "cache_bytes" in m else "-"
                    print(
                        f"| {r['maps']} x {r['size']}^2 | {m['cells']:,} | {mode} | {m['setup_s']:.1f} | "
                        f"{m['iteration_s']:.3f} ({m['cpu_s']:.3f}) | {m['anon_rss_setup_mb']:.0f} / "
                        f"{m['anon_rss_mb']:.0f} | {size} |"
                    )
    if not ("local" in args.modes and "ray" in args.modes):
        for r in results:
            for mode in ("local", "ray", "raycache"):
                if mode in r:
                    m = r[mode]
                    print(
                        f"{mode} {r['maps']} x {r['size']}^2: {m['iteration_s']:.3f} s/it ({m['cpu_s']:.3f} CPU s)"
                        + (
                            f", bytes out/in {m['bytes_out'] / 1e3:.0f} KB / {m['bytes_in'] / 1e6:.2f} MB, "
                            f"worker RSS {', '.join(f'{x:.0f}' for x in m['worker_rss_mb'])} MB (private "
                            f"{', '.join(f'{x:.0f}' for x in m['worker_anon_rss_mb'])} MB)"
                            if mode != "local"
                            else ""
                        )
                        + (f", cache {m['cache_bytes'] / 2**30:.2f} GiB" if "cache_bytes" in m else "")
                    )
        if len(results) >= 3:
            print("\nlinearity: least-squares seconds per iteration = a + b * maps")
            print("\n".join(linearity(results)))
        if args.out:
            with open(args.out, "w") as f:
                json.dump(results, f, indent=1)
        return 0
    print(
        "| maps | cells | local s/it (CPU s) | Ray s/it (CPU s) | Ray/local wall (CPU) | shard | fit | "
        "round trip | bytes out/in per it | worker RSS MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        lo, ra = r["local"], r["ray"]
        print(
            f"| {r['maps']} x {r['size']}^2 | {lo['cells']:,} | {lo['iteration_s']:.3f} ({lo['cpu_s']:.3f}) | "
            f"{ra['iteration_s']:.3f} ({ra['cpu_s']:.3f}) | {ra['iteration_s'] / lo['iteration_s']:.2f} "
            f"({ra['cpu_s'] / lo['cpu_s']:.2f}) | "
            f"{ra['shard_s']:.3f} | {ra['fitting_s']:.3f} | {ra['round_trip_s']:.3f} | "
            f"{ra['bytes_out'] / 1e3:.0f} KB / {ra['bytes_in'] / 1e6:.2f} MB | "
            f"{', '.join(f'{m:.0f}' for m in ra['worker_rss_mb'])} |"
        )
    if len(results) >= 3:
        print("\nlinearity: least-squares seconds per iteration = a + b * maps")
        print("\n".join(linearity(results)))
    print("\nprojection from the largest size (shard work and the driver's fit in CPU seconds):")
    print("\n".join(project(results, args.workers, args.bandwidth)))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
