"""Thesis 6.6.2 (Figs. 6.9-6.10): a learned 2-D navigation heuristic makes a footstep planner fast.

Per robot (biped, quadruped): plan optimally on training boards, train MmpBoost (10-leaf trees) so that a 2-D
grid planner reproduces the body trajectories, then on held-out boards plan with three heuristics (Euclidean,
engineered 2-D cost map, learned 2-D cost map) in three settings (uninflated, inflated 2.5, best-first) and
report the speed-up (ratio of node expansions) and cost difference of learned vs each other heuristic.

Resumable and chunked: trained heuristics go to OUT/ROBOT/{learned,engineered}.pt, each test board's results to
one line of OUT/ROBOT/results.jsonl (boards already there are skipped; --chunk limits the boards per call);
the table, histograms and pictures are rebuilt from the results every call.

    python scripts/bench_footstep_heuristic.py                       # 40 train + 8 val + 90 test boards each
    python scripts/bench_footstep_heuristic.py --test 10 --train 10  # a quick look
    python scripts/bench_footstep_heuristic.py --terrain walls --fill # boards with walls across the way
    python scripts/bench_footstep_heuristic.py --terrain walls-large --fill --cell 0.025 --headings 32 \
        --grid-cell 0.05 --clearance --select-stages 60,120      # larger boards, finer lattice (Fig. 6.10)

--select-scale then chooses each heuristic's scale on --scale-val validation boards (seeds [seed, 2, i]) among
the least-squares scale times --scale-factors and the --scale-quantiles rules fitted on the training plans: the
largest mean uninflated speed-up over Euclidean whose mean cost excess over the optimum is <= --max-excess %
(`select_scale`), the same rule for the learned and the engineered map; the chosen scales go into
OUT/ROBOT/{learned,engineered}.pt and every candidate's numbers into OUT/ROBOT/scale_selection.json.
--block-infeasible select also measures both maps with grid cells that no feasible state occupies blocked
(--block-by: by the state's stance cell, the default, or its body position), and keeps
the blocking (for both maps) only if it raises the learned map's validation best-first speed-up without lowering
its chosen uninflated speed-up; --best-first-map select lets best-first search (which ignores the scale) take
the maps with the larger learned validation best-first speed-up on its own. --block-by lattice: the 2-D planner
moves along the body moves of the lattice's feasible steps (walls impassable).

--test-stream 4 plans a second held-out set (seeds [seed, 4, i]); --jobs N plans N boards at a time in spawned
processes (one thread each; the same rows as one process).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import closing
from functools import partial
from pathlib import Path

import numpy as np
import torch

from learch_torch.planning.errors import NoPathError
from learch_torch.planning.footstep import (
    BEST_FIRST_WEIGHT,
    Biped,
    Quadruped,
    build_lattice,
    euclidean_heuristic,
    goal_region,
    grid_heuristic,
    perfect_speedup,
    plan_footsteps,
    start_state,
)
from learch_torch.tasks.footstep_heuristic import (
    BOARD_FAMILIES,
    NavigationHeuristic,
    ScaleCandidate,
    body_moves,
    body_path,
    demonstrate,
    engineered_heuristic,
    lsq_scale,
    quantile_scale,
    sample_query,
    scale_samples,
    select_scale,
    train_heuristic,
)
from learch_torch.tasks.footstep_heuristic.boards import STREAMS, generated_board

SETTINGS = {"uninflated": 1.0, "inflated": 2.5, "best-first": BEST_FIRST_WEIGHT}
# weighted A* with w = 1e6 (path costs break ties, closed states are reopened): the earlier stand-in for
# best-first, kept as a diagnostic; it is not one of Fig. 6.10's settings
DIAGNOSTIC = {"weighted-1e6": 1e6}
HEURISTICS = ("euclidean", "engineered", "learned")
SPLIT_ID = STREAMS
TERRAINS = BOARD_FAMILIES  # walls-large: run with --cell 0.025 --headings 32


def make_robot(name: str) -> Biped | Quadruped:
    return Biped() if name == "biped" else Quadruped()


def board_and_query(args, split: str, i: int):
    stream = args.test_stream if split == "test" else SPLIT_ID[split]
    board, cfg, rng = generated_board(args.terrain, args.seed, stream, i)
    return board, sample_query((cfg.length, cfg.width), rng), cfg


def line_blocked(board, query) -> bool | None:
    """Whether the straight segment from the start to the goal crosses a wall (None on boards without walls)."""
    if board.walls is None:
        return None
    t = np.linspace(0.0, 1.0, 400)[:, None]
    pts = np.asarray(query.start[:2]) + t * (np.asarray(query.goal) - np.asarray(query.start[:2]))
    rc = np.clip(np.rint(pts[:, ::-1] / board.cell_size).astype(np.int64), 0, np.array(board.walls.shape) - 1)
    return bool(board.walls[rc[:, 0], rc[:, 1]].any())


def _worker_init() -> None:
    torch.set_num_threads(1)


def in_order(fn: Callable, items: Iterable, jobs: int = 1) -> Iterator[tuple]:
    """``(item, fn(item))`` for each item, in order; with ``jobs`` > 1 in that many spawned processes, keeping
    ``jobs`` items in flight (a consumer that stops early discards the ones computed ahead)."""
    if jobs <= 1:
        for item in items:
            yield item, fn(item)
        return
    pool = ProcessPoolExecutor(
        jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init
    )
    try:
        pending: deque = deque()
        for item in items:
            pending.append((item, pool.submit(fn, item)))
            if len(pending) >= jobs:
                first, fut = pending.popleft()
                yield first, fut.result()
        while pending:
            first, fut = pending.popleft()
            yield first, fut.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _demonstration(args, robot, split: str, keep_edges: bool, moves: bool, i: int):
    board, query, _ = board_and_query(args, split, i)
    lat = build_lattice(robot, board.heights, board.cell_size, cell=args.cell, headings=args.headings)
    try:
        d = demonstrate(board.heights, board.cell_size, lat, query)
    except NoPathError:
        return None
    if moves:
        d = dataclasses.replace(d, moves=body_moves(lat, args.grid_cell))
    return d if keep_edges else dataclasses.replace(d, lattice=lat.without_edges())


def demonstrations(
    args, robot, split: str, n: int, keep_edges: bool = True, moves: bool = False
) -> tuple[list, int]:
    """n optimal plans of a split; without ``keep_edges`` each lattice keeps its states only (learning reads no
    steps; a 2.5 cm / 32-heading lattice of a large board holds about 0.7 GB of steps), with ``moves`` its
    body moves on the 2-D grid (for the lattice-move 2-D planner). --jobs boards at a time."""
    out, skipped = [], 0
    make = partial(_demonstration, args, robot, split, keep_edges, moves)
    for _, d in in_order(make, range(4 * n), args.jobs):  # unreachable goals are replaced by the next board
        if d is None:
            skipped += 1
        else:
            out.append(d)
        if len(out) == n:
            break
    return out, skipped


def train_stage(args, robot, rdir: Path) -> tuple[NavigationHeuristic, NavigationHeuristic]:
    learned_p, eng_p = rdir / "learned.pt", rdir / "engineered.pt"
    if learned_p.exists() and eng_p.exists():
        return NavigationHeuristic.load(learned_p), NavigationHeuristic.load(eng_p)
    t0, c0 = time.perf_counter(), time.process_time()
    train, skip_tr = demonstrations(args, robot, "train", args.train, keep_edges=False)
    val, skip_va = demonstrations(args, robot, "val", args.val)
    t1 = time.perf_counter()
    selection = {}
    train_kwargs = dict(
        seed=args.seed, threads=args.threads, grid_cell=args.grid_cell, clearance=args.clearance
    )
    if args.select_stages:  # train once per candidate, keep the fastest on the validation boards
        best = None
        for stages in args.select_stages:
            cand, summ = train_heuristic(train, val, stages=stages, **train_kwargs)
            selection[stages] = validation_speedups(cand, val)
            print(f"[{robot.name}] {stages} stages: validation {selection[stages]}", flush=True)
            if best is None or selection[stages]["score"] > selection[best[0]]["score"]:
                best = (stages, cand, summ)
        chosen, learned, summary = best
    else:
        chosen = args.stages
        learned, summary = train_heuristic(train, val, stages=args.stages, **train_kwargs)
    engineered = engineered_heuristic(train, args.grid_cell)
    t2 = time.perf_counter()
    learned.save(learned_p)
    engineered.save(eng_p)
    info = {
        "train_boards": len(train),
        "val_boards": len(val),
        "skipped_unreachable": skip_tr + skip_va,
        "demo_seconds": t1 - t0,
        "train_seconds": t2 - t1,
        "cpu_seconds": time.process_time() - c0,
        "learned_scale": learned.scale,
        "engineered_scale": engineered.scale,
        "stages": chosen,
        "stage_selection": selection,
        "train_objective": summary["train_objective"],
        "val_objective": summary["val_objective"],
        "mean_demo_steps": float(np.mean([d.plan.num_steps for d in train])),
        "lattice_states": train[0].lattice.num_states,
        "lattice_shape": list(train[0].lattice.shape),
        "grid_cell": args.grid_cell,
        "clearance": args.clearance,
    }
    (rdir / "training.json").write_text(json.dumps(info, indent=1))
    print(
        f"[{robot.name}] trained on {len(train)} boards ({chosen} stages) in {t2 - t1:.1f} s (demos {t1 - t0:.1f} s); "
        f"scales learned {learned.scale:.3f}, engineered {engineered.scale:.3f}",
        flush=True,
    )
    return learned, engineered


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def scale_candidates(args, heuristic: NavigationHeuristic, train: list) -> dict[str, float]:
    """Candidate scales of a heuristic: the least-squares fit times each factor, and each quantile rule."""
    R, g = scale_samples(heuristic, train)  # one 2-D field per training plan for every candidate
    lsq = lsq_scale(R, g)
    out = {f"lsq x{f:g}": f * lsq for f in args.scale_factors}
    out.update({f"quantile {q:g}": quantile_scale(R, g, q) for q in args.scale_quantiles})
    return out


def scale_stage(args, robot, rdir: Path, learned: NavigationHeuristic, engineered: NavigationHeuristic):
    """--select-scale: choose the scales (and with --block-infeasible select, the blocking) on validation boards,
    write them into learned.pt / engineered.pt and scale_selection.json; a folder that has the json is kept."""
    sel_p = rdir / "scale_selection.json"
    if sel_p.exists():
        return learned, engineered, best_first_maps(json.loads(sel_p.read_text()), learned, engineered)
    t0, c0 = time.perf_counter(), time.process_time()
    blocks = (False, True) if args.block_infeasible == "select" else (args.block_infeasible == "yes",)
    variants = {
        (kind, b): dataclasses.replace(
            h, block_infeasible=b, block_by=args.block_by, block_core=args.block_core
        )
        for kind, h in (("learned", learned), ("engineered", engineered))
        for b in blocks
    }
    own = args.block_by != "lattice" or args.lattice_scales == "own"
    train, _ = demonstrations(
        args, robot, "train", args.train, keep_edges=False, moves=args.block_by == "lattice" and own
    )
    # the lattice-move maps read the training lattices' body moves, kept before their steps were dropped
    if own:
        cands = {key: scale_candidates(args, h, train) for key, h in variants.items()}
    else:  # --lattice-scales plain: blocked maps take the plain maps' candidates
        cands = {key: scale_candidates(args, h, train) for key, h in variants.items() if not key[1]}
        cands.update({(kind, True): cands[(kind, False)] for kind, b in variants if b})
    del train
    print(f"[{robot.name}] scale candidates from {args.train} training plans: {cands}", flush=True)
    rows_p = rdir / "scale_validation.jsonl"
    done = {r["board"]: r for r in load_rows(rows_p)}
    # rows of an earlier selection are completed with the variants and candidates they lack
    known = {j: r for j, r in done.items() if missing_entries(r, variants, cands)}
    todo = [j for j in range(3 * args.scale_val) if j not in done or j in known]
    validate = partial(validate_board, args, robot, variants, cands, dict(known))
    i = reached = 0
    with closing(in_order(validate, todo, args.jobs)) as results, rows_p.open("a") as f:
        while reached < args.scale_val and i < 3 * args.scale_val:
            if i not in done or i in known:
                j, done[i] = next(results)
                assert j == i
                known.pop(i, None)
                f.write(json.dumps(done[i]) + "\n")
                f.flush()
            reached += "optimal_cost" in done[i]
            i += 1
    rows = [done[j] for j in range(i) if "optimal_cost" in done[j]]
    result: dict = {"validation_boards": [r["board"] for r in rows], "max_excess_pct": args.max_excess}
    chosen = {}
    for (kind, b), cs in cands.items():
        tag = f"{kind}{' blocked' if b else ''}"
        # per candidate, per validation board: Euclidean / candidate expansions, and the cost excess in %
        sp = {n: np.array([r["euclidean_expanded"] / r[tag][n]["expanded"] for r in rows]) for n in cs}
        ex = {
            n: np.array([100 * (r[tag][n]["cost"] - r["optimal_cost"]) / r["optimal_cost"] for r in rows])
            for n in cs
        }
        measured = [
            ScaleCandidate(n, scale, float(np.mean(sp[n])), float(np.mean(ex[n]))) for n, scale in cs.items()
        ]
        best = select_scale(measured, args.max_excess)
        bf = [r["euclidean_best_first_expanded"] / r[tag]["best-first"]["expanded"] for r in rows]
        chosen[(kind, b)] = best
        result[tag] = {
            "candidates": {
                c.name: {
                    "scale": c.scale,
                    "speedup_mean": c.speedup,
                    "excess_pct_mean": c.excess_pct,
                    "speedup_geomean": float(np.exp(np.mean(np.log(sp[c.name])))),
                    "excess_pct_worst": float(ex[c.name].max()),
                }
                for c in measured
            },
            "chosen": best.name,
            "scale": best.scale,
            "best_first_speedup_mean": float(np.mean(bf)),
            "best_first_speedup_median": float(np.median(bf)),
        }
        print(f"[{robot.name}] {tag}: chose {best} (best-first {np.mean(bf):.1f}x)", flush=True)
    block = blocks[0]
    if len(blocks) == 2:  # keep the blocking only if it helps the learned map on the validation boards
        plain, masked = result["learned"], result["learned blocked"]
        block = bool(
            masked["best_first_speedup_mean"] > plain["best_first_speedup_mean"]
            and chosen[("learned", True)].speedup >= chosen[("learned", False)].speedup
        )
    result["block_infeasible"], result["block_by"], result["block_core"] = (
        block,
        args.block_by,
        args.block_core,
    )
    # --best-first-map select: best-first search, which no scale changes, takes the maps with the larger
    # learned validation best-first speed-up (blocked or not), whatever the uninflated rule chose
    bf_block = block
    if len(blocks) == 2 and args.best_first_map == "select":
        bf_block = bool(
            result["learned blocked"]["best_first_speedup_mean"]
            > result["learned"]["best_first_speedup_mean"]
        )
    result["best_first_block_infeasible"] = bf_block
    result["seconds"], result["cpu_seconds"] = time.perf_counter() - t0, time.process_time() - c0
    learned, engineered = (
        dataclasses.replace(
            h,
            block_infeasible=block,
            block_by=args.block_by,
            block_core=args.block_core,
            scale=chosen[(kind, block)].scale,
        )
        for kind, h in (("learned", learned), ("engineered", engineered))
    )
    learned.save(rdir / "learned.pt")
    engineered.save(rdir / "engineered.pt")
    sel_p.write_text(json.dumps(result, indent=1))
    print(
        f"[{robot.name}] scales: learned {learned.scale:.4f}, engineered {engineered.scale:.4f}, "
        f"block_infeasible {block}, best-first block_infeasible {bf_block} ({result['seconds']:.0f} s)",
        flush=True,
    )
    return learned, engineered, best_first_maps(result, learned, engineered)


def best_first_maps(selection: dict, learned, engineered) -> tuple | None:
    """The (learned, engineered) maps of best-first search when scale_selection.json chose other ones than the
    scaled settings' (``best_first_block_infeasible``), else None."""
    block = selection.get("best_first_block_infeasible", selection["block_infeasible"])
    if block == learned.block_infeasible:
        return None
    kw = dict(block_infeasible=block, block_by=selection["block_by"], block_core=selection["block_core"])
    return dataclasses.replace(learned, **kw), dataclasses.replace(engineered, **kw)


