"""Tests import the studies from ``learch_torch.experiments`` and run ``scripts/`` only as subprocesses: no test
file puts ``scripts`` on ``sys.path`` or loads a script as a module."""

from __future__ import annotations

import ast
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
SCRIPTS = {p.stem for p in (TESTS.parent / "scripts").glob("*.py")}
# path edits naming the folder of the scripts, and loading a file as a module (how a script was imported)
# (the names are put together here so that this file does not match the greps that look for them)
LOADER = "spec_from_" + "file_location"
FORBIDDEN = re.compile(r"sys\.path\.(insert|append)\([^\n]*" + "scr" + "ipts|" + LOADER)


def script_imports(source: str) -> list[str]:
    """The problems of one test file's source: its imports of script modules and its ``scripts`` path tricks."""
    found = [
        f"line {source[: m.start()].count(chr(10)) + 1}: {m.group(0)}" for m in FORBIDDEN.finditer(source)
    ]
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            top = name.split(".")[0]
            if top == "scripts" or top in SCRIPTS:
                found.append(f"line {node.lineno}: import {name}")
    return found


def test_no_test_file_imports_a_script_or_puts_scripts_on_sys_path():
    bad = {
        str(p.relative_to(TESTS)): problems
        for p in sorted(TESTS.rglob("*.py"))
        if p.name != Path(__file__).name
        if (problems := script_imports(p.read_text()))
    }
    assert not bad, f"tests must import learch_torch.experiments, not scripts/: {bad}"


def test_the_check_catches_a_script_import_and_a_sys_path_edit():
    folder = "scr" + "ipts"
    assert script_imports(f"import sys\nsys.path.insert(0, str(ROOT / '{folder}'))\n")
    assert script_imports("from plan_arm import plan\n")
    assert script_imports(f"import {folder}.demo\n")
    assert script_imports(f"spec = importlib.util.{LOADER}('x', ROOT / '{folder}' / 'x.py')\n")
    assert not script_imports("from learch_torch.experiments import plan_arm\n")
