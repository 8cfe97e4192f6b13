"""Write a generated navigation data set in the folder format users bring (docs/navigation.md).

    learch-make-data navigation --out data/navigation_example --size 64 --train 6 --val 2 --test 2
    learch-make-data navigation --out data/aerial_example --world aerial --size 128

Each split gets NAME.png (RGB overhead image), NAME.json ({"paths": [[[row, col], ...], ...]}) and
NAME.cost.npy (the hidden expert costs, which only generated data has; it enables the cost-ratio metric).

The set is written into a temporary folder beside --out and moved into place when complete, so an interrupted
run leaves no partial data; an --out that already holds files is refused unless --overwrite is given (then
its train/, val/ and test/ folders are replaced). Bad arguments get one line ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import shutil
import signal
import sys
import tempfile
from pathlib import Path

from learch_torch.core.splits import SPLITS
from learch_torch.tasks.common.data_maker import data_maker_parser, generated_counts
from learch_torch.tasks.navigation import GeneratedData, generate_split
from learch_torch.tasks.navigation.folder import write_split


def _fail(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command in messages) and write the set; the
    exit status (bad arguments exit 2 with one line)."""
    p = data_maker_parser(prog, __doc__, train=6, val=2, test=2, unit="images", out="data/navigation_example")
    p.add_argument("--size", type=int, default=64, help="image side in cells (at least 16)")
    p.add_argument("--paths", type=int, default=2, help="demonstrations per image (at least 1)")
    p.add_argument("--expert", default="road", choices=["road", "stealthy"])
    p.add_argument(
        "--world",
        default="classic",
        choices=["classic", "aerial"],
        help="the generated world (aerial: rendered imagery)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace the splits of an existing --out")
    a = p.parse_args(argv)
    for name, value, low in (("--size", a.size, 16), ("--train", a.train, 1), ("--val", a.val, 1)):
        if value < low:
            _fail(f"{name} {value}: must be at least {low}")
    if a.test < 0:
        _fail(f"--test {a.test}: must be at least 0")
    if a.paths < 1:
        _fail(f"--paths {a.paths}: must be at least 1 (an image without demonstrations teaches nothing)")
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        _fail(f"--out {out} is an existing file; give a folder")
    if out.is_dir() and any(out.iterdir()) and not a.overwrite:
        _fail(f"--out {out} already holds files; give a new folder, or --overwrite to replace its splits")
    try:
        cfg = GeneratedData(
            **generated_counts(a), size=a.size, paths_per_map=a.paths, expert=a.expert, world=a.world
        )
    except ValueError as exc:
        _fail(str(exc).replace("task.data.generated.", "--"))
    signal.signal(signal.SIGTERM, _terminate)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _fail(f"--out {out}: cannot create its parent folder ({exc.strerror})")
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        written = {}
        for split in SPLITS:
            if cfg.count(split):
                write_split(tmp, split, generate_split(cfg, split))
                written[split] = cfg.count(split)
        out.mkdir(exist_ok=True)
        for split in SPLITS:
            if (out / split).exists() and split in written:
                shutil.rmtree(out / split)
                print(f"replaced {out / split}")
            if split in written:
                (tmp / split).rename(out / split)
                print(f"wrote {written[split]} images to {out / split}")
            elif (out / split).exists():
                print(f"kept {out / split} from before (this run wrote no {split} split)")
    except KeyboardInterrupt:
        _fail(f"interrupted; nothing was written to {out}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0
