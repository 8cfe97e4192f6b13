"""The shell commands of README.md and docs/*.md, extracted so that tests and a script can check and run them.

A command is a line of a shell code block whose first word is ``python``, ``learch-...``, ``make``, ``nice`` or
``pip`` (``\\`` continuation lines joined). A command line carries no comment: zsh, macOS's default shell, takes
a pasted ``learch-train a=b # note`` as the arguments ``#`` and ``note`` unless ``setopt interactivecomments``
(:func:`trailing_comment_errors` names each such line). What a reader should know goes on comment lines of its
own: the comment lines directly above a command are its :attr:`DocCommand.comment`, and one of them may be the
marker ``# long: why`` (:data:`LONG_MARKER`): the command runs longer than a test may, so only
``scripts/run_docs_commands.py`` runs it. The comment line directly after a command, with the lines after it that
are indented (``#   ...``), names the files it writes after a ``->`` (``# -> OUT/prediction.json, OUT/x.png``). The
installation commands (``python -m venv``, ``pip``: :data:`INSTALL_TOOLS`) are checked as shell words but never
run here: ``tests/test_install.py`` runs them in a fresh virtual environment, and run here they would install
into this one.

To run a command, :func:`prepare_page` substitutes its placeholders by the rules of :data:`FOLDERS` and
:data:`FILES` (written once, here) and appends the small settings of its tool (:func:`small_settings`); a
``learch-NAME`` console script and ``python scripts/NAME.py`` are the same tool ``NAME``, so renaming one into
the other keeps every rule. :func:`zsh_glob_errors` is zsh's rule for unquoted patterns, in Python.
"""

from __future__ import annotations

import functools
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LONG_MARKER = "# long"
LONG = re.compile(r"#\s*long(?![\w-])")
INSTALL_TOOLS = ("venv", "pip")
COMMAND_WORDS = ("python", "python3", "make", "nice", "pip")
SHELL_LANGUAGES = ("bash", "sh", "shell", "zsh", "console", "")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")


@dataclass(frozen=True)
class DocCommand:
    """One documented command: where it is, its shell text, the comment above it and what it says it writes."""

    doc: str
    line: int
    text: str
    comment: str = ""
    """The comment lines directly above the command, one per line (``# long: why`` among them marks it long)."""
    writes: tuple[str, ...] = ()
    block: int = 0
    """Line of the code block's first line: a block is what a reader runs together."""

    @property
    def where(self) -> str:
        """``doc:line`` of the command's first line."""
        return f"{self.doc}:{self.line}"

    @property
    def long(self) -> bool:
        """Whether a comment line directly above the command starts with the marker ``# long``."""
        return any(LONG.match(c) for c in self.comment.splitlines())

    @property
    def install(self) -> bool:
        """Whether the command installs (``python -m venv``, ``pip``): tests/test_install.py runs those."""
        return self.tool in INSTALL_TOOLS

    @property
    def words(self) -> list[str]:
        """The command's words as a POSIX shell splits them (no expansion)."""
        try:
            return shlex.split(self.text)
        except ValueError:
            return self.text.split()

    @property
    def args(self) -> list[str]:
        """The words after the tool (``learch-train``, ``python scripts/train.py``, ``nice -n 10 ...``)."""
        return self._tool_and_args()[1]

    @property
    def tool(self) -> str:
        """``train`` for ``learch-train``, ``python scripts/train.py`` and ``python -m learch_torch train`` alike;
        ``make demo``; ``pip``."""
        return self._tool_and_args()[0]

    def _tool_and_args(self) -> tuple[str, list[str]]:
        words = self.words
        if words[:1] == ["nice"]:
            words = words[3:] if words[1:2] == ["-n"] else words[1:]
        if not words:
            return "", []
        first, rest = words[0], words[1:]
        if first.startswith("learch-"):
            return first[len("learch-") :].replace("-", "_"), rest
        if first in ("python", "python3") and rest[:2] == ["-m", "learch_torch"] and len(rest) > 2:
            return rest[2].replace("-", "_"), rest[3:]
        if first in ("python", "python3") and rest[:1] == ["-m"] and len(rest) > 1:
            return rest[1].rsplit(".", 1)[-1], rest[2:]
        if first in ("python", "python3") and rest and rest[0].endswith(".py"):
            return Path(rest[0]).stem, rest[1:]
        if first == "make" and rest:
            return f"make {rest[0]}", rest[1:]
        return first, rest


