"""Arm benchmarks (thesis 10.3.2): every pair of end configurations of a scene family, per method and variant.

    python scripts/bench_chomp.py                                   # household scene, 105 pairs
    python scripts/bench_chomp.py --family hard                     # generated pillars / narrow shelves / windows
    python scripts/bench_chomp.py --methods covariant --variants none --iterations 100 arm.planner.dtype=float64
    python scripts/bench_chomp.py --compare-threads 1,2 --load  # thread counts idle and beside a busy process
    python scripts/bench_chomp.py --checker --load              # the dense check's clearance, 1 and 128 configs
                                                                # (compiled, torch and the former search)

The planner comes from the Hydra config ``conf/plan_arm.yaml`` (its ``arm`` group, ``conf/arm/wam.yaml``);
trailing arguments are Hydra overrides. Variants:

- ``none``: straight-line start, no restarts, ``--iterations`` iterations (the thesis's plain runs);
- ``restarts``: straight-line start; a chain still colliding after ``restart_every`` iterations restarts (HMC
  with new momentum, descent from a perturbed line) until solved or ``--budget`` iterations are spent;
- ``restarts+rrt``: as ``restarts``, and a problem whose first attempt fails restarts from an RRT-Connect path
  (``init=auto``);
- ``rrt``: every problem starts from the RRT-Connect path, with restarts.

All pairs of a scene run in one batch. A problem counts as solved when the planner's dense check passes (body
spheres and capsules against the exact boxes at 4x finer interpolation, joint limits). As an audit, every
reported success is checked again at 16x finer interpolation (``false_success`` counts those that fail it).
Writes ``results.json`` and prints one table row per family, method and variant.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from learch_torch.chomp import METHODS, ArmPlanner, DenseCollisionChecker, SignedDistanceField, straight_line
from learch_torch.chomp.families import LAYOUTS, end_configurations, layout
from learch_torch.chomp.sdf import occupancy_grid, signed_distance_grid
from learch_torch.experiments.common import Competitor

CONF = Path(__file__).resolve().parents[1] / "conf"
VARIANTS = ("none", "restarts", "restarts+rrt", "rrt")


def time_distance_field(planner: ArmPlanner, repeats: int = 10) -> dict:
    """Median times (ms) of building the field (voxelising plus both transforms) and of the transforms alone,
    as wall time and as this process's CPU time (which other load on the machine does not inflate)."""
    total, cpu, edt = [], [], []
    for _ in range(repeats):
        c0 = time.process_time()
        field = SignedDistanceField.from_scene(planner.scene, planner.grid, clip=True)
        cpu.append((time.process_time() - c0) * 1e3)
        total.append(field.build_seconds * 1e3)
        occ = occupancy_grid(planner.scene, planner.grid, clip=True)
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


def scenes(
    family: str, cfg, count: int, cache: Path | None, voxel: float = 0.025
) -> list[tuple[str, ArmPlanner, dict]]:
    """``(name, planner, configurations)`` per scene of the family (generated scenes: a fitted grid of
    ``voxel`` m voxels, end configurations from :func:`end_configurations`, kept in ``cache``)."""
    make = instantiate(cfg.arm.planner, _partial_=True)
    if family == "household":
        planner = make()
        return [("household", planner, dict(planner.configurations))]
    stored = json.loads(cache.read_text()) if cache is not None and cache.is_file() else {}
    out = []
    for k, name in enumerate(LAYOUTS):
        lay = layout(name, seed=k)
        planner = make(scene=lay.scene, grid=None, voxel=voxel)
        if lay.name in stored:
            configs = stored[lay.name]
        else:
            t0, c0 = time.perf_counter(), time.process_time()
            names, ends, _ = end_configurations(planner, lay, count=count, seed=k)
            configs = {n: [round(float(v), 5) for v in q] for n, q in zip(names, ends.tolist(), strict=True)}
            stored[lay.name] = configs
            if cache is not None:
                cache.write_text(json.dumps(stored, indent=1))
            print(
                f"{lay.name}: {len(configs)} end configurations in {time.perf_counter() - t0:.0f} s "
                f"({time.process_time() - c0:.0f} s CPU)",
                flush=True,
            )
        planner.configurations = configs
        out.append((lay.name, planner, configs))
    if cache is not None:
        cache.write_text(json.dumps(stored, indent=1))
    return out