def _stale(entry: dict | None, scale: float | None) -> bool:
    """A validation plan to make (again): absent, or made at another scale than its candidate's now."""
    return entry is None or ("scale" in entry and entry["scale"] != scale)


def missing_entries(row: dict, variants: dict, cands: dict) -> dict[tuple, list[str]]:
    """Per variant, the plans a validation row lacks (candidate names and ``"best-first"``); {} when complete.

    A candidate's plan counts as there when the row has its name at the same scale (rows written before the
    scale was recorded, 2026-12-22, are taken by name: their candidates came from the same training plans)."""
    if "skipped" in row:
        return {}
    out = {}
    for kind, b in variants:
        have, scales = row.get(f"{kind}{' blocked' if b else ''}", {}), cands[(kind, b)]
        names = [n for n in (*scales, "best-first") if _stale(have.get(n), scales.get(n))]
        if names:
            out[(kind, b)] = names
    return out


def validate_board(args, robot, variants: dict, cands: dict, known: dict, i: int) -> dict:
    """One validation board: the optimal cost, Euclidean's expansions (uninflated, best-first) and, per variant,
    every candidate scale's uninflated plan and the best-first plan (which no scale changes). ``known[i]``, an
    earlier row of this board, is completed with what it lacks."""
    board, q, _ = board_and_query(args, "val", i)
    lat = build_lattice(robot, board.heights, board.cell_size, cell=args.cell, headings=args.headings)
    row: dict = dict(known.get(i) or {})
    if not row:
        he = euclidean_heuristic(lat, q.goal, q.radius)
        try:
            pe = plan_footsteps(lat, q.start, q.goal, radius=q.radius, heuristic=he)
        except NoPathError as exc:
            return {"board": i, "skipped": str(exc)}
        pb = plan_footsteps(
            lat, q.start, q.goal, radius=q.radius, heuristic=he, weight=SETTINGS["best-first"]
        )
        row = {
            "board": i,
            "optimal_cost": pe.cost,
            "optimal_steps": pe.num_steps,
            "euclidean_expanded": pe.expanded,
            "euclidean_best_first_expanded": pb.expanded,
            "euclidean_best_first_cost": pb.cost,
        }
    for (kind, b), names in missing_entries(row, variants, cands).items():
        h = variants[(kind, b)]
        unit = grid_heuristic(
            lat, h.field(board.heights, board.cell_size, lat, q.goal), 1.0, cell=h.grid_cell
        )
        out = dict(row.get(f"{kind}{' blocked' if b else ''}", {}))
        for name in names:
            if name == "best-first":
                p = plan_footsteps(
                    lat, q.start, q.goal, radius=q.radius, heuristic=unit, weight=SETTINGS["best-first"]
                )
                out[name] = {"expanded": p.expanded, "cost": p.cost, "steps": p.num_steps}
            else:
                p = plan_footsteps(
                    lat, q.start, q.goal, radius=q.radius, heuristic=cands[(kind, b)][name] * unit
                )
                out[name] = {"expanded": p.expanded, "cost": p.cost, "scale": cands[(kind, b)][name]}
        row[f"{kind}{' blocked' if b else ''}"] = out
    return row


