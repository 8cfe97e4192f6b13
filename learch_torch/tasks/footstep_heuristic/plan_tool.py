"""``learch-plan-footsteps``: plan footsteps on a height map and draw them (thesis 6.6.2's footstep planner on
its own, optionally guided by a heuristic this task learned).

    learch-plan-footsteps --heights board.npy --robot biped --start 0.2,0.75,0 --goal 2.8,0.75
    learch-plan-footsteps --heights board.npy --start 0.2,0.75,0 --goal 2.8,0.75 \\
        --heuristic outputs/heuristic/checkpoints/best.pt            # learch-train task=footstep_heuristic
    learch-plan-footsteps --board-seed 3 --robot quadruped --start 0.2,0.7,0 --goal 2.7,0.8 \\
        --heuristic learned --model outputs/footstep_heuristic/default/quadruped/learned.pt --weight 2.5
    learch-plan-footsteps --board-seed 3 --terrain walls --robot biped --start 0.2,0.7,0 \\
        --goal 2.7,0.8 --heuristic learned --model outputs/footstep_heuristic/walls/biped/learned.pt \\
        --weight best-first

``--heights`` is an (H, W) .npy of heights in metres (x along columns, y along rows, ``--cell-size`` metres per
cell); ``--board-seed`` generates a footstep-task board instead (``--terrain walls``: one with impassable walls).
Writes OUT/plan.json (footholds, body poses, step costs, cost, expansions) and OUT/plan.png (height map with the
steps); when OUT already holds a plan, OUT-2 (-3, ...) instead, and it says so. Errors are one line on stderr
(``error: ...``) with exit status 2: an infeasible start stance and an unreachable goal say which.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch import version_line
from learch_torch.io.output_dirs import unused_dir


def _floats(text: str, n: tuple[int, ...], name: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--{name} must be comma-separated numbers, got {text!r}") from None
    if len(vals) not in n:
        raise ValueError(f"--{name} needs {' or '.join(map(str, n))} numbers, got {text!r}")
    return vals


HEURISTICS = ("euclidean", "engineered", "learned", "none")


def heuristic_choice(heuristic: str, model: str | None) -> tuple[str, str | None]:
    """(kind, heuristic file) of ``--heuristic`` and ``--model``: ``--heuristic FILE`` is ``learned`` with
    that file."""
    if heuristic in HEURISTICS:
        return heuristic, model
    if Path(heuristic).suffix == ".pt" or Path(heuristic).is_file():
        if model is not None:
            raise ValueError(f"--heuristic {heuristic} is a heuristic file: give it alone, without --model")
        return "learned", heuristic
    raise ValueError(
        f"--heuristic must be one of {', '.join(HEURISTICS)} or a heuristic file (.pt), got {heuristic!r}"
    )


def note_robot(path: str, robot: str) -> None:
    """A note on stderr when a learch-train checkpoint's heuristic was trained for another robot (its scale is
    in that robot's step-cost units)."""
    import torch

    data = torch.load(path, map_location="cpu", weights_only=True)  # NavigationHeuristic.load checked it
    trained = ((data.get("config") or {}).get("task") or {}).get("robot") if "config" in data else None
    if trained is not None and trained != robot:
        print(
            f"note: {path} was trained for the {trained}; planning for the {robot} (its scale is in the "
            f"{trained}'s step costs)",
            file=sys.stderr,
        )


def make_heuristic(
    args: argparse.Namespace, lat: Any, heights: np.ndarray, cell_size: float, goal: tuple, robot: str
) -> np.ndarray | None:
    """The (S,) heuristic over ``lat`` that ``--heuristic`` (``--model``, ``--scale``) names, or None."""
    from learch_torch.planning.footstep import euclidean_heuristic

    kind, model = heuristic_choice(args.heuristic, args.model)
    if kind == "none":
        return None
    if kind == "euclidean":
        return euclidean_heuristic(lat, goal, args.radius)
    from learch_torch.tasks.footstep_heuristic import NavigationHeuristic

    if kind == "engineered":
        nav = NavigationHeuristic(None, 0.3 if args.scale is None else args.scale)
    elif model is None:
        raise ValueError(
            "--heuristic learned needs --model PATH (best.pt of learch-train task=footstep_heuristic, "
            "or learned.pt of bench_footstep_heuristic.py)"
        )
    else:
        nav = NavigationHeuristic.load(model)
        note_robot(model, robot)
        if args.scale is not None:
            nav.scale = args.scale
    return nav(heights, cell_size, lat, goal)


