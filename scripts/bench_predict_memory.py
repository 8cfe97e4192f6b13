"""Peak memory and time of ``learch-predict`` on large images (docs/cli.md): costs are evaluated in tiles, so memory
beyond the image, its cost map and the planner's arrays stays bounded, and time grows linearly with the pixels.

    python scripts/bench_predict_memory.py --checkpoint RUN/checkpoints/best.pt [--sizes 1000 2000 4000]

Each size runs the real command line (``scripts/predict.py``) in a fresh process on a generated overhead image
(a 512^2 world enlarged to the size), corner to corner; the peak resident memory of that process
(``ru_maxrss``) is compared with the same command on a 64^2 image (Python, torch and the model alone). Without
``--checkpoint`` a model of the default size (30 iterations of an 8 x 15 MLP ensemble) is trained first.
With ``--geo`` the images are GeoTIFFs (3 uint8 bands, a UTM CRS, tiled and compressed) and the model is
trained on ``data/navigation_geo_example`` (``task.data.format=geo``); the command also writes the learned
cost GeoTIFF and the path GeoJSON (``geo_out``). Beside each size the same process peak of the peer way to read
it, the whole stack at once in float64 (``rasterio``'s ``read()``, what the reader did before it read windows),
is measured in a child of its own. Not a timed test: run it by hand; it prints one JSON line per size and a
table.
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


def _geotiff(size: int, folder: Path) -> Path:
    """The enlarged world as a (3, size, size) uint8 GeoTIFF in UTM zone 32N, written 512 rows at a time."""
    import rasterio
    from rasterio.transform import Affine
    from rasterio.windows import Window

    path = folder / f"map_{size}.tif"
    if not path.is_file():
        big = cv2.imread(str(_image(size, folder)))[:, :, ::-1]
        profile = {"driver": "GTiff", "height": size, "width": size, "count": 3, "dtype": "uint8"}
        profile |= {"crs": "EPSG:32632", "transform": Affine(0.5, 0, 500000, 0, -0.5, 5000000)}
        with rasterio.open(path, "w", tiled=True, compress="deflate", **profile) as dst:
            for r0 in range(0, size, 512):
                rows = big[r0 : r0 + 512]
                dst.write(np.moveaxis(rows, 2, 0), window=Window(0, r0, size, len(rows)))
    return path


def _whole_stack_read(image: Path) -> dict:
    """Peak RSS (MB) of a child that reads the GeoTIFF as the reader once did: every band at once in float64."""
    code = (
        "import resource, sys, numpy as np, rasterio; src = rasterio.open(sys.argv[1]); d = src.read(masked=True); "
        "s = [d[i].astype(np.float64).filled(np.nan) for i in range(src.count)]; "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code, str(image)], capture_output=True, text=True, check=True)
    return {"whole_stack_read_mb": int(out.stdout.split()[-1]) / 1024}


def _predict(ck: Path, image: Path, size: int, out: Path, extra: tuple[str, ...] = ()) -> dict:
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
        *extra,
    ]
    proc = subprocess.run([sys.executable, "-c", code, *cmd], capture_output=True, text=True)
    rc, rss_kb, seconds, cpu = proc.stdout.split()
    if int(rc) != 0:
        raise SystemExit(f"predict failed on {image}: {proc.stderr.strip()}")
    return {"mb": int(rss_kb) / 1024, "seconds": float(seconds), "cpu_seconds": float(cpu)}


def _train(folder: Path, geo: bool) -> Path:
    run = folder / ("run_geo" if geo else "run")
    data = (
        [f"task.data.root={ROOT / 'data' / 'navigation_geo_example'}", "task.data.format=geo"]
        if geo
        else ["task.data.generated.num_train=8"]
    )
    print(f"training a default-size model (30 iterations, 8 x 15 ensemble) on {data[0]} ...", flush=True)
    subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *data, "logger=none", f"hydra.run.dir={run}"],
        check=True,
        capture_output=True,
    )
    return run / "checkpoints" / "best.pt"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000])
    p.add_argument("--work", default=None, help="folder for images and outputs (default: a temporary one)")
    p.add_argument("--geo", action="store_true", help="GeoTIFF images, a geo-trained model, geo_out files")
    a = p.parse_args()
    folder = Path(a.work or tempfile.mkdtemp(prefix="bench_predict_"))
    folder.mkdir(parents=True, exist_ok=True)
    ck = Path(a.checkpoint) if a.checkpoint else _train(folder, a.geo)
    make = _geotiff if a.geo else _image
    extra = ("geo_out={out}",) if a.geo else ()

    def run(size: int) -> dict:
        out = folder / f"out_{size}"
        return _predict(ck, make(size, folder), size, out, tuple(e.format(out=out) for e in extra))

    base = run(64)
    print(json.dumps({"size": 64, **base}), flush=True)
    rows = []
    for size in a.sizes:
        t0 = time.perf_counter()
        image = make(size, folder)
        r = run(size)
        if a.geo:
            r |= _whole_stack_read(image)
        r["above_baseline_mb"] = r["mb"] - base["mb"]
        r["us_per_pixel"] = 1e6 * (r["seconds"] - base["seconds"]) / size**2
        r["cpu_us_per_pixel"] = 1e6 * (r["cpu_seconds"] - base["cpu_seconds"]) / size**2
        rows.append((size, r))
        print(
            json.dumps({"size": size, **r, "image_seconds": time.perf_counter() - t0 - r["seconds"]}),
            flush=True,
        )
    print(f"\nbaseline (64^2 image: Python, torch, the model): {base['mb']:.0f} MB, {base['seconds']:.1f} s")
    peer = " whole-stack read peak (MB) |" if a.geo else ""
    print(
        "| image | peak RSS (MB) | above baseline (MB) | bytes per pixel above baseline | wall (s) | CPU (s) |"
        f" CPU us per pixel |{peer}"
    )
    print("|---" * (7 + bool(a.geo)) + "|")
    for size, r in rows:
        bpp = r["above_baseline_mb"] * 2**20 / size**2
        whole = f" {r['whole_stack_read_mb']:.0f} |" if a.geo else ""
        print(
            f"| {size}^2 | {r['mb']:.0f} | {r['above_baseline_mb']:.0f} | {bpp:.0f} | {r['seconds']:.1f} | "
            f"{r['cpu_seconds']:.1f} | {r['cpu_us_per_pixel']:.1f} |{whole}"
        )


if __name__ == "__main__":
    main()
