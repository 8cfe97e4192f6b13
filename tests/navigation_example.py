"""The shipped navigation example (data/navigation_example) as the Ray and feature-cache tests build it, and
the comparison of two training runs' histories."""

from __future__ import annotations

from pathlib import Path

import pytest

from learch_torch.tasks.navigation import NavigationTask

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "navigation_example"
TASK = {
    "_target_": "learch_torch.tasks.navigation.NavigationTask",
    "data": {"root": str(EXAMPLE)},
    "loss_scale": 0.1,
}


def make_task() -> NavigationTask:
    """The task ``TASK`` configures: the example's folder, loss scale 0.1."""
    return NavigationTask(data={"root": str(EXAMPLE)}, loss_scale=0.1)


class WholeTask:
    """A task without the ``examples_shard`` hook (its splits built whole, then sliced or spilled)."""

    def __init__(self, task: NavigationTask) -> None:
        self.task = task

    def examples(self, split: str):
        return self.task.examples(split)


def assert_same_history(
    local: list[dict], remote: list[dict], rel: float = 1e-9, abs: float = 1e-12, label: tuple = ()
) -> None:
    """The two runs logged as many rows, and every value but the timings agrees to ``rel`` / ``abs``; a
    mismatch names ``label``, the iteration and the key."""
    assert len(local) == len(remote)
    for a, b in zip(local, remote, strict=True):
        for k, v in a.items():
            if not k.startswith("time/"):
                assert b[k] == pytest.approx(v, rel=rel, abs=abs), (*label, a["iteration"], k)
