"""No tracker references in the tree: code, configs, tests, scripts and docs say what they mean (a link to the
docs page that explains a decision, or the fact itself), never a tracker's issue or item number."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("learch_torch", "conf", "tests", "scripts", "docs")
FILES = ("README.md", "Makefile", "pyproject.toml")
SUFFIXES = {".py", ".yaml", ".yml", ".md", ".c", ".h", ".toml", ".txt", ".cfg"}
MENTION = re.compile(r"\b(issue[ -]?#?\d+|item[ -]\d+)", re.IGNORECASE)


def mentions(text: str) -> list[str]:
    """``line N: MATCH`` for every issue or item number in ``text``."""
    return [f"line {text[: m.start()].count(chr(10)) + 1}: {m.group(0)}" for m in MENTION.finditer(text)]


def tree_files() -> list[Path]:
    files = [ROOT / f for f in FILES if (ROOT / f).exists()]
    for folder in FOLDERS:
        files += [p for p in (ROOT / folder).rglob("*") if p.is_file() and p.suffix in SUFFIXES]
    return sorted(files)


def test_no_issue_or_item_numbers_in_code_conf_tests_scripts_or_docs():
    found = {
        str(p.relative_to(ROOT)): m for p in tree_files() if (m := mentions(p.read_text(errors="replace")))
    }
    assert not found, f"replace these with what they refer to (a docs link or the fact): {found}"


def test_the_check_finds_the_spellings_it_forbids():
    issue, item = "issue", "item"  # spelled apart, so that this file passes its own check
    for text in (f"({issue} 15)", f"{issue.title()} #9", f"{issue}-14", f"see {item} 3", f"#policy-{item}-3"):
        assert mentions(text), text
    assert not mentions("an issue with 3 seeds") and not mentions("items 3")
