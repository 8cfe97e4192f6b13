"""Every command of README.md and docs/*.md runs as written, in bash and in zsh (macOS's default shell).

Four checks, over the commands tests/docs_commands.py extracts:

- no shell line of a page ends in a comment: pasted into zsh without ``setopt interactivecomments`` (its
  default), ``learch-train a=b  # note`` passes ``#`` and ``note`` as arguments (checked against zsh itself);
- shell safety, no run: zsh's rule (an unquoted ``[...]``, ``*`` or ``?`` that matches no file is an error) in
  Python, always; and, where zsh is installed, the words each command gives in zsh are those it gives in bash
  (both shells print the argv they would run instead of running it);
- every command not marked long (a ``# long: why`` comment line above it) and no installation
  (``python -m venv``, ``pip``: tests/test_install.py runs those in a fresh venv) runs once, under bash, page by page in doc order, with small settings
  appended, exits 0 and writes the files its ``# -> PATH`` comment names. Each command runs under bash only:
  with the argv check above it runs the same in zsh, and running it twice would double the test's time. A
  command that repeats an earlier one of its page runs once (a train of the same resolved config, such as
  ``experiment=NAME`` "the same run, named", whose equality tests/test_experiments.py checks);
- the extraction itself, on a small Markdown page with an oracle.

The long ones run at full size in ``scripts/run_docs_commands.py`` (nightly).
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import docs_commands as dc
import pytest

COMMANDS = dc.all_commands()
PAGES = list(dict.fromkeys(c.doc for c in COMMANDS))


def test_extraction_on_a_small_page(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        textwrap.dedent(
            """\
            ```bash
            # a note
            learch-train task=grasp \\
                hydra.run.dir=RUN
            #   -> RUN/checkpoints/{last,best}.pt, ROBOT/x.png
            # long: two hours
            nice -n 10 python scripts/bench_x.py --big
            # -> OUT/bench.png (the bench's, not the train's)
            ls outputs   # a listing
            pip install -e .
            ```

            ```python
            python = 3
            ```

            ```
            DIR/train/NAME.png   the layout
            ```

              ```
              make demo  # long: a trailing marker is no marker
              ```
            """
        )
    )
    got = dc.extract(page)
    assert [(c.line, c.text, c.long, c.install, c.tool) for c in got] == [
        (3, "learch-train task=grasp hydra.run.dir=RUN", False, False, "train"),
        (7, "nice -n 10 python scripts/bench_x.py --big", True, False, "bench_x"),
        (10, "pip install -e .", False, True, "pip"),
        (22, "make demo", False, False, "make demo"),
    ]
    assert got[0].comment == "# a note"
    assert got[1].comment == "#   -> RUN/checkpoints/{last,best}.pt, ROBOT/x.png\n# long: two hours"
    assert got[0].writes == ("RUN/checkpoints/last.pt", "RUN/checkpoints/best.pt")
    assert got[1].writes == ("OUT/bench.png",)
    assert got[0].doc == str(page)
    assert dc.trailing_comment_errors(page) == [
        f"{page}:9: move '# a listing' to a comment line of its own above the command (pasted into zsh, its words"
        " are arguments)",
        f"{page}:22: move '# long: a trailing marker is no marker' to a comment line of its own above the command"
        " (pasted into zsh, its words are arguments)",
    ]


def _pasted_words(shell: str, text: str) -> list[str]:
    """The words of ``text`` typed into an interactive ``shell`` (no rc files), without running anything."""
    argv = [shell, "-f", "-i"] if shell.endswith("zsh") else [shell, "--norc", "-i"]
    prelude = dc.ARGV_PRELUDE.replace("printf '%s\\0' \"$@\"", "printf 'ARGV:'; printf '%s\\0' \"$@\"")
    proc = subprocess.run(
        argv, input=prelude + text + "\nexit\n", capture_output=True, text=True, timeout=30, check=False
    )
    found = re.search(r"ARGV:([^\n]*)", proc.stdout)
    return found.group(1).split("\0")[:-1] if found else []


@pytest.mark.skipif(
    dc.zsh() is None, reason="zsh is not installed (apt-get install zsh); the Python rule ran"
)
def test_trailing_comment_rule_matches_pasting_into_zsh(tmp_path):
    """The rule in Python against zsh itself: pasted, a trailing comment is arguments in zsh (not in bash)."""
    texts = ("x a=b  # note", "x 'a # b'", "x a#b", "x a \\#b")
    for text in texts:
        page = tmp_path / "page.md"
        page.write_text(f"```bash\n{text}\n```\n")
        in_zsh, in_bash = _pasted_words(dc.zsh(), text), _pasted_words("bash", text)
        assert in_zsh[:1] == ["x"] and in_bash[:1] == ["x"], (text, in_zsh, in_bash)
        assert (in_zsh != in_bash) == bool(dc.trailing_comment_errors(page)), text


def test_no_shell_line_ends_in_a_comment():
    errors = [e for doc in dc.doc_files() for e in dc.trailing_comment_errors(doc)]
    assert not errors, "these lines end in a comment (move it to a line above):\n" + "\n".join(errors)


def test_same_tool_under_either_name():
    texts = ("learch-plan-arm a=1", "python scripts/plan_arm.py a=1", "python -m learch_torch plan-arm a=1")
    spell = [dc.DocCommand("x.md", 1, t) for t in texts]
    assert {c.tool for c in spell} == {"plan_arm"} and all(c.args == ["a=1"] for c in spell)
    assert dc.DocCommand("x.md", 1, "nice -n 10 make test").tool == "make test"


def test_zsh_rule_in_python():
    bad = dc.DocCommand("x.md", 7, "learch-predict image=IMG.png start=[5,5] 'goal=[6,6]' \"a*b\" c\\?")
    assert dc.zsh_glob_errors(bad) == ["x.md:7: quote 'start=[5,5]' (zsh: no matches found: start=[5,5])"]
    assert dc.zsh_glob_errors(dc.DocCommand("x.md", 1, "ls conf/*.yaml")) == []  # it matches: zsh expands it


@pytest.mark.skipif(
    dc.zsh() is None, reason="zsh is not installed (apt-get install zsh); the Python rule ran"
)
def test_zsh_rule_matches_zsh():
    for text in ("x start=[5,5]", "x 'start=[5,5]'", "x a?b", "x conf/*.yaml", 'x "*"'):
        cmd = dc.DocCommand("x.md", 1, text)
        assert (dc.shell_argv(dc.zsh(), text).returncode != 0) == bool(dc.zsh_glob_errors(cmd)), text


def test_commands_are_shell_safe():
    errors = [e for c in COMMANDS for e in dc.zsh_glob_errors(c)]
    assert not errors, "zsh refuses these words (quote them):\n" + "\n".join(errors)


@pytest.mark.skipif(
    dc.zsh() is None, reason="zsh is not installed (apt-get install zsh); the Python rule ran"
)
def test_commands_give_the_same_words_in_zsh_and_bash(tmp_path):
    # the checkout as a reader has it after `python -m venv .venv` (whose activate script the install line
    # sources): its entries, and a .venv whose activate script does nothing
    for entry in dc.ROOT.iterdir():
        if entry.name not in (".venv", ".git"):
            (tmp_path / entry.name).symlink_to(entry)
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    (tmp_path / ".venv" / "bin" / "activate").write_text("")
    errors = []
    for c in COMMANDS:
        in_bash, in_zsh = dc.shell_argv("bash", c.text, tmp_path), dc.shell_argv(dc.zsh(), c.text, tmp_path)
        if (in_zsh.returncode, in_zsh.stdout) != (in_bash.returncode, in_bash.stdout):
            why = [re.sub(r"^zsh:\d+: ", "zsh: ", e) for e in in_zsh.stderr.strip().splitlines()[-1:]]
            why = why or [f"words differ: {in_zsh.stdout!r}"]
            errors.append(f"{c.where}: {why[0]}  [{c.text}]")
    assert not errors, "these commands do not run as written in zsh:\n" + "\n".join(errors)


def _page(doc: str):
    """The page runs share one worker (not twice in parallel); a page whose commands start a Ray cluster runs
    in the Ray tests' group, so that one cluster runs at a time."""
    ray = any("backend=ray" in c.text for c in COMMANDS if c.doc == doc and not c.long)
    return pytest.param(doc, marks=pytest.mark.xdist_group("ray" if ray else "docs_commands"))


