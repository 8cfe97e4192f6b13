"""``learch-make-data TASK [OPTIONS]``: write a generated data set of one task in the folder format it reads.

The options are the task's own (``learch-make-data TASK --help``). A task offers this by holding a module
``learch_torch/tasks/TASK/make_data.py`` with ``main(argv, prog) -> int``; this dispatch finds it by the task's
name, so it names no task itself. Bad arguments get one line ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
from pathlib import Path

from learch_torch import version_line
from learch_torch.io.notes import notes_on_stderr

COMMAND = "learch-make-data"


def _tasks_dir() -> Path:
    spec = importlib.util.find_spec("learch_torch.tasks")  # its location, without importing any task
    assert spec is not None and spec.submodule_search_locations is not None
    return Path(next(iter(spec.submodule_search_locations)))


def data_makers() -> dict[str, str]:
    """Task name -> the first line of its ``make_data`` module's docstring, for every task that has one (read
    from the files: no task is imported)."""
    out = {}
    for path in sorted(_tasks_dir().glob("*/make_data.py")):
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        out[path.parent.name] = doc.splitlines()[0].replace("``", "") if doc else ""
    return out


def _usage() -> str:
    makers = data_makers()
    width = max(map(len, makers)) + 2
    return "\n".join(
        [
            f"usage: {COMMAND} TASK [OPTIONS ...]   ({COMMAND} TASK --help: that task's options)",
            "",
            __doc__.splitlines()[0].split(": ", 1)[1],
            "",
            "tasks:",
            *(f"  {name:<{width}}{summary}" for name, summary in makers.items()),
        ]
    )


def main(argv: list[str] | None = None) -> int:
    """Run ``learch-make-data`` on ``argv`` (default: the command line); the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv[0] == "--version":
        print(version_line(COMMAND))
        return 0
    name, makers = argv[0], data_makers()
    if name not in makers:
        known = ", ".join(makers)
        print(
            f"error: no data maker for task {name!r}; the tasks: {known} (see {COMMAND} --help)",
            file=sys.stderr,
        )
        return 2
    notes_on_stderr()  # what a reader converts or drops: one "note: ..." line each
    module = importlib.import_module(f"learch_torch.tasks.{name}.make_data")
    try:
        return int(module.main(argv[1:], prog=f"{COMMAND} {name}") or 0)
    except (ValueError, OSError) as exc:  # a value the generator refuses, a folder it cannot write
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"error: {text} (see {COMMAND} {name} --help)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{COMMAND} {name}: interrupted", file=sys.stderr)
        return 130