def _split_comment(line: str) -> tuple[str, str]:
    """``(code, comment)`` of one line: a comment starts at an unquoted ``#`` that begins a word."""
    quote = ""
    i = 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == quote:
                quote = ""
            elif ch == "\\" and quote == '"':
                i += 1
        elif ch in "'\"":
            quote = ch
        elif ch == "\\":
            i += 1
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i].rstrip(), line[i:].strip()
        i += 1
    return line.rstrip(), ""


def _is_command(code: str) -> bool:
    first = code.split(maxsplit=1)[0] if code.strip() else ""
    return first in COMMAND_WORDS or first.startswith("learch-")


def _shell_blocks(lines: list[str]) -> list[tuple[int, list[str]]]:
    """``(first line number, lines)`` of every fenced block that is shell (not Python, YAML or a layout)."""
    blocks: list[tuple[int, list[str]]] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, lang = m.group(1), m.group(2), m.group(3).lower()
        body: list[str] = []
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            body.append(lines[j][len(indent) :] if lines[j].startswith(indent) else lines[j].lstrip())
            j += 1
        first = next((b for b in body if b.strip() and not b.lstrip().startswith("#")), "")
        if lang in SHELL_LANGUAGES and (lang or _is_command(first)):
            blocks.append((i + 2, body))
        i = j + 1
    return blocks


WRITE_PATH = re.compile(r"(?<![\w/.])([A-Z][A-Z0-9_]*/[\w./{},-]*[\w}])")


def _written_paths(comments: list[str]) -> tuple[str, ...]:
    """The placeholder-rooted paths after the first ``->`` of these comment lines (``{a,b}`` expanded)."""
    text = " ".join(c.lstrip("#") for c in comments)
    if "->" not in text:
        return ()
    out: list[str] = []
    for path in WRITE_PATH.findall(text.split("->", 1)[1]):
        m = re.search(r"\{([^{}]*)\}", path)
        names = [path[: m.start()] + alt + path[m.end() :] for alt in m.group(1).split(",")] if m else [path]
        out += [n for n in names if is_folder(n.split("/")[0])]
    return tuple(out)


def _code_lines(body: list[str]) -> list[tuple[int, str, list[str]]]:
    """``(index of its first line, code, its trailing comments)`` of each shell line of a block body (``\\``
    continuations joined); a comment-only line is ``(i, "", [comment])``, a blank line ``(i, "", [])``."""
    out: list[tuple[int, str, list[str]]] = []
    i = 0
    while i < len(body):
        first = i
        code, comment = _split_comment(body[i])
        trailing = [comment] if comment else []
        while code.endswith("\\") and i + 1 < len(body):
            i += 1
            more, comment = _split_comment(body[i])
            code = code[:-1].rstrip() + " " + more.strip()
            trailing += [comment] if comment else []
        out.append((first, code.strip(), trailing))
        i += 1
    return out


def extract(doc: Path) -> list[DocCommand]:
    """The commands of one Markdown file, in order."""
    path = doc.resolve()
    rel = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(doc)
    commands: list[DocCommand] = []
    for start, body in _shell_blocks(doc.read_text().splitlines()):
        lines = _code_lines(body)
        for k, (first, code, trailing) in enumerate(lines):
            if not _is_command(code):
                continue
            above = []  # the comment lines directly above, nearest last
            for _, other, notes in reversed(lines[:k]):
                if other or not notes:
                    break
                above.insert(0, notes[0])
            after = list(trailing)  # the comment line directly after, and its indented continuations
            for _, other, notes in lines[k + 1 :]:
                if other or not notes or LONG.match(notes[0]) or (after and not re.match(r"#\s\s", notes[0])):
                    break
                after.append(notes[0])
            commands.append(
                DocCommand(rel, start + first, code, "\n".join(above), _written_paths(after), start)
            )
    return commands


def trailing_comment_errors(doc: Path) -> list[str]:
    """One ``doc:line: ...`` per shell line of the page that ends in a comment (zsh's interactive default, no
    ``interactivecomments``, passes the comment's words as arguments)."""
    path = doc.resolve()
    rel = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(doc)
    errors = []
    for start, body in _shell_blocks(doc.read_text().splitlines()):
        for first, code, trailing in _code_lines(body):
            if code and trailing:
                errors.append(
                    f"{rel}:{start + first}: move {trailing[0]!r} to a comment line of its own above the command"
                    " (pasted into zsh, its words are arguments)"
                )
    return errors