def run(args: argparse.Namespace) -> tuple[dict, Path]:
    """Plan with the parsed ``args``; the plan's summary and the folder it was written to."""
    from learch_torch.planning.footstep import (
        BEST_FIRST_WEIGHT,
        Biped,
        Quadruped,
        build_lattice,
        plan_footsteps,
    )

    if args.heights is not None:
        path = Path(args.heights)
        if not path.is_file():
            raise ValueError(f"--heights {path}: no such file")
        try:
            heights = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise ValueError(f"--heights {path}: not a .npy array ({exc})") from None
        cell_size = args.cell_size
    else:
        from learch_torch.tasks.footstep_heuristic.boards import draw_board

        board, _ = draw_board(args.terrain, np.random.default_rng(args.board_seed))
        heights, cell_size = board.heights, board.cell_size
    start = _floats(args.start, (2, 3), "start")
    start = start if len(start) == 3 else (*start, 0.0)
    goal = _floats(args.goal, (2,), "goal")
    robot = Biped() if args.robot == "biped" else Quadruped()
    t0 = time.perf_counter()
    lat = build_lattice(robot, heights, cell_size, cell=args.lattice_cell, headings=args.headings)
    t1 = time.perf_counter()
    h = make_heuristic(args, lat, heights, cell_size, goal, robot.name)
    weight = BEST_FIRST_WEIGHT if args.weight == "best-first" else float(args.weight)
    plan = plan_footsteps(lat, start, goal, radius=args.radius, foot=args.foot, heuristic=h, weight=weight)
    t2 = time.perf_counter()
    out = {
        "robot": robot.name,
        "cost": plan.cost,
        "steps": plan.num_steps,
        "expanded": plan.expanded,
        "lattice": {
            "states": lat.num_states,
            "edges": lat.num_edges,
            "shape": list(lat.shape),
            "cell": lat.cell,
        },
        "seconds": {"build": t1 - t0, "plan": t2 - t1},
        "body": plan.body.round(4).tolist(),
        "footholds": plan.footholds.round(4).tolist(),
        "stance": [("left", "right")[f] if f >= 0 else None for f in plan.stance.tolist()],
        "step_costs": plan.step_costs.round(4).tolist(),
    }
    odir = unused_dir(Path(args.out), ("plan.json", "plan.png"))  # an earlier plan there is kept
    if odir != Path(args.out):
        print(f"{args.out} holds an earlier plan; writing this one to {odir} instead")
    odir.mkdir(parents=True, exist_ok=True)
    (odir / "plan.json").write_text(json.dumps(out, indent=1))
    draw(heights, cell_size, plan, goal, args.radius, robot, odir / "plan.png")
    return out, odir


def draw(heights, cell_size, plan, goal, radius, robot, path: Path) -> None:
    """Draw ``plan`` over the height map into ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    h, w = heights.shape
    fig, ax = plt.subplots(figsize=(max(4.0, 8 * w / max(h, w)), max(3.0, 8 * h / max(h, w)) + 0.6))
    ax.imshow(heights, cmap="terrain", extent=(0, (w - 1) * cell_size, (h - 1) * cell_size, 0))
    ax.plot(plan.body[:, 0], plan.body[:, 1], "k-", lw=1, label="body")
    if robot.name == "biped":
        for (x, y), theta, f in zip(plan.footholds, plan.body[:, 2], plan.stance, strict=True):
            c, s = np.cos(theta), np.sin(theta)
            hl, hw = robot.foot_length / 2, robot.foot_width / 2
            corners = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]]) @ np.array([[c, s], [-s, c]])
            ax.add_patch(
                Polygon(corners + (x, y), closed=True, fill=False, color="r" if f == 0 else "b", lw=1)
            )
    else:
        feet = plan.footholds.reshape(-1, 2)
        ax.plot(feet[:, 0], feet[:, 1], "r.", ms=3, label="footholds")
    ax.add_patch(Circle(goal, radius, fill=False, color="lime", lw=1.5))
    ax.set_title(
        f"{robot.name}: {plan.num_steps} steps, cost {plan.cost:.2f}, {plan.expanded} expanded", fontsize=9
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line), plan and draw; the exit status (2 with one line on bad input)."""
    ap = argparse.ArgumentParser(
        prog="learch-plan-footsteps", description="Plan footsteps on a height map and draw them."
    )
    ap.add_argument("--version", action="version", version=version_line("learch-plan-footsteps"))
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--heights", help="(H, W) .npy heights in metres")
    src.add_argument("--board-seed", type=int, help="generate a footstep-task board with this seed")
    ap.add_argument(
        "--terrain",
        choices=["default", "rough", "walls", "walls-large", "walls-xl"],
        default="default",
        help="board family of --board-seed: the footstep task's boards, rougher ones, the same with impassable "
        "walls, or 4.5 x 2.25 m (9 x 4.5 m) boards with walls (use --lattice-cell 0.025 --headings 32)",
    )
    ap.add_argument("--cell-size", type=float, default=0.01, help="metres per height-map cell")
    ap.add_argument("--robot", choices=["biped", "quadruped"], default="biped")
    ap.add_argument("--start", required=True, help="x,y[,heading] body pose (m, rad)")
    ap.add_argument("--goal", required=True, help="x,y goal point (m)")
    ap.add_argument("--radius", type=float, default=0.15, help="goal region radius (m)")
    ap.add_argument(
        "--foot", choices=["left", "right"], default="right", help="biped stance foot at the start"
    )
    ap.add_argument(
        "--heuristic",
        default="euclidean",
        help="euclidean, engineered, learned (with --model), none, or a heuristic file: a checkpoint of "
        "learch-train task=footstep_heuristic (best.pt) or a learned.pt of bench_footstep_heuristic.py",
    )
    ap.add_argument(
        "--model",
        help="the learned heuristic of --heuristic learned: best.pt of learch-train task=footstep_heuristic "
        "or learned.pt of bench_footstep_heuristic.py (read with weights_only: no code runs)",
    )
    ap.add_argument(
        "--scale",
        type=float,
        default=None,
        help="scale of the engineered heuristic (0.3), or a scale replacing the learned heuristic's own",
    )
    ap.add_argument("--weight", default="1.0", help="heuristic weight, or best-first")
    ap.add_argument("--lattice-cell", type=float, default=0.05)
    ap.add_argument("--headings", type=int, default=16)
    ap.add_argument("--out", default="outputs/plan_footsteps")
    args = ap.parse_args(argv)
    try:
        out, odir = run(args)
    except (ValueError, TypeError, RuntimeError) as exc:  # NoPathError (unreachable goal) is a RuntimeError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{out['robot']}: {out['steps']} steps, cost {out['cost']:.3f}, {out['expanded']} expanded; "
        f"lattice {out['lattice']['states']} states, build {out['seconds']['build']:.2f} s, "
        f"plan {out['seconds']['plan']:.2f} s -> {odir}/plan.json, plan.png"
    )
    return 0
