"""The reproduction scripts run from a fresh install: each one's --quick mode writes its table, results and plot."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = (
    "repro_loglinear_vs_linear_mmp.py",
    "repro_mmpboost.py",
    "repro_kernel_vs_euclidean.py",
    "repro_bundle_vs_fgd.py",
    "repro_learners_navigation.py",
)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS)
def test_quick_reproduction_writes_table_and_plot(script, tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout}\n{proc.stderr}"
    table = (tmp_path / "table.md").read_text()
    assert table.count("|") > 10 and "python" in table
    assert json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 1000
