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
