"""Navigation's loss field against a brute-force distance, and the same training run twice in two processes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from learch_torch.tasks.navigation.loss import hamming_loss_field, path_distance


def test_path_distance_is_the_exact_euclidean_distance() -> None:
    rng = np.random.default_rng(3)
    path = rng.integers(0, 23, size=(9, 2))
    d = path_distance((23, 31), path)
    rows, cols = np.mgrid[0:23, 0:31]
    brute = np.sqrt(
        ((rows[..., None] - path[:, 0]) ** 2 + (cols[..., None] - path[:, 1]) ** 2).min(axis=-1).astype(float)
    )
    assert d.dtype == np.float64
    np.testing.assert_allclose(d, brute, rtol=0, atol=1e-12)
    loss = hamming_loss_field((23, 31), path, radius=2.0)
    np.testing.assert_allclose(loss, 1 - np.exp(-(brute**2) / 8.0), rtol=0, atol=1e-12)


_RUN = """
from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, StepSize, Trainer
from learch_torch.tasks.navigation import NavigationTask
task = NavigationTask(data={"generated": {"num_train": 3, "num_val": 1, "num_test": 0, "size": 64}}, loss_scale=0.1)
learner = ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, steps=20), step_size=StepSize("sqrt", 1.0))
r = Trainer(iterations=3, checkpoint_dir="", progress=False).fit(
    learner, task.examples("train"), task.examples("val"), hooks=task
)
print(repr([r.history[-1][k] for k in ("train/objective", "val/objective", "val/cost_ratio")]))
"""


def test_the_same_run_in_two_processes_gives_the_same_numbers() -> None:
    """Bitwise: the loss field used OpenCV's threaded float32 transform, which differed by one ulp between
    processes, and LEARCH turned that into different objectives after a few iterations."""
    outs = [
        subprocess.run([sys.executable, "-c", _RUN], capture_output=True, text=True, check=True).stdout
        for _ in range(2)
    ]
    assert outs[0] == outs[1] and outs[0].startswith("[")
