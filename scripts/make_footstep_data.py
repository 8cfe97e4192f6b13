"""Thin wrapper of the installed ``learch-make-data footstep`` (learch_torch/tasks/footstep/make_data.py)."""

import sys

from learch_torch.tools.make_data import main

if __name__ == "__main__":
    sys.exit(main(["footstep", *sys.argv[1:]]))
