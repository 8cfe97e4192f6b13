"""The documented install without ``make`` works, and every user tool is an installed command.

The fresh-venv test follows the README's pip steps (torch first, then ``pip install -e .`` from a copy of the
checkout) and runs the tools from that environment, then a newcomer's walk-through of README and docs/cli.md
(``tests/walkthrough.sh``: install, own data, help and typos, a failed start, train, resume and its conflicts,
predict with quoted brackets, a scale note, evaluate with a missing split and pictures, another task's data, a
transposed demonstration) in bash, each step asserting the message or file a user looks for, and in zsh, where
every tool command must get bash's very words. It is grouped (``xdist_group("install")``) so that ``make
test``'s two workers never build two environments at once. The other tests check the same promises in this
process: pyproject installs exactly the tools of ``learch_torch.tools``, each answers ``--help`` and
``--version``, and every extra the docs write exists.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from learch_torch import __version__
from learch_torch.__main__ import main as module_main
from learch_torch.tools import TOOLS, find
from learch_torch.tools.make_data import data_makers
from learch_torch.tools.make_data import main as make_data_main

tomllib = pytest.importorskip("tomllib") if sys.version_info >= (3, 11) else pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
# what a source install needs (setup.py bundles conf/ and these data folders; the rest of the checkout is not
# installed)
SOURCE = [
    "learch_torch",
    "conf",
    "data/urdf",
    "data/pedestrian_example",
    "pyproject.toml",
    "setup.py",
    "README.md",
]
# torch as the Makefile installs it (the CPU build; TORCH_CPU there, LEARCH_TEST_TORCH here)
TORCH = os.environ.get("LEARCH_TEST_TORCH", "torch==2.13.0")
# as the README writes it; no retries: where that index cannot be reached, pip goes on at once with its other
# sources (a local wheel, as on a machine that lends torch)
TORCH_INDEX = ["--index-url", "https://download.pytorch.org/whl/cpu", "--retries", "0", "--timeout", "10"]


def _copy_source(dst: Path) -> Path:
    ignore = shutil.ignore_patterns("__pycache__", "*.so", "*.pyc", "*.egg-info")
    for rel in SOURCE:
        src = ROOT / rel
        if src.is_dir():
            shutil.copytree(src, dst / rel, ignore=ignore)
        else:
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    return dst


def _run(cmd: list, cwd: Path, timeout: int = 600) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    proc = subprocess.run(
        [str(c) for c in cmd], capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout
    )
    assert proc.returncode == 0, (
        f"{cmd} failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    )
    return proc.stdout


@pytest.mark.slow
@pytest.mark.xdist_group("install")
def test_the_documented_pip_install_in_a_fresh_venv_gives_every_tool(tmp_path):
    src = _copy_source(tmp_path / "learch-torch")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bin_dir = env_dir / "bin"
    py = bin_dir / "python"
    pip = [py, "-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-compile"]  # no .pyc: faster
    _run([*pip, TORCH, *TORCH_INDEX], cwd=tmp_path)
    _run([*pip, "-e", "."], cwd=src)
    work = tmp_path / "work"  # not the source folder: the installed package is what gets imported
    work.mkdir()

    assert (
        _run([bin_dir / "learch-train", "--version"], work).strip()
        == f"learch-train (learch-torch) {__version__}"
    )
    assert _run([py, "-m", "learch_torch", "--version"], work).strip() == f"learch-torch {__version__}"
    listed = _run([py, "-m", "learch_torch"], work)
    assert all(tool.command in listed for tool in TOOLS)
    assert all((bin_dir / tool.command).is_file() for tool in TOOLS), sorted(
        p.name for p in bin_dir.iterdir()
    )
    meta = _run([py, "-c", "import importlib.metadata as m; print(m.version('learch-torch'))"], work)
    assert meta.strip() == __version__
    assert "--out" in _run([bin_dir / "learch-make-data", "navigation", "--help"], work)
    # the compiled planner built: a tiny data set's demonstrations are planned with it
    _run(
        [
            bin_dir / "learch-make-data",
            "navigation",
            "--out",
            "d",
            "--size",
            "16",
            "--train",
            "1",
            "--val",
            "1",
        ],
        work,
    )
    assert len(list((work / "d" / "train").glob("*.json"))) == 1
    # the newcomer's walk-through (tests/walkthrough.sh) with these installed tools in bash; then in zsh over the
    # same folder, where every tool command must get exactly bash's words (so the tools behave alike)
    walk, words = tmp_path / "walk", {shell: tmp_path / f"words-{shell}.txt" for shell in ("bash", "zsh")}
    out = _run(["bash", ROOT / "tests" / "walkthrough.sh", bin_dir, walk, words["bash"]], work)
    assert out.strip().endswith("walkthrough: every step passed"), out
    assert words["bash"].read_text().count("\n") >= 20  # each of its tool commands recorded
    if shutil.which("zsh") is None:
        print("note: no zsh on PATH; the walk-through's words in zsh are not checked")
    else:
        out = _run(["zsh", ROOT / "tests" / "walkthrough.sh", bin_dir, walk, words["zsh"], "words"], work)
        assert out.strip().endswith("walkthrough: every step passed"), out
        assert words["zsh"].read_text() == words["bash"].read_text()


def test_pyproject_installs_exactly_the_tools_of_learch_torch_tools():
    assert PYPROJECT["project"]["scripts"] == {tool.command: tool.target for tool in TOOLS}
    assert all(tool.command.startswith("learch-") for tool in TOOLS)
    from learch_torch import cli

    # the Hydra tools' commands, derived from their names, are installed ones, each with its --help example
    assert all(find(command) is not None for command in cli.TOOLS.values()) and set(cli.EXAMPLES) == set(
        cli.TOOLS
    )
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "learch_torch.__version__"}


@pytest.mark.parametrize("tool", TOOLS, ids=lambda t: t.command)
def test_every_tool_answers_version_and_help(tool, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    for flag in ("--version", "--help"):
        try:
            status = tool.run([flag])
        except SystemExit as exc:  # argparse ends --help and --version with SystemExit(0)
            status = exc.code or 0
        out = capsys.readouterr().out
        assert status == 0
        if flag == "--version":
            assert out.strip() == f"{tool.command} (learch-torch) {__version__}"
        else:
            assert tool.command in out and "usage" in out.lower()


def test_python_m_learch_torch_lists_the_tools_and_runs_one_by_name(capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    assert module_main([]) == 0
    out = capsys.readouterr().out
    assert all(f"  {tool.command}" in out for tool in TOOLS)
    assert (
        module_main(["--version"]) == 0 and capsys.readouterr().out.strip() == f"learch-torch {__version__}"
    )
    assert module_main(["make-data", "--version"]) == 0
    assert capsys.readouterr().out.strip() == f"learch-make-data (learch-torch) {__version__}"
    assert module_main(["bogus"]) == 2
    assert (
        capsys.readouterr().err.strip()
        == "error: no tool named 'bogus'; `python -m learch_torch` lists the tools"
    )
    assert find("learch-train") is find("train") is TOOLS[0]


def test_make_data_finds_each_tasks_data_maker_by_name(capsys, tmp_path):
    tasks = sorted(p.parent.name for p in (ROOT / "learch_torch" / "tasks").glob("*/make_data.py"))
    assert list(data_makers()) == tasks
    assert {"navigation", "footstep", "grasp", "pedestrian", "taxi", "arm"} <= set(tasks)
    assert make_data_main(["--help"]) == 0
    listed = capsys.readouterr().out
    assert all(f"  {name}" in listed for name in tasks)
    for name in tasks:  # each task's options answer --version too (argparse ends it with SystemExit(0))
        with pytest.raises(SystemExit, match="^0$"):
            make_data_main([name, "--version"])
        assert capsys.readouterr().out.strip() == f"learch-make-data {name} (learch-torch) {__version__}"
    assert make_data_main(["mars", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert re.fullmatch(
        r"error: no data maker for task 'mars'; the tasks: arm, .*taxi \(see learch-make-data --help\)\n", err
    )
    assert (
        make_data_main(
            [
                "taxi",
                "--out",
                str(tmp_path / "t"),
                "--rows",
                "3",
                "--cols",
                "3",
                "--train",
                "4",
                "--val",
                "2",
                "--test",
                "0",
            ]
        )
        == 0
    )
    assert (tmp_path / "t" / "network.json").is_file() and "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "key"),
    [
        (["footstep", "--train", "-1"], "num_train must be a non-negative integer, got -1"),
        (["grasp", "--approaches", "0"], "approaches_per_object must be at least 1"),
        (["arm", "--problems", "0"], "problems_per_scene must be at least 1"),
    ],
)
def test_make_data_refuses_a_bad_value_in_one_line(args, key, capsys, tmp_path):
    """A value the task's generator refuses is one ``error:`` line naming it, with exit status 2 (no traceback)."""
    assert make_data_main([*args, "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and key in err, err
    assert f"(see learch-make-data {args[0]} --help)" in err and not (tmp_path / "d").exists()


EXTRA = re.compile(r"(?:\.|learch-torch)\[([a-z,]+)\]")


def test_every_extra_the_docs_write_exists_and_no_pip_line_asks_pypi_for_the_package():
    extras = set(PYPROJECT["project"]["optional-dependencies"])
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        text = path.read_text()
        for match in EXTRA.finditer(text):
            unknown = set(match.group(1).split(",")) - extras
            assert not unknown, f"{path.name}: {match.group(0)} names no extra of pyproject.toml: {unknown}"
        for line in re.findall(r"`pip install [^`]*`", text):
            assert "learch-torch" not in line.split("pip install", 1)[1].split("(")[0], f"{path.name}: {line}"