def compare_threads(
    planner: ArmPlanner, start, goal, counts: list[int | str], iterations: int, repeats: int
) -> list[dict]:
    """Wall and CPU time of one covariant batch (no restarts) at each torch thread count, alternated."""
    out = {c: {"threads": c, "wall_s": [], "cpu_s": []} for c in counts}
    for _ in range(repeats):
        for c in counts:
            planner.threads = c
            res, _ = planner.plan(
                start, goal, init="line", iterations=iterations, restart_every=0, max_iterations=None
            )
            out[c]["wall_s"].append(res.seconds)
            out[c]["cpu_s"].append(res.cpu_seconds)
    return list(out.values())


def searched_clearance(checker: DenseCollisionChecker, q: torch.Tensor) -> torch.Tensor:
    """The dense check's clearance with the capsules' distances by the former golden-section search."""
    with torch.no_grad():
        centers, radii, a, b, r = checker.robot.collision_bodies(q, backend="pk")
        spheres = (checker.scene.signed_distance(centers) - radii).amin(dim=-1)
        return torch.minimum(spheres, (checker.scene.segment_distance_search(a, b) - r).amin(dim=-1))


def time_checker(checker: DenseCollisionChecker, sizes: tuple[int, ...], repeats: int) -> list[dict]:
    """Median wall and CPU time per configuration (us) of the clearance, compiled (the checker's path on the CPU),
    exact in torch and searched, and of the torch path's parts (forward kinematics, the capsules' distances), for
    random configurations in batches of each size, alternated in one run (each timed call right after an untimed
    one of the same work); with the largest differences of the compiled and the searched clearances from the
    torch one (m)."""
    robot, scene = checker.robot, checker.scene
    lo, hi = robot.limits(torch.zeros(robot.dof, dtype=torch.float64))
    g = torch.Generator().manual_seed(0)
    rows = []
    for n in sizes:
        q = lo + (hi - lo) * torch.rand(n, robot.dof, generator=g, dtype=torch.float64)
        _, _, a, b, _ = robot.collision_bodies(q, backend="pk")
        work = {
            "compiled": lambda q=q: checker.clearance(q, backend="kernel"),
            "exact": lambda q=q: checker.clearance(q, backend="torch"),
            "searched": lambda q=q: searched_clearance(checker, q),
            "kinematics": lambda q=q: robot.collision_bodies(q, backend="pk"),
            "capsules exact": lambda a=a, b=b: scene.segment_distance(a, b),
            "capsules searched": lambda a=a, b=b: scene.segment_distance_search(a, b),
        }
        wall: dict[str, list[float]] = {k: [] for k in work}
        cpu: dict[str, list[float]] = {k: [] for k in work}
        for _ in range(repeats):
            for k, f in work.items():
                f()  # warm up: the timed call finds its code and data in cache, as in a planner's loop
                t0, c0 = time.perf_counter(), time.process_time()
                f()
                wall[k].append((time.perf_counter() - t0) * 1e6 / n)
                cpu[k].append((time.process_time() - c0) * 1e6 / n)
        exact = checker.clearance(q, backend="torch")
        diff = float((exact - searched_clearance(checker, q)).abs().max())
        compiled = float((exact - checker.clearance(q, backend="kernel")).abs().max())
        row = {"configurations": n, "max_difference_m": diff, "compiled_difference_m": compiled}
        for k in work:
            row[k] = {"wall_us": statistics.median(wall[k]), "cpu_us": statistics.median(cpu[k])}
        rows.append(row)
    return rows


def report_checker(checker: DenseCollisionChecker, load: bool, repeats: int = 20) -> list[dict]:
    """:func:`time_checker` for 1 and 128 configurations idle and (``load``) beside one busy process, printed."""
    runs = [(False, time_checker(checker, (1, 128), repeats))]
    if load:
        with Competitor():
            runs.append((True, time_checker(checker, (1, 128), repeats)))
    out = []
    for busy, rows in runs:
        for row in rows:
            row["competitor"] = busy
            parts = ", ".join(f"{k} {v['wall_us']:.1f}" for k, v in row.items() if isinstance(v, dict))
            ratio = row["searched"]["wall_us"] / row["exact"]["wall_us"]
            speedup = row["exact"]["wall_us"] / row["compiled"]["wall_us"]
            cpu = ", ".join(f"{k} {row[k]['cpu_us']:.1f}" for k in ("compiled", "exact", "searched"))
            print(
                f"checker, {row['configurations']} configuration(s){' +1 busy process' if busy else ''}: "
                f"us per configuration (wall, median of {repeats}): {parts}; CPU {cpu}; exact/compiled "
                f"{speedup:.0f}x, searched/exact {ratio:.1f}x; largest clearance difference from exact: compiled "
                f"{row['compiled_difference_m']:.1e} m, searched {row['max_difference_m']:.1e} m",
                flush=True,
            )
            out.append(row)
    return out


