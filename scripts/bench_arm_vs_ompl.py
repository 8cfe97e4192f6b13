"""CHOMP against OMPL on the arm benchmark's scene families, every path judged by the same dense check.

    python scripts/bench_arm_vs_ompl.py                              # household scene, 105 pairs
    python scripts/bench_arm_vs_ompl.py --family hard --problems 40  # 40 pairs of each hard scene
    python scripts/bench_arm_vs_ompl.py --no-ompl                    # CHOMP only

Planners: CHOMP (covariant descent and HMC, with restarts and RRT initialisation, ``restarts+rrt`` of
``scripts/bench_chomp.py``) on all pairs of a scene in one batch, and covariant descent one problem per call;
OMPL (optional: the ``ompl`` extra, or ``pip install ompl``) RRT-Connect with path simplification and one
asymptotically optimal planner (``--ao-planner``, BIT* by default) with a time budget, both with the dense
check's compiled clearance (``DenseCollisionChecker.fast``, the kernel ``DenseCollisionChecker.clearance`` runs on
the CPU, > margin) as the state validity test and edges checked
every ``--resolution`` rad of joint-space distance. Every path (CHOMP's waypoints; OMPL's path interpolated to
as many states) is judged by the planner's dense check at 4x finer interpolation. Reported per planner: solved,
median and 90th-percentile seconds per problem (a batch's time divided by its problems for the batched runs),
and over the solved problems the median joint-space length, bending (the sum of squared second differences of
the path resampled at 64 points of equal joint-space arc length, over the spacing cubed: about the integral of
squared curvature for a smooth path, 0 for a straight line, a corner of angle a adding about a^2 / spacing) and
dense-check clearance.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from bench_chomp import CONF, overrides_for, scenes
from hydra import compose, initialize_config_dir

from learch_torch.chomp import ArmPlanner
from learch_torch.chomp.rrt import resample_path

AO_PLANNERS = ("BITstar", "RRTstar", "InformedRRTstar", "AORRTC")


def path_metrics(paths: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Joint-space length and bending of ``(B, T, m)`` paths: ``((B,), (B,))``."""
    B, T, _ = paths.shape
    length = torch.linalg.vector_norm(paths[:, 1:] - paths[:, :-1], dim=-1).sum(1)
    even = resample_path(paths, torch.full((B,), T, dtype=torch.int64), 64)
    h = (length / 63).clamp(min=1e-12)  # the spacing of the resampled points
    smooth = ((even[:, 2:] - 2 * even[:, 1:-1] + even[:, :-2]) ** 2).sum(dim=(1, 2)) / h**3
    return length, smooth


def summarise(
    name: str,
    planner: ArmPlanner,
    paths: torch.Tensor,
    seconds: list[float],
    found: torch.Tensor | None = None,
) -> dict:
    """One table row: the dense check's verdict on ``(B, T, m)`` paths (of the problems the planner ``found``
    a path for, default all), times, and the solved paths' metrics."""
    report = planner.checker.check(paths)
    ok = report.success if found is None else report.success & found
    length, smooth = path_metrics(paths)
    times = sorted(seconds)

    def median(v: torch.Tensor) -> float | None:
        return float(v[ok].median()) if bool(ok.any()) else None

    return {
        "planner": name,
        "solved": int(ok.sum()),
        "found": int(ok.numel() if found is None else found.sum()),  # paths the planner returned
        "problems": int(ok.numel()),
        "median_s": statistics.median(times),
        "p90_s": times[min(len(times) - 1, int(0.9 * len(times)))],
        "length": median(length),
        "bending": median(smooth),
        "clearance_m": median(report.min_clearance),
    }


def run_chomp(planner: ArmPlanner, start: torch.Tensor, goal: torch.Tensor, seed: int) -> list[dict]:
    """CHOMP with restarts and RRT initialisation: each method in one batch, and covariant one problem per call."""
    B = start.shape[0]
    over, init = overrides_for("restarts+rrt", 400, 2000, 1)
    seeds = torch.arange(B) + seed
    rows = []
    for method in ("covariant", "hmc"):
        planner.plan(
            start[:2], goal[:2], method=method, iterations=2, restart_every=0, init="line"
        )  # warm-up
        result, _ = planner.plan(start, goal, seeds=seeds, init=init, method=method, **over)
        rows.append(summarise(f"CHOMP {method}, batch", planner, result.trajectory, [result.seconds / B] * B))
    paths, seconds = [], []
    for i in range(B):
        one = {"seeds": seeds[i : i + 1], "init": init, "method": "covariant", **over}
        result, _ = planner.plan(start[i : i + 1], goal[i : i + 1], **one)
        paths.append(result.trajectory)
        seconds.append(result.seconds)
    rows.append(summarise("CHOMP covariant, one per call", planner, torch.cat(paths), seconds))
    return rows


