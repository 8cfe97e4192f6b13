# The few-line test task of tests/argmin_task.py (importable with tests/ on PYTHONPATH).
_target_: argmin_task.ArgminTask
candidates: 12
dim: 4
seed: 0
