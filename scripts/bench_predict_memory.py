"""Peak memory and time of ``learch-predict`` on large images (docs/cli.md): costs are evaluated in tiles, so memory
beyond the image, its cost map and the planner's arrays stays bounded, and time grows linearly with the pixels.

    python scripts/bench_predict_memory.py --checkpoint RUN/checkpoints/best.pt [--sizes 1000 2000 4000]

Each size runs the real command line (``scripts/predict.py``) in a fresh process on a generated overhead image
(a 512^2 world enlarged to the size), corner to corner; the peak resident memory of that process
(``ru_maxrss``) is compared with the same command on a 64^2 image (Python, torch and the model alone). Without
``--checkpoint`` a model of the default size (30 iterations of an 8 x 15 MLP ensemble) is trained first.
Not a timed test: run it by hand; it prints one JSON line per size and a table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from learch_torch.tasks.navigation.world import generate_world

ROOT = Path(__file__).resolve().parents[1]


def _image(size: int, folder: Path) -> Path:
    path = folder / f"map_{size}.png"
    if not path.is_file():
        base = generate_world(512, np.random.default_rng(0)).image
        big = cv2.resize(base, (size, size), interpolation=cv2.INTER_LINEAR)
        cv2.imwrite(str(path), cv2.cvtColor(big, cv2.COLOR_RGB2BGR))
    return path


def _predict(ck: Path, image: Path, size: int, out: Path) -> dict:
    """One learch-predict run in a child process: wall seconds and the child's peak RSS (MB)."""
    code = (
        "import resource, subprocess, sys, time; t = time.perf_counter(); "
        "p = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
        "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
        "print(p.returncode, u.ru_maxrss, time.perf_counter() - t, u.ru_utime + u.ru_stime); "
        "sys.stderr.write(p.stderr)"
    )
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "predict.py"),
        f"checkpoint={ck}",
        f"image={image}",
        "start=[0,0]",
        f"goal=[{size - 1},{size - 1}]",
        f"out_dir={out}",
        "overwrite=true",
    ]
    proc = subprocess.run([sys.executable, "-c", code, *cmd], capture_output=True, text=True)
    rc, rss_kb, seconds, cpu = proc.stdout.split()
    if int(rc) != 0:
        raise SystemExit(f"predict failed on {image}: {proc.stderr.strip()}")
    return {"mb": int(rss_kb) / 1024, "seconds": float(seconds), "cpu_seconds": float(cpu)}


def _train(folder: Path) -> Path:
    run = folder / "run"
    print("training a default-size model (30 iterations, 8 x 15 ensemble, 8 maps) ...", flush=True)
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "train.py"),
            "task.data.generated.num_train=8",
            "logger=none",
            f"hydra.run.dir={run}",
        ],
        check=True,
        capture_output=True,
    )
    return run / "checkpoints" / "best.pt"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000])
    p.add_argument("--work", default=None, help="folder for images and outputs (default: a temporary one)")
    a = p.parse_args()
    folder = Path(a.work or tempfile.mkdtemp(prefix="bench_predict_"))
    folder.mkdir(parents=True, exist_ok=True)
    ck = Path(a.checkpoint) if a.checkpoint else _train(folder)
    base = _predict(ck, _image(64, folder), 64, folder / "out_64")
    print(json.dumps({"size": 64, **base}), flush=True)
    rows = []
    for size in a.sizes:
        t0 = time.perf_counter()
        image = _image(size, folder)
        r = _predict(ck, image, size, folder / f"out_{size}")
        r["above_baseline_mb"] = r["mb"] - base["mb"]
        r["us_per_pixel"] = 1e6 * (r["seconds"] - base["seconds"]) / size**2
        r["cpu_us_per_pixel"] = 1e6 * (r["cpu_seconds"] - base["cpu_seconds"]) / size**2
        rows.append((size, r))
        print(
            json.dumps({"size": size, **r, "image_seconds": time.perf_counter() - t0 - r["seconds"]}),
            flush=True,
        )
    print(f"\nbaseline (64^2 image: Python, torch, the model): {base['mb']:.0f} MB, {base['seconds']:.1f} s")
    print(
        "| image | peak RSS (MB) | above baseline (MB) | bytes per pixel above baseline | wall (s) | us per pixel |"
    )
    print("|---|---|---|---|---|---|")
    for size, r in rows:
        bpp = r["above_baseline_mb"] * 2**20 / size**2
        print(
            f"| {size}^2 | {r['mb']:.0f} | {r['above_baseline_mb']:.0f} | {bpp:.0f} | {r['seconds']:.1f} | "
            f"{r['cpu_seconds']:.1f} | {r['cpu_us_per_pixel']:.1f} |"
        )


if __name__ == "__main__":
    main()
