"""Run the console-script entry points (``learch_torch.cli.*_main``) with ``sys.argv`` set, several invocations in
one child process (each with its own working directory), as the installed commands run them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from helpers import ROOT

_CHILD = r"""
import contextlib, io, json, os, sys
from learch_torch import cli
jobs, results = json.loads(open(sys.argv[1]).read()), []
for tool, args, cwd in jobs:
    err, out, rc = io.StringIO(), io.StringIO(), 0
    os.chdir(cwd)
    sys.argv = ["learch-" + tool, *args]
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            getattr(cli, tool + "_main")()
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    results.append({"rc": rc, "stdout": out.getvalue(), "stderr": err.getvalue()})
print(json.dumps(results))
"""

TINY_NAVIGATION = [
    "task.data.generated.num_train=2",
    "task.data.generated.num_val=1",
    "task.data.generated.num_test=1",
    "task.data.generated.size=24",
    "trainer.threads=1",
    "trainer.torch_threads=1",
    "logger=none",
]
"""Overrides of a seconds-long navigation run: 2 training maps of 24^2, one thread, no logger."""

SMALL = ["regressor.members=1", "regressor.hidden=2", "regressor.steps=5", "trainer.threads=1", "logger=none"]


def run_tools(jobs: list[tuple[str, list[str], Path]], spec: Path) -> list[dict]:
    """``[(tool, args, cwd), ...]`` -> ``[{"rc", "stdout", "stderr"}, ...]`` (tool: train, predict, ...)."""
    spec.write_text(json.dumps([[t, a, str(c)] for t, a, c in jobs]))
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(spec)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)},
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def one_error(result: dict) -> str:
    """The result's single ``error:`` line (exit status 2, no traceback)."""
    err = result["stderr"]
    assert result["rc"] == 2, result
    assert "Traceback" not in err, err
    errors = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1, err
    return errors[0]


def train_resume_evaluate_predict(args: list[str], tmp: Path, predict_with: str = "best.pt") -> list[dict]:
    """Train ``args`` for 2 iterations in ``tmp/run`` and resume it to 3, train 3 uninterrupted in
    ``tmp/straight``, evaluate ``run``'s ``last.pt`` on the val split and predict with ``run``'s
    ``predict_with`` on a 40x40 generated ``map.png`` from [1, 2] to [37, 35] into ``tmp/pred``: the five
    results (each checked to exit 0)."""
    import cv2
    import numpy as np

    from learch_torch.tasks.navigation.world import generate_world

    image = generate_world(40, np.random.default_rng(7)).image
    cv2.imwrite(str(tmp / "map.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    run, straight = tmp / "run", tmp / "straight"
    ck = run / "checkpoints"
    jobs = [
        ("train", [*args, "trainer.iterations=2", f"hydra.run.dir={run}"], tmp),
        ("train", [*args, "trainer.iterations=3", "trainer.resume=true", f"hydra.run.dir={run}"], tmp),
        ("train", [*args, "trainer.iterations=3", f"hydra.run.dir={straight}"], tmp),
        ("evaluate", [f"checkpoint={ck / 'last.pt'}", "split=val"], tmp),
        (
            "predict",
            [
                f"checkpoint={ck / predict_with}",
                "image=map.png",
                "start=[1,2]",
                "goal=[37,35]",
                "out_dir=pred",
            ],
            tmp,
        ),
    ]
    results = run_tools(jobs, tmp / "jobs.json")
    for r in results:
        assert r["rc"] == 0, r["stderr"]
    return results
