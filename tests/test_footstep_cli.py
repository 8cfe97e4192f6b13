"""train -> resume -> evaluate -> predict for task=footstep through the real command line, on tiny boards.

Needs the task-agnostic applications (``learch-predict`` answering any Task's queries); skipped until
they are in.
"""

import json

import numpy as np
import pytest
from helpers import run_script

from learch_torch.tasks.footstep import GeneratedData, generate_split, write_split

predict_app = pytest.importorskip("learch_torch.apps.predict")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not hasattr(predict_app, "APP_KEYS"), reason="needs the generic Task applications"),
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("footstep")
    cfg = GeneratedData(
        num_train=1, num_val=1, num_test=1, sequences_per_board=1, length=1.2, width=0.8, max_steps=8, seed=5
    )
    for split in ("train", "val", "test"):
        write_split(root, split, generate_split(cfg, split))
    return root


def test_train_resume_evaluate_predict(tiny, tmp_path):
    run_dir = tmp_path / "run"
    common = [
        "task=footstep",
        f"task.data.root={tiny}",
        "regressor.steps=20",
        "regressor.members=2",
        "logger.images_every=1",
        f"hydra.run.dir={run_dir}",
    ]
    run_script("train.py", *common, "trainer.iterations=2", threads=1)
    ck = run_dir / "checkpoints" / "last.pt"
    assert ck.is_file() and (run_dir / "checkpoints" / "best.pt").is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(next((run_dir / "tb").glob("events.out.tfevents.*"))))
    acc.Reload()
    for tag in ("val/objective", "val/foothold_error_cm", "val/within_2cm", "val/regret"):
        assert tag in acc.Tags()["scalars"], tag
    assert "val/costmap_0" in acc.Tags()["images"]

    run_script("train.py", *common, "trainer.iterations=3", "trainer.resume=true", threads=1)
    from learch_torch.io.checkpoint import load_checkpoint

    assert load_checkpoint(ck)["iteration"] == 3

    proc = run_script("evaluate.py", f"checkpoint={ck}", f"task.data.root={tiny}", "split=test", threads=1)
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"foothold_error_cm", "within_2cm", "regret", "baseline_nominal"} <= set(metrics)
    assert {"regret", "within_2cm"} <= set(
        metrics["baseline_nominal"]
    )  # the rule docs/footstep.md compares with

    board = next((tiny / "test").glob("*.npy"))
    step = json.loads(board.with_suffix(".json").read_text())["sequences"][0][0]
    stance = json.dumps(step["stance"]).replace(" ", "")
    out = tmp_path / "pred"
    queries = tmp_path / "q.json"
    query = {"heights": board.name, "cell_size": 0.01, "stance": step["stance"], "heading": step["heading"]}
    queries.write_text(
        json.dumps([{**query, "foot": step["foot"]}, {**query, "foot": step["foot"], "steps": 3}])
    )
    (tmp_path / board.name).write_bytes(board.read_bytes())  # relative file names resolve beside the queries
    run_script("predict.py", f"checkpoint={ck}", f"queries={queries}", f"out_dir={out}", threads=1)
    preds = json.loads((out / "predictions.json").read_text())
    assert len(preds) == 2 and "steps" not in preds[0] and len(preds[1]["steps"]) == 3
    assert (out / "decision_0.png").is_file() and (out / "sequence_1.png").is_file()

    # single-query keys (the footstep task's query_keys, read from the checkpoint)
    args = [f"checkpoint={ck}", f"heights={board}", "cell_size=0.01", f"stance={stance}"]
    args += [f"heading={step['heading']}", f"foot={step['foot']}", f"out_dir={out}"]
    run_script("predict.py", *args, "steps=5", threads=1)
    pred = json.loads((out / "prediction.json").read_text())
    assert len(pred["foothold"]) == 2 and len(pred["steps"]) == 5
    assert np.linalg.norm(np.array(pred["foothold"]) - np.array(step["chosen"])) < 0.25  # inside the square
    assert (out / "decision.png").is_file() and (out / "sequence.png").is_file()

    bad = run_script("predict.py", *args[:-2], "foot=9", f"out_dir={out}_bad", check=False)
    assert bad.returncode == 2 and "foot must be an index 0-3" in bad.stderr and "Traceback" not in bad.stderr
