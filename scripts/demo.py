"""`make demo`: train LEARCH on the default generated navigation data, predict on held-out maps, evaluate.

    python scripts/demo.py [--out outputs/demo] [--iterations 30]

Everything goes through the real command-line tools (learch-train, learch-predict, learch-evaluate), so the
demo is also a recipe: the commands it runs are printed as it goes. An earlier demo in --out is kept: the new one
goes to --out-2 (-3, ...) and the demo says so.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path

import cv2

from learch_torch.io.output_dirs import unused_dir
from learch_torch.tasks.navigation import GeneratedData, generate_split

SCRIPTS = Path(__file__).resolve().parent


def run(script: str, *args: str) -> str:
    cmd = [sys.executable, str(SCRIPTS / script), *args]
    print("$ " + " ".join(shlex.quote(c) for c in ["python", f"scripts/{script}", *args]), flush=True)
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        sys.exit(proc.returncode)
    return proc.stdout


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="outputs/demo")
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--maps", type=int, default=4, help="held-out maps to predict on")
    a = p.parse_args()
    asked = Path(a.out).resolve()
    # Never overwrite an earlier demo (its checkpoints may be someone's work): version the folder instead.
    out = unused_dir(asked)
    if out != asked:
        print(f"{asked} holds an earlier demo; writing this one to {out} instead")
    run_dir = out / "run"
    print(run("train.py", f"trainer.iterations={a.iterations}", f"hydra.run.dir={run_dir}"), end="")

    # Held-out maps of the default benchmark (the test split), as a user would bring them: PNG files + queries.
    images = out / "test_images"
    images.mkdir(parents=True, exist_ok=True)
    queries = []
    for rec in generate_split(GeneratedData(), "test")[: a.maps]:
        path = images / f"{rec.name}.png"
        cv2.imwrite(str(path), cv2.cvtColor(rec.image, cv2.COLOR_RGB2BGR))
        demo = rec.paths[0]
        queries.append({"image": str(path), "start": demo[0].tolist(), "goal": demo[-1].tolist()})
    (out / "queries.json").write_text(json.dumps(queries, indent=1))
    ck = run_dir / "checkpoints" / "best.pt"
    print(
        run(
            "predict.py",
            f"checkpoint={ck}",
            f"queries={out / 'queries.json'}",
            f"out_dir={out / 'predictions'}",
        ),
        end="",
    )
    metrics = run("evaluate.py", f"checkpoint={ck}", "split=test", "pictures=true").strip().splitlines()[-1]
    (out / "test_metrics.json").write_text(metrics + "\n")
    m = json.loads(metrics)
    b = m["baseline_uniform"]
    print(
        f"\nheld-out test maps ({m['examples']} demonstrations): cost ratio {m['cost_ratio']:.3f} "
        f"(straight line {b['cost_ratio']:.3f}), path match {m['path_match']:.3f} (straight line "
        f"{b['path_match']:.3f})"
    )
    print(f"pictures:    {out / 'predictions'}/overlay_*.png, costmap_*.png (the learned plans)")
    print(f"             {run_dir / 'pictures' / 'test'}/*.png (demonstrated vs learned plans)")
    print(f"answers:     {out / 'predictions' / 'predictions.json'}")
    print(f"checkpoints: {run_dir / 'checkpoints'}")
    print(f"TensorBoard: tensorboard --logdir {run_dir / 'tb'}")


if __name__ == "__main__":
    main()
