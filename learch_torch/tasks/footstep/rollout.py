"""Closed-loop step sequences: a greedy chooser applied along the crawl gait, each step from the previous one.

The same loop walks the expert (to make demonstrations) and the learned planner (thesis Fig. 6.4: "each
prediction starts from the result of the previous"). R sequences on one board advance together, so each step
is one batched decision of R x M candidates.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch

from learch_torch.tasks.footstep.geometry import Robot, step_stance

# chooser(stance (R, 4, 2), heading (R,), foot (R,), candidates (R, M, 2)) -> (R,) int64 chosen candidates
Chooser = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@contextmanager
def small_ops(rows: int, limit: int = 200_000) -> Iterator[None]:
    """One intra-op thread while the tensors are small (``rows`` < ``limit``): on a loaded machine OpenMP's
    fork-join costs milliseconds per op on a few thousand elements. The setting is restored afterwards."""
    before = torch.get_num_threads()
    if rows < limit and before > 1:
        torch.set_num_threads(1)
    try:
        yield
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)


@dataclass
class Rollout:
    """K steps of R sequences.

    Attributes:
        stances: (R, K, 4, 2) stance before each step.
        headings: (R,) headings (constant along a sequence).
        feet: (R, K) swing foot of each step.
        chosen: (R, K) chosen candidate index of each step.
        footholds: (R, K, 2) chosen footholds (map frame, m).
        candidates: (R, K, M, 2) the candidate squares (kept only when asked for).
    """

    stances: np.ndarray
    headings: np.ndarray
    feet: np.ndarray
    chosen: np.ndarray
    footholds: np.ndarray
    candidates: np.ndarray | None = None


def rollout(
    robot: Robot,
    chooser: Chooser,
    stance: np.ndarray,
    heading: np.ndarray,
    foot: np.ndarray,
    steps: int,
    keep_candidates: bool = False,
    dtype: torch.dtype = torch.float64,
) -> Rollout:
    """Walk R sequences ``steps`` steps of the crawl from stances (R, 4, 2), headings (R,), first feet (R,).

    Args:
        robot: geometry of the decision.
        chooser: picks one candidate per sequence and step.
        stance, heading, foot: start of each sequence.
        steps: K.
        keep_candidates: also return every candidate square (for pictures).
        dtype: dtype of the geometry.
    """
    st = torch.as_tensor(np.asarray(stance), dtype=dtype).reshape(-1, 4, 2).clone()
    hd = torch.as_tensor(np.asarray(heading), dtype=dtype).reshape(-1)
    ft = torch.as_tensor(np.asarray(foot), dtype=torch.int64).reshape(-1)
    r = len(st)
    stances, feet, chosen, holds, cands = [], [], [], [], []
    with small_ops(r * robot.num_candidates):
        _walk(robot, chooser, st, hd, ft, steps, keep_candidates, stances, feet, chosen, holds, cands)
    stack = (lambda xs: np.stack(xs, 1)) if steps else (lambda xs: np.zeros((r, 0)))
    return Rollout(
        stances=stack(stances),
        headings=hd.numpy(),
        feet=stack(feet).astype(np.int64),
        chosen=stack(chosen).astype(np.int64),
        footholds=stack(holds),
        candidates=stack(cands) if keep_candidates else None,
    )


def _walk(robot, chooser, st, hd, ft, steps, keep_candidates, stances, feet, chosen, holds, cands) -> None:
    r = len(st)
    for _ in range(steps):
        cand = robot.candidates(st, hd, ft)  # (R, M, 2)
        k = chooser(st, hd, ft, cand).to(torch.int64).cpu()
        hold = cand[torch.arange(r), k]
        stances.append(st.numpy().copy())
        feet.append(ft.numpy().copy())
        chosen.append(k.numpy())
        holds.append(hold.numpy())
        if keep_candidates:
            cands.append(cand.numpy())
        st = step_stance(st, ft, hold)
        ft = (ft + 1) % 4
