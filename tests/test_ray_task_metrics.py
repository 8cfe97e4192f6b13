"""Ray's metrics equal local ones for tasks whose metrics are ratios of sums (pedestrian, taxi): the workers
return each example's additive parts and the driver combines them as the task does in one process. Before, the
driver averaged per-example ratios, so ``val/`` metrics (and possibly ``best.pt``) differed from a local run.
Compared to 1e-9 relative, as tests/test_distributed_ray.py (shards may round sums differently)."""

from __future__ import annotations

from pathlib import Path

import pytest

from learch_torch.core.learners import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.task import build_task
from learch_torch.core.trainer import Trainer
from learch_torch.distributed import fit_ray

pytestmark = pytest.mark.xdist_group("ray")  # one Ray cluster at a time under pytest -n

DATA = Path(__file__).resolve().parents[1] / "data"
TASKS = {
    "pedestrian": {
        "_target_": "learch_torch.tasks.pedestrian.PedestrianTask",
        "data": {"root": str(DATA / "pedestrian_example")},
        "samples": 10,
        "metric_rng": "per_track",
    },
    "taxi": {
        "_target_": "learch_torch.tasks.taxi.TaxiTask",
        "data": {
            "generated": {"seed": 1, "rows": 4, "cols": 4, "num_train": 12, "num_val": 6, "num_test": 2}
        },
    },
}


def learner() -> ExponentiatedLearch:
    return ExponentiatedLearch(
        objective_kind="nll", regressor=MLPEnsembleRegressor(members=2, hidden=4, steps=20), novelty=0.0
    )


def trainer() -> Trainer:
    return Trainer(iterations=2, checkpoint_dir="", progress=False, seed=0, torch_threads=1)


@pytest.mark.parametrize("name", list(TASKS))
def test_ray_metrics_equal_local_metrics_for_ratio_of_sums_tasks(ray_cluster, name):
    from omegaconf import OmegaConf

    task = build_task(OmegaConf.create(TASKS[name]), "task")
    local = trainer().fit(learner(), task.examples("train"), task.examples("val"), hooks=task)
    remote = fit_ray(trainer(), learner(), TASKS[name], hooks=task, workers=2)
    keys = [k for k in local.history[-1] if k.startswith(("val/", "train/"))]
    assert any(k.startswith("val/") and k != "val/objective" for k in keys)
    for a, b in zip(local.history, remote.history, strict=True):
        for k in keys:
            if k in a:
                assert b[k] == pytest.approx(a[k], rel=1e-9, abs=1e-12), (name, a["iteration"], k)


def test_a_shared_random_stream_is_refused_on_ray_in_one_line():
    from omegaconf import OmegaConf

    config = {**TASKS["pedestrian"], "metric_rng": "sequential"}
    task = build_task(OmegaConf.create(config), "task")
    with pytest.raises(ValueError, match=r"one random stream .* set task.metric_rng=per_track"):
        fit_ray(trainer(), learner(), config, hooks=task, workers=2)
