"""Install the package without extras into a fresh virtual environment and run every documented command-line
option for one iteration: what a new user gets from ``pip install .`` must be enough (docs/learners.md, "Dependencies").

Takes minutes (torch alone is ~200 MB; the CPU build is installed first, as ``make`` does), so it is a script to
run before a release rather than a test; ``tests/test_dependencies.py`` checks the imports statically in seconds.

    python scripts/check_plain_install.py [--venv DIR] [--keep] [--torch "torch==2.13.0"] [--torch-index URL]

Exit status 0 when every command succeeds; a failing command's output is printed.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "navigation_example"
TORCH_CPU_INDEX = "https://download.pytorch.org/whl/cpu"

# Every learner / regressor option the README and docs/learners.md document, one training iteration each.
TRAIN_OPTIONS = (
    [],
    ["learner=additive"],
    ["learner=additive", "regressor=linear"],
    ["learner=loglinear"],
    ["learner=linear_mmp"],
    ["learner=linear_mmp", "learner.mode=incremental"],
    ["learner=mmpboost"],
    ["learner=mmpboost", "regressor=tree"],
    ["learner=bundle"],
    ["learner=bundle", "learner.variant=values", "learner.l2=50"],
    ["learner.novelty=0"],
    ["learner.objective_kind=nll"],
    ["trainer.torch_threads=1"],
    ["trainer.torch_threads=null", "trainer.threads=1"],
)

# Every task on tiny generated data (or its shipped example), one iteration of the default learner; the
# pedestrian and taxi Gibbs / IOHC models where the task trains them itself. Options of later tasks are added
# here as they are documented.
_SMALL = ["regressor.members=2", "regressor.steps=20"]
TASK_OPTIONS = (
    ["task=footstep", "task.data.generated.num_train=1", "task.data.generated.num_val=1",
     "task.data.generated.num_test=1", "task.data.generated.max_steps=12", *_SMALL],
    ["task=grasp", "task.data.generated.num_train=2", "task.data.generated.num_val=1",
     "task.data.generated.num_test=1", "task.data.generated.approaches_per_object=1", *_SMALL],
    ["task=pedestrian", "learner.objective_kind=nll", *_SMALL],
    ["task=taxi", "task.data.generated.rows=4", "task.data.generated.cols=4",
     "task.data.generated.num_train=10", "task.data.generated.num_val=5", "task.data.generated.num_test=5",
     *_SMALL],
    ["task=pedestrian", "task.model=iohc"],
    ["task=taxi", "task.model=iohc", "task.data.generated.rows=4", "task.data.generated.cols=4",
     "task.data.generated.num_train=10", "task.data.generated.num_val=5", "task.data.generated.num_test=5"],
    ["task=arm", "task.data.generated.num_train=1", "task.data.generated.num_val=1",
     "task.data.generated.num_test=1", "task.data.generated.problems_per_scene=2", "task.grid.voxel=0.2",
     "task.grid.lower=[-0.6,-1.0,-0.4]", "task.grid.upper=[1.2,1.0,1.4]", "task.chomp.waypoints=6",
     "task.chomp.iterations=20", "task.chomp.max_iterations=40", "task.chomp.restart_every=20",
     "task.chomp.voxel=0.08", *_SMALL],
)  # fmt: skip


def run(cmd: list[str], log: list[str], env: dict[str, str] | None = None, timeout: int = 1800) -> bool:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout, cwd=ROOT)
    ok = proc.returncode == 0
    line = f"{'ok  ' if ok else 'FAIL'} {time.perf_counter() - t0:6.1f} s  {' '.join(cmd)}"
    print(line, flush=True)
    log.append(line)
    if not ok:
        print(proc.stdout[-3000:], proc.stderr[-3000:], sep="\n")
    return ok


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--venv", default=None, help="where to create the environment (default: a temporary folder)"
    )
    p.add_argument("--keep", action="store_true", help="keep the environment afterwards")
    p.add_argument("--reuse", action="store_true", help="--venv already holds the plain install: only run")
    p.add_argument("--skip", type=int, default=0, help="skip the first N training options (with --reuse)")
    p.add_argument("--torch", default="torch", help="torch requirement installed first (as make does)")
    p.add_argument(
        "--torch-index", default=None, help=f"index for torch, e.g. the CPU builds' {TORCH_CPU_INDEX}"
    )
    a = p.parse_args()
    venv = Path(a.venv or tempfile.mkdtemp(prefix="learch-plain-"))
    log: list[str] = []
    py = str(venv / ("Scripts" if os.name == "nt" else "bin") / "python")
    if a.reuse:
        ok = Path(py).exists()
    else:
        ok = run([sys.executable, "-m", "venv", str(venv)], log)
        index = ["--index-url", a.torch_index] if a.torch_index else []
        ok = ok and run([py, "-m", "pip", "install", "-q", *index, a.torch], log)
        ok = ok and run([py, "-m", "pip", "install", "-q", str(ROOT)], log)  # no extras
    if ok:
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg", "PYTHONPATH": ""}
        bin_dir = Path(py).parent
        with tempfile.TemporaryDirectory() as tmp:
            base = [f"task.data.root={DATA}", "trainer.iterations=1", "trainer.progress=false"]
            for i, options in enumerate(TRAIN_OPTIONS):
                if i < a.skip and i > 0:  # run0 is needed by predict / evaluate / distill
                    continue
                ok &= run(
                    [str(bin_dir / "learch-train"), *base, *options, f"hydra.run.dir={tmp}/run{i}"], log, env
                )
            for i, options in enumerate(TASK_OPTIONS):
                cmd = [str(bin_dir / "learch-train"), "trainer.iterations=1", "trainer.progress=false"]
                ok &= run([*cmd, *options, f"hydra.run.dir={tmp}/task{i}"], log, env)
            ck = f"{tmp}/run0/checkpoints/best.pt"
            image = sorted((DATA / "test").glob("*.png"))[0]
            ok &= run(
                [
                    str(bin_dir / "learch-predict"),
                    f"checkpoint={ck}",
                    f"image={image}",
                    "start=[2,2]",
                    "goal=[60,60]",
                    f"out_dir={tmp}/pred",
                ],
                log,
                env,
            )
            ok &= run(
                [
                    str(bin_dir / "learch-evaluate"),
                    f"checkpoint={ck}",
                    f"task.data.root={DATA}",
                    "split=test",
                ],
                log,
                env,
            )
            ok &= run(
                [str(bin_dir / "learch-distill"), f"checkpoint={ck}", f"out={tmp}/distilled.pt", "steps=20"],
                log,
                env,
            )
    if not a.keep and a.venv is None:
        shutil.rmtree(venv, ignore_errors=True)
    print(
        f"\n{sum(line.startswith('ok') for line in log)} ok, {sum(line.startswith('FAIL') for line in log)} failed"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
