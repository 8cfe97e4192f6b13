"""Write a generated navigation data set in the folder format users bring (see README, "Your own data").

    python scripts/make_navigation_data.py --out data/navigation_example --size 64 --train 6 --val 2 --test 2

Each split gets NAME.png (RGB overhead image), NAME.json ({"paths": [[[row, col], ...], ...]}) and
NAME.cost.npy (the hidden expert costs, which only generated data has; it enables the cost-ratio metric).
"""

from __future__ import annotations

import argparse

from learch_torch.io.navigation_folder import write_split
from learch_torch.tasks.navigation import GeneratedData, generate_split


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="data/navigation_example")
    p.add_argument("--size", type=int, default=64)
    p.add_argument("--train", type=int, default=6)
    p.add_argument("--val", type=int, default=2)
    p.add_argument("--test", type=int, default=2)
    p.add_argument("--paths", type=int, default=2, help="demonstrations per image")
    p.add_argument("--expert", default="road", choices=["road", "stealthy"])
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    cfg = GeneratedData(
        num_train=a.train,
        num_val=a.val,
        num_test=a.test,
        size=a.size,
        paths_per_map=a.paths,
        expert=a.expert,
        seed=a.seed,
    )
    for split in ("train", "val", "test"):
        if cfg.count(split):
            folder = write_split(a.out, split, generate_split(cfg, split))
            print(f"wrote {cfg.count(split)} images to {folder}")


if __name__ == "__main__":
    main()
