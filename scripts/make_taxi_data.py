"""Thin wrapper of the installed ``learch-make-data taxi`` (learch_torch/tasks/taxi/make_data.py)."""

import sys

from learch_torch.tools.make_data import main

if __name__ == "__main__":
    sys.exit(main(["taxi", *sys.argv[1:]]))
