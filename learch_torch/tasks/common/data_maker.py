"""What every task's data maker (``learch-make-data TASK``, ``tasks/TASK/make_data.py``) shares: a parser whose
bad arguments get one line ``error: ...`` (exit status 2), and the options where to write, how many examples per
split and which seed."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from learch_torch import version_line


class DataMakerParser(argparse.ArgumentParser):
    """An argument parser that reports a bad argument in one line ``error: ... (see --help)``, exit status 2."""

    def error(self, message: str) -> NoReturn:  # one line, not usage + message
        print(f"error: {message} (see --help)", file=sys.stderr)
        sys.exit(2)


def data_maker_parser(
    prog: str | None, doc: str, *, train: int, val: int, test: int, unit: str, out: str | None = None
) -> DataMakerParser:
    """The parser of one task's data maker with ``--version``, ``--out`` (required unless ``out`` is its default), ``--train``,
    ``--val``, ``--test`` (``unit`` per split) and ``--seed``; the task adds its own options.

    Args:
        prog: the command in messages (``learch-make-data TASK``); None: the script's name.
        doc: the maker module's docstring (shown by ``--help``).
        train, val, test: the default counts per split.
        unit: what is counted (``images``, ``boards``, ...).
        out: the default data root; None makes ``--out`` required.
    """
    p = DataMakerParser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=version_line(prog or p.prog))
    where = "the data root to write (train/ val/ test/)"
    if out is None:
        p.add_argument("--out", required=True, help=where)
    else:
        p.add_argument("--out", default=out, help=where)
    for split, count in (("train", train), ("val", val), ("test", test)):
        p.add_argument(f"--{split}", type=int, default=count, help=f"{unit} in the {split} split")
    p.add_argument("--seed", type=int, default=0, help="seed of the generator")
    return p


def generated_counts(args: argparse.Namespace) -> dict[str, int]:
    """``num_train``, ``num_val``, ``num_test`` and ``seed`` of the parsed options: the keys every task's
    generated-data settings take."""
    return {"num_train": args.train, "num_val": args.val, "num_test": args.test, "seed": args.seed}
