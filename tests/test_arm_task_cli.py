"""task=arm through the real command line on tiny settings, learner defaults (no novelty prior, the task's
own default): train (TensorBoard scalars and pictures) -> resume
-> evaluate on a folder -> predict a start/goal query in a scene file (trajectory JSON, pictures) -> a bad query
is one line with exit 2."""

import json

import numpy as np
import pytest
import yaml
from helpers import run_script

from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.arm import ArmTask

pytestmark = pytest.mark.slow

TINY = {
    "grid": {"lower": [-0.6, -1.0, -0.4], "upper": [1.2, 1.0, 1.4], "voxel": 0.2},
    "chomp": {"waypoints": 6, "iterations": 20, "max_iterations": 40, "restart_every": 20, "voxel": 0.08},
}
OVERRIDES = [
    "task.grid.voxel=0.2",
    "task.grid.lower=[-0.6,-1.0,-0.4]",
    "task.grid.upper=[1.2,1.0,1.4]",
    "task.chomp.waypoints=6",
    "task.chomp.iterations=20",
    "task.chomp.max_iterations=40",
    "task.chomp.restart_every=20",
    "task.chomp.voxel=0.08",
    "regressor.hidden=4",
    "regressor.members=2",
    "regressor.steps=20",
]


def run(script, *args, check=True):
    return run_script(script, *args, check=check, threads=1)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("arm_cli") / "data"
    gen = {"num_train": 1, "num_val": 1, "num_test": 1, "problems_per_scene": 2, "seed": 3}
    task = ArmTask(data={"generated": gen}, **TINY)
    for split in ("train", "val", "test"):
        task.data_format.write_split(root, split, task.records(split))
    return root


def test_train_resume_evaluate_predict(tiny, tmp_path):
    run_dir = tmp_path / "run"
    common = [
        "task=arm",
        f"task.data.root={tiny}",
        "task.preference=above",
        *OVERRIDES,
        f"hydra.run.dir={run_dir}",
    ]
    run("train.py", *common, "trainer.iterations=2", "logger.images_every=1")
    ck = run_dir / "checkpoints" / "last.pt"
    assert ck.is_file() and (run_dir / "checkpoints" / "best.pt").is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(next((run_dir / "tb").glob("events.out.tfevents.*"))))
    acc.Reload()
    for tag in ("val/objective", "val/path_distance_cm", "val/preference_ratio", "val/success"):
        assert tag in acc.Tags()["scalars"], tag
    assert any(t.startswith("val/") for t in acc.Tags()["images"])

    run("train.py", *common, "trainer.iterations=3", "trainer.resume=true")
    state = load_checkpoint(ck)
    assert state["iteration"] == 3
    # the task's own defaults (conf/task/arm.yaml learner_defaults, trainer_defaults): exp LEARCH without its novelty prior
    assert state["config"]["learner"]["novelty"] == 0.0 and state["model"]["prior"] is None
    assert state["config"]["trainer"]["monitor"] == "val/path_distance_cm"

    proc = run("evaluate.py", f"checkpoint={ck}", f"task.data.root={tiny}", "split=test")
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    assert 0 <= metrics["path_distance_cm"] < 100 and 0 <= metrics["success"] <= 1

    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump([{"name": "block", "center": [0.6, 0.3, 0.3], "size": [0.2, 0.2, 0.2]}]))
    out = tmp_path / "pred"
    run("predict.py", f"checkpoint={ck}", f"scene={scene}", "start=home", "goal=table_near", f"out_dir={out}")
    answer = json.loads((out / "prediction.json").read_text())
    traj = np.asarray(answer["trajectory"])
    assert traj.shape == (8, 7)  # 6 free waypoints and the ends
    np.testing.assert_allclose(traj[0], 0.0, atol=1e-6)
    assert (
        isinstance(answer["success"], bool)
        and (out / "poses.png").is_file()
        and (out / "joints.png").is_file()
    )

    bad = run(
        "predict.py",
        f"checkpoint={ck}",
        "start=home",
        "goal=[0,0,0]",
        f"out_dir={tmp_path / 'bad'}",
        check=False,
    )
    assert bad.returncode == 2
    assert "query goal: waypoint 0 has 3 joint values" in bad.stderr and "Traceback" not in bad.stderr
