"""The thread governor of ``trainer.torch_threads=auto`` on a scripted /proc/stat and clock."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from learch_torch import threads as threads_mod
from learch_torch.core import ExponentiatedLearch, Trainer
from learch_torch.core.example import Example
from learch_torch.planning.elements import ArgminPlanner, Visitation
from learch_torch.threads import ThreadGovernor


class _Machine:
    """A fake 4-CPU machine: per-CPU busy ticks, the wall clock and this process's CPU time, all scripted."""

    def __init__(self, tmp_path, monkeypatch) -> None:
        self.stat = tmp_path / "stat"
        self.busy = [0, 0, 0, 0]
        self.wall, self.own = 100.0, 0.0
        monkeypatch.setattr(threads_mod, "_PROC_STAT", self.stat)
        monkeypatch.setattr(threads_mod.time, "perf_counter", lambda: self.wall)
        monkeypatch.setattr(threads_mod.time, "process_time", lambda: self.own)
        monkeypatch.setattr(threads_mod.time, "sleep", lambda s: None)
        monkeypatch.setattr(threads_mod.os, "sysconf", lambda name: 100)
        monkeypatch.setattr(threads_mod, "_usable_cpus", lambda: {0, 1})
        self.write()

    def write(self) -> None:
        total = sum(self.busy)
        lines = [f"cpu  {total} 0 0 500 0 0 0 0 0 0"]
        lines += [f"cpu{i} {b} 0 0 500 7 0 0 0 0 0" for i, b in enumerate(self.busy)]
        self.stat.write_text("\n".join(lines + ["intr 0", "ctxt 0"]) + "\n")

    def run(self, seconds: float, own_cores: float, other_cores: tuple[float, float, float, float]) -> None:
        """``seconds`` of wall time: this process busy on ``own_cores`` of CPUs 0-1, others per CPU."""
        self.wall += seconds
        self.own += own_cores * seconds
        for i, c in enumerate(other_cores):
            self.busy[i] += round(100 * c * seconds)
        self.busy[0] += round(100 * own_cores * seconds)
        self.write()


def test_auto_takes_the_cores_others_leave_free(tmp_path, monkeypatch) -> None:
    m = _Machine(tmp_path, monkeypatch)
    g = ThreadGovernor(budget=8)
    assert g.budget == 2  # capped at the usable CPUs
    m.run(2.0, own_cores=1.0, other_cores=(0, 0, 3, 3))  # busy CPUs 2-3 are not ours: both of ours are free
    assert g.choose() == 2 and g.others == pytest.approx(0.0)
    m.run(2.0, own_cores=1.5, other_cores=(0, 0.9, 0, 0))  # a competitor on CPU 1
    assert g.choose() == 1 and g.others == pytest.approx(0.9)
    m.run(2.0, own_cores=1.0, other_cores=(0, 0.3, 0, 0))  # a quarter core or more still keeps torch off it
    assert g.choose() == 1
    m.run(2.0, own_cores=1.0, other_cores=(0, 0.1, 0, 0))
    assert g.choose() == 2
    assert ThreadGovernor(budget=1).choose() == 1


def test_intervals_too_short_to_measure_keep_the_choice_without_sleeping(tmp_path, monkeypatch) -> None:
    m = _Machine(tmp_path, monkeypatch)
    slept: list[float] = []

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        m.run(seconds, own_cores=0.0, other_cores=(0, 0, 0, 0))

    monkeypatch.setattr(threads_mod.time, "sleep", sleep)
    g = ThreadGovernor(budget=2)
    m.run(0.02, own_cores=1.0, other_cores=(0, 0, 0, 0))
    assert g.choose() == 2 and slept == [pytest.approx(0.08)]  # the first choice waits out its 0.1 s
    for _ in range(3):  # fast iterations of 0.03 s with a competitor on CPU 1: too short to measure
        m.run(0.03, own_cores=1.0, other_cores=(0, 1.0, 0, 0))
        assert g.choose() == 2 and g.others == 0.0  # the choice is kept, nothing slept
    m.run(0.03, own_cores=1.0, other_cores=(0, 1.0, 0, 0))
    assert g.choose() == 1 and g.others == pytest.approx(1.0)  # measured over the 0.12 s since the first
    assert len(slept) == 1


def test_auto_is_one_thread_where_proc_stat_cannot_be_read(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(threads_mod, "_PROC_STAT", tmp_path / "missing")
    assert ThreadGovernor(budget=2).choose() == 1


def _examples() -> list[Example]:
    g = torch.Generator().manual_seed(0)
    out = []
    for i in range(3):
        loss = np.ones(20)
        loss[i] = 0.0
        demo = Visitation(np.array([i]), np.array([1.0]))
        out.append(Example(torch.randn(20, 3, generator=g), demo, loss, ArgminPlanner(20), f"e{i}"))
    return out


@pytest.mark.skipif(not os.path.exists("/proc/stat"), reason="reads Linux's /proc/stat")
def test_the_trainer_chooses_threads_per_iteration_and_restores_torch() -> None:
    before = torch.get_num_threads()
    seen: list[tuple[int, float]] = []
    trainer = Trainer(iterations=3, checkpoint_dir="", progress=False, threads=2)
    assert trainer.torch_threads == "auto" and trainer.torch_thread_count == 1
    trainer.fit(
        ExponentiatedLearch(novelty=0.0),
        _examples(),
        on_iteration=lambda t, row: seen.append((torch.get_num_threads(), row["time/torch_threads"])),
    )
    assert len(seen) == 3 and all(n in (1, 2) and float(n) == logged for n, logged in seen)
    assert torch.get_num_threads() == before
    with pytest.raises(ValueError, match="trainer.torch_threads must be a positive integer, auto or null"):
        Trainer(torch_threads="many")
