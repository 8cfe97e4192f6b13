"""Shared pytest configuration: hypothesis profiles (deterministic in CI), and under ``pytest -n N`` (pytest-xdist,
as ``make test`` runs it) each worker pinned to its own share of the CPUs."""

import os

import pytest
import torch
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", derandomize=True, deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None, max_examples=60, derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def pytest_configure(config: pytest.Config) -> None:
    """Pin an xdist worker (and the processes it starts) to a disjoint share of this process's CPUs.

    ``trainer.torch_threads=auto`` and ``threads: auto`` give torch the cores other processes leave free; with two
    workers on two cores that count would change with whatever the other worker is doing, and runs a test
    compares bit for bit would differ in the last float bits. On its own CPUs each worker's count is fixed (the
    governor reads the affinity) and the workers do not oversubscribe the cores.
    """
    worker, count = os.environ.get("PYTEST_XDIST_WORKER"), os.environ.get("PYTEST_XDIST_WORKER_COUNT")
    if not worker or not count or not hasattr(os, "sched_setaffinity"):
        return
    cpus, n = sorted(os.sched_getaffinity(0)), int(count)
    if 1 < n <= len(cpus):
        share = cpus[int(worker.removeprefix("gw")) % n :: n]
        os.sched_setaffinity(0, share)
        torch.set_num_threads(len(share))


@pytest.fixture
def one_torch_thread():
    """Run a test with one torch thread: small MLP fits are much faster without thread hand-offs."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def ray_cluster():
    """A local 2-CPU Ray cluster for the tests of one module (skipped without the ray extra)."""
    ray = pytest.importorskip("ray", reason="trainer.backend=ray needs the ray extra (pip install ray)")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
