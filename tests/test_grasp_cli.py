"""train -> resume -> evaluate -> predict (one query and a queries file) -> distil for task=grasp through the
real command line, on three tiny objects with a coarse 4 x 3 x 2 preshape grid.

The PCA fitted on the training split travels in the checkpoint (``task_state``): evaluation runs on a folder that
holds only the test split and prediction runs after the data folder is gone, so both must use the checkpoint's
projection; the predicted fingertips are checked against the hand's own forward kinematics.
"""

import json
import shutil

import numpy as np
import pytest
import torch
from helpers import run_script, tensorboard_tags, write_splits
from test_grasp_task import SMALL as TASK_SMALL

from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.grasp import BarrettHand, GraspTask

pytestmark = pytest.mark.slow

# the grasp task tests' tiny settings, with the command line's (and GraspTask's) default contact features
SMALL = {**TASK_SMALL, "contact_features": True}
OVERRIDES = [
    "task.preshapes.rolls=4",
    "task.preshapes.spreads=3",
    "task.preshapes.standoffs=2",
    "task.voxel=0.006",
    "task.rays.tip_rings=1",
    "task.rays.tip_ring_size=4",
    "task.rays.palm_grid=2",
    "task.rays.palm_cone=4",
    "task.pca_dim=5",
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("grasp_cli") / "data"
    gen = {"num_train": 2, "num_val": 1, "num_test": 1, "approaches_per_object": 1, "seed": 11}
    return write_splits(GraspTask(data={"generated": gen}, **SMALL), root)


def run(script, *args, check=True):
    return run_script(script, *args, check=check, threads=1)


def test_train_resume_evaluate_predict_distill(tiny, tmp_path):
    run_dir = tmp_path / "run"
    common = ["task=grasp", f"task.data.root={tiny}", *OVERRIDES, f"hydra.run.dir={run_dir}"]
    common += ["regressor.hidden=3", "regressor.members=2", "regressor.steps=20", "logger.images_every=1"]
    run("train.py", *common, "trainer.iterations=2")
    ck = run_dir / "checkpoints" / "last.pt"
    assert ck.is_file() and (run_dir / "checkpoints" / "best.pt").is_file()
    state = load_checkpoint(ck)
    pca = state["task_state"]["pca"]
    assert np.asarray(pca["components"]).shape == (5, 3 * 5 + 8)  # 5 directions of 3 x 5 tip + 8 palm rays
    tags = tensorboard_tags(run_dir)
    for tag in ("val/objective", "val/fingertip_loss_cm", "val/force_closure"):
        assert tag in tags["scalars"], tag
    assert any(t.startswith("val/") for t in tags["images"])

    run("train.py", *common, "trainer.iterations=3", "trainer.resume=true")
    assert load_checkpoint(ck)["iteration"] == 3

    # evaluation on a folder with the test split only: the PCA can come from the checkpoint alone
    only_test = tmp_path / "only_test"
    shutil.copytree(tiny / "test", only_test / "test")
    proc = run("evaluate.py", f"checkpoint={ck}", f"task.data.root={only_test}", "split=test")
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    assert metrics["examples"] == 1 and {"fingertip_loss_cm", "force_closure", "objective"} <= set(metrics)
    assert 0 <= metrics["fingertip_loss_cm"] < 60 and metrics["force_closure"] in (0.0, 1.0)

    student = tmp_path / "student.pt"
    proc = run("distill.py", f"checkpoint={ck}", f"out={student}", "steps=50", "samples=40", "hidden=4")
    assert json.loads(proc.stdout.strip().splitlines()[-1])["examples"] == 1
    run("evaluate.py", f"checkpoint={student}", f"task.data.root={only_test}", "split=test")

    # prediction after the data folder is gone: object and approach on the command line, and a queries file
    mesh = next((only_test / "test").glob("*.obj"))
    gone = tiny.with_name("moved")
    tiny.rename(gone)
    try:
        out = tmp_path / "pred"
        run("predict.py", f"checkpoint={ck}", f"object={mesh}", "approach=[0,0,-1]", f"out_dir={out}")
        pred = json.loads((out / "prediction.json").read_text())
        assert (out / "grasp.png").is_file() and 0 <= pred["cell"] < 24
        assert set(pred["preshape"]) == {"roll", "spread", "standoff"} and len(pred["joints"]) == 8
        assert pred["approach"] == [0.0, 0.0, -1.0] and isinstance(pred["force_closure"], bool)
        # the answered joints put the fingertips where the answer says, up to the hand frame: compare the
        # fingertips' pairwise distances with forward kinematics of the actuated values (independent of pose)
        hand = BarrettHand()
        q = pred["joints"]
        act = torch.tensor([[q["bh/j11"], q["bh/j12"], q["bh/j22"], q["bh/j32"]]], dtype=torch.float64)
        fk = hand.fingertips(act)[0].numpy()
        tips = np.asarray(pred["fingertips"])
        np.testing.assert_allclose(
            np.linalg.norm(tips[:, None] - tips[None], axis=-1),
            np.linalg.norm(fk[:, None] - fk[None], axis=-1),
            atol=2e-4,
        )

        queries = tmp_path / "q" / "queries.json"
        queries.parent.mkdir()
        shutil.copy(mesh, queries.parent / "obj.obj")  # relative names resolve beside the queries file
        queries.write_text(
            json.dumps(
                [{"object": "obj.obj", "approach": [0, 0, -1]}, {"object": "obj.obj", "approach": [1, 0, 0]}]
            )
        )
        out2 = tmp_path / "pred2"
        run("predict.py", f"checkpoint={ck}", f"queries={queries}", f"out_dir={out2}")
        preds = json.loads((out2 / "predictions.json").read_text())
        assert (
            len(preds) == 2 and preds[0]["cell"] == pred["cell"] and preds[1]["approach"] == [1.0, 0.0, 0.0]
        )
        assert (out2 / "grasp_0.png").is_file() and (out2 / "grasp_1.png").is_file()

        bad = run(
            "predict.py",
            f"checkpoint={ck}",
            f"object={mesh}",
            "approach=[0,0,0]",
            f"out_dir={out}",
            check=False,
        )
        assert (
            bad.returncode == 2
            and "approach is the zero vector" in bad.stderr
            and "Traceback" not in bad.stderr
        )
    finally:
        gone.rename(tiny)
