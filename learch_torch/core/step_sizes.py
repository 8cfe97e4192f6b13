"""Step-size schedules alpha_t for functional-gradient and subgradient methods (thesis 5.3, 7)."""

from __future__ import annotations

import math
from dataclasses import dataclass

SCHEDULES = ("constant", "sqrt", "linear", "inverse_lambda")


@dataclass(frozen=True)
class StepSize:
    """alpha_t for iteration t = 1, 2, ...: ``constant`` alpha0, ``sqrt`` alpha0/sqrt(t) (r/sqrt(t) of Theorem
    3.2.1 with r = alpha0), ``linear`` alpha0/t, ``inverse_lambda`` 1/(lambda t) for lambda-strongly convex
    objectives (Theorem 3.2.2; alpha0 is ignored, lambda is passed as ``l2``).

    Args:
        schedule: one of ``constant``, ``sqrt``, ``linear``.
        alpha0: the initial step.
    """

    schedule: str = "sqrt"
    alpha0: float = 1.0

    def __post_init__(self) -> None:
        if self.schedule not in SCHEDULES:
            raise ValueError(f"step_size.schedule must be one of {SCHEDULES}, got {self.schedule!r}")
        if not (isinstance(self.alpha0, (int, float)) and self.alpha0 > 0):
            raise ValueError(f"step_size.alpha0 must be > 0, got {self.alpha0!r}")

    def __call__(self, t: int, l2: float = 0.0) -> float:
        if t < 1:
            raise ValueError(f"iterations count from 1, got {t}")
        if self.schedule == "constant":
            return float(self.alpha0)
        if self.schedule == "sqrt":
            return self.alpha0 / math.sqrt(t)
        if self.schedule == "linear":
            return self.alpha0 / t
        if not l2 > 0:
            raise ValueError("step_size.schedule=inverse_lambda (1/(lambda t)) needs l2 = lambda > 0")
        return 1.0 / (l2 * t)


@dataclass(frozen=True)
class SubgradientStep(StepSize):
    """The step sizes of the subgradient method (chapter 3): :class:`StepSize` with a smaller default alpha0
    (0.3: linear MMP and MmpBoost on the navigation benchmark, docs/learners.md)."""

    schedule: str = "sqrt"
    alpha0: float = 0.3