def doc_files() -> list[Path]:
    """README.md and docs/*.md."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def all_commands() -> list[DocCommand]:
    """Every documented command, page by page in doc order."""
    return [c for doc in doc_files() for c in extract(doc)]


# --- zsh's globbing rule --------------------------------------------------------------------------------------


def _unquoted_words(text: str) -> list[tuple[str, str]]:
    """``(word, its unquoted characters)`` of a shell line; the second keeps only what no quote protects."""
    words: list[tuple[str, str]] = []
    word, bare, quote = "", "", ""
    i = 0
    while i < len(text):
        ch = text[i]
        if quote:
            word += ch
            if ch == quote:
                quote = ""
            elif ch == "\\" and quote == '"' and i + 1 < len(text):
                i += 1
                word += text[i]
        elif ch in "'\"":
            quote = ch
            word += ch
        elif ch == "\\" and i + 1 < len(text):
            word += ch + text[i + 1]
            i += 1
        elif ch.isspace() or ch in ";&|()<>":
            if word:
                words.append((word, bare))
            word, bare = "", ""
        else:
            word += ch
            bare += ch
        i += 1
    if word:
        words.append((word, bare))
    return words


def _is_pattern(bare: str) -> bool:
    return any(ch in bare for ch in "*?[")


def zsh_glob_errors(command: DocCommand, cwd: Path = ROOT) -> list[str]:
    """Words zsh (default options) refuses: an unquoted ``*``, ``?`` or ``[...]`` that matches no file.

    Returns one ``doc:line: quote WORD (zsh: no matches found)`` line per such word.
    """
    errors = []
    for word, bare in _unquoted_words(command.text):
        if not _is_pattern(bare) or "$" in word:
            continue
        try:
            matches = list(cwd.glob(word)) if "'" not in word and '"' not in word else []
        except (ValueError, NotImplementedError):
            matches = []
        if not matches:
            errors.append(f"{command.where}: quote {word!r} (zsh: no matches found: {word})")
    return errors


ARGV_PRELUDE = (
    "command_not_found_handler() { printf '%s\\0' \"$@\"; printf '\\n'; return 0; }\n"
    "command_not_found_handle() { printf '%s\\0' \"$@\"; printf '\\n'; return 0; }\n"
    "PATH=/nonexistent-docs-commands\n"
)


def shell_argv(shell: str, text: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """The words ``shell -c TEXT`` would run, without running anything: every command word is looked up on an
    empty PATH, and the not-found handler prints its argv (NUL separated, one command a line)."""
    return subprocess.run(
        [shell, "-c", ARGV_PRELUDE + text], capture_output=True, text=True, cwd=cwd, timeout=30, check=False
    )


def zsh() -> str | None:
    """The zsh on PATH, or None."""
    return shutil.which("zsh")


# --- placeholders and small settings --------------------------------------------------------------------------

FOLDERS = ("RUN", "RUN2", "RUN_HMC", "OUT", "OUT2", "PRED", "DIR")
"""Folder placeholders: DIR is the page's task's shipped data/TASK_example; the others are folders of the run,
and so is every ``RUN_NAME`` (one run of several on a page: ``RUN_BOOST``, ``RUN_BUNDLE``)."""
RUN_NAME = re.compile(r"RUN_[A-Z][A-Z0-9]*")


def is_folder(name: str) -> bool:
    """Whether ``name`` is a folder placeholder (:data:`FOLDERS`, ``RUN_NAME``)."""
    return name in FOLDERS or RUN_NAME.fullmatch(name) is not None


OUTPUT_FOLDERS = ("OUT", "OUT2", "PRED")
FILES = {
    "IMG.png": "data/navigation_example/test/test_000.png",
    "B.npy": "data/footstep_example/test/test_000.npy",
    "MUG.obj": "data/grasp_example/test/test_004_mug.obj",
    "M.png": "data/pedestrian_example/test/office_000.png",
    "Q.json": "",  # written for the page's task by _queries
}
"""File placeholders: a shipped example file (Q.json: a queries file written for the task)."""
PLACEHOLDER = re.compile(r"(?<![\w.-])([A-Z][A-Z0-9_]*(?:\.[a-z]+)?)(?=$|[/\s'\",\]])")
VALUE_PLACEHOLDER = re.compile(r"\[[a-z](?:,[a-z])+\]|\.\.\.|<[a-z]+>")
SMALL_DATA = {
    "navigation": "task.data.generated.num_train=2 task.data.generated.num_val=1 task.data.generated.num_test=1"
    " task.data.generated.size=32 task.data.generated.paths_per_map=2",
    "footstep": "task.data.generated.num_train=1 task.data.generated.num_val=1 task.data.generated.num_test=1"
    " task.data.generated.sequences_per_board=1 task.data.generated.max_steps=3",
    "grasp": "task.data.generated.num_train=2 task.data.generated.num_val=1 task.data.generated.num_test=1",
    "taxi": "task.data.generated.num_train=10 task.data.generated.num_val=5 task.data.generated.num_test=5",
    "arm": "task.data.generated.num_train=1 task.data.generated.num_val=1 task.data.generated.num_test=1"
    " task.data.generated.problems_per_scene=2",
    "footstep_heuristic": "task.data.generated.num_train=2 task.data.generated.num_val=1"
    " task.data.generated.num_test=1",
}
"""Generated data of a few seconds per task (applied when the command reads no data.root)."""
SMALL_TASK = {
    "grasp": "task.preshapes.rolls=4 task.preshapes.spreads=3 task.preshapes.standoffs=2 task.voxel=0.006"
    " task.rays.tip_rings=1 task.rays.tip_ring_size=4 task.rays.palm_grid=2 task.rays.palm_cone=4 task.pca_dim=5",
    "pedestrian": "task.samples=10",
    "arm": "task.grid.voxel=0.2 task.grid.lower=[-0.6,-1.0,-0.4] task.grid.upper=[1.2,1.0,1.4]"
    " task.chomp.waypoints=6 task.chomp.iterations=20 task.chomp.max_iterations=40 task.chomp.restart_every=20"
    " task.chomp.voxel=0.08",
}
"""Task settings of a few seconds (those of tests/test_grasp_cli.py, test_pedestrian_cli.py, test_arm_task_cli.py)."""
SMALL_MLP = "regressor.members=2 regressor.steps=10"
SMALL_TOOL = {
    "predict": "",
    "evaluate": "",
    "distill": "steps=20 samples=500",
    "train_iohc": "--iterations 1",
    "repro_iohc_illustrative": "--iterations 1 --seeds 0",
    "plan_arm": "arm.planner.config.iterations=20 arm.planner.config.max_iterations=40"
    " arm.planner.config.restart_every=20 arm.planner.rrt.max_iterations=500 arm.planner.rrt.shortcut_rounds=5 hydra.run.dir={tmp}/plan_arm-L{line}",
    "plan_footsteps": "--out {tmp}/plan_footsteps-L{line}",
    "learch_torch": "",  # python -m learch_torch: lists the tools
    "track_fixture": "",  # python -m learch_torch.tasks.pedestrian.track_fixture OUT (docs/your_data.md)
    "osm_fixture": "",  # python -m learch_torch.tasks.taxi.osm_fixture OUT (docs/your_data.md)
    "make_data": "",  # learch-make-data taxi --from-osm OUT --out OUT2: converts the small fixture
    "check_cuda": "",  # the dry run (--against cpu --iterations 1) is already tiny
}
"""Small settings of the tools other than train ({tmp}, {line}: the page's folder, the command's line)."""


def _value(words: list[str], key: str) -> str | None:
    vals = [w.split("=", 1)[1] for w in words if w.startswith(key + "=")]
    return vals[-1] if vals else None


def command_task(words: list[str]) -> str:
    """The task of a train command: ``task=X``, else its ``experiment=``'s ``override /task``, else navigation."""
    task = _value(words, "task")
    exp = _value(words, "experiment")
    if task is None and exp and (ROOT / "conf" / "experiment" / f"{exp}.yaml").is_file():
        m = re.search(r"override /task:\s*(\w+)", (ROOT / "conf" / "experiment" / f"{exp}.yaml").read_text())
        task = m.group(1) if m else None
    return task or "navigation"


