"""learch-torch: nonlinear LEARCH (learning to search) in PyTorch.

Subpackages: ``planning`` (compiled A*/Dijkstra and element planners), ``core`` (task-agnostic learners and the
trainer), ``tasks`` (navigation, ...), ``chomp`` (arm motion optimisation), ``io`` (checkpoints, data sets,
logging), ``apps`` (train / predict / evaluate), ``tools`` (the installed ``learch-*`` commands;
``python -m learch_torch`` lists them).
"""

# The one place the version is written: pyproject.toml reads it (``[tool.setuptools.dynamic]``), so the
# installed metadata and every tool's ``--version`` agree.
__version__ = "0.1.0"


def version_line(command: str) -> str:
    """What ``COMMAND --version`` prints for every installed tool."""
    return f"{command} (learch-torch) {__version__}"
