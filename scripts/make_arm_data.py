"""Thin wrapper of the installed ``learch-make-data arm`` (learch_torch/tasks/arm/make_data.py)."""

import sys

from learch_torch.tools.make_data import main

if __name__ == "__main__":
    sys.exit(main(["arm", *sys.argv[1:]]))