def best_first_reached(lattice, query, heuristic: np.ndarray) -> tuple[np.ndarray, int]:
    """(S,) bool states greedy best-first search generated (it expands about as many), and its expansions: the
    same search as ``plan_footsteps(..., weight=BEST_FIRST_WEIGHT)``, reading the kernel's distance array."""
    from learch_torch.planning._kernel import core

    n = lattice.num_states
    region = goal_region(lattice, query.goal, query.radius)
    h = np.zeros(n + 1)
    h[:n] = np.where(region, 1.0, 2.0 + np.where(region, 0.0, heuristic[:n]))
    indptr, indices, _ = lattice.csr(region)
    dist = np.full(n + 1, np.inf)
    s = start_state(lattice, query.start)
    _, expanded, _ = core.graph_search(
        indptr.astype(np.int64), indices.astype(np.int64), lattice.zero_weights, n + 1, s, n, h, 1.0, dist
    )
    return np.isfinite(dist[:n]), int(expanded)


def _distance_to(points: np.ndarray, to: np.ndarray) -> np.ndarray:
    """(K,) distance from each of ``points`` (K, 2) to the nearest of ``to`` (M, 2)."""
    return np.sqrt(((points[:, None, :] - to[None, :, :]) ** 2).sum(-1)).min(1)