def small_settings(tool: str, words: list[str]) -> str | None:
    """What to append to a command of ``tool`` so that it runs in a few seconds; None: no rule for the tool.

    Hydra and argparse both let a later ``key=value`` / ``--opt v`` win, so the doc's own values are overridden.
    """
    if any(w in ("--help", "-h", "--version") for w in words):
        return ""
    if tool == "predict" and _value(words, "out_dir") is None:
        return "out_dir={tmp}/predictions-L{line}"  # not the default ./predictions in the repository
    if tool != "train":
        return SMALL_TOOL.get(tool)
    task = command_task(words)
    resume = _value(words, "trainer.resume") == "true"
    parts = [f"trainer.iterations={2 if resume else 1}", "trainer.progress=false", SMALL_TASK.get(task, "")]
    if _value(words, "hydra.run.dir") is None:
        parts.append("hydra.run.dir={tmp}/train-L{line}")  # not the default outputs/train/TIME
    if _value(words, "task.data.root") is None and not _reads_data_root(words):
        parts.append(SMALL_DATA.get(task, ""))
    if _value(words, "regressor") in (None, "mlp_ensemble"):
        parts.append(SMALL_MLP)  # also where task.model fits no regressor: trains written either way compare
    return " ".join(p for p in parts if p)


def _reads_data_root(words: list[str]) -> bool:
    exp = _value(words, "experiment")
    path = ROOT / "conf" / "experiment" / f"{exp}.yaml"
    return bool(exp) and path.is_file() and "root:" in path.read_text()


