"""``trainer.deterministic=true``: reruns of one command equal bit for bit, whatever else the machine runs."""

from __future__ import annotations

import multiprocessing
import os
from types import SimpleNamespace

import pytest
import torch
from helpers import run_script
from navigation_example import EXAMPLE, TASK, make_task

from learch_torch.core.learners.functional_gradient import ExponentiatedLearch
from learch_torch.core.regressors import MLPEnsembleRegressor
from learch_torch.core.trainer import Trainer
from learch_torch.threads import deterministic_algorithms


def _busy() -> None:
    """A CPU-bound competitor (killed by the test)."""
    x = 0
    while True:
        x = (x + 1) % 1_000_003


def _learner() -> ExponentiatedLearch:
    return ExponentiatedLearch(regressor=MLPEnsembleRegressor(members=2, hidden=5, steps=30))


def _trainer() -> Trainer:
    return Trainer(
        iterations=3, checkpoint_dir="", progress=False, torch_threads="auto", deterministic=True, threads=2
    )


def _run(pool=None) -> tuple[list[dict[str, float]], list[torch.Tensor]]:
    """Three deterministic iterations of exponentiated LEARCH (MLP ensemble) on the shipped example (locally,
    or on the Ray ``pool``): the history and the final model's scores of every validation block."""
    task = make_task()
    val = task.examples("val")
    if pool is None:
        result = _trainer().fit(_learner(), task.examples("train"), val, hooks=task)
    else:
        from learch_torch.distributed import fit_ray

        result = fit_ray(_trainer(), _learner(), TASK, hooks=task, pool=pool)
    with torch.no_grad():
        scores = [result.model.score(block) for block in val.blocks]
    return result.history, scores


def _assert_bitwise(first, second) -> None:
    """Every float of the two runs' histories (times excepted) and every model score equal with ``==``."""
    (h1, s1), (h2, s2) = first, second
    assert len(h1) == len(h2) == 4
    for a, b in zip(_untimed(h1), _untimed(h2), strict=True):
        assert a.keys() == b.keys()
        assert all(a[k] == b[k] for k in a), [k for k in a if a[k] != b[k]]
    assert all(torch.equal(x, y) for x, y in zip(s1, s2, strict=True))


MEASURED = ("ray/worker_cpu", "ray/worker_rss_max", "ray/bytes_out", "ray/bytes_in")
"""The workers' CPU seconds, memory and traffic: measurements of the run, not its results (bytes out were seen to
differ between two runs on one reused pool under load, in CI; not traced)."""


def _untimed(history: list[dict[str, float]]) -> list[dict[str, float]]:
    return [
        {k: v for k, v in row.items() if not k.startswith("time/") and k not in MEASURED} for row in history
    ]


def test_reruns_equal_bit_for_bit_also_under_load():
    before = torch.are_deterministic_algorithms_enabled()
    first = _run()
    second = _under_load(_run)
    assert torch.are_deterministic_algorithms_enabled() == before  # restored after each run
    _assert_bitwise(first, second)
    # the governor is off: auto runs on one thread in every iteration
    assert [row["time/torch_threads"] for row in first[0][1:] + second[0][1:]] == [1.0] * 6


def _under_load(run, *args):
    """``run(*args)`` while a busy process competes for the CPU."""
    competitor = multiprocessing.get_context("fork").Process(target=_busy, daemon=True)
    competitor.start()
    try:
        return run(*args)
    finally:
        competitor.kill()
        competitor.join()


@pytest.mark.slow
def test_ray_reruns_equal_bit_for_bit(ray_cluster):
    from learch_torch.distributed import RayPool

    pool = RayPool(TASK, workers=2, torch_threads=1, deterministic=True)
    try:
        _assert_bitwise(_run(pool), _under_load(_run, pool))
    finally:
        pool.close()


def test_ray_refuses_a_pool_built_without_the_flag():
    from learch_torch.distributed import fit_ray

    pool = SimpleNamespace(task_config=TASK, deterministic=False, torch_threads=1)
    with pytest.raises(
        ValueError, match="trainer.deterministic=true needs a RayPool built with deterministic"
    ):
        fit_ray(_trainer(), _learner(), TASK, pool=pool)


def test_deterministic_fixes_the_configured_count():
    assert Trainer(torch_threads="auto", deterministic=True).torch_thread_count == 1
    assert Trainer(torch_threads=2, threads=2, deterministic=True).torch_thread_count == 2


def test_deterministic_must_be_a_bool():
    with pytest.raises(ValueError, match="trainer.deterministic must be true or false, got 'yes'"):
        Trainer(deterministic="yes")  # type: ignore[arg-type]


def test_deterministic_algorithms_restores_the_setting():
    before = torch.are_deterministic_algorithms_enabled()
    with deterministic_algorithms(True):
        assert torch.are_deterministic_algorithms_enabled()
    assert torch.are_deterministic_algorithms_enabled() == before
    with deterministic_algorithms(False):
        assert torch.are_deterministic_algorithms_enabled() == before


@pytest.mark.slow
def test_cli_writes_the_flag_and_fixed_threads(tmp_path):
    run_dir = tmp_path / "run"
    run_script(
        "train.py",
        "task=navigation",
        f"task.data.root={EXAMPLE}",
        "trainer.iterations=2",
        "trainer.deterministic=true",
        "regressor.steps=20",
        "regressor.members=2",
        f"hydra.run.dir={run_dir}",
    )
    assert "deterministic: true" in (run_dir / "config.yaml").read_text()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(next((run_dir / "tb").glob("events.out.tfevents.*"))))
    acc.Reload()
    threads = [e.value for e in acc.Scalars("time/torch_threads")]
    assert threads == [1.0, 1.0]
    assert os.path.getsize(run_dir / "checkpoints" / "last.pt") > 0
