"""The arm planner configs (conf/arm/wam.yaml via plan_arm.yaml) compose, their end configurations are valid, and the planning script runs."""

import json
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from learch_torch.chomp import torch_threads
from learch_torch.tools import plan_arm
from tests.helpers import run_script

# one torch thread: the batches are small, and a second thread only waits on a busy machine
pytestmark = pytest.mark.usefixtures("one_torch_thread")

ROOT = Path(__file__).resolve().parents[1]


def _plan_arm():
    return plan_arm


def _compose(overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name="plan_arm", overrides=overrides)


def test_benchmark_end_configurations_are_collision_free_and_within_limits():
    cfg = _compose(["arm.planner.config.iterations=1"])
    planner = instantiate(cfg.arm.planner)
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
    plan_arm = _plan_arm()
    cfg = _compose(
        [
            "start=table_near",
            "goal=[0.0,0.3,0.0,1.0,0.0,0.0,0.0]",
            "arm.planner.config.iterations=5",
            "arm.planner.config.method=hmc",
            "arm.planner.prior.waypoints=12",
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
    plan_arm.plan(cfg)  # planning again into the same folder keeps the first plan and writes beside it
    assert json.loads((tmp_path / "trajectory.json").read_text()) == record
    assert json.loads((tmp_path.parent / f"{tmp_path.name}-2" / "trajectory.json").read_text())["trajectory"]


def test_the_arm_planner_settings_are_apart_from_the_arm_learning_task():
    """plan_arm composes the planner settings (conf/arm) and no task; task=arm is the learning task."""
    learning = (ROOT / "conf" / "task" / "arm.yaml").read_text()
    assert "_target_: learch_torch.tasks.arm.ArmTask" in learning
    cfg = _compose([])
    assert "task" not in cfg and cfg.arm.planner.init == "auto" and cfg.arm.planner.threads == "auto"


@pytest.mark.parametrize(
    "override, message",
    [
        ("start=kitchen_sink", "unknown configuration 'kitchen_sink'"),
        ("start=[0,0,0]", "needs 7 values, got 3"),
        ("goal=[3,0,0,0,0,0,0]", r"joint 0 \(wam/j1\) = 3.0000 is outside its limits"),
        ("start=[nan,0,0,0,0,0,0]", "not finite"),
        ("threads=-1", "threads must be a non-negative integer"),
        ("init=sideways", "init must be one of"),
        ("scene=/no/such/scene.yaml", "scene file not found"),
    ],
)
def test_bad_plan_inputs_raise_one_clear_error(override, message, tmp_path):
    cfg = _compose([override, f"out_dir={tmp_path}", "arm.planner.config.iterations=1"])
    with pytest.raises(ValueError, match=message):
        _plan_arm().plan(cfg)


@pytest.mark.slow
def test_plan_script_bad_input_is_one_line_and_exit_status_2():
    proc = run_script(
        "plan_arm.py", "start=[0,0,0,0,0,0,nan]", "hydra.run.dir=/tmp/learch_plan_arm_bad", check=False
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: start has a value that is not finite: [0, 0, 0, 0, 0, 0, nan]"
    ]


def test_thread_setting_is_scoped():
    before = torch.get_num_threads()  # 1 (the module's fixture)
    with torch_threads(2):
        assert torch.get_num_threads() == 2
    assert torch.get_num_threads() == before
    with pytest.raises(ValueError, match="non-negative integer"):
        with torch_threads(-1):
            pass


def test_auto_threads_follow_the_free_cores(monkeypatch):
    """arm.planner.threads=auto: each plan gets the cores other processes left free (the trainer's governor, here
    on a scripted machine where the other processes hold one of two cores, then none); bad values are refused."""
    import learch_torch.threads as governor

    cfg = _compose(["arm.planner.threads=auto", "arm.planner.prior.waypoints=8"])
    planner = instantiate(cfg.arm.planner)
    assert planner.threads == "auto"
    state = {"wall": 0.0, "busy": 0.0, "others": 0.0}

    def advance(self):  # one more second, in which the other processes used state["others"] cores
        state["wall"] += 1.0
        state["busy"] += state["others"]
        return state["wall"], state["busy"], 0.0  # (wall, busy seconds of the usable CPUs, own CPU seconds)

    monkeypatch.setattr(governor, "_usable_cpus", lambda: {0, 1})
    monkeypatch.setattr(governor.ThreadGovernor, "_sample", advance)
    planner._governor = governor.ThreadGovernor(2)
    state["others"] = 1.0  # one core held by another process
    assert planner.thread_count() == 1
    state["others"] = 0.0
    assert planner.thread_count() == 2
    from learch_torch.chomp import ArmPlanner

    with pytest.raises(ValueError, match="non-negative integer or auto, got 'many'"):
        ArmPlanner(planner.robot, planner.scene, planner.grid, planner.objective.prior, threads="many")


@pytest.mark.slow
def test_plan_with_a_scene_file_fits_the_grid_to_it(tmp_path):
    cfg = _compose(
        [
            "start=home",
            "goal=[0.0,0.3,0.0,1.0,0.0,0.0,0.0]",
            "scene=conf/arm/scenes/pillar_shelf.yaml",
            "init=line",
            "arm.planner.config.iterations=3",
            "arm.planner.prior.waypoints=8",
            f"out_dir={tmp_path}",
        ]
    )
    summary = _plan_arm().plan(cfg)
    record = json.loads((tmp_path / "trajectory.json").read_text())
    assert summary["init"] == "line" and summary["threads"] == "auto"
    assert [b["name"] for b in record["boxes"]][-1] == "pillar" and len(record["boxes"]) == 15
