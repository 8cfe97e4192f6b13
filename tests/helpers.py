"""Small worlds with known answers, shared by the learning tests."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from learner_problems import band_terrain, grid_example

from learch_torch.core import Example


def two_terrain_examples(n: int = 4, size: int = 16, seed: int = 0) -> tuple[list[Example], np.ndarray]:
    """Maps of two terrains (feature [1, 0] or [0, 1], plus a constant); the expert pays 1 on terrain A and 5
    on terrain B, so its paths hug terrain A. Returns the examples and the expert's per-terrain costs."""
    rng = np.random.default_rng(seed)
    truth = np.array([1.0, 5.0])
    out = []
    for i in range(n):
        # A band of terrain A (0) in a sea of B (1), at a random row, so straight lines are wrong.
        terrain = band_terrain(rng, size)
        feats = np.zeros((size, size, 3), np.float32)
        feats[..., 0] = terrain == 0
        feats[..., 1] = terrain == 1
        feats[..., 2] = 1.0
        costs = truth[terrain]
        corners = (0, 0), (size - 1, size - 1)
        out.append(grid_example(feats, costs, *corners, f"toy{i}", hidden_costs=costs, terrain=terrain))
    return out, truth


ROOT = Path(__file__).resolve().parents[1]


def run_script(
    script: str, *args: str, check: bool = True, threads: int | None = None, env: dict | None = None
) -> subprocess.CompletedProcess:
    """Run ``scripts/SCRIPT`` as a user would; fail with its output unless it succeeds (when ``check``).

    ``threads`` caps OpenMP threads in the child (small fits are faster on one thread); ``env`` adds
    environment variables.
    """
    env = {**os.environ, **(env or {})}
    if threads is not None:
        env["OMP_NUM_THREADS"] = str(threads)
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env=env,
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"{script} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def write_splits(task: Any, root: Path) -> Path:
    """Write ``task``'s train, val and test records into the data folder ``root`` in its own format; ``root``."""
    for split in ("train", "val", "test"):
        task.data_format.write_split(root, split, task.records(split))
    return root


def tensorboard_tags(run_dir: Path) -> dict:
    """The tags by kind (``scalars``, ``images``, ...) of the TensorBoard event file in ``run_dir / "tb"``."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(next((run_dir / "tb").glob("events.out.tfevents.*"))))
    acc.Reload()
    return acc.Tags()


def predict_pedestrian_query(checkpoint: Path, root: Path, out: Path) -> dict:
    """learch-predict with the pedestrian single-query keys (its query_keys, read from the checkpoint): two
    observed cells and a goal on ``root``'s test map, 6 steps ahead, into ``out``; the prediction.json written."""
    run_script(
        "predict.py",
        f"checkpoint={checkpoint}",
        f"map={root / 'test' / 'office.png'}",
        "observed=[[2,2],[3,3]]",
        "goal=[10,11]",
        "horizon=6",
        f"out_dir={out}",
        threads=1,
    )
    return json.loads((out / "prediction.json").read_text())


def concurrent_events(work: Callable[[], object], threads: int = 2) -> list[tuple[str, int]]:
    """Call ``work`` in ``threads`` Python threads at once; the ``("start", i)`` and ``("end", i)`` events of
    thread ``i`` in the order they happened (both starts first when the calls release the GIL)."""
    events: list[tuple[str, int]] = []
    lock = threading.Lock()

    def run(tag: int) -> None:
        with lock:
            events.append(("start", tag))
        work()
        with lock:
            events.append(("end", tag))

    ts = [threading.Thread(target=run, args=(i,)) for i in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return events
