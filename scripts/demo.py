"""`make demo`: plan across a generated cost map and write a picture of the path.

python scripts/demo.py [--out outputs/demo]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from learch_torch.planning import astar


def generated_costs(size: int, rng: np.random.Generator) -> np.ndarray:
    """Smooth random terrain costs in [1, 20) with a few blocked discs."""
    noise = cv2.GaussianBlur(rng.standard_normal((size, size)), (0, 0), size / 20)
    noise = (noise - noise.min()) / (np.ptp(noise) + 1e-12)
    costs = 1.0 + 19.0 * noise**2
    for _ in range(6):
        c = rng.integers(size // 5, 4 * size // 5, 2)
        mask = np.zeros((size, size), np.uint8)
        cv2.circle(mask, (int(c[1]), int(c[0])), int(rng.integers(size // 30, size // 12)), 1, -1)
        costs[mask > 0] = np.inf
    return costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="outputs/demo")
    parser.add_argument("--size", type=int, default=300)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    costs = generated_costs(args.size, rng)
    start, goal = (2, 2), (args.size - 3, args.size - 3)
    res = astar(costs, start, goal)
    finite = np.isfinite(costs)
    img = np.zeros(costs.shape, np.uint8)
    img[finite] = (255 * (1 - (costs[finite] - 1) / 19)).astype(np.uint8)
    rgb = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    rgb[~finite] = (40, 40, 40)
    rgb[res.path[:, 0], res.path[:, 1]] = (0, 200, 0)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(
        str(out / "planner_path.png"), cv2.resize(rgb, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    )
    print(f"A* from {start} to {goal}: cost {res.cost:.2f}, {len(res.path)} cells, {res.expanded} expanded")
    print(f"picture: {out / 'planner_path.png'}")


if __name__ == "__main__":
    main()
