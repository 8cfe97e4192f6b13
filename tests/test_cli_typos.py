"""A mistyped key, config group option, flag or list value gets one line naming the closest valid names, with advice
that works when followed, and no Hydra config search path or grammar dump (docs/cli.md, "Mistakes")."""

from __future__ import annotations

import re
import sys

import pytest

from learch_torch import cli
from learch_torch.cli_advice import grammar_advice, unknown_flag


@pytest.fixture
def capsys(capsys, monkeypatch):
    """capsys, with the entry points' process-wide setup (signal handler, warning display) left out."""
    monkeypatch.setattr(cli, "_setup", lambda: None)
    return capsys


def _error(capsys, tool: str, argv: list[str]) -> str:
    """The one ``error:`` line (exit status 2) of ``learch-TOOL ARGV`` stopped before the tool runs."""
    old = sys.argv
    sys.argv = [f"learch-{tool}", *argv]
    try:
        with pytest.raises(SystemExit) as stop:
            cli.run_hydra_tool(tool, lambda: pytest.fail("the tool ran"))
    finally:
        sys.argv = old
    assert stop.value.code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for dump in ("search path", "provider=", "expecting {", "Traceback", "hydra.cc/docs"):
        assert dump not in err, err
    return lines[0]


def _advice(line: str) -> list[str]:
    """The KEY=VALUE settings a line suggests (``did you mean A=1 or B=2?``)."""
    m = re.search(r"did you mean (.+?)\?", line)
    return m.group(1).split(" or ") if m else []


def _composes(tool: str, overrides: list[str]) -> None:
    from hydra.core.global_hydra import GlobalHydra

    try:
        cli._compose(tool, overrides)
    finally:
        GlobalHydra.instance().clear()


@pytest.mark.parametrize(
    "tool, argv, pattern, advice",
    [
        (
            "train",
            ["trainer.iteratons=5"],
            r"unknown key trainer\.iteratons \(Trainer takes no argument",
            "trainer.iterations=5",
        ),
        (
            "train",
            ["+trainer.iteratons=5"],
            r"\+trainer\.iteratons=5: Trainer takes no argument iteratons",
            "trainer.iterations=5",
        ),
        ("train", ["task.dta.root=x"], r"unknown key task\.dta\.root", "task.data.root=x"),
        ("train", ["tsk=navigation"], r"unknown key tsk", "task=navigation"),
        (
            "train",
            ["task=navigaton"],
            r"task=navigaton: conf/task/ has no navigaton\.yaml.*options: arm,",
            "task=navigation",
        ),
        (
            "train",
            ["learner=exp_lerch"],
            r"learner=exp_lerch: conf/learner/ has no exp_lerch\.yaml",
            "learner=exp_learch",
        ),
        ("train", ["experiment=grsp"], r"experiment=grsp", "experiment=grasp"),
        ("evaluate", ["checkpoint=x.pt", "splt=val"], r"unknown key splt", "split=val"),
        ("distill", ["checkpoint=x.pt", "out=y.pt", "hiden=8"], r"unknown key hiden", "hidden=8"),
    ],
)
def test_a_mistyped_name_gets_the_closest_valid_one(capsys, tool, argv, pattern, advice):
    line = _error(capsys, tool, argv)  # the mistyped setting is the last one
    assert re.search(pattern, line), line
    assert _advice(line) == [advice], line
    _composes(tool, [*argv[:-1], advice])  # the advice works when followed


def test_a_key_that_exists_is_not_added_with_plus(capsys):
    line = _error(capsys, "train", ["+trainer.iterations=5"])
    assert "trainer.iterations already exists: set it without '+' (trainer.iterations=5)" in line


def test_plus_is_suggested_only_for_an_argument_the_class_takes():
    from learch_torch.cli_advice import _unknown_key

    container = {"trainer": {"_target_": "learch_torch.core.trainer.Trainer", "iterations": 3}}
    assert "+trainer.eval_every=2" in _unknown_key("trainer.eval_every", "2", container, [])
    assert "+" not in _unknown_key("trainer.bogus", "2", container, [])


def test_a_tuple_value_says_how_to_write_a_list(capsys):
    line = _error(capsys, "predict", ["checkpoint=x.pt", "image=a.png", "start=(5,5)", "goal=[1,1]"])
    assert (
        line
        == "error: start=(5,5) is not a value Hydra reads; write start=[5,5] (a list in brackets; in zsh quote it: 'start=[5,5]')"
    )
    assert grammar_advice(["trainer.iterations=5", "goal=[1,2]"]) is None


def test_an_unknown_flag_gets_one_line(capsys):
    line = _error(capsys, "train", ["--hepl"])
    assert "unknown option --hepl (did you mean --help?)" in line
    assert unknown_flag(["--help", "--cfg", "job", "trainer.iterations=2"]) is None
