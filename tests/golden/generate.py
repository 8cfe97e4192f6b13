"""Write the goldens: ``python -m tests.golden.generate [--only PATTERN ...]`` from the repository root.

A deliberate step: regenerate only when a change of numbers is intended, and say so in the commit. Each case's
result goes to ``tests/golden/data/NAME.json``. The ``checkpoint/*`` cases evaluate the stored checkpoints
(``tests/golden/data/checkpoint/NAME.pt``): they pin that checkpoints written by today's code keep loading, so an
existing one is kept, and a missing one is trained and stored; ``--new-checkpoints`` trains them all again. The
tests never write.
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
import tempfile
import time
from pathlib import Path

import torch

from .cases import all_cases, checkpoint_file, dumps, make_checkpoint


def main(argv: list[str] | None = None) -> int:
    """Compute and write the goldens selected by ``--only`` (all of them by default).

    Args:
        argv: command-line arguments (None: ``sys.argv[1:]``).

    Returns:
        The exit status.
    """
    parser = argparse.ArgumentParser(prog="python -m tests.golden.generate", description=__doc__)
    parser.add_argument(
        "--only",
        action="append",
        metavar="NAME",
        help="a case name or fnmatch pattern (e.g. learner/bundle_values, 'config/*'); repeatable",
    )
    parser.add_argument(
        "--new-checkpoints",
        action="store_true",
        help="train and store the checkpoints of the selected checkpoint/* cases again (default: keep them)",
    )
    parser.add_argument("--list", action="store_true", help="print the case names and exit")
    args = parser.parse_args(argv)
    cases = all_cases()
    if args.only:
        chosen = [c for c in cases if any(fnmatch.fnmatchcase(c.name, p) for p in args.only)]
        if not chosen:
            parser.error(f"no case matches {args.only}; see --list")
        cases = chosen
    if args.list:
        print("\n".join(c.name for c in cases))
        return 0
    torch.set_num_threads(1)
    for case in cases:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="golden-") as scratch:
            if case.checkpoint is not None and (
                args.new_checkpoints or not checkpoint_file(case.checkpoint).is_file()
            ):
                make_checkpoint(case.checkpoint, Path(scratch) / "checkpoint")
            result = case.compute(Path(scratch) / "case")
        case.path.parent.mkdir(parents=True, exist_ok=True)
        case.path.write_text(dumps(result))
        print(f"{case.name}: {case.path} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