def overrides_for(variant: str, iterations: int, budget: int, chains: int) -> tuple[dict, str]:
    if variant == "none":
        return {
            "iterations": iterations,
            "max_iterations": None,
            "restart_every": 0,
            "chains": chains,
        }, "line"
    base = {"iterations": iterations, "max_iterations": budget, "chains": chains}
    base["restart_every"] = 200
    return base, {"restarts": "line", "restarts+rrt": "auto", "rrt": "rrt"}[variant]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=("household", "hard"), default="household")
    parser.add_argument(
        "--methods", default=",".join(METHODS), help="comma-separated, of " + ", ".join(METHODS)
    )
    parser.add_argument("--variants", default="none,restarts,restarts+rrt", help="of " + ", ".join(VARIANTS))
    parser.add_argument("--iterations", type=int, default=400)
    parser.add_argument("--budget", type=int, default=2000, help="total iterations with restarts")
    parser.add_argument("--chains", type=int, default=1)
    parser.add_argument(
        "--configurations", type=int, default=10, help="end configurations per generated scene"
    )
    parser.add_argument(
        "--cache", default="hard_family.json", help="generated configurations (reused if present)"
    )
    parser.add_argument(
        "--voxel", type=float, default=0.025, help="voxel edge (m) of generated scenes' grids"
    )
    parser.add_argument(
        "--threads",
        type=lambda v: v if v == "auto" else int(v),
        default=None,
        help="torch CPU threads, or auto (default: the planner's)",
    )
    parser.add_argument(
        "--compare-threads",
        default="",
        help="e.g. 1,2,auto: time a 100-iteration covariant batch per thread count and exit",
    )
    parser.add_argument(
        "--load",
        action="store_true",
        help="with --compare-threads or --checker: time as the machine is and with one competing busy process",
    )
    parser.add_argument(
        "--checker",
        action="store_true",
        help="time the dense check's clearance (compiled, torch and the former search) on the first scene and exit",
    )
    parser.add_argument("--out", default="results.json")
    parser.add_argument("--seed", type=int, default=0, help="seeds are seed + problem index")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/plan_arm.yaml")
    args = parser.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    variants = [v for v in args.variants.split(",") if v]
    bad = sorted(set(methods) - set(METHODS)) + sorted(set(variants) - set(VARIANTS))
    if bad:
        parser.error(f"unknown methods or variants {bad}; choose from {list(METHODS)} and {list(VARIANTS)}")

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="plan_arm", overrides=list(args.overrides))
    if args.threads is not None:  # every planner, the scene generation's included
        cfg.arm.planner.threads = args.threads
    threads = cfg.arm.planner.threads
    if threads and threads != "auto":  # also for what runs outside the planner: scene generation, checks
        torch.set_num_threads(int(threads))
    cache = Path(args.cache) if args.family == "hard" else None
    results = {"family": args.family, "scenes": {}, "summary": []}
    rows = []
    for scene_name, planner, configs in scenes(args.family, cfg, args.configurations, cache, args.voxel):
        names = list(configs)
        ends = torch.stack([planner.configuration(n) for n in names])  # (K, m)
        end_check = planner.checker.check(ends.unsqueeze(1).repeat(1, 2, 1))
        if not bool(end_check.success.all()):
            bad_ends = [n for n, ok in zip(names, end_check.success.tolist(), strict=True) if not ok]
            raise SystemExit(f"{scene_name}: end configurations in collision or outside limits: {bad_ends}")
        pairs = list(itertools.combinations(range(len(names)), 2))
        start, goal = ends[[a for a, _ in pairs]], ends[[b for _, b in pairs]]
        B = len(pairs)
        if args.checker:
            print(f"load average before: {os.getloadavg()[0]:.1f}", flush=True)
            Path(args.out).write_text(json.dumps({"checker": report_checker(planner.checker, args.load)}))
            return
        if args.compare_threads:
            counts = [c if c == "auto" else int(c) for c in args.compare_threads.split(",")]
            print(f"load average before: {os.getloadavg()[0]:.1f}", flush=True)
            timings = compare_threads(planner, start, goal, counts, 100, 3)
            for t in timings:
                t["competitor"] = False
            if args.load:
                with Competitor():
                    busy = compare_threads(planner, start, goal, counts, 100, 3)
                for t in busy:
                    t["competitor"] = True
                timings += busy
            for t in timings:
                print(
                    f"{scene_name}: {t['threads']} thread(s){' +1 busy process' if t['competitor'] else ''}: "
                    f"wall {statistics.median(t['wall_s']):.2f} s, "
                    f"CPU {statistics.median(t['cpu_s']):.2f} s (median of {len(t['wall_s'])}; "
                    f"all wall {[round(v, 2) for v in t['wall_s']]})",
                    flush=True,
                )
            Path(args.out).write_text(json.dumps({"threads": timings}))
            return
        seeds = torch.arange(B) + args.seed
        n = planner.objective.waypoints
        line = torch.cat([start.unsqueeze(1), straight_line(start, goal, n), goal.unsqueeze(1)], dim=1)
        audit = DenseCollisionChecker(
            planner.scene, planner.robot, upsample=16, margin=planner.checker.margin
        )
        scene_rec = {
            "boxes": planner.scene.to_dict(),
            "configurations": configs,
            "grid": {
                "lower": planner.grid.lower,
                "size": planner.grid.size,
                "resolution": planner.grid.resolution,
            },
            "distance_field": time_distance_field(planner),
            "straight_line_solved": int(planner.checker.check(line).success.sum()),
            "problems": [{"start": names[a], "goal": names[b], "runs": {}} for a, b in pairs],
        }
        for method in methods:
            planner.plan(
                start[:2], goal[:2], method=method, iterations=2, restart_every=0, init="line"
            )  # warm-up
            for variant in variants:
                over, init = overrides_for(variant, args.iterations, args.budget, args.chains)
                result, report = planner.plan(start, goal, seeds=seeds, init=init, method=method, **over)
                ok = report.success
                false_success = int((ok & ~audit.check(result.trajectory).success).sum())
                ff = result.first_free
                solved_ff = ff[ok & (ff >= 0)].tolist()
                row = {
                    "scene": scene_name,
                    "method": method,
                    "variant": variant,
                    "solved": int(ok.sum()),
                    "problems": B,
                    "false_success": false_success,
                    "iterations_run": result.iterations,
                    "seconds_batch": result.seconds,
                    "cpu_seconds_batch": result.cpu_seconds,
                    "ms_per_problem": 1e3 * result.seconds / B,
                    "cpu_ms_per_problem": 1e3 * result.cpu_seconds / B,
                    "median_first_free_iteration": statistics.median(solved_ff) if solved_ff else None,
                    "restarts": int(result.restarts.sum()),
                    "problems_restarted": int((result.restarts > 0).sum()),
                    "max_restarts": int(result.restarts.max()),
                    "chains": result.chains,
                    "rrt_inits": int(result.rebased.sum()) if init == "auto" else (B if init == "rrt" else 0),
                    "threads": planner.threads or torch.get_num_threads(),
                }
                rows.append(row)
                traj = result.trajectory.detach().cpu().double()
                for i, p in enumerate(scene_rec["problems"]):
                    p["runs"][f"{method}/{variant}"] = {
                        "success": bool(ok[i]),
                        "min_clearance": float(report.min_clearance[i]),
                        "objective": float(result.objective[i]),
                        "restarts": int(result.restarts[i]),
                        "trajectory": traj[i].tolist(),
                    }
                print(
                    f"{scene_name} {method} {variant}: {row['solved']}/{B}, {result.seconds:.1f} s "
                    f"({result.cpu_seconds:.1f} s CPU), restarts {row['restarts']}",
                    flush=True,
                )
        results["scenes"][scene_name] = scene_rec
    results["summary"] = rows
    results["urdf"] = planner.robot.urdf_path
    results["dtype"] = str(planner.dtype).replace("torch.", "")
    results["device"] = str(planner.device)
    Path(args.out).write_text(json.dumps(results))

    print()
    header = (
        "| scene | method | variant | solved | false successes | median 1st free iter | restarts (problems, max) "
        "| iterations run | wall / CPU ms per problem |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for r in rows:
        med = "-" if r["median_first_free_iteration"] is None else f"{r['median_first_free_iteration']:.0f}"
        print(
            f"| {r['scene']} | {r['method']} | {r['variant']} | {r['solved']}/{r['problems']} | {r['false_success']} "
            f"| {med} | {r['restarts']} ({r['problems_restarted']}, {r['max_restarts']}) | {r['iterations_run']} "
            f"| {r['ms_per_problem']:.0f} / {r['cpu_ms_per_problem']:.0f} |"
        )
    print(f"results: {args.out}")


if __name__ == "__main__":
    main()
