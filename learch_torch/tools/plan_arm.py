"""``learch-plan-arm``: plan one arm motion with CHOMP (thesis chapter 10) and write what came of it.

    learch-plan-arm start=table_near goal=shelf_high
    learch-plan-arm start=[0,0,0,0,0,0,0] goal=cupboard_low arm.planner.config.method=hmc
    learch-plan-arm start=table_near goal=shelf_high scene=my_scene.yaml init=rrt

The planner is ``conf/arm/wam.yaml`` (config group ``arm``). Into the run directory go ``trajectory.json``
(joint angles of every waypoint, ends included, and the dense check's verdict), ``poses.png`` (arm poses along
the trajectory among the scene's boxes, from two viewpoints), ``joints.png`` (joint traces with their limits,
as Fig. 10.5) and TensorBoard curves of the objective under ``tb/``; a run directory that already holds a plan
is kept and the new one goes to DIR-2 (-3, ...), as it says. Bad input (an unknown configuration name,
the wrong number of joint values, values outside the limits or not finite, a bad thread count or scene file)
ends with a one-line ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import hydra
import numpy as np
import torch
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch.utils.tensorboard import SummaryWriter

from learch_torch.chomp import INITS, ArmPlanner, joint_traces, load_scene, pose_picture
from learch_torch.cli import CONFIG_DIR, guard, run_hydra_tool
from learch_torch.io.output_dirs import unused_dir


def _spec(name: str, value) -> str | list[float]:
    """A configuration name, or a list of finite joint angles."""
    value = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
    if isinstance(value, str):
        return value
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{name} must be a configuration name or a list of joint angles, got {value!r}")
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ValueError(f"{name} has a value that is not a number: {value!r}") from None
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} has a value that is not finite: {value!r}")
    return out


def build_planner(cfg: DictConfig) -> ArmPlanner:
    """The planner of ``cfg.arm.planner``, with ``cfg.scene`` (a scene file, fitted grid) and ``cfg.threads``."""
    kwargs = {}
    threads = cfg.get("threads")
    if threads is not None:
        if threads != "auto" and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 0):
            raise ValueError(
                f"threads must be a non-negative integer (0: torch's default) or auto, got {threads!r}"
            )
        kwargs["threads"] = threads
    if cfg.get("scene"):
        kwargs["scene"] = load_scene(str(cfg.scene))
        kwargs["grid"] = None  # a grid fitted to the user's scene
    try:
        return instantiate(cfg.arm.planner, _partial_=True)(**kwargs)
    except InstantiationException as err:  # a bad value inside the planner's config
        cause = err.__cause__
        if isinstance(cause, (ValueError, TypeError)):
            raise ValueError(str(cause)) from None
        raise


def plan(cfg: DictConfig) -> dict:
    """Plan from ``cfg.start`` to ``cfg.goal`` and write the outputs into ``cfg.out_dir``; returns the summary."""
    init = cfg.get("init")
    if init is not None and init not in INITS:
        raise ValueError(f"init must be one of {list(INITS)}, got {init!r}")
    seed = cfg.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    start_spec, goal_spec = _spec("start", cfg.start), _spec("goal", cfg.goal)
    planner = build_planner(cfg)
    start, goal = planner.configuration(start_spec), planner.configuration(goal_spec)
    result, report = planner.plan(start, goal, seeds=torch.tensor([seed]), init=init)
    out = unused_dir(Path(cfg.out_dir), ("trajectory.json", "poses.png"))  # an earlier plan there is kept
    if out != Path(cfg.out_dir):
        print(f"{cfg.out_dir} holds an earlier plan; writing this one to {out} instead")
    out.mkdir(parents=True, exist_ok=True)

    traj = result.trajectory[0].detach().cpu().double().numpy()  # (T, m)
    lo, hi = (t.detach().cpu().double().numpy() for t in planner.robot.limits(result.trajectory))
    summary = {
        "start": start_spec,
        "goal": goal_spec,
        "method": planner.config.method,
        "init": init or planner.init,
        "iterations": planner.config.iterations,
        "iterations_run": result.iterations,
        "success": bool(report.success[0]),
        "collision_free": bool(report.collision_free[0]),
        "within_limits": bool(report.within_limits[0]),
        "min_clearance": float(report.min_clearance[0]),
        "objective": float(result.objective[0]),
        "prior": float(result.prior[0]),
        "obstacle": float(result.obstacle[0]),
        "first_free_iteration": int(result.first_free[0]),
        "restarts": int(result.restarts[0]),
        "chains": result.chains,
        "chain": int(result.chain[0]),
        "rrt_used": bool(result.rebased[0]) if result.rebased is not None else False,
        "margin": planner.checker.margin,
        "threads": planner.threads,
        "seconds": result.seconds,
        "cpu_seconds": result.cpu_seconds,
    }
    record = {
        **summary,
        "joint_names": planner.robot.joint_names,
        "lower": lo.tolist(),
        "upper": hi.tolist(),
        "trajectory": traj.tolist(),
        "urdf": planner.robot.urdf_path,
        "boxes": planner.scene.to_dict(),
    }
    (out / "trajectory.json").write_text(json.dumps(record, indent=1))

    idx = np.unique(np.linspace(0, traj.shape[0] - 1, int(cfg.frames)).round().astype(int))
    with torch.no_grad():
        pts = planner.robot.body_points(result.trajectory[0, idx]).cpu().double().numpy()
    verdict = "collision-free" if summary["success"] else "IN COLLISION or outside limits"
    title = f"{start_spec} -> {goal_spec}  {summary['method']}: {verdict}"
    cv2.imwrite(
        str(out / "poses.png"),
        pose_picture(planner.scene, pts, planner.robot.point_radius.numpy(), title=title),
    )
    cv2.imwrite(str(out / "joints.png"), joint_traces(traj, lo, hi, planner.robot.joint_names))

    with SummaryWriter(str(out / "tb")) as writer:
        for key in ("objective", "prior", "obstacle", "clearance"):
            for k, v in enumerate(result.history[key][:, 0].tolist()):
                writer.add_scalar(f"plan/{key}", v, k)
    print(json.dumps(summary))
    return summary


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="plan_arm")
def _plan(cfg: DictConfig) -> None:
    guard(plan, cfg)


def main() -> None:
    """The console script: ``--help`` lists the keys of ``conf/plan_arm.yaml``, ``--version`` the package's
    version; bad input (see above) gets one line ``error: ...`` and exit status 2, before Hydra starts where
    it is a mistyped key."""
    run_hydra_tool("plan_arm", _plan)
