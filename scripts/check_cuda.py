"""The CUDA path in one short run, for a machine with a GPU: each device-following part trained or evaluated
on ``cuda`` and on ``cpu`` with the same seed and settings, their numbers compared.

Checked: ``learch-train`` (in process, as the CLI runs it) on tiny generated navigation data with
exponentiated LEARCH on the MLP ensemble and on the CNN (``regressor=cnn task.features=pixels``), and the
parametric learners ``maxent_deep``, ``direct_mmp``, ``blackbox`` and ``bc``: that the CUDA run allocated device
memory (it really ran there), and its validation objective of every iteration against the CPU run's (float32
kernels differ between devices in the last bits: relative 1e-3 by default); then the arm's dense clearance on
CUDA tensors (the torch path) against the compiled CPU kernel.

    python scripts/check_cuda.py [--out DIR] [--iterations 2]
    python scripts/check_cuda.py --against cpu     # a dry run of the script itself, CPU against CPU

Exit status 0 when every check passes, 1 when one differs, 2 without a CUDA device (nothing to check).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import torch
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "task.data.generated.num_train=2",
    "task.data.generated.num_val=1",
    "task.data.generated.num_test=1",
    "task.data.generated.size=32",
    "task.data.generated.paths_per_map=2",
    "logger=none",
    "trainer.progress=false",
    "trainer.torch_threads=1",
]
# name -> overrides (one config option each, as docs/deep.md writes them)
RUNS: dict[str, list[str]] = {
    "exp_learch mlp": ["regressor.members=2", "regressor.steps=10"],
    "exp_learch cnn": ["regressor=cnn", "task.features=pixels", "regressor.members=2", "regressor.steps=10"],
    "maxent_deep": ["learner=maxent_deep", "regressor=cnn", "task.features=pixels"],
    "direct_mmp": ["learner=direct_mmp", "regressor=cnn", "task.features=pixels"],
    "blackbox": ["learner=blackbox", "regressor=cnn", "task.features=pixels"],
    "bc": ["learner=bc"],
}


def _train(overrides: list[str], device: str, iterations: int, run_dir: Path) -> dict[str, Any]:
    from learch_torch.apps.train import train
    from learch_torch.io.checkpoint import load_checkpoint

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            config_name="train",
            overrides=[
                *TINY,
                *overrides,
                f"device={device}",
                f"trainer.iterations={iterations}",
                f"trainer.checkpoint_dir={run_dir / 'checkpoints'}",
            ],
        )
    on_gpu = device.startswith("cuda")
    if on_gpu:
        torch.cuda.reset_peak_memory_stats()
    train(cfg, run_dir)
    last = load_checkpoint(run_dir / "checkpoints" / "last.pt")
    peak = torch.cuda.max_memory_allocated() if on_gpu else 0  # > 0: the run did use the device
    return {"history": last["history"], "peak_bytes": int(peak)}


def _compare(cpu: dict[str, Any], gpu: dict[str, Any], rel: float) -> tuple[bool, str]:
    worst = 0.0
    for a, b in zip(cpu["history"], gpu["history"], strict=True):
        key = "val/objective"
        if key in a:
            worst = max(worst, abs(a[key] - b[key]) / max(abs(a[key]), 1e-12))
    return worst <= rel, f"max rel. diff. val/objective {worst:.2e}"


def _clearance(device: str) -> tuple[bool, str]:
    from learch_torch.chomp import DenseCollisionChecker, household_scene
    from learch_torch.chomp.robot import ArmRobot

    robot = ArmRobot.from_urdf().to(torch.float64)
    checker = DenseCollisionChecker(household_scene(), robot)
    q = torch.rand(256, 7, dtype=torch.float64, generator=torch.Generator().manual_seed(0)) * 2 - 1
    want = checker.clearance(q, backend="kernel")
    got = checker.clearance(q.to(device), backend="torch").cpu()
    diff = float((want - got).abs().max())
    return diff <= 1e-6, f"max |kernel - torch on {device}| {diff:.2e} m"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=None, help="folder of the runs (default: a temporary one)")
    parser.add_argument("--iterations", type=int, default=2, help="iterations of each run (2)")
    parser.add_argument("--rel", type=float, default=1e-3, help="relative tolerance on val/objective (1e-3)")
    parser.add_argument(
        "--against", default="cuda", help="the device compared with cpu (cuda; cpu: a dry run of this script)"
    )
    args = parser.parse_args(argv)
    if args.against.startswith("cuda") and not torch.cuda.is_available():
        print("error: no CUDA device here: nothing to check (run this on the GPU machine)", file=sys.stderr)
        return 2
    out = Path(args.out or tempfile.mkdtemp(prefix="check_cuda_"))
    rows, ok = [], True
    for name, overrides in RUNS.items():
        folder = out / name.replace(" ", "_")
        cpu = _train(overrides, "cpu", args.iterations, folder / "cpu")
        dev = _train(overrides, args.against, args.iterations, folder / "other")
        passed, why = _compare(cpu, dev, args.rel)
        used = dev["peak_bytes"] > 0 or not args.against.startswith("cuda")
        passed = passed and used
        detail = f"{why}; peak device memory {dev['peak_bytes'] / 2**20:.1f} MiB"
        rows.append({"check": name, "passed": passed, "detail": detail})
        ok &= passed
    passed, why = _clearance(args.against)
    rows.append({"check": "arm clearance", "passed": passed, "detail": why})
    ok &= passed
    for r in rows:
        print(f"{'ok  ' if r['passed'] else 'FAIL'} {r['check']:16s} {r['detail']}")
    (out / "check_cuda.json").write_text(json.dumps(rows, indent=1))
    name = torch.cuda.get_device_name(0) if args.against.startswith("cuda") else "cpu (dry run)"
    print(f"device: {name}; runs under {out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
