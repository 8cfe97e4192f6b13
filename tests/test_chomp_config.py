"""The task=arm configs compose, their end configurations are valid, and the planning script runs."""

import json
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

ROOT = Path(__file__).resolve().parents[1]


def _compose(overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name="plan_arm", overrides=overrides)


def test_benchmark_end_configurations_are_collision_free_and_within_limits():
    cfg = _compose(["task.planner.config.iterations=1"])
    planner = instantiate(cfg.task.planner)
    assert len(planner.configurations) == 15
    ends = torch.stack([planner.configuration(n) for n in planner.configurations])
    report = planner.checker.check(ends.unsqueeze(1).repeat(1, 2, 1).double())
    assert report.success.all(), [
        n for n, ok in zip(planner.configurations, report.success, strict=True) if not ok
    ]
    with pytest.raises(ValueError, match="unknown configuration"):
        planner.configuration("kitchen_sink")


@pytest.mark.slow
def test_plan_script_writes_trajectory_pictures_and_curves(tmp_path):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import plan_arm
    finally:
        sys.path.pop(0)
    cfg = _compose(
        [
            "start=table_near",
            "goal=[0.0,0.3,0.0,1.0,0.0,0.0,0.0]",
            "task.planner.config.iterations=5",
            "task.planner.config.method=hmc",
            "task.planner.prior.waypoints=12",
            f"out_dir={tmp_path}",
        ]
    )
    summary = plan_arm.plan(cfg)
    assert summary["method"] == "hmc" and summary["iterations"] == 5
    record = json.loads((tmp_path / "trajectory.json").read_text())
    assert len(record["trajectory"]) == 14 and len(record["trajectory"][0]) == 7
    assert record["boxes"] and record["urdf"].endswith("wam.urdf")
    for name in ("poses.png", "joints.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
