"""The README's Python API example, run as it is written (in a temporary folder, shrunk by its own settings)."""

from __future__ import annotations

import os
import re

import numpy as np
from helpers import ROOT

# Kept character for character equal to the README's block that starts with this comment (checked below).
EXAMPLE = """\
# Python API: build a task, train, load the checkpoint, predict
import cv2
import numpy as np
from hydra import compose, initialize_config_dir

from learch_torch.apps.common import load_trained
from learch_torch.apps.train import train
from learch_torch.cli import CONFIG_DIR
from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.world import generate_world

# 1. Objects in code: a task (generated data here; data={"root": DIR} reads your folder), a learner, a trainer.
task = NavigationTask(data={"generated": {"num_train": 4, "num_val": 2, "size": 48}}, loss_scale=0.1)
learner = ExponentiatedLearch(
    regressor=MLPEnsembleRegressor(members=2, hidden=8, steps=40), step_size=StepSize("sqrt", 1.0)
)
result = Trainer(iterations=3, checkpoint_dir="", progress=False).fit(
    learner, task.examples("train"), task.examples("val"), hooks=task
)
print(result.history[-1]["val/path_match"])  # metrics per iteration; result.model is the cost function

# 2. The same run as learch-train does it: the shipped config with KEY=VALUE overrides, into a run folder
#    (checkpoints/{last,best}.pt, config.yaml). Outside a Hydra run, give the checkpoint folder and logger.
with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
    cfg = compose("train", overrides=[
        "task.data.generated.num_train=4", "task.data.generated.num_val=2", "task.data.generated.size=48",
        "trainer.iterations=3", "regressor.members=2", "regressor.steps=40",
        "trainer.checkpoint_dir=run/checkpoints", "logger=none",
    ])
summary = train(cfg, run_dir="run")
print(summary["best"]["iteration"], summary["best"]["val/objective"])

# 3. A checkpoint alone rebuilds the task and the cost function; predict on a new image.
trained = load_trained("run/checkpoints/best.pt", device="cpu")  # device="cuda": costs on the GPU
image = generate_world(64, np.random.default_rng(7)).image  # (H, W, 3) uint8 RGB
cv2.imwrite("map.png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
pred = trained.task.predict(trained.model, {"image": "map.png", "start": [2, 3], "goal": [60, 58]})
print(pred.answer["cost"], len(pred.answer["path"]))  # also pred.pictures["overlay"], ["costmap"]: RGB arrays

# 4. Lower level: the learned (H, W) cost map (evaluated in tiles: bounded memory) and an A* plan on it.
costs = trained.task.cost_map(trained.model, image)
plan = trained.task.plan_image(trained.model, image, (2, 3), (60, 58))
assert np.isclose(plan["cost"], pred.answer["cost"])
"""


def test_readme_python_example_runs(tmp_path, one_torch_thread):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        namespace: dict = {}
        exec(compile(EXAMPLE, "README-python-api", "exec"), namespace)
    finally:
        os.chdir(cwd)
    assert (tmp_path / "run" / "checkpoints" / "best.pt").is_file()
    pred = namespace["pred"]
    assert pred.answer["path"][0] == [2, 3] and pred.answer["path"][-1] == [60, 58]
    assert namespace["costs"].shape == (64, 64) and np.all(namespace["costs"] > 0)


def test_readme_holds_the_same_example():
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    ours = [b for b in blocks if b.startswith(EXAMPLE.splitlines()[0])]
    assert ours, "README.md lost its Python API example"
    assert ours[0] == EXAMPLE
