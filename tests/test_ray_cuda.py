"""CUDA (docs/scale.md): cost evaluation and regressor fits on the GPU with ``device=cuda``, planning on CPU
threads, locally and through the Ray backend. Skipped where no CUDA device exists (never run on the machines of
this project so far: none had a GPU)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from learch_torch.core.learners.functional_gradient import ExponentiatedLearch
from learch_torch.core.learners.linear_mmp import LinearMMP
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.step_sizes import SubgradientStep
from learch_torch.core.trainer import Trainer
from learch_torch.tasks.navigation import NavigationTask

pytestmark = [
    pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device"),
    pytest.mark.xdist_group("ray"),  # one Ray cluster at a time under pytest -n
]

ROOT = Path(__file__).resolve().parents[1] / "data" / "navigation_example"


def task_config(device: str) -> dict:
    return {
        "_target_": "learch_torch.tasks.navigation.NavigationTask",
        "data": {"root": str(ROOT)},
        "loss_scale": 0.1,
        "device": device,
    }


def make_learner(name: str, device: str):
    if name == "linear_mmp":
        return LinearMMP(step_size=SubgradientStep(alpha0=0.1))
    return ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30, device=device), novelty=0.0
    )


def local_run(name: str, device: str):
    task = NavigationTask(data={"root": str(ROOT)}, loss_scale=0.1, device=device)
    trainer = Trainer(iterations=2, checkpoint_dir="", progress=False, seed=0)
    return trainer.fit(make_learner(name, device), task.examples("train"), task.examples("val"), hooks=task)


@pytest.mark.parametrize("name", ["exp_learch", "linear_mmp"])
def test_cuda_training_matches_the_cpu_run(name):
    cpu, gpu = local_run(name, "cpu"), local_run(name, "cuda")
    assert gpu.model.device.type == "cuda"
    for a, b in zip(cpu.history, gpu.history, strict=True):
        assert b["val/objective"] == pytest.approx(a["val/objective"], rel=1e-3)  # float32 kernels differ


@pytest.mark.parametrize("name", ["exp_learch", "linear_mmp"])
def test_ray_workers_on_cuda_equal_the_local_cuda_run(name):
    ray = pytest.importorskip("ray", reason="trainer.backend=ray needs the ray extra (pip install ray)")
    from learch_torch.distributed import fit_ray

    local = local_run(name, "cuda")
    ray.init(num_cpus=2, num_gpus=1, include_dashboard=False, log_to_driver=False)
    try:
        trainer = Trainer(iterations=2, checkpoint_dir="", progress=False, seed=0)
        task = NavigationTask(data={"root": str(ROOT)}, loss_scale=0.1, device="cuda")
        remote = fit_ray(
            trainer,
            make_learner(name, "cuda"),
            task_config("cuda"),
            hooks=task,
            workers=2,
            gpus_per_worker=0.5,
        )
    finally:
        ray.shutdown()
    assert remote.model.device.type == "cuda"
    for a, b in zip(local.history, remote.history, strict=True):
        assert b["val/objective"] == pytest.approx(a["val/objective"], rel=1e-6)
