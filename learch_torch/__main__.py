"""``python -m learch_torch``: list the installed tools, print the version, or run a tool by name.

python -m learch_torch                      # the tools and what each does
python -m learch_torch --version
python -m learch_torch make-data navigation --out DIR   # = learch-make-data navigation --out DIR
"""

from __future__ import annotations

import sys

from learch_torch import __version__
from learch_torch.tools import find, usage


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line); the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0
    if argv[0] == "--version":
        print(f"learch-torch {__version__}")
        return 0
    tool = find(argv[0])
    if tool is None:
        print(f"error: no tool named {argv[0]!r}; `python -m learch_torch` lists the tools", file=sys.stderr)
        return 2
    return tool.run(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
