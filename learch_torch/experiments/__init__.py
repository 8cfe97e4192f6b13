"""Studies as library code: the logic of the benchmark, reproduction and sweep scripts in ``scripts/``.

Each module holds one study (or the pieces several share, ``common.py``); the script of the same name parses its
command line and calls in here. Tests import these modules and run the scripts only as subprocesses. Result
tables, each with the command that produced it, live in ``docs/results/``.
"""
