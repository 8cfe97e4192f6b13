"""Run every command of README.md and docs/*.md, the long ones too, at their documented (full) settings.

    python scripts/run_docs_commands.py --list
    python scripts/run_docs_commands.py
    python scripts/run_docs_commands.py --only docs/arm.md --small --shell zsh

The first lists every command (doc:line, ``long``, ``install`` or ``-``, its tool, its text); the second runs
them all in doc order under bash (nightly-sized); the third runs one page with the tests' small settings under
zsh. The installation commands (``python -m venv``, ``pip``) are never run: they would install into the
environment that runs this script (tests/test_install.py runs them in a fresh one).

Placeholders (RUN, OUT, DIR, IMG.png, ...) are substituted by the rules of tests/docs_commands.py, under
``--tmp`` (default: a fresh temporary folder). Without ``--small`` no small settings are appended: each command
runs as documented. Exit status 1 when any command fails; each failure is one line.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import docs_commands as dc  # noqa: E402


def _child_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> int:
    """Entry point: list or run the documented commands."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--list", action="store_true", help="print every command with its doc:line and whether long"
    )
    ap.add_argument("--only", action="append", default=[], help="run only this doc (repeatable)")
    ap.add_argument(
        "--small", action="store_true", help="append the tests' small settings (and skip long ones)"
    )
    ap.add_argument("--shell", default="bash", help="bash (default) or zsh")
    ap.add_argument(
        "--tmp", type=Path, default=None, help="folder for RUN, OUT, ... (default: a temporary one)"
    )
    args = ap.parse_args(argv)
    commands = dc.all_commands()
    if args.only:
        commands = [c for c in commands if c.doc in args.only]
    if args.list:
        for c in commands:
            kind = "long" if c.long else "install" if c.install else "-"
            print(f"{c.where}\t{kind}\t{c.tool}\t{c.text}")
        return 0
    tmp = args.tmp or Path(tempfile.mkdtemp(prefix="docs-commands-"))
    failures: list[str] = []
    for doc in dict.fromkeys(c.doc for c in commands):
        page = [c for c in commands if c.doc == doc and not (c.install or (args.small and c.long))]
        prepared = dc.prepare_page(page, tmp / Path(doc).stem, small=args.small)
        for p in prepared:
            same = f"  (as {p.same_as}: not run again)" if p.same_as else ""
            print(f"$ {p.command.where}: {p.text}{same}", flush=True)
            found = list(p.problems)
            found += dc.zsh_glob_errors(p.command) if args.shell == "zsh" else []
            wall, cpu = time.perf_counter(), _child_cpu()
            found = found or dc.run(p, args.shell, timeout=24 * 3600)
            failures += found
            took = f"({time.perf_counter() - wall:.1f} s wall, {_child_cpu() - cpu:.1f} s CPU)"
            print("\n".join(found) or "ok", took, flush=True)
    ran = sum(1 for c in commands if not (c.install or (args.small and c.long)))
    print(f"{len(failures)} failing of {ran} commands; folders under {tmp}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
