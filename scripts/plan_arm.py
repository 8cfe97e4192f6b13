"""Plan one arm motion with CHOMP (thesis chapter 10) and write what came of it.

    python scripts/plan_arm.py start=table_near goal=shelf_high
    python scripts/plan_arm.py start=[0,0,0,0,0,0,0] goal=cupboard_low task.planner.config.method=hmc

Into the run directory go ``trajectory.json`` (joint angles of every waypoint, ends included, and the dense
check's verdict), ``poses.png`` (arm poses along the trajectory among the scene's boxes, from two viewpoints),
``joints.png`` (joint traces with their limits, as Fig. 10.5) and TensorBoard curves of the objective under
``tb/``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import hydra
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torch.utils.tensorboard import SummaryWriter

from learch_torch.chomp import ArmPlanner, joint_traces, pose_picture


def _spec(value) -> str | list[float]:
    value = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
    return value if isinstance(value, str) else [float(v) for v in value]


def plan(cfg: DictConfig) -> dict:
    """Plan from ``cfg.start`` to ``cfg.goal`` and write the outputs into ``cfg.out_dir``; returns the summary."""
    if int(cfg.get("threads", 0)):
        torch.set_num_threads(int(cfg.threads))
    planner: ArmPlanner = instantiate(cfg.task.planner)
    start_spec, goal_spec = _spec(cfg.start), _spec(cfg.goal)
    start, goal = planner.configuration(start_spec), planner.configuration(goal_spec)
    result, report = planner.plan(start, goal, seeds=torch.tensor([int(cfg.seed)]))
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)

    traj = result.trajectory[0].detach().cpu().double().numpy()  # (T, m)
    lo, hi = (t.detach().cpu().double().numpy() for t in planner.robot.limits(result.trajectory))
    summary = {
        "start": start_spec,
        "goal": goal_spec,
        "method": planner.config.method,
        "iterations": planner.config.iterations,
        "success": bool(report.success[0]),
        "collision_free": bool(report.collision_free[0]),
        "within_limits": bool(report.within_limits[0]),
        "min_clearance": float(report.min_clearance[0]),
        "objective": float(result.objective[0]),
        "prior": float(result.prior[0]),
        "obstacle": float(result.obstacle[0]),
        "first_free_iteration": int(result.first_free[0]),
        "restarts": int(result.restarts[0]),
        "seconds": result.seconds,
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


@hydra.main(version_base="1.3", config_path="../conf", config_name="plan_arm")
def main(cfg: DictConfig) -> None:
    plan(cfg)


if __name__ == "__main__":
    main()