def examine_boards(args, robot, learned, engineered, rdir: Path, boards: list[int]) -> list[dict]:
    """--examine: for held-out boards, where greedy search under the learned heuristic floods and why.

    Per board: the learned and engineered maps' optimal 2-D paths (start cell to goal cell), the optimal footstep
    plan's body path, the best-first learned plan and the states its search generated, and the grid cells that
    hold no feasible state's body (:func:`open_cells`). Measures: the 2-D path's cells that are not open (it
    crosses a wall or terrain no stance can take), its clearance (distance to the nearest closed cell), and how
    far the optimal body path strays from it (the largest distance of a body position to the 2-D path: large
    when the two take different corridors). Writes ROBOT/examine/board_I.png and ROBOT/examine.json.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import ndimage

    from learch_torch.planning import astar
    from learch_torch.planning.footstep import body_cells
    from learch_torch.tasks.footstep_heuristic import goal_cell, open_cells

    edir = rdir / "examine"
    edir.mkdir(exist_ok=True)
    out = []
    for i in boards:
        board, q, cfg = board_and_query(args, "test", i)
        lat = build_lattice(robot, board.heights, board.cell_size, cell=args.cell, headings=args.headings)
        gc = learned.grid_cell or lat.cell
        opened = open_cells(lat, learned.grid_cell, "stance" if args.block_by == "lattice" else args.block_by)
        wall_zone = (
            None  # wall pixels grown by 5 cm: a closed cell there is a wall, not the terrain beside it
        )
        if board.walls is not None:
            wall_zone = ndimage.binary_dilation(
                board.walls > 0, iterations=int(round(0.05 / board.cell_size))
            )
        closed_xy = np.argwhere(~opened)[:, ::-1] * gc
        start_rc = goal_cell(lat, q.start[:2], learned.grid_cell)
        goal_rc = goal_cell(lat, q.goal, learned.grid_cell)
        opt = plan_footsteps(
            lat, q.start, q.goal, radius=q.radius, heuristic=euclidean_heuristic(lat, q.goal, q.radius)
        )
        row: dict = {"board": i, "optimal_steps": opt.num_steps, "optimal_cost": opt.cost}
        paths = {}
        for name, h in (("learned", learned), ("engineered", engineered)):
            path = astar(h.cost_map(board.heights, board.cell_size, lat), start_rc, goal_rc).path
            xy = path[:, ::-1] * gc
            paths[name] = xy
            crossing = ~opened[path[:, 0], path[:, 1]]
            cx = xy[crossing]
            px = np.clip(
                np.rint(cx[:, ::-1] / board.cell_size).astype(np.int64), 0, np.array(board.heights.shape) - 1
            )
            on_wall = (
                wall_zone[px[:, 0], px[:, 1]] if wall_zone is not None else np.zeros(len(cx), dtype=bool)
            )
            at_edge = (
                np.minimum.reduce([cx[:, 0], cx[:, 1], cfg.length - cx[:, 0], cfg.width - cx[:, 1]]) < 0.2
            )
            row[name] = {
                "path_closed_cells": int(crossing.sum()),
                "closed_on_wall": int(on_wall.sum()),
                "closed_at_board_edge": int((at_edge & ~on_wall).sum()),
                "closed_elsewhere": int((~at_edge & ~on_wall).sum()),
                "path_clearance_m": float(_distance_to(xy, closed_xy).min()) if len(closed_xy) else None,
                "body_path_to_2d_path_max_m": float(_distance_to(opt.body[:, :2], xy).max()),
            }
            hv = h(board.heights, board.cell_size, lat, q.goal)
            reached, expanded = best_first_reached(lat, q, hv)
            row[name]["best_first_expanded"] = expanded
            if name == "learned":
                flood = reached
                bf = plan_footsteps(
                    lat, q.start, q.goal, radius=q.radius, heuristic=hv, weight=SETTINGS["best-first"]
                )
                row["learned"]["best_first_steps"] = bf.num_steps
                blocked = dataclasses.replace(
                    learned, block_infeasible=True, block_by=args.block_by, block_core=args.block_core
                )
                _, row["learned"]["best_first_expanded_blocked"] = best_first_reached(
                    lat, q, blocked(board.heights, board.cell_size, lat, q.goal)
                )
        out.append(row)
        fig, ax = plt.subplots(figsize=(9, 5))
        ext = (0, cfg.length, cfg.width, 0)
        cells = (-gc / 2, (opened.shape[1] - 0.5) * gc, (opened.shape[0] - 0.5) * gc, -gc / 2)
        ax.imshow(board.heights, cmap="gray", extent=ext)
        ax.imshow(
            np.ma.masked_where(opened, np.ones_like(opened, dtype=float)),
            cmap="autumn",
            alpha=0.45,
            extent=cells,
        )
        fc = body_cells(lat, np.flatnonzero(flood), learned.grid_cell)
        dens = np.zeros(opened.shape)
        np.add.at(dens, (fc[:, 0], fc[:, 1]), 1.0)
        ax.imshow(
            np.ma.masked_where(dens == 0, np.log10(dens + 1)),
            cmap="Blues",
            alpha=0.8,
            vmin=0,
            extent=cells,
        )
        ax.plot(paths["learned"][:, 0], paths["learned"][:, 1], "c-", lw=2, label="learned 2-D path")
        bf_label = (
            f"best-first learned ({bf.num_steps} steps, {row['learned']['best_first_expanded']} expanded)"
        )
        drawn = (
            (paths["engineered"], "-", "tab:orange", 1.5, "engineered 2-D path"),
            (opt.body, "-", "lime", 1.5, f"optimal plan ({opt.num_steps} steps)"),
            (bf.body, "--", "magenta", 1, bf_label),
        )
        for xy, style, color, lw, label in drawn:
            ax.plot(xy[:, 0], xy[:, 1], style, color=color, lw=lw, label=label)
        ax.add_patch(plt.Circle(q.goal, q.radius, fill=False, color="lime"))
        ax.set_title(
            f"{robot.name}, held-out board {i}: red = no feasible stance, blue = states best-first "
            "learned generated",
            fontsize=8,
        )
        ax.legend(fontsize=7, loc="lower right")
        fig.tight_layout()
        fig.savefig(edir / f"board_{i}.png", dpi=100)
        plt.close(fig)
        print(f"[{robot.name}] examined board {i}: {row}", flush=True)
        del lat
    (rdir / "examine.json").write_text(json.dumps(out, indent=1))
    return out


def best_first_variant(args, robot, learned, engineered, rdir: Path) -> dict:
    """--best-first-variant: on the held-out boards of ROBOT/results.jsonl, greedy best-first search under the
    learned and engineered maps with ``block_infeasible`` by --block-by (scale-free: best-first orders by the
    heuristic alone), against the Euclidean best-first expansions of results.jsonl. Writes
    ROBOT/results_best_first_BLOCKBY.jsonl (resumable) and returns the summary."""
    kw = dict(block_infeasible=True, block_by=args.block_by, block_core=args.block_core)
    variants = {
        "learned": dataclasses.replace(learned, **kw),
        "engineered": dataclasses.replace(engineered, **kw),
    }
    base = {r["board"]: r for r in held_out_rows(args, rdir / "results.jsonl") if "plans" in r}
    out_p = rdir / f"results_best_first_{args.block_by}.jsonl"
    done = {r["board"]: r for r in load_rows(out_p)}
    with out_p.open("a") as f:
        for i in sorted(base):
            if i in done:
                continue
            board, q, _ = board_and_query(args, "test", i)
            lat = build_lattice(robot, board.heights, board.cell_size, cell=args.cell, headings=args.headings)
            row: dict = {"board": i}
            for name, h in variants.items():
                t0 = time.perf_counter()
                hv = h(board.heights, board.cell_size, lat, q.goal)
                p = plan_footsteps(
                    lat, q.start, q.goal, radius=q.radius, heuristic=hv, weight=SETTINGS["best-first"]
                )
                row[name] = {
                    "expanded": p.expanded,
                    "cost": p.cost,
                    "steps": p.num_steps,
                    "heuristic_seconds": time.perf_counter() - t0 - p.seconds,
                }
            done[i] = row
            f.write(json.dumps(row) + "\n")
            f.flush()
            del lat
    boards = sorted(base)
    eu = np.array([base[i]["plans"]["best-first/euclidean"]["expanded"] for i in boards], dtype=np.float64)
    eu_cost = np.array([base[i]["plans"]["best-first/euclidean"]["cost"] for i in boards])
    steps_opt = np.array(
        [base[i]["plans"]["uninflated/euclidean"]["steps"] for i in boards], dtype=np.float64
    )
    summary: dict = {"boards": len(boards), "block_by": args.block_by}
    for name in variants:
        e = np.array([done[i][name]["expanded"] for i in boards], dtype=np.float64)
        c = np.array([done[i][name]["cost"] for i in boards])
        st = np.array([done[i][name]["steps"] for i in boards], dtype=np.float64)
        plain = np.array(
            [base[i]["plans"][f"best-first/{name}"]["expanded"] for i in boards], dtype=np.float64
        )
        sp = eu / e
        summary[name] = {
            "speedup_vs_euclidean_mean": float(sp.mean()),
            "speedup_vs_euclidean_std": float(sp.std()),
            "speedup_vs_euclidean_median": float(np.median(sp)),
            "expanded_mean": float(e.mean()),
            "expanded_median": float(np.median(e)),
            "stuck_fraction": float(np.mean(e > 5 * st + 10)),
            "cost_diff_pct_vs_euclidean_mean": float(np.mean(100 * (c - eu_cost) / eu_cost)),
            "speedup_vs_plain_mean": float(np.mean(plain / e)),
            "speedup_vs_plain_median": float(np.median(plain / e)),
            "perfect_speedup_mean": float(np.mean(perfect_speedup(e, steps_opt))),
            "heuristic_ms_mean": 1e3 * float(np.mean([done[i][name]["heuristic_seconds"] for i in boards])),
        }
    lb = np.array([done[i]["learned"]["expanded"] for i in boards], dtype=np.float64)
    eb = np.array([done[i]["engineered"]["expanded"] for i in boards], dtype=np.float64)
    summary["learned_vs_engineered_speedup_mean"] = float(np.mean(eb / lb))
    summary["learned_vs_engineered_speedup_median"] = float(np.median(eb / lb))
    (rdir / f"best_first_{args.block_by}.json").write_text(json.dumps(summary, indent=1))
    print(f"[{robot.name}] best-first with block_by={args.block_by}: {json.dumps(summary)}", flush=True)
    return summary


def validation_speedups(learned: NavigationHeuristic, val: list) -> dict:
    """Geometric-mean expansions ratio Euclidean / learned on the validation demonstrations, per setting, and
    their geometric mean over the three settings (``score``), with the mean cost excess (%) uninflated."""
    out: dict = {}
    excess = []
    for setting, w in SETTINGS.items():
        logs = []
        for d in val:
            q = d.query
            hl = learned(d.heights, d.cell_size, d.lattice, q.goal)
            he = euclidean_heuristic(d.lattice, q.goal, q.radius)
            pl = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=hl, weight=w)
            pe = plan_footsteps(d.lattice, q.start, q.goal, radius=q.radius, heuristic=he, weight=w)
            logs.append(np.log(pe.expanded / pl.expanded))
            if setting == "uninflated":
                excess.append(100 * (pl.cost - pe.cost) / pe.cost)
        out[setting] = float(np.exp(np.mean(logs)))
    out["score"] = float(np.exp(np.mean(np.log([out[s] for s in SETTINGS]))))
    out["uninflated_cost_excess_pct"] = float(np.mean(excess))
    return out


def evaluate_board(args, robot, i: int, learned, engineered, best_first: tuple | None = None) -> dict:
    """One held-out board: the lattice, the three heuristics and every (setting, heuristic) plan, with times;
    ``best_first``: other (learned, engineered) maps for best-first search (:func:`best_first_maps`)."""
    board, q, _ = board_and_query(args, "test", i)
    row: dict = {"board": i, "stream": args.test_stream, "line_blocked": line_blocked(board, q)}
    c0 = time.process_time()
    t0 = time.perf_counter()
    lat = build_lattice(robot, board.heights, board.cell_size, cell=args.cell, headings=args.headings)
    row["build_seconds"] = time.perf_counter() - t0
    row["states"], row["edges"] = lat.num_states, lat.num_edges
    heur, row["heuristic_seconds"] = {}, {}
    maps = (learned, engineered, *(best_first or ()))
    if any(h.block_infeasible and h.block_by == "lattice" for h in maps):
        t0 = time.perf_counter()
        body_moves(lat, args.grid_cell)  # kept for every map of this board
        row["moves_seconds"] = time.perf_counter() - t0
    makers = [
        ("euclidean", lambda: euclidean_heuristic(lat, q.goal, q.radius)),
        ("engineered", lambda: engineered(board.heights, board.cell_size, lat, q.goal)),
        ("learned", lambda: learned(board.heights, board.cell_size, lat, q.goal)),
    ]
    if best_first is not None:
        row["best_first_maps"] = maps_label(best_first)
        makers += best_first_makers(best_first, board.heights, board.cell_size, lat, q.goal)
    for name, make in makers:
        t0 = time.perf_counter()
        heur[name] = make()
        row["heuristic_seconds"][name] = time.perf_counter() - t0
    row["plans"] = {}
    try:
        for setting, w in {**SETTINGS, **({} if args.no_diagnostic else DIAGNOSTIC)}.items():
            for name in HEURISTICS:
                h = heur[heuristic_key(setting, name, best_first)]
                t0 = time.perf_counter()
                p = plan_footsteps(lat, q.start, q.goal, radius=q.radius, heuristic=h, weight=w)
                row["plans"][f"{setting}/{name}"] = {
                    "expanded": p.expanded,
                    "cost": p.cost,
                    "steps": p.num_steps,
                    "search_seconds": p.seconds,
                    "call_seconds": time.perf_counter() - t0,
                }
    except NoPathError as exc:
        return {"board": i, "skipped": str(exc)}
    row["cpu_seconds"] = time.process_time() - c0
    return row


def load_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:  # a line cut short by an interrupted run: redo that board
            continue
    return rows


def heuristic_key(setting: str, name: str, best_first: tuple | None) -> str:
    """Which heuristic a (setting, heuristic) plan reads: with ``best_first`` maps, best-first plans of the learned
    and engineered maps read ``"NAME best-first"``, everything else ``NAME``."""
    own = best_first is not None and setting == "best-first" and name != "euclidean"
    return f"{name} best-first" if own else name


def best_first_makers(best_first: tuple, heights: np.ndarray, cell_size: float, lat, goal) -> list[tuple]:
    """(key, thunk) of the best-first maps' heuristics on a board, keys as :func:`heuristic_key` reads them."""
    return [
        (f"{kind} best-first", lambda h=h: h(heights, cell_size, lat, goal))
        for kind, h in zip(("learned", "engineered"), best_first, strict=True)
    ]