def ompl_solver(
    planner: ArmPlanner, name: str, budget: float, resolution: float, states: int, simplify: bool
) -> Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, float]]:
    """A function ``(start (m,), goal (m,)) -> ((states, m) path, seconds)`` planning with OMPL's ``name``; the
    path has no states where none was found."""
    try:
        from ompl import base as ob
        from ompl import geometric as og
    except ImportError as err:
        raise SystemExit(
            "OMPL is not installed: pip install -e '.[ompl]' or pip install ompl (or run with --no-ompl)"
        ) from err
    m = planner.robot.dof
    lo, hi = planner.robot.limits(torch.zeros(m, dtype=torch.float64))
    space = ob.RealVectorStateSpace(m)
    bounds = ob.RealVectorBounds(m)
    for j in range(m):
        bounds.setLow(j, float(lo[j]))
        bounds.setHigh(j, float(hi[j]))
    space.setBounds(bounds)
    fast, margin = planner.checker.fast(), planner.checker.margin  # the dense check's compiled clearance

    def valid(s) -> bool:
        return bool(fast.array(np.array([[s[j] for j in range(m)]]))[0] > margin)

    def solve(start: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, float]:
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
        a, b = space.allocState(), space.allocState()
        for j in range(m):
            a[j], b[j] = float(start[j]), float(goal[j])
        ss.setStartAndGoalStates(a, b)
        ss.setPlanner(getattr(og, name)(si))
        t0 = time.perf_counter()
        solved = bool(ss.solve(budget)) and ss.haveExactSolutionPath()
        if solved and simplify:
            ss.simplifySolution()
        seconds = time.perf_counter() - t0
        if not solved:
            return torch.zeros(0, m, dtype=torch.float64), seconds
        path = ss.getSolutionPath()
        path.interpolate(states)
        q = [[path.getState(i)[j] for j in range(m)] for i in range(path.getStateCount())]
        return torch.tensor(q, dtype=torch.float64), seconds

    return solve


def run_ompl(planner: ArmPlanner, start, goal, args) -> list[dict]:
    """OMPL RRT-Connect with simplification and the asymptotically optimal planner, one problem per call."""
    rows = []
    T = planner.objective.waypoints + 2
    for name, budget, simplify in (
        ("RRTConnect", args.ompl_time, True),
        (args.ao_planner, args.ao_time, False),
    ):
        solve = ompl_solver(planner, name, budget, args.resolution, T, simplify)
        paths, seconds, found = [], [], []
        for i in range(start.shape[0]):
            path, s = solve(start[i].double(), goal[i].double())
            line = torch.stack([start[i], goal[i]]).double()  # judged, but not counted, where none was found
            path = path if path.shape[0] else line
            found.append(path is not line)
            paths.append(resample_path(path[None], torch.tensor([path.shape[0]]), T))
            seconds.append(s)
        label = f"OMPL {name}{' + simplification' if simplify else ''}, {budget:g} s budget"
        rows.append(summarise(label, planner, torch.cat(paths).to(start.dtype), seconds, torch.tensor(found)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=("household", "hard"), default="household")
    parser.add_argument(
        "--problems", type=int, default=0, help="N pairs of each scene, evenly spread (0: all)"
    )
    parser.add_argument("--no-ompl", action="store_true", help="CHOMP only")
    parser.add_argument("--ompl-time", type=float, default=1.0, help="RRT-Connect's time budget (s)")
    parser.add_argument("--ao-planner", choices=AO_PLANNERS, default="BITstar")
    parser.add_argument("--ao-time", type=float, default=1.0, help="the optimal planner's time budget (s)")
    parser.add_argument("--resolution", type=float, default=0.04, help="OMPL's edge checks (rad)")
    parser.add_argument("--configurations", type=int, default=10, help="end configurations per hard scene")
    parser.add_argument(
        "--cache", default="hard_family.json", help="generated configurations (as bench_chomp)"
    )
    parser.add_argument("--out", default="arm_vs_ompl.json")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/plan_arm.yaml")
    args = parser.parse_args()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="plan_arm", overrides=["arm.planner.threads=1", *args.overrides])
    torch.set_num_threads(1)
    cache = Path(args.cache) if args.family == "hard" else None
    rows = []
    for scene_name, planner, configs in scenes(args.family, cfg, args.configurations, cache):
        names = list(configs)
        ends = torch.stack([planner.configuration(n) for n in names])
        pairs = list(itertools.combinations(range(len(names)), 2))
        if 0 < args.problems < len(pairs):  # evenly spread over the pairs
            pairs = [pairs[round(k * len(pairs) / args.problems)] for k in range(args.problems)]
        start, goal = ends[[a for a, _ in pairs]], ends[[b for _, b in pairs]]
        found = run_chomp(planner, start, goal, args.seed)
        if not args.no_ompl:
            found += run_ompl(planner, start, goal, args)
        for row in found:
            row["scene"] = scene_name
            print(json.dumps(row), flush=True)
        rows += found
    Path(args.out).write_text(json.dumps(rows, indent=1))
    print("\n| scene | planner | solved (found) | median / p90 s | length (rad) | bending | clearance (mm) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        fmt = lambda v, k=1.0, d=2: "-" if v is None else f"{v * k:.{d}f}"  # noqa: E731
        print(
            f"| {r['scene']} | {r['planner']} | {r['solved']}/{r['problems']} ({r['found']}) | "
            f"{r['median_s']:.2f} / {r['p90_s']:.2f} | {fmt(r['length'])} | {fmt(r['bending'])} | "
            f"{fmt(r['clearance_m'], 1e3, 0)} |"
        )


if __name__ == "__main__":
    main()
