"""Thin wrapper of the installed ``learch-make-data navigation`` (learch_torch/tasks/navigation/make_data.py)."""

import sys

from learch_torch.tools.make_data import main

if __name__ == "__main__":
    sys.exit(main(["navigation", *sys.argv[1:]]))
