"""Every learner is a Hydra option that trains, logs, checkpoints, resumes and predicts like the default one, through
the real command line (one Hydra multirun process trains all learners; a second resumes them all)."""

import json

import pytest
from helpers import ROOT, run_script
from hydra import compose, initialize_config_dir

from learch_torch.apps.predict import predict, query_overrides
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.navigation import GeneratedData, generate_split
from learch_torch.tasks.navigation.folder import write_split

LEARNERS = ("exp_learch", "additive", "loglinear", "linear_mmp", "mmpboost", "bundle")


def run(script, *args):
    return run_script(script, *args, threads=1)


@pytest.mark.slow
def test_every_learner_trains_resumes_and_predicts(tmp_path):
    data = tmp_path / "data"
    cfg = GeneratedData(num_train=2, num_val=1, num_test=1, size=24, paths_per_map=2, seed=4)
    for split in ("train", "val", "test"):
        write_split(data, split, generate_split(cfg, split))
    sweep = tmp_path / "sweep"
    common = [
        "-m",
        f"learner={','.join(LEARNERS)}",
        f"task.data.root={data}",
        "regressor.steps=10",
        "regressor.members=2",
        "trainer.progress=false",
        "logger.images_every=1",
        f"hydra.sweep.dir={sweep}",
        "hydra.sweep.subdir=${hydra.job.num}",  # jobs are numbered in the order of the learner list
    ]
    run("train.py", *common, "trainer.iterations=2")
    run("train.py", *common, "trainer.iterations=3", "trainer.resume=true")
    image = sorted((data / "test").glob("*.png"))[0]
    for num, learner in enumerate(LEARNERS):
        run_dir = sweep / str(num)
        ck = load_checkpoint(run_dir / "checkpoints" / "last.pt")
        assert (
            ck["iteration"] == 3 and learner.split("_")[0] in ck["config"]["learner"]["_target_"].lower()
        ), learner
        assert [r["iteration"] for r in ck["history"]] == [0, 1, 2, 3], learner
        assert (run_dir / "checkpoints" / "best.pt").is_file() and list((run_dir / "tb").glob("events.*"))
        out = tmp_path / "pred" / learner
        args = [
            f"checkpoint={run_dir / 'checkpoints' / 'last.pt'}",
            f"image={image}",
            "start=[0,0]",
            "goal=[23,23]",
        ]
        if learner == "mmpboost":  # the most composite model, through the real command line
            run("predict.py", *args, f"out_dir={out}")
        else:  # the same application function the command line calls, in this process (faster)
            with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
                predict(compose("predict", overrides=query_overrides([*args, f"out_dir={out}"])))
        pred = json.loads((out / "prediction.json").read_text())
        assert pred["path"][0] == [0, 0] and pred["path"][-1] == [23, 23] and pred["cost"] > 0, learner
