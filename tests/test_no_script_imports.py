"""Tests import the studies from ``learch_torch.experiments`` and run ``scripts/`` only as subprocesses: no test
file puts ``scripts`` on ``sys.path`` or loads a script as a module."""

from __future__ import annotations

import ast
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
SCRIPTS = {p.stem for p in (TESTS.parent / "scripts").glob("*.py")}
# sys.path edits that name the scripts folder, and loading a file as a module (how a script was imported)
FORBIDDEN = re.compile(r"sys\.path\.(insert|append)\([^\n]*scripts|spec_from_file_location")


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
    assert script_imports("import sys\nsys.path.insert(0, str(ROOT / 'scripts'))\n")
    assert script_imports("from plan_arm import plan\n")
    assert script_imports("import scripts.demo\n")
    assert script_imports("spec = importlib.util.spec_from_file_location('x', ROOT / 'scripts' / 'x.py')\n")
    assert not script_imports("from learch_torch.experiments import plan_arm\n")