def maps_label(best_first: tuple | None) -> str | None:
    """How a held-out row's best-first plans were made: None (the scaled settings' maps) or the other maps."""
    if best_first is None:
        return None
    return f"blocked by {best_first[0].block_by}" if best_first[0].block_infeasible else "plain"


def held_out_rows(args, path: Path, best_first: tuple | None = None) -> list[dict]:
    """The held-out rows of ``path`` (results.jsonl); rows before --test-stream existed are of stream 3.

    Raises:
        SystemExit: the file holds boards of another --test-stream, or best-first plans of other maps (one line
            naming the file and what to do).
    """
    rows = load_rows(path)
    other = sorted({r.get("stream", SPLIT_ID["test"]) for r in rows} - {args.test_stream})
    if other:
        raise SystemExit(
            f"error: {path} holds held-out boards of --test-stream {other[0]}, not {args.test_stream}: "
            "use another --out for another held-out set"
        )
    label = maps_label(best_first)
    if any(r.get("best_first_maps") != label for r in rows if "plans" in r):
        raise SystemExit(
            f"error: {path} holds best-first plans of other maps than this run's "
            f"({label or 'those of the scaled settings'}): use another --out, or remove the file to re-plan"
        )
    return rows


def statistics(rows: list[dict]) -> dict:
    ok = [r for r in rows if "plans" in r]
    out: dict = {"boards": len(ok), "skipped": len(rows) - len(ok)}
    blocked = [r.get("line_blocked") for r in ok]
    if any(b is not None for b in blocked):
        out["line_blocked_fraction"] = float(np.mean([bool(b) for b in blocked]))
    settings = [s for s in (*SETTINGS, *DIAGNOSTIC) if all(f"{s}/learned" in r["plans"] for r in ok)]
    for setting in settings:
        for other in ("euclidean", "engineered"):
            el = np.array([r["plans"][f"{setting}/learned"]["expanded"] for r in ok], dtype=np.float64)
            eo = np.array([r["plans"][f"{setting}/{other}"]["expanded"] for r in ok], dtype=np.float64)
            cl = np.array([r["plans"][f"{setting}/learned"]["cost"] for r in ok])
            co = np.array([r["plans"][f"{setting}/{other}"]["cost"] for r in ok])
            sp, cd, rel = eo / el, cl - co, 100 * (cl - co) / co
            out[f"{setting}/{other}"] = {
                "speedup_mean": float(sp.mean()),
                "speedup_std": float(sp.std()),
                "speedup_median": float(np.median(sp)),
                "cost_diff_mean": float(cd.mean()),
                "cost_diff_std": float(cd.std()),
                "cost_diff_pct_mean": float(rel.mean()),
                "cost_diff_pct_std": float(rel.std()),
            }
        steps_opt = np.array([r["plans"]["uninflated/euclidean"]["steps"] for r in ok], dtype=np.float64)
        for name in HEURISTICS:
            key = f"{setting}/{name}"
            exp = np.array([r["plans"][key]["expanded"] for r in ok], dtype=np.float64)
            steps = np.array([r["plans"][key]["steps"] for r in ok], dtype=np.float64)
            out[f"{key}/expanded_median"] = float(np.median(exp))
            out[f"{key}/stuck_fraction"] = float(np.mean(exp > 5 * steps + 10))
            bound = perfect_speedup(exp, steps_opt)  # what a perfect heuristic would gain over this one
            out[f"{key}/perfect_speedup_mean"] = float(bound.mean())
            out[f"{key}/perfect_speedup_median"] = float(np.median(bound))
            out[f"{key}/expanded_mean"] = float(np.mean([r["plans"][key]["expanded"] for r in ok]))
            out[f"{key}/search_ms_mean"] = 1e3 * float(
                np.mean([r["plans"][key]["search_seconds"] for r in ok])
            )
            out[f"{key}/call_ms_mean"] = 1e3 * float(np.mean([r["plans"][key]["call_seconds"] for r in ok]))
    out["build_ms_mean"] = 1e3 * float(np.mean([r["build_seconds"] for r in ok]))
    for name in HEURISTICS:
        out[f"heuristic_ms_mean/{name}"] = 1e3 * float(np.mean([r["heuristic_seconds"][name] for r in ok]))
    label = ok[0].get("best_first_maps")  # held_out_rows keeps one kind per file
    if label is not None:
        out["best_first_maps"] = label
        for name in ("learned best-first", "engineered best-first"):
            out[f"heuristic_ms_mean/{name}"] = 1e3 * float(
                np.mean([r["heuristic_seconds"][name] for r in ok])
            )
    if any("moves_seconds" in r for r in ok):
        out["moves_ms_mean"] = 1e3 * float(np.mean([r.get("moves_seconds", 0.0) for r in ok]))
    out["cpu_seconds_per_board"] = float(np.mean([r["cpu_seconds"] for r in ok]))
    out["states"], out["edges_mean"] = ok[0]["states"], float(np.mean([r["edges"] for r in ok]))
    return out


