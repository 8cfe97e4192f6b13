"""Thin wrapper of the installed ``learch-make-data grasp`` (learch_torch/tasks/grasp/make_data.py)."""

import sys

from learch_torch.tools.make_data import main

if __name__ == "__main__":
    sys.exit(main(["grasp", *sys.argv[1:]]))
