"""Write a generated grasp data set in the folder format (NAME.obj + NAME.json, plus NAME.expert.json).

    learch-make-data grasp --out DIR [--train 12 --val 3 --test 6 --approaches 2 --seed 0]

The objects cycle through ten kinds (boxes, cylinders, spheres, cones, tori, bottles, mugs with handles, L- and
T-shaped composites, random convex hulls); each approach direction is uniform on the sphere and its grasp is the
hidden expert's choice on the default 24 x 13 x 8 preshape grid.
"""

from __future__ import annotations

import torch

from learch_torch.tasks.common.data_maker import data_maker_parser, generated_counts
from learch_torch.tasks.grasp import GraspTask


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; 0."""
    ap = data_maker_parser(prog, __doc__, train=12, val=3, test=6, unit="objects")
    ap.add_argument("--approaches", type=int, default=2, help="approach directions (grasps) per object")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    gen = {**generated_counts(args), "approaches_per_object": args.approaches}
    task = GraspTask(data={"generated": gen})
    for split in ("train", "val", "test"):
        if gen[f"num_{split}"]:
            folder = task.data_format.write_split(args.out, split, task.records(split))
            print(f"{folder}: {len(task.records(split))} objects")
    return 0
