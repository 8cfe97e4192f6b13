"""Which iterate is best: one rule for ``best.pt``, early stopping and studies that pick an iterate afterwards.

A monitor is a metric key (``val/objective``, ``val/fingertip_loss_cm``, ``val/turn_accuracy``) and a mode:
``min`` (lower is better) or ``max``. The rule is the same live (the fit loop) and after the fact
(:func:`select` over a recorded history), so a study that re-selects from a history finds the iterate the run
saved.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

MODES = ("min", "max")


def check_mode(mode: str, key: str = "trainer.mode") -> str:
    """``mode`` if it is ``min`` or ``max``, else a one-line ``ValueError`` naming ``key``."""
    if mode not in MODES:
        raise ValueError(f"{key} must be min (lower is better) or max, got {mode!r}")
    return mode


def improves(value: float, best: float | None, mode: str) -> bool:
    """Whether ``value`` is strictly better than ``best`` (None: nothing to beat) under ``mode``."""
    if best is None:
        return True
    return value < best if mode == "min" else value > best


@dataclass
class Selection:
    """The live selection state of a run: the best row so far and the validations since it improved.

    Args:
        monitor: the metric key that decides.
        mode: ``min`` or ``max``.
        patience: stop after this many validations without improvement (None: never).
        best: the best row so far (restored on resume).
        bad: validations since the best one (restored on resume).
    """

    monitor: str = "val/objective"
    mode: str = "min"
    patience: int | None = None
    best: dict[str, float] = field(default_factory=dict)
    bad: int = 0

    def __post_init__(self) -> None:
        check_mode(self.mode)

    def offer(self, row: Mapping[str, float]) -> bool:
        """Take a validated ``row``: True when it is the new best (then ``bad`` restarts), else one more bad
        validation."""
        if self.monitor in row and improves(row[self.monitor], self.best.get(self.monitor), self.mode):
            self.best, self.bad = dict(row), 0
            return True
        self.bad += 1
        return False

    def judge(self, row: Mapping[str, float], validated: bool, has_validation: bool = True) -> bool:
        """Whether ``row`` is the new best: offered when it was validated; without validation data the newest
        row is the best one (and is never a "new best" to save early)."""
        if not has_validation:
            self.best = dict(row)
            return False
        return self.offer(row) if validated else False

    @property
    def stop(self) -> bool:
        """Whether ``patience`` validations went by without improvement."""
        return self.patience is not None and self.bad >= self.patience


def select(history: Sequence[Mapping[str, float]], monitor: str, mode: str = "min") -> Mapping[str, float]:
    """The row of ``history`` a live :class:`Selection` would have kept: the first strictly best ``monitor``.

    Raises:
        ValueError: no row holds ``monitor``.
    """
    check_mode(mode)
    best: Mapping[str, float] | None = None
    for row in history:
        if monitor in row and improves(row[monitor], None if best is None else best[monitor], mode):
            best = row
    if best is None:
        raise ValueError(f"no iterate of the history reports {monitor}")
    return best