@dataclass
class Prepared:
    """A command ready to run: its shell text after substitution, the files it must write, what is missing."""

    command: DocCommand
    text: str
    writes: list[Path] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    same_as: str | None = None
    """``doc:line`` of an earlier identical command of the page: this one need not run again."""


def _queries(task: str, folder: Path) -> str:
    """A queries file for the page's task (the Q.json placeholder)."""
    query = {
        "navigation": {"image": str(ROOT / FILES["IMG.png"]), "start": [2, 3], "goal": [60, 58]},
        "grasp": {"object": str(ROOT / FILES["MUG.obj"]), "approach": [0, 0, -1]},
    }.get(task, {})
    path = folder / "Q.json"
    path.write_text(json.dumps([query, query]))
    return str(path)


def train_config(overrides: list[str]) -> str | None:
    """The train config these overrides compose to, resolved as in a run in ``RUN`` (``hydra`` keys left out),
    as JSON; None where it does not compose (the run then shows Hydra's error)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf, open_dict

    try:
        with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3", job_name="train"):
            cfg = compose(config_name="train", overrides=overrides, return_hydra_config=True)
        cfg.hydra.runtime.output_dir = "RUN"
        HydraConfig.instance().set_config(cfg)
        with open_dict(cfg):
            del cfg["hydra"]
        return json.dumps(OmegaConf.to_container(cfg, resolve=True), sort_keys=True)
    except Exception:  # noqa: BLE001 - any composition error: no key, the command runs and reports it
        return None


OUTPUT_OPTIONS = ("hydra.run.dir=", "out_dir=", "out=", "--out=")


def _unrunnable(cmd: DocCommand) -> list[str]:
    """What keeps a command from running as written: value placeholders (``[r,c]``, ``...``) and this machine's
    absolute paths (``/data/nav``)."""
    values = list(dict.fromkeys(VALUE_PLACEHOLDER.findall(cmd.text)))
    values += [a for a in cmd.args if re.match(r"^(?:[\w.-]+=)?/(?!tmp/)", a)]
    return [f"{cmd.where}: placeholder values {values} have no rule: write values that run"] if values else []


def _writes_into_repository(cmd: DocCommand) -> list[str]:
    """Output folders that are no placeholder: ``hydra.run.dir=runs/x`` lands in the repository, and a second
    run of the page finds the first one's files (the tests do not run these; the nightly script does)."""
    args = cmd.args
    outs = [a.split("=", 1)[1] for a in args if a.startswith(OUTPUT_OPTIONS)]
    outs += [b for a, b in zip(args, args[1:], strict=False) if a == "--out"]
    inside = [o for o in outs if not is_folder(re.split(r"[/.]", o)[0]) and not o.startswith("/")]
    return [f"{cmd.where}: writes into the repository ({o}): name RUN, OUT, ... instead" for o in inside]


