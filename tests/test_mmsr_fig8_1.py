"""Thesis Fig. 8.1 in small: MMSR's heuristic has a lower RMS error against the true footstep cost-to-go on
held-out boards than regressed MMP's (the two-stage approach), after the same number of iterations.

The setting: 3 generated training boards and 3 test boards of the default family, no validation boards, 8
iterations, the task's defaults otherwise; the measure: the mean of the held-out RMS error over iterations 5-8 (the
MMSR iterates alternate between over- and underestimating, docs/footstep_heuristic.md). Measured on data seeds
0-3 (regressed MMP / MMSR): 2.02 / 2.02, 5.83 / 2.15, 2.68 / 1.97, 2.57 / 2.23; the test runs seeds 2 and 3 (the
fastest) and asserts MMSR lower by at least 0.1 cost units (seed 0 is a tie: the ordering does not hold on every
seed of this tiny setting)."""

from __future__ import annotations

import numpy as np
import pytest

from learch_torch.experiments.mmsr import run_method
from learch_torch.tasks.footstep_heuristic import FootstepHeuristicTask

TOLERANCE = 0.1  # footstep-cost units


@pytest.mark.parametrize("seed", [2, 3])
def test_mmsr_heldout_rms_error_is_below_regressed_mmps(seed):
    data = {"generated": {"num_train": 3, "num_val": 0, "num_test": 3, "seed": seed}}
    task = FootstepHeuristicTask(data=data)
    rms = {m: run_method(task, m, 8, evaluate=False)["test_rms"] for m in ("regressed_mmp", "mmsr")}
    assert rms["mmsr"][0] == pytest.approx(
        rms["regressed_mmp"][0], rel=1e-9
    )  # both start at the scaled distance
    late = {m: float(np.mean(r[-4:])) for m, r in rms.items()}
    assert late["mmsr"] < late["regressed_mmp"] - TOLERANCE, late
