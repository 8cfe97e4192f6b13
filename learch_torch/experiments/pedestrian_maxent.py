"""The ``learch-train task=pedestrian`` MaxEnt command shared by ``scripts/repro_pedestrian_maxent.py``
and ``scripts/sweep_pedestrian.py``."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the checkout holding scripts/train.py


def maxent_train_command(
    root: str,
    *,
    temperature: float,
    floor: float,
    alpha0: float,
    iterations: int,
    run_dir: Path,
    extra: Sequence[str] = (),
) -> list[str]:
    """argv of one nonlinear MaxEnt training run (exp LEARCH on the NLL objective, docs/pedestrian.md).

    Args:
        root: the pedestrian data folder (``task.data.root``).
        temperature: the soft planner's T (``task.temperature``).
        floor: the cost floor in units of T (``task.floor``).
        alpha0: exp LEARCH's step size (``learner.step_size.alpha0``).
        iterations: ``trainer.iterations``.
        run_dir: ``hydra.run.dir``.
        extra: further Hydra overrides, appended last (so they win).
    """
    return [
        sys.executable,
        str(ROOT / "scripts" / "train.py"),
        "task=pedestrian",
        f"task.data.root={root}",
        "learner.objective_kind=nll",
        f"task.temperature={temperature}",
        f"task.floor={floor}",
        f"learner.step_size.alpha0={alpha0}",
        f"trainer.iterations={iterations}",
        "trainer.train_metrics=false",
        "logger=none",
        f"hydra.run.dir={run_dir}",
        *extra,
    ]
