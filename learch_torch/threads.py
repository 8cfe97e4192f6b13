"""Torch's intra-op thread count during training, chosen from the cores other processes leave free.

On a 2-core machine torch's default (one thread per core) makes an idle machine's LEARCH iteration about 1.6x
faster than one thread, and a busy one's about 1.6x slower (``python scripts/bench_learch.py --load``): an
OpenMP region split over two threads waits for the one whose core another process holds. ``auto`` takes the
best of both: before each iteration it reads how much CPU the *other* processes used since the last choice
(``/proc/stat``'s busy time minus this process's own CPU time) and gives torch the cores they left free, at
least one and at most the run's budget.

Torch's float32 reductions split their work by thread, so runs on different thread counts can differ in the
last bits (about 1e-7 relative); a fixed ``trainer.torch_threads`` makes a run bitwise repeatable whatever
else the machine is doing, and ``trainer.deterministic=true`` fixes it for ``auto`` too (one thread) and turns
on torch's deterministic algorithms (:func:`deterministic_algorithms`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch

_PROC_STAT = Path("/proc/stat")
# idle and iowait among the columns after "cpuN": user nice system idle iowait irq softirq steal
_IDLE_COLUMNS = (3, 4)


def _usable_cpus() -> set[int]:
    try:
        return set(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return set(range(os.cpu_count() or 1))


def _busy_seconds(cpus: set[int]) -> float | None:
    """Seconds the CPUs ``cpus`` have spent busy since boot (Linux's per-CPU lines of ``/proc/stat``), or None
    where they cannot be read."""
    try:
        lines = _PROC_STAT.read_text().splitlines()
    except OSError:
        return None
    busy, seen = 0, 0
    for line in lines:
        fields = line.split()
        if len(fields) < 9 or not fields[0].startswith("cpu") or not fields[0][3:].isdigit():
            continue
        if int(fields[0][3:]) in cpus:
            ticks = [int(v) for v in fields[1:9]]
            busy += sum(v for i, v in enumerate(ticks) if i not in _IDLE_COLUMNS)
            seen += 1
    return busy / os.sysconf("SC_CLK_TCK") if seen else None


class ThreadGovernor:
    """Picks torch's thread count from the cores the rest of the machine left idle.

    Args:
        budget: the most threads (the run's CPU budget, ``trainer.threads``; None: every CPU this process may
            use).
        margin: a core counts as free when others used less than ``1 - margin`` of it (0.25: a competitor
            using a quarter of a core or more keeps torch off that core).

    Only the CPUs this process may run on count (``os.sched_getaffinity``): other processes on other cores of a
    large machine leave these free. Call :meth:`choose` at the start of each iteration; each call measures the
    interval since the previous one (the first, since the governor was made). Where ``/proc/stat`` cannot be read
    (macOS, Windows) it always gives 1, the safe choice on a shared machine.
    """

    def __init__(self, budget: int | None = None, margin: float = 0.25) -> None:
        self.cpus = _usable_cpus()
        self.budget = max(1, min(len(self.cpus) if budget is None else int(budget), len(self.cpus)))
        self.margin = float(margin)
        self.others = 0.0  # cores the other processes used over the last interval
        self._measured = False  # whether a choice was measured yet (the first waits out its 0.1 s)
        self._mark = self._sample()

    def _sample(self) -> tuple[float, float, float] | None:
        busy = _busy_seconds(self.cpus)
        if busy is None:
            return None
        return time.perf_counter(), busy, time.process_time()

    def choose(self) -> int:
        """Threads for the next iteration: the free cores over the interval since the last measurement, in
        [1, budget].

        Clock ticks are 10 ms, so an interval shorter than 0.1 s is too short to measure: the previous choice is
        kept and the interval grows until a later call (fast iterations are measured over several). Only the first
        choice, having none to keep, waits out its 0.1 s (once per governor).
        """
        if self._mark is None:
            return 1
        wall = time.perf_counter() - self._mark[0]
        if wall < 0.1:
            if self._measured:  # keep the previous view: others changes only when measured
                return self._threads()
            time.sleep(0.1 - wall)
        now = self._sample()
        if now is None:
            return 1
        if now[0] > self._mark[0]:  # a clock that did not move keeps the previous view
            others = ((now[1] - self._mark[1]) - (now[2] - self._mark[2])) / (now[0] - self._mark[0])
            self.others, self._mark = max(0.0, others), now
        self._measured = True
        return self._threads()

    def _threads(self) -> int:
        free = len(self.cpus) - self.others
        return max(1, min(self.budget, int(free + self.margin)))


@contextmanager
def deterministic_algorithms(on: bool = True) -> Iterator[None]:
    """``torch.use_deterministic_algorithms(True)`` inside the block where ``on``, the previous setting (and its
    ``warn_only``) restored after; nothing changes where ``on`` is false.

    CUDA's cuBLAS needs ``CUBLAS_WORKSPACE_CONFIG`` for repeatable matrix products: it is set to ``:4096:8``
    unless already set (it takes effect where CUDA was not yet initialised in this process).
    """
    if not on:
        yield
        return
    before = torch.are_deterministic_algorithms_enabled()
    warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.use_deterministic_algorithms(True)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(before, warn_only=warn_only)
