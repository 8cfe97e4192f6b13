"""The installed command-line tools: one ``learch-*`` console script each, listed here once.

``pyproject.toml``'s ``[project.scripts]`` installs exactly these (``tests/test_install.py`` checks that the two
agree), ``python -m learch_torch`` prints them and runs one by name, and every one answers ``--help`` and
``--version`` (the package's version, before anything else starts). The modules of the tools know no particular
task: a per-task tool (making a data set) lives with its task and is found by the task's name.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass

from learch_torch import __version__


@dataclass(frozen=True)
class Tool:
    """One console script.

    Attributes:
        command: the installed command, ``learch-...``.
        target: ``module:function`` it runs (the function reads ``sys.argv`` and returns an exit status or None).
        summary: what it does, one line.
    """

    command: str
    target: str
    summary: str

    def run(self, argv: Sequence[str]) -> int:
        """Run the tool with ``argv`` as its arguments (``sys.argv`` is set as the console script would)."""
        module, function = self.target.split(":")
        sys.argv = [self.command, *argv]
        status = getattr(importlib.import_module(module), function)()
        return 0 if status is None else int(status)


TOOLS: tuple[Tool, ...] = (
    Tool("learch-train", "learch_torch.cli:train_main", "train a cost function on a task (conf/train.yaml)"),
    Tool("learch-predict", "learch_torch.cli:predict_main", "answer queries with a trained checkpoint"),
    Tool("learch-evaluate", "learch_torch.cli:evaluate_main", "a checkpoint's metrics on a data split"),
    Tool("learch-distill", "learch_torch.cli:distill_main", "distill a checkpoint into one small regressor"),
    Tool(
        "learch-make-data",
        "learch_torch.tools.make_data:main",
        "write a generated data set of a task: TASK --out DIR",
    ),
    Tool(
        "learch-plan-arm",
        "learch_torch.tools.plan_arm:main",
        "plan one arm motion with CHOMP (conf/plan_arm.yaml)",
    ),
    Tool(
        "learch-plan-footsteps",
        "learch_torch.tasks.footstep_heuristic.plan_tool:main",
        "plan footsteps on a height map and draw them",
    ),
    Tool(
        "learch-train-iohc",
        "learch_torch.experiments.iohc_training:main",
        "train the Gibbs and IOHC pedestrian models and compare them (Fig. 9.3)",
    ),
)


def find(name: str) -> Tool | None:
    """The tool called ``name``, with or without its ``learch-`` prefix; None when there is none."""
    name = name if name.startswith("learch-") else f"learch-{name}"
    return next((t for t in TOOLS if t.command == name), None)


def usage() -> str:
    """The list of the tools that ``python -m learch_torch`` prints."""
    width = max(len(t.command) for t in TOOLS) + 2
    lines = [
        f"learch-torch {__version__}: nonlinear LEARCH (learning to search) in PyTorch",
        "",
        "usage: python -m learch_torch TOOL [ARGS ...]  (the same as the installed command learch-TOOL ARGS ...)",
        "       python -m learch_torch --version",
        "",
        "tools (each answers --help and --version):",
        *(f"  {t.command:<{width}}{t.summary}" for t in TOOLS),
    ]
    return "\n".join(lines)