def _settings(st: dict) -> list[str]:
    return [s for s in (*SETTINGS, *DIAGNOSTIC) if f"{s}/euclidean" in st]


def table(stats: dict[str, dict]) -> str:
    lines = [
        "| robot | setting | learned vs | cost diff mean | std | cost diff % mean | speed-up mean | std | median |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, st in stats.items():
        for setting in _settings(st):
            for other in ("euclidean", "engineered"):
                s = st[f"{setting}/{other}"]
                lines.append(
                    f"| {robot} | {setting} | {other} | {s['cost_diff_mean']:.2f} | {s['cost_diff_std']:.2f} | "
                    f"{s['cost_diff_pct_mean']:.1f} | {s['speedup_mean']:.2f} | {s['speedup_std']:.2f} | "
                    f"{s['speedup_median']:.2f} |"
                )
    lines += [
        "",
        "| robot | setting | heuristic | expansions (mean) | search ms (mean) | plan call ms (mean) |",
        "|---|---|---|---|---|---|",
    ]
    for robot, st in stats.items():
        for setting in _settings(st):
            for name in HEURISTICS:
                k = f"{setting}/{name}"
                lines.append(
                    f"| {robot} | {setting} | {name} | {st[k + '/expanded_mean']:.0f} | "
                    f"{st[k + '/search_ms_mean']:.2f} | {st[k + '/call_ms_mean']:.1f} |"
                )
    lines += [
        "",
        "| robot | setting | heuristic | expansions median | stuck (> 5 steps + 10) | perfect heuristic's speed-up "
        "over it: mean / median |",
        "|---|---|---|---|---|---|",
    ]
    for robot, st in stats.items():
        for setting in ("best-first",):  # greedy search: a perfect heuristic expands the optimal plan only
            for name in HEURISTICS:
                k = f"{setting}/{name}"
                lines.append(
                    f"| {robot} | {setting} | {name} | {st[k + '/expanded_median']:.0f} | "
                    f"{100 * st[k + '/stuck_fraction']:.0f} % | {st[k + '/perfect_speedup_mean']:.1f} / "
                    f"{st[k + '/perfect_speedup_median']:.1f} |"
                )
    lines += [
        "",
        "| robot | boards (skipped) | line blocked | states | edges | lattice build ms | euclidean / engineered / "
        "learned heuristic ms | CPU s per board (all plans) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for robot, st in stats.items():
        blocked = f"{100 * st['line_blocked_fraction']:.0f} %" if "line_blocked_fraction" in st else "-"
        lines.append(
            f"| {robot} | {st['boards']} ({st['skipped']}) | {blocked} | {st['states']} | {st['edges_mean']:.0f} | "
            f"{st['build_ms_mean']:.0f} | {st['heuristic_ms_mean/euclidean']:.1f} / "
            f"{st['heuristic_ms_mean/engineered']:.1f} / {st['heuristic_ms_mean/learned']:.1f} | "
            f"{st['cpu_seconds_per_board']:.2f} |"
        )
    for robot, st in stats.items():
        if "best_first_maps" in st:
            lines.append(
                f"\n{robot}: best-first rows with the learned and engineered maps {st['best_first_maps']} "
                f"(--best-first-map select; heuristic ms {st['heuristic_ms_mean/learned best-first']:.1f} / "
                f"{st['heuristic_ms_mean/engineered best-first']:.1f}, body moves {st.get('moves_ms_mean', 0):.0f} ms "
                "per board)"
            )
    return "\n".join(lines)


def histograms(rows: list[dict], path: Path, robot: str, setting: str = "uninflated") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if "plans" in r]
    fig, axes = plt.subplots(2, 1, figsize=(5, 5.5))
    L = np.array([r["plans"][f"{setting}/learned"]["expanded"] for r in ok], dtype=np.float64)
    for ax, other in zip(axes, ("euclidean", "engineered"), strict=True):
        sp = np.array([r["plans"][f"{setting}/{other}"]["expanded"] for r in ok]) / L
        bins = np.logspace(np.log10(max(sp.min(), 1e-2)) - 0.05, np.log10(sp.max()) + 0.05, 25)
        ax.hist(sp, bins=bins, color="tab:blue" if other == "euclidean" else "tab:orange")
        ax.set_xscale("log")
        ax.axvline(1.0, color="k", lw=0.8)
        ax.set_title(
            f"{robot}, {setting}: expansions {other} / learned (mean {sp.mean():.1f}, median {np.median(sp):.1f})",
            fontsize=8,
        )
        ax.set_ylabel("boards")
    axes[-1].set_xlabel("speed-up of the learned heuristic (ratio of node expansions)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pictures(
    args, robot, learned, engineered, path: Path, board_index: int = 0, best_first: tuple | None = None
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    board, q, cfg = board_and_query(args, "test", board_index)
    lat = build_lattice(robot, board.heights, board.cell_size, cell=args.cell, headings=args.headings)
    ext = (0, cfg.length, cfg.width, 0)
    heur = {
        "euclidean": euclidean_heuristic(lat, q.goal, q.radius),
        "engineered": engineered(board.heights, board.cell_size, lat, q.goal),
        "learned": learned(board.heights, board.cell_size, lat, q.goal),
    }
    fig, axes = plt.subplots(3, 2, figsize=(12, 9))
    axes[0, 0].imshow(board.heights, cmap="terrain", extent=ext)
    axes[0, 0].set_title(f"height map ({robot.name}, held-out board {board_index})")
    for ax, h, title in (
        (axes[0, 1], learned, "learned (MmpBoost) cost map"),
        (axes[1, 0], engineered, "engineered cost map"),
    ):
        im = ax.imshow(h.cost_map(board.heights, board.cell_size, lat), cmap="magma", extent=ext)
        fig.colorbar(im, ax=ax, fraction=0.025)
        ax.set_title(title)
    opt = demonstrate(board.heights, board.cell_size, lat, q)
    bp = body_path(lat, opt.plan) * lat.cell
    axes[0, 1].plot(bp[:, 1], bp[:, 0], "c-", lw=1.5, label="optimal body path")
    axes[0, 1].legend(fontsize=7, loc="lower right")
    colours = {"euclidean": "tab:red", "engineered": "tab:orange", "learned": "tab:cyan"}
    if best_first is not None:  # best-first plans under their own maps (--best-first-map select)
        heur.update(
            {
                k: make()
                for k, make in best_first_makers(best_first, board.heights, board.cell_size, lat, q.goal)
            }
        )
    for ax, setting in ((axes[1, 1], "uninflated"), (axes[2, 0], "inflated"), (axes[2, 1], "best-first")):
        ax.imshow(board.heights, cmap="gray", extent=ext)
        for name in HEURISTICS:
            p = plan_footsteps(
                lat,
                q.start,
                q.goal,
                radius=q.radius,
                heuristic=heur[heuristic_key(setting, name, best_first)],
                weight=SETTINGS[setting],
            )
            feet = p.footholds.reshape(-1, 2)
            ax.plot(
                p.body[:, 0],
                p.body[:, 1],
                "-",
                color=colours[name],
                lw=1,
                label=f"{name}: cost {p.cost:.1f}, {p.expanded} expanded",
            )
            ax.plot(feet[:, 0], feet[:, 1], ".", color=colours[name], ms=3)
        ax.add_patch(plt.Circle(q.goal, q.radius, fill=False, color="lime"))
        ax.set_title(f"footstep plans, {setting}")
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes.ravel():
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def int_list(text: str) -> list[int]:
    """A comma-separated list of integers on the command line (``3,5,8``)."""
    return [int(v) for v in text.split(",")]


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/bench_footstep_heuristic.py``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", nargs="+", default=["biped", "quadruped"], choices=["biped", "quadruped"])
    ap.add_argument("--train", type=int, default=40)
    ap.add_argument("--val", type=int, default=8)
    ap.add_argument("--test", type=int, default=90)
    ap.add_argument(
        "--chunk", type=int, default=None, help="at most this many new test boards per robot per call"
    )
    ap.add_argument("--stages", type=int, default=20, help="MmpBoost stages (one 10-leaf tree each)")
    ap.add_argument(
        "--select-stages",
        type=int_list,
        default=None,
        help="comma-separated stage counts: train each and keep the one whose heuristic expands the fewest nodes "
        "on the validation boards (geometric-mean ratio to Euclidean over the three settings); overrides --stages",
    )
    ap.add_argument("--cell", type=float, default=0.05, help="lattice cell (m)")
    ap.add_argument("--headings", type=int, default=16)
    ap.add_argument(
        "--grid-cell", type=float, default=None, help="2-D planner cell (m); default the lattice cell"
    )
    ap.add_argument(
        "--clearance",
        action="store_true",
        help="add the distance-to-height-jump features to the learned map's features",
    )
    ap.add_argument("--terrain", choices=sorted(TERRAINS), default="default")
    ap.add_argument(
        "--fill",
        action="store_true",
        help="replace test boards whose goal is unreachable by the next ones until --test boards have plans",
    )
    ap.add_argument(
        "--no-diagnostic", action="store_true", help="skip the weighted-A* w=1e6 diagnostic plans"
    )
    ap.add_argument(
        "--select-scale",
        action="store_true",
        help="choose each heuristic's scale on validation boards (see the module docstring); written into the .pt files",
    )
    ap.add_argument("--scale-factors", type=_floats, default=[0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    ap.add_argument("--scale-quantiles", type=_floats, default=[0.5, 0.75, 0.9])
    ap.add_argument("--scale-val", type=int, default=16, help="validation boards for --select-scale")
    ap.add_argument(
        "--max-excess", type=float, default=3.0, help="--select-scale: largest mean cost excess (%%) allowed"
    )
    ap.add_argument(
        "--block-infeasible",
        choices=["no", "yes", "select"],
        default="no",
        help="block 2-D cells without a feasible lattice state (select: keep it only if it helps on validation; "
        "needs --select-scale)",
    )
    ap.add_argument(
        "--examine",
        type=int_list,
        default=None,
        help="comma-separated held-out boards: draw and measure where best-first learned search floods "
        "(ROBOT/examine/, ROBOT/examine.json); no table is written",
    )
    ap.add_argument(
        "--block-by",
        choices=["stance", "body", "lattice"],
        default="stance",
        help="--block-infeasible: a cell is open if a feasible state's stance cell (biped: the stance foot) or its "
        "body lies in it (open_cells); lattice: the 2-D planner moves along the body moves of feasible steps "
        "(lattice_cost_to_go, body_moves; see --lattice-scales)",
    )
    ap.add_argument(
        "--block-core",
        type=int,
        default=0,
        help="--block-infeasible: block only closed regions holding a fully closed (2 K + 1)-cell square (0: all)",
    )
    ap.add_argument(
        "--best-first-variant",
        action="store_true",
        help="re-plan the held-out boards of OUT/ROBOT/results.jsonl in best-first with both maps blocked by "
        "--block-by (ROBOT/results_best_first_BLOCKBY.jsonl, best_first_BLOCKBY.json); no table is written",
    )
    ap.add_argument(
        "--first-board",
        type=int,
        default=0,
        help="held-out boards from this index on (to split the held-out boards over processes with separate --out "
        "folders holding the same trained heuristics; their results.jsonl lines concatenate)",
    )
    ap.add_argument(
        "--lattice-scales",
        choices=["own", "plain"],
        default="own",
        help="--block-by lattice: fit the lattice-move maps' scale candidates on their own 2-D cost-to-go (own; the "
        "training lattices keep their body moves) or take the plain maps' candidates (plain, before 2026-12-22)",
    )
    ap.add_argument(
        "--best-first-map",
        choices=["same", "select"],
        default="same",
        help="--block-infeasible select: best-first search uses the maps the uninflated rule chose (same) or, since "
        "it ignores the scale, the ones (blocked or not) with the larger learned validation best-first speed-up "
        "(select)",
    )
    ap.add_argument(
        "--test-stream",
        type=int,
        default=SPLIT_ID["test"],
        help="held-out boards are seeded [seed, STREAM, i]: 3 (default) or another set, e.g. 4, disjoint from the "
        "training (1) and validation (2) boards",
    )
    ap.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="boards planned at a time, each in its own process (one thread each)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("outputs/footstep_heuristic"))
    return ap


def check_args(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse option combinations that cannot run (``ap.error``: usage, exit status 2)."""
    if args.block_infeasible == "select" and not args.select_scale:
        ap.error("--block-infeasible select chooses on validation boards: add --select-scale")
    if args.best_first_map == "select" and args.block_infeasible != "select":
        ap.error(
            "--best-first-map select chooses between the plain and blocked maps: add --block-infeasible select"
        )
    if args.test_stream in (SPLIT_ID["train"], SPLIT_ID["val"]) or args.test_stream < 0:
        ap.error(
            f"--test-stream {args.test_stream} would reuse training (1) or validation (2) boards: use 3, 4, ..."
        )
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")


def run(args: argparse.Namespace) -> int:
    """Every stage for each of ``args.robots`` (train, scale selection, held-out boards), then the table.

    Returns:
        The exit status (0).
    """
    torch.set_num_threads(1)
    out = args.out / args.terrain
    stats = {}
    for name in args.robots:
        robot = make_robot(name)
        rdir = out / name
        rdir.mkdir(parents=True, exist_ok=True)
        learned, engineered = train_stage(args, robot, rdir)
        best_first = None
        if args.select_scale:
            learned, engineered, best_first = scale_stage(args, robot, rdir, learned, engineered)
        elif args.block_infeasible == "yes":
            kw = dict(block_infeasible=True, block_by=args.block_by, block_core=args.block_core)
            learned = dataclasses.replace(learned, **kw)
            engineered = dataclasses.replace(engineered, **kw)
        if args.examine is not None:
            examine_boards(args, robot, learned, engineered, rdir, args.examine)
            continue
        if args.best_first_variant:
            best_first_variant(args, robot, learned, engineered, rdir)
            continue
        res = rdir / "results.jsonl"
        done = {r["board"]: r for r in held_out_rows(args, res, best_first)}
        # test boards 0, 1, ...: --test of them, or with --fill as many as give --test reachable queries
        limit = args.first_board + (3 * args.test if args.fill else args.test)
        i, reached, new = args.first_board, 0, 0
        t0 = time.perf_counter()
        todo = [j for j in range(args.first_board, limit) if j not in done]
        evaluate = partial(
            evaluate_board, args, robot, learned=learned, engineered=engineered, best_first=best_first
        )
        with closing(in_order(evaluate, todo, args.jobs)) as results, res.open("a") as f:
            while i < limit and (reached < args.test if args.fill else True):
                if i not in done:
                    if args.chunk is not None and new >= args.chunk:
                        break
                    j, done[i] = next(results)
                    assert j == i
                    f.write(json.dumps(done[i]) + "\n")
                    f.flush()
                    new += 1
                    if new % 10 == 0:
                        print(f"[{name}] {new} new boards, {time.perf_counter() - t0:.0f} s", flush=True)
                reached += "plans" in done[i]
                i += 1
        rows = [done[j] for j in range(args.first_board, i)]
        if not any("plans" in r for r in rows):
            continue
        stats[name] = statistics(rows)
        blocked = [r for r in rows if r.get("line_blocked")]
        if blocked and len(blocked) < len(rows) and any("plans" in r for r in blocked):
            stats[f"{name} (line blocked)"] = statistics(blocked)
        for setting in ("uninflated", "best-first"):
            suffix = "" if setting == "uninflated" else "_best_first"
            histograms(rows, rdir / f"speedup_histograms{suffix}.png", name, setting)
        ok = [r for r in rows if "plans" in r]  # boards with an unreachable goal have no plans
        first = next((r for r in ok if r.get("line_blocked")), ok[0])["board"]
        pictures(args, robot, learned, engineered, rdir / "plans.png", first, best_first)
    if stats:
        text = table(stats)
        (out / "table.md").write_text(text + "\n")
        (out / "summary.json").write_text(json.dumps(stats, indent=1))
        print(text)
        print(
            f"\nwritten: {out}/table.md, summary.json, */speedup_histograms.png, */plans.png "
            f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)"
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: ``sys.argv``), check it and :func:`run` the bench."""
    ap = parser()
    args = ap.parse_args(argv)
    check_args(ap, args)
    return run(args)
