"""Write a generated footstep data set in the folder format users bring (docs/footstep.md).

    learch-make-data footstep --out data/footstep_example --length 2.0 --width 1.0 --train 6 --val 2 --test 2

Each split gets NAME.npy ((H, W) float32 heights in metres at 1 cm), NAME.json ({"cell_size", "sequences": the
expert's walks across the board}) and NAME.expert.json (the hidden expert's parameters, which only generated
data has; it enables the regret and limit metrics).
"""

from __future__ import annotations

from learch_torch.tasks.common.data_maker import data_maker_parser, generated_counts
from learch_torch.tasks.footstep import GeneratedData, generate_split, write_split


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; 0."""
    p = data_maker_parser(prog, __doc__, train=6, val=2, test=2, unit="boards", out="data/footstep_example")
    p.add_argument("--length", type=float, default=2.0, help="board length along x (m)")
    p.add_argument("--width", type=float, default=1.0, help="board width along y (m)")
    p.add_argument("--sequences", type=int, default=2, help="expert walks per board")
    a = p.parse_args(argv)
    cfg = GeneratedData(
        **generated_counts(a), sequences_per_board=a.sequences, length=a.length, width=a.width
    )
    for split in ("train", "val", "test"):
        if cfg.count(split):
            recs = generate_split(cfg, split)
            folder = write_split(a.out, split, recs)
            print(f"wrote {len(recs)} boards ({sum(r.num_steps for r in recs)} steps) to {folder}")
    return 0