class Page:
    """The state of one page's run, in doc order: a train's ``hydra.run.dir=RUN`` gets a fresh folder (a resume
    keeps the last), later commands of the page name the last train's folder, and a command that repeats an
    earlier one of the page runs once: a train of the same resolved config (``experiment=NAME``, "the same run,
    named"), another tool with the same arguments (``learch-X`` and ``python scripts/X.py`` alike)."""

    def __init__(self, tmp: Path, small: bool = True) -> None:
        tmp.mkdir(parents=True, exist_ok=True)
        self.tmp, self.small = tmp, small
        self.current: dict[str, str] = {}
        self.task = "navigation"
        self.seen: dict[tuple[str, ...], tuple[str, str | None]] = {}
        self.block = -1

    def _placeholder(self, m: re.Match, where: str, problems: list[str]) -> str:
        name = m.group(1)
        if name == "DIR":
            return f"data/{self.task}_example"
        if is_folder(name):
            return self.current.setdefault(name, str(self.tmp / f"{name}-L{self.block}"))
        if name == "Q.json":
            return _queries(self.task, self.tmp)
        if name in FILES:
            return FILES[name]
        problems.append(f"{where}: placeholder {name!r} has no rule in tests/docs_commands.py")
        return name

    def _train_folder(self, cmd: DocCommand) -> str | None:
        """Point the run's placeholder at its folder (an earlier identical train's); that train's ``doc:line``.

        Identical: the same resolved config as run, small settings included (two trains that differ only in
        ``trainer.iterations`` are one run at the tests' size)."""
        words = cmd.words
        self.task = command_task(words)
        run_dir = _value(words, "hydra.run.dir")
        small = (small_settings(cmd.tool, words) or "") if self.small else ""
        args = [*cmd.args, *small.split()]
        args = [re.sub(r"=DIR$", f"=data/{self.task}_example", a) for a in args if not a.startswith("hydra.")]
        config = train_config(args)
        key = (cmd.tool, config) if config else (cmd.tool, *cmd.args)
        same, folder = self.seen.get(key, (None, None))
        if run_dir is not None and is_folder(run_dir) and _value(words, "trainer.resume") != "true":
            self.current[run_dir] = folder or str(self.tmp / f"{run_dir}-L{cmd.line}")
        self.seen.setdefault(key, (cmd.where, self.current.get(run_dir or "")))
        return same

    def prepare(self, cmd: DocCommand) -> Prepared:
        """The command with its placeholders substituted and its tool's small settings appended."""
        if cmd.block != self.block:  # a new code block: fresh output folders (a run folder stays the page's)
            self.block = cmd.block
            for name in OUTPUT_FOLDERS:
                self.current.pop(name, None)
        same = self._train_folder(cmd) if cmd.tool == "train" else None
        problems = _unrunnable(cmd) + (_writes_into_repository(cmd) if self.small else [])
        sub = functools.partial(self._placeholder, where=cmd.where, problems=problems)
        text = PLACEHOLDER.sub(sub, cmd.text)
        if cmd.tool != "train":
            key = (cmd.tool, *DocCommand(cmd.doc, cmd.line, text).args)
            same = self.seen.setdefault(key, (cmd.where, None))[0]
            same = None if same == cmd.where else same
        small = small_settings(cmd.tool, cmd.words) if self.small else ""
        if small is None:
            problems.append(
                f"{cmd.where}: no small settings for {cmd.tool!r}: put a '{LONG_MARKER}: why' line above it"
                " or add a rule"
            )
        elif small:
            text += " " + " ".join(shlex.quote(w) for w in small.format(tmp=self.tmp, line=cmd.line).split())
        writes = [Path(PLACEHOLDER.sub(sub, w)) for w in cmd.writes]
        return Prepared(cmd, text, writes, problems, same)


def prepare_page(commands: list[DocCommand], tmp: Path, small: bool = True) -> list[Prepared]:
    """The commands of one page, prepared in doc order (:class:`Page`); ``small=False``: at their full size."""
    page = Page(tmp, small)
    return [page.prepare(c) for c in commands]


def run_env() -> dict[str, str]:
    """The environment of a documented command: the venv's bin first on PATH (``python``, ``learch-*``)."""
    env = {**os.environ, "PATH": os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")}
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def run(prepared: Prepared, shell: str = "bash", timeout: float = 600) -> list[str]:
    """Run one prepared command in ``shell`` from the repository root; the failures, one line each. A repeat of
    an earlier command of the page (``same_as``) is not run again; the files it names are still checked."""
    where = prepared.command.where
    if prepared.same_as:
        return [f"{where}: did not write {p}" for p in prepared.writes if not p.exists()]
    proc = subprocess.run(
        [shell, "-c", prepared.text],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=run_env(),
        timeout=timeout,
        check=False,
    )
    if proc.returncode != 0:
        lines = [ln for ln in (proc.stderr or proc.stdout).strip().splitlines() if ln.strip()]
        return [
            f"{where}: exit {proc.returncode}: {lines[-1] if lines else '(no output)'}  [{prepared.text}]"
        ]
    return [f"{where}: did not write {p}" for p in prepared.writes if not p.exists()]