@pytest.mark.slow
@pytest.mark.parametrize("doc", [_page(d) for d in PAGES])
def test_documented_commands_run(doc, tmp_path):
    prepared = dc.prepare_page([c for c in COMMANDS if c.doc == doc and not (c.long or c.install)], tmp_path)
    failures = [q for p in prepared for q in p.problems]
    for p in prepared:
        if not p.problems:
            failures += dc.run(p, "bash", timeout=300)
    assert not failures, f"{doc}: these commands fail as written:\n" + "\n".join(failures)


def test_run_docs_commands_lists_every_command():
    proc = subprocess.run(
        [sys.executable, str(dc.ROOT / "scripts" / "run_docs_commands.py"), "--list"],
        capture_output=True,
        text=True,
        cwd=dc.ROOT,
        timeout=60,
        check=True,
    )
    rows = [r.split("\t") for r in proc.stdout.splitlines()]
    assert [r[0] for r in rows] == [c.where for c in COMMANDS]
    assert {r[1] for r in rows} <= {"long", "install", "-"}


def test_a_later_key_wins_in_hydra():
    """Small settings are appended after the doc's own values: Hydra takes the later of two equal keys."""
    once = dc.train_config(["trainer.iterations=1"])
    assert once is not None and dc.train_config(["trainer.iterations=30", "trainer.iterations=1"]) == once
