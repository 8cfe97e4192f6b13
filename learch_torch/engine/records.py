"""What a run leaves behind, written once per iteration: the history, the checkpoints, the progress bar and the
logger's scalars.

:class:`RunRecords` is the last stop of an iteration of :func:`~learch_torch.engine.loop.fit_loop`: the loop
hands it the finished row (metrics), the run's checkpoint part and which checkpoints are due; it appends the
row, writes ``best.pt`` / ``last.pt`` (atomic, :mod:`learch_torch.io.checkpoint`), moves the bar and sends
the scalars to the logger.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from learch_torch.io.checkpoint import save_checkpoints


class RunRecords:
    """The history, checkpoints, bar and logger of one run.

    Args:
        checkpoint_dir: where ``best.pt`` and ``last.pt`` go (None: none are written).
        config: the resolved run config, saved in every checkpoint.
        logger: scalars sink (``scalars(dict, step)``).
        history: rows recorded before (a resumed run's history).
    """

    def __init__(
        self,
        checkpoint_dir: Path | None,
        config: Mapping[str, Any],
        logger: Any,
        history: Sequence[dict[str, float]] = (),
    ) -> None:
        self.checkpoint_dir, self.config = checkpoint_dir, dict(config)
        self.logger = logger
        self.history: list[dict[str, float]] = list(history)
        self.bar: _Progress | None = None

    def start_progress(self, enabled: bool, total: int, headline: Sequence[str]) -> None:
        """Show a progress bar of ``total`` iterations, from the last one recorded (see :class:`_Progress`)."""
        start = int(self.history[-1]["iteration"]) if self.history else 0
        self.bar = _Progress(enabled, start, total, headline)

    def write(self, row: dict[str, float], state: Mapping[str, Any], *, best: bool, last: bool) -> None:
        """Record one finished iteration: the row, ``best.pt`` / ``last.pt`` when asked, the bar, the logger.

        Args:
            row: the iteration's metrics (``iteration`` among them).
            state: the run's part of a checkpoint (``family``, the selection's ``best`` row and ``bad`` count,
                ``model``, what resuming needs).
            best: write ``best.pt``.
            last: write ``last.pt``.
        """
        self.history.append(row)
        t = int(row["iteration"])
        names = [name for name, due in (("best.pt", best), ("last.pt", last)) if due]
        if names and self.checkpoint_dir is not None:  # best.pt and last.pt of one iteration hold the same
            payload = {
                "config": self.config,
                "family": state["family"],
                "iteration": t,
                "history": self.history,
            }
            save_checkpoints(self.checkpoint_dir, names, {**payload, **state})
        if self.bar is not None:
            self.bar.update(row)
        self.logger.scalars({k: v for k, v in row.items() if k != "iteration" and v is not None}, t)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class _Progress:
    """A tqdm bar showing iteration and key metrics (silent when disabled or when stderr is not a terminal, so
    logs are not filled with bar redraws)."""

    def __init__(self, enabled: bool, start: int, total: int, headline: Sequence[str]) -> None:
        self.keys = ("train/objective", "val/objective", *(f"val/{k}" for k in headline))
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=start, desc="LEARCH", unit="it", dynamic_ncols=True)

    def update(self, row: Mapping[str, float]) -> None:
        if self._bar is not None:
            self._bar.set_postfix(
                {
                    k.split("/", 1)[0][0] + ":" + k.split("/", 1)[1]: f"{row[k]:.3g}"
                    for k in self.keys
                    if k in row
                }
            )
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
