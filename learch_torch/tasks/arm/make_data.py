"""Write the arm task's generated data set (household scenes + the hidden-preference expert's trajectories).

    learch-make-data arm --out data/arm --seed 0 --preference above
    learch-train task=arm task.data.root=data/arm task.preference=above learner.novelty=0

The folder is in the task's user format (ROOT/{train,val,test}/scenes/NAME.yaml + trajectories.json), to
inspect or edit; ROOT/meta.json records the generator's settings and the hidden cost.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

from learch_torch.tasks.arm import ArmTask
from learch_torch.tasks.arm.features import PREFERENCE_TEXT
from learch_torch.tasks.common.data_maker import data_maker_parser, generated_counts


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; the exit
    status (2 with one line when ``--out`` already holds a data set)."""
    p = data_maker_parser(prog, __doc__, train=3, val=2, test=3, unit="scenes")
    p.add_argument("--preference", default="above", choices=sorted(PREFERENCE_TEXT))
    p.add_argument("--problems", type=int, default=5, help="demonstrations per scene")
    args = p.parse_args(argv)
    root = Path(args.out)
    if any((root / s / "trajectories.json").exists() for s in ("train", "val", "test")):
        print(f"error: {root} already holds an arm data set; give a new --out", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    gen = {**generated_counts(args), "problems_per_scene": args.problems}
    task = ArmTask(data={"generated": gen}, preference=args.preference)
    for split in ("train", "val", "test"):
        recs = task.records(split)
        if recs:
            task.data_format.write_split(root, split, recs)
        print(task.describe(split))
    meta = {"generated": gen, "preference": args.preference, "hidden_cost": PREFERENCE_TEXT[args.preference]}
    root.mkdir(parents=True, exist_ok=True)
    (root / "meta.json").write_text(json.dumps(meta, indent=1))
    print(f"wrote {root}")
    return 0
