"""Thin wrapper of the installed ``learch-make-data pedestrian`` (learch_torch/tasks/pedestrian/make_data.py)."""

import sys

from learch_torch.tools.make_data import main

if __name__ == "__main__":
    sys.exit(main(["pedestrian", *sys.argv[1:]]))
