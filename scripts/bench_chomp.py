"""The 105-problem arm benchmark of thesis 10.3.2: every pair of 15 end configurations, three optimisers.

    python scripts/bench_chomp.py                       # covariant, hmc, euclidean; 400 iterations each
    python scripts/bench_chomp.py --methods covariant --iterations 100 task.planner.dtype=float64

The planner comes from the Hydra config ``conf/plan_arm.yaml`` (``task=arm``); trailing arguments are Hydra
overrides. All 105 problems of a method are optimised together in one batch. A problem counts as solved when
the independent dense check passes: body spheres against the exact boxes at 4x finer interpolation between
waypoints, and joint limits. Writes ``results.json`` and prints a summary table.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from learch_torch.chomp import METHODS, ArmPlanner, SignedDistanceField, straight_line
from learch_torch.chomp.sdf import occupancy_grid, signed_distance_grid

CONF = Path(__file__).resolve().parents[1] / "conf"


def time_distance_field(planner: ArmPlanner, repeats: int = 20) -> dict:
    """Median times (ms) of building the 50^3 field (voxelising plus both transforms) and of the transforms
    alone, as wall time and as this process's CPU time (which other load on the machine does not inflate)."""
    total, cpu, edt = [], [], []
    for _ in range(repeats):
        c0 = time.process_time()
        field = SignedDistanceField.from_scene(planner.scene, planner.grid)
        cpu.append((time.process_time() - c0) * 1e3)
        total.append(field.build_seconds * 1e3)
        occ = occupancy_grid(planner.scene, planner.grid)
        t0 = time.perf_counter()
        signed_distance_grid(occ, planner.grid.voxel)
        edt.append((time.perf_counter() - t0) * 1e3)
    return {
        "resolution": planner.grid.resolution,
        "voxel_m": planner.grid.voxel,
        "build_ms_median": statistics.median(total),
        "build_cpu_ms_median": statistics.median(cpu),
        "edt_ms_median": statistics.median(edt),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--methods", default=",".join(METHODS), help="comma-separated, of " + ", ".join(METHODS)
    )
    parser.add_argument("--iterations", type=int, default=400)
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    parser.add_argument("--out", default="results.json")
    parser.add_argument("--seed", type=int, default=0, help="HMC seeds are seed + problem index")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/plan_arm.yaml")
    args = parser.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    bad = sorted(set(methods) - set(METHODS))
    if bad:
        parser.error(f"unknown methods {bad}; choose from {list(METHODS)}")
    if args.threads:
        torch.set_num_threads(args.threads)

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="plan_arm", overrides=list(args.overrides))
    planner: ArmPlanner = instantiate(cfg.task.planner)
    names = list(planner.configurations)
    if len(names) < 2:
        raise SystemExit("the config needs at least two named configurations")
    ends = torch.stack([planner.configuration(n) for n in names])  # (K, m)
    end_check = planner.checker.check(ends.unsqueeze(1).repeat(1, 2, 1))
    if not bool(end_check.success.all()):
        bad_ends = [n for n, ok in zip(names, end_check.success.tolist(), strict=True) if not ok]
        raise SystemExit(f"end configurations in collision or outside limits: {bad_ends}")
    pairs = list(itertools.combinations(range(len(names)), 2))
    start = ends[[a for a, _ in pairs]]
    goal = ends[[b for _, b in pairs]]
    B = len(pairs)
    seeds = torch.arange(B) + args.seed

    sdf = time_distance_field(planner)
    n = planner.objective.waypoints
    line = torch.cat([start.unsqueeze(1), straight_line(start, goal, n), goal.unsqueeze(1)], dim=1)
    line_ok = planner.checker.check(line).success

    problems = [{"start": names[a], "goal": names[b], "methods": {}} for a, b in pairs]
    summary = {}
    for method in methods:
        planner.plan(start[:2], goal[:2], method=method, iterations=2)  # warm-up
        result, report = planner.plan(start, goal, seeds=seeds, method=method, iterations=args.iterations)
        ok = report.success
        ff = result.first_free
        solved_ff = ff[ok & (ff >= 0)].tolist()
        summary[method] = {
            "solved": int(ok.sum()),
            "collision_free": int(report.collision_free.sum()),
            "within_limits": int(report.within_limits.sum()),
            "problems": B,
            "iterations": args.iterations,
            "seconds_batch": result.seconds,
            "cpu_seconds_batch": result.cpu_seconds,
            "ms_per_problem": 1e3 * result.seconds / B,
            "median_first_free_iteration": statistics.median(solved_ff) if solved_ff else None,
            "mean_objective_solved": float(result.objective[ok].mean()) if bool(ok.any()) else None,
            "restarts": int(result.restarts.sum()),
            "problems_restarted": int((result.restarts > 0).sum()),
        }
        traj = result.trajectory.detach().cpu().double()
        for i, p in enumerate(problems):
            p["methods"][method] = {
                "success": bool(ok[i]),
                "collision_free": bool(report.collision_free[i]),
                "within_limits": bool(report.within_limits[i]),
                "min_clearance": float(report.min_clearance[i]),
                "objective": float(result.objective[i]),
                "first_free_iteration": int(ff[i]),
                "restarts": int(result.restarts[i]),
                "seconds": result.seconds / B,
                "trajectory": traj[i].tolist(),
            }
        print(f"{method}: {summary[method]['solved']}/{B} in {result.seconds:.1f} s", flush=True)

    results = {
        "urdf": planner.robot.urdf_path,
        "boxes": planner.scene.to_dict(),
        "configurations": planner.configurations,
        "waypoints": n,
        "dtype": str(planner.dtype).replace("torch.", ""),
        "device": str(planner.device),
        "threads": torch.get_num_threads(),
        "distance_field": sdf,
        "straight_line_solved": int(line_ok.sum()),
        "summary": summary,
        "problems": problems,
        "note": "seconds per problem is the batch time divided by the number of problems (all run in one batch)",
    }
    Path(args.out).write_text(json.dumps(results))

    print()
    print(
        f"{B} problems, {n} waypoints, {results['dtype']} on {results['device']} ({results['threads']} threads)"
    )
    print(
        f"distance field {sdf['resolution']}^3: {sdf['build_ms_median']:.1f} ms wall, "
        f"{sdf['build_cpu_ms_median']:.1f} ms CPU (transforms alone {sdf['edt_ms_median']:.1f} ms wall); "
        f"straight lines collision-free: {int(line_ok.sum())}/{B}"
    )
    header = (
        "| method | solved | collision-free | within limits | median 1st free iter | restarts "
        "| batch wall time (s) | batch CPU time (s) |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for method, s in summary.items():
        med = "-" if s["median_first_free_iteration"] is None else f"{s['median_first_free_iteration']:.0f}"
        print(
            f"| {method} | {s['solved']}/{B} | {s['collision_free']} | {s['within_limits']} | {med} | "
            f"{s['restarts']} | {s['seconds_batch']:.1f} | {s['cpu_seconds_batch']:.1f} |"
        )
    print(f"results: {args.out}")


if __name__ == "__main__":
    main()
