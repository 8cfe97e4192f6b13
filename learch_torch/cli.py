"""Console entry points (``learch-train``, ``learch-predict``, ``learch-evaluate``, ``learch-distill``): Hydra
wrappers around ``learch_torch.apps``.

One rule for every tool: a bad input gets one line ``error: ...`` on stderr naming the file, key or value and
what to do, with exit status 2, never a traceback; mistyped keys and config groups are caught before Hydra
starts (same rule), with the closest valid names (:mod:`learch_torch.cli_advice`). What was converted or left
out of the user's data is printed as ``note: ...`` lines. ``learch-train trainer.resume=true`` continues with the
configuration the checkpoint holds (:mod:`learch_torch.apps.resume`); a run that fails before writing anything
removes the run folder it created.
``--help`` lists the keys of the chosen config with their meaning, taken from the comments in ``conf/``.
An interrupt (Ctrl-C or SIGTERM) ends with exit status 130 after the running step cleaned up its temporary
files; a training run keeps its last finished iteration in ``checkpoints/last.pt``.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

HYDRA_TOOLS = ("train", "predict", "evaluate", "distill", "plan_arm")
"""The Hydra tools this module runs (plan_arm: learch_torch.tools.plan_arm, the same entry, help and errors)."""
TOOLS = {name: "learch-" + name.replace("_", "-") for name in HYDRA_TOOLS}
"""Tool name -> its installed command (the list of all commands: :data:`learch_torch.tools.TOOLS`)."""
EXAMPLES = {
    "train": "learch-train task.data.root=DIR trainer.iterations=30 hydra.run.dir=RUN",
    "predict": "learch-predict checkpoint=RUN/checkpoints/best.pt image=IMG.png start=[10,12] goal=[120,100]",
    "evaluate": "learch-evaluate checkpoint=RUN/checkpoints/best.pt task.data.root=DIR split=test",
    "distill": "learch-distill checkpoint=RUN/checkpoints/best.pt out=RUN/distilled.pt",
    "plan_arm": "learch-plan-arm start=table_near goal=shelf_high",
}


def _config_dir() -> str:
    """The repository's ``conf/`` in a source checkout, else the copy installed inside the package."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "conf", here / "conf"):
        if (candidate / "train.yaml").is_file():
            return str(candidate)
    raise RuntimeError("learch_torch's Hydra configs (conf/) are missing from this installation")


CONFIG_DIR = _config_dir()


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (Hydra's wrapped errors reduced to their cause)."""
    from hydra.errors import InstantiationException

    while isinstance(exc, InstantiationException) and exc.__cause__ is not None:
        exc = exc.__cause__
    text = str(exc).strip() or type(exc).__name__
    if isinstance(exc, KeyError) and text.startswith("'"):
        text = f"missing key {text}"
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    lines = [ln for ln in lines if not ln.startswith("Set the environment variable HYDRA_FULL_ERROR")]
    return "; ".join(lines)


def _fail(message: str, status: int = 2) -> None:
    print(f"error: {message}", file=sys.stderr, flush=True)
    sys.exit(status)


def guard(fn: Callable[[DictConfig], Any], cfg: DictConfig) -> Any:
    """``fn(cfg)``, with every user-facing failure (bad value, missing file, no path, Hydra's errors) ended as
    one ``error: ...`` line and exit status 2 (130 on Ctrl-C): what every Hydra tool's body runs inside."""
    from hydra.errors import HydraException

    from learch_torch.io.checkpoint import CheckpointError
    from learch_torch.planning.errors import NoPathError

    try:
        return fn(cfg)
    except (
        ValueError,
        TypeError,
        OSError,
        ImportError,  # an optional extra that is not installed: its message names the extra
        CheckpointError,
        NoPathError,
        HydraException,
        OmegaConfBaseException,
    ) as exc:
        _fail(_one_line(exc))
    except KeyboardInterrupt:
        _fail("interrupted", 130)


# ---------------------------------------------------------------------- notes, signals
def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # runs the finally blocks (temporary checkpoint files are removed)


def _setup() -> None:
    from learch_torch.io.notes import notes_on_stderr

    notes_on_stderr()
    try:
        signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread (embedded use): leave signals alone
        pass


# ---------------------------------------------------------------------- composition check and --help
def _overrides(argv: list[str]) -> list[str] | None:
    """The KEY=VALUE overrides of a command line, or None when it has Hydra flags we leave to Hydra."""
    if any(a.startswith("-") for a in argv):
        return None
    return list(argv)


def _compose(name: str, overrides: list[str]) -> DictConfig:
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3", job_name=name):
        return compose(config_name=name, overrides=overrides, return_hydra_config=True)


def _precheck(name: str, argv: list[str]) -> Path | None:
    """Compose the config once with the command line's overrides: a mistyped key, group or value syntax gets
    one line (exit 2) instead of Hydra's multi-line report. Returns the run folder (None: Hydra flags)."""
    from learch_torch.cli_advice import unknown_flag

    flag = unknown_flag(argv)
    if flag:
        _fail(f"{flag} (see {TOOLS[name]} --help)")
    overrides = _overrides(argv)
    if overrides is None:
        return None
    from hydra.core.global_hydra import GlobalHydra

    from learch_torch.cli_advice import composition_advice, extra_key_advice

    try:
        cfg = _compose(name, overrides)
        run_dir = Path(str(cfg.hydra.run.dir))
    except Exception as exc:  # Hydra raises several types for bad overrides
        GlobalHydra.instance().clear()
        advice = composition_advice(exc, overrides, lambda o: _compose(name, o), Path(CONFIG_DIR))
        text = advice or _one_line(exc).replace("Could not override", "could not set")
        _fail(f"{text} (see {TOOLS[name]} --help)")
    finally:
        GlobalHydra.instance().clear()
    extra = extra_key_advice(cfg, overrides)
    if extra:
        _fail(f"{extra} (see {TOOLS[name]} --help)")
    if run_dir.exists() and not run_dir.is_dir():
        _fail(f"hydra.run.dir={run_dir} is an existing file; give a folder")
    if cfg.hydra.get("output_subdir") is None:  # Hydra writes nothing there: nothing to undo on a failure
        return None
    return Path(os.path.abspath(run_dir))


_KEY = re.compile(r"^(\s*)(-\s+)?([A-Za-z_][\w]*)\s*:(.*)$")


def _comments(path: Path, prefix: str) -> dict[str, str]:
    """Dotted key -> its comment in one YAML file: the inline comment (with the comment lines aligned under it
    that continue it), else a comment line just above the key at the key's indentation."""
    out: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    above, last_key, last_col = "", None, -1
    for raw in path.read_text().splitlines():
        stripped = raw.strip()
        if stripped.startswith("#"):
            col = raw.index("#")
            text = stripped.lstrip("#").strip()
            if last_key is not None and col == last_col:
                out[last_key] += " " + text
            else:
                above, last_key = (text, None) if not above else (above, None)
                above_col = col
            continue
        m = _KEY.match(raw)
        if not m or m.group(2):
            above, last_key = "", None
            continue
        indent, key, rest = len(m.group(1)), m.group(3), m.group(4)
        while stack and stack[-1][0] >= indent:
            stack.pop()
        dotted = f"{prefix}{'.'.join([*(k for _, k in stack), key])}"
        stack.append((indent, key))
        last_key, last_col = None, -1
        if "#" in rest and rest.count('"') % 2 == 0:
            out[dotted] = rest.split("#", 1)[1].strip()
            last_key, last_col = dotted, raw.index("#", len(raw) - len(rest))
        elif above and above_col == indent and key not in ("defaults", "_target_"):
            out[dotted] = above
        above = ""
    return out


def _docstring_args(target: str) -> dict[str, str]:
    """Argument name -> description from the Google-style ``Args:`` of a ``_target_`` class (or function)."""
    from hydra.utils import get_object

    try:
        obj = get_object(target)
    except Exception:
        return {}
    doc = (obj.__doc__ or "") + "\n" + (getattr(getattr(obj, "__init__", None), "__doc__", None) or "")
    out: dict[str, str] = {}
    in_args, current, indent = False, None, 0
    for line in doc.splitlines():
        if line.strip() in ("Args:", "Arguments:", "Attributes:"):
            in_args, current, indent = True, None, len(line) - len(line.lstrip()) + 4
            continue
        if not in_args:
            continue
        if not line.strip():
            current = None
            continue
        lead = len(line) - len(line.lstrip())
        if lead < indent:
            in_args = False
            continue
        m = re.match(r"^([\w, ]+?)\s*(\([^)]*\))?:\s*(.*)$", line.strip())
        if lead == indent and m:
            current = [n.strip() for n in m.group(1).split(",")]
            for n in current:
                out[n] = m.group(3)
        elif current is not None:
            for n in current:
                out[n] += " " + line.strip()
    return out


def _target_docs(node: Any, prefix: str = "") -> dict[str, str]:
    """Dotted key -> description from the docstrings of every ``_target_`` in a config tree."""
    out: dict[str, str] = {}
    if isinstance(node, dict):
        if isinstance(node.get("_target_"), str):
            out.update({f"{prefix}{k}": v for k, v in _docstring_args(node["_target_"]).items()})
        for k, v in node.items():
            out.update(_target_docs(v, f"{prefix}{k}."))
    return out


def help_rows(
    name: str, overrides: list[str]
) -> tuple[DictConfig, dict[str, str], list[tuple[str, str, str]]]:
    """The config ``conf/NAME.yaml`` composed with ``overrides``, its group choices and one row per key:
    ``(dotted key, value as shown, help text)`` (the comment in ``conf/``, else the ``_target_``'s docstring;
    empty when neither has one).

    Raises:
        Exception: Hydra's, when the config cannot be composed.
    """
    from hydra.core.global_hydra import GlobalHydra

    from learch_torch.engine import config_leaves  # torch comes with it: not at import time

    try:
        cfg = _compose(name, overrides)
    finally:
        GlobalHydra.instance().clear()
    conf = Path(CONFIG_DIR)
    choices = {
        k: v
        for k, v in OmegaConf.to_container(cfg.hydra.runtime.choices).items()
        if not k.startswith("hydra")
    }
    comments = _comments(conf / f"{name}.yaml", "")
    for group, chosen in choices.items():
        if chosen and (conf / group / f"{chosen}.yaml").is_file():
            comments.update(_comments(conf / group / f"{chosen}.yaml", f"{group}."))
    container = OmegaConf.to_container(cfg, resolve=False)
    container.pop("hydra", None)
    comments = {**_target_docs(container), **comments}
    flat = [(k, v) for k, v in config_leaves(container).items() if not k.endswith("_target_")]
    parent = {k: k.rpartition(".")[0] for k, _ in flat}
    documented = {parent[k] for k, _ in flat if comments.get(k)}
    for k, _ in flat:  # an entry of a table documented as a whole (no entry has its own comment)
        if not comments.get(k) and parent[k] not in documented and comments.get(parent[k]):
            comments[k] = f"an entry of {parent[k]}: {comments[parent[k]]}"
    rows = [(k, json.dumps(v) if not isinstance(v, str) else v, comments.get(k, "")) for k, v in flat]
    return cfg, choices, rows


def _help(name: str, argv: list[str], extra: list[str] | None = None) -> None:
    """Print what the tool does, its config groups and every key of the chosen config with its meaning (then
    ``extra`` lines: learch-predict's single-query keys)."""
    overrides = [a for a in argv if not a.startswith("-")]
    try:
        _, choices, rows = help_rows(name, overrides)
    except Exception as exc:
        _fail(_one_line(exc))
    conf = Path(CONFIG_DIR)
    head = (conf / f"{name}.yaml").read_text().splitlines()[0].lstrip("#").strip()
    lines = [head, "", f"usage: {TOOLS[name]} [KEY=VALUE ...]", f"  e.g. {EXAMPLES[name]}", ""]
    if choices:
        lines.append("config groups (GROUP=OPTION picks a file conf/GROUP/OPTION.yaml; chosen in brackets):")
        for group, chosen in choices.items():
            options = sorted(p.stem for p in (conf / group).glob("*.yaml"))
            shown = ", ".join(f"[{o}]" if o == chosen else o for o in options)
            lines.append(f"  {group}: {shown}")
        lines.append("")
    lines.append("keys of this config (KEY=VALUE sets one; ??? must be given):")
    width = min(40, max(len(f"{k}: {v}") for k, v, _ in rows) + 4)
    for key, value, comment in rows:
        text = f"  {key}: {value}"
        lines.append(f"{text:<{width}} # {comment}" if comment else text)
    lines += [*(extra or []), "", "Hydra's own options: --hydra-help; the composed config: --cfg job"]
    print("\n".join(lines))


def _predict_argv(argv: list[str]) -> list[str]:
    """learch-predict's command line with the checkpoint's task's flat single-query keys mapped onto ``query``
    (``apps.predict.query_overrides``); an unknown key or an unreadable checkpoint gets one line."""
    from learch_torch.apps.predict import query_overrides
    from learch_torch.io.checkpoint import CheckpointError

    try:
        return query_overrides(argv)
    except (ValueError, TypeError, OSError, CheckpointError, OmegaConfBaseException) as exc:
        _fail(_one_line(exc))
        raise  # not reached: _fail exits


def _query_help(argv: list[str]) -> list[str]:
    """The ``--help`` lines on learch-predict's single-query keys: the checkpoint's task's when the command line
    gives ``checkpoint=``, else those of every task in ``conf/task/``."""
    from learch_torch.apps.predict import QueryKeys, checkpoint_arg, checkpoint_query_keys, task_query_keys

    ck = checkpoint_arg([a for a in argv if not a.startswith("-")])
    tasks: list[QueryKeys] = []
    if ck is not None:
        try:
            tasks.append(checkpoint_query_keys(ck))
        except Exception as exc:  # a help text reports the checkpoint's problem and goes on
            return ["", f"single-query keys: unknown ({_one_line(exc)})"]
        head = f"single-query keys of the checkpoint's task (task={tasks[0].task}; KEY=VALUE, null ones not given):"
    else:
        for path in sorted(Path(CONFIG_DIR, "task").glob("*.yaml")):
            try:
                tasks.append(task_query_keys(OmegaConf.to_container(OmegaConf.load(path))))  # type: ignore[arg-type]
            except Exception:  # a task whose extra is not installed: its keys are not shown
                continue
        head = (
            "single-query keys (KEY=VALUE): they depend on the checkpoint's task; "
            f"{TOOLS['predict']} --help checkpoint=CK lists only its task's"
        )
    lines = ["", head]
    indent = "  " if ck is not None else "    "
    width = max([len(k) for qk in tasks for k in qk.keys] or [0]) + len(indent) + 9
    for qk in tasks:
        if ck is None:
            lines.append(f"  task={qk.task}:" + ("" if qk.keys else " none (queries=Q.json only)"))
        for key in qk.keys:
            text, comment = f"{indent}{key}: null", qk.help.get(key, "")
            lines.append(f"{text:<{width}} # {comment}" if comment else text)
    return lines


def run_hydra_tool(name: str, main: Callable[[], Any]) -> None:
    """Run the Hydra tool ``name`` (a key of :data:`TOOLS`) whose ``@hydra.main`` function is ``main``: the
    package's ``--version``, this module's ``--help`` and one-line advice for a line Hydra cannot read."""
    argv = sys.argv[1:]
    if "--version" in argv:  # the package's version, not Hydra's
        from learch_torch import version_line

        print(version_line(TOOLS[name]))
        return
    _setup()
    from learch_torch.cli_advice import grammar_advice

    bad = grammar_advice(argv) if _overrides(argv) is not None else None  # flags: Hydra parses the line
    if bad:
        _fail(bad)
    if name == "predict":
        if any(a in ("--help", "-h") for a in argv):
            _help(name, _predict_argv([a for a in argv if a not in ("--help", "-h")]), _query_help(argv))
            return
        argv = sys.argv[1:] = _predict_argv(argv)
    if any(a in ("--help", "-h") for a in argv):
        _help(name, argv)
        return
    run_dir = _precheck(name, argv)
    if run_dir is None:
        main()
        return
    from learch_torch.io.output_dirs import before_run, undo_failed_start

    before = before_run(run_dir)
    sys.argv.append(f"hydra.run.dir={_quoted(str(run_dir))}")  # the folder looked at, not a second ${now:}
    try:
        main()
    except (SystemExit, KeyboardInterrupt) as exc:
        if not isinstance(exc, SystemExit) or exc.code not in (0, None):
            try:
                undo_failed_start(before)
            except OSError as err:
                print(f"note: could not tidy the run folder {run_dir}: {err}", file=sys.stderr)
        raise


def _quoted(value: str) -> str:
    """``value`` as a Hydra override value: bare when plain, else single-quoted with escapes."""
    if re.fullmatch(r"[\w./:+-]+", value):
        return value
    return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"


# ---------------------------------------------------------------------- the tools


def _defaults_config() -> DictConfig:
    """``conf/train.yaml`` composed without the command line's overrides (inside the running tool)."""
    from hydra import compose

    return compose(config_name="train")


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="train")
def _train(cfg: DictConfig) -> None:
    from learch_torch.apps.resume import resume_config
    from learch_torch.apps.train import train

    run_dir = HydraConfig.get().runtime.output_dir

    def run(c: DictConfig) -> dict:
        try:
            c = resume_config(c, run_dir, list(HydraConfig.get().overrides.task), _defaults_config)
            return train(c, run_dir)
        except KeyboardInterrupt:
            last = Path(run_dir) / "checkpoints" / "last.pt"
            hint = f"; {last} holds the last finished iteration: continue with trainer.resume=true"
            _fail("interrupted" + (hint if last.is_file() else ""), 130)

    summary = guard(run, cfg)
    fin = summary["final"]
    print(json.dumps({k: v for k, v in fin.items() if not k.startswith("time/")}, indent=None))
    lines = [f"run directory: {run_dir}"]
    if summary.get("checkpoint_dir"):
        lines.append(f"  checkpoints: {summary['checkpoint_dir']}/{{last,best}}.pt")
    if summary.get("tensorboard"):
        lines.append(f"  TensorBoard: tensorboard --logdir {summary['tensorboard']}")
    print("\n".join(lines))


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="predict")
def _predict(cfg: DictConfig) -> None:
    from learch_torch.apps.predict import predict

    target = guard(predict, cfg)
    print(f"wrote {target}")


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="evaluate")
def _evaluate(cfg: DictConfig) -> None:
    from learch_torch.apps.evaluate import evaluate

    print(json.dumps(guard(lambda c: evaluate(c, _task_configs), cfg)))


def _task_configs() -> dict[str, dict]:
    """``conf/task/NAME.yaml`` -> its config, for naming the task whose data a checkpoint was given."""
    return {
        p.stem: OmegaConf.to_container(OmegaConf.load(p))
        for p in sorted(Path(CONFIG_DIR, "task").glob("*.yaml"))
    }  # type: ignore[misc]


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="distill")
def _distill(cfg: DictConfig) -> None:
    from learch_torch.apps.distill import distill

    print(json.dumps(guard(distill, cfg)))


def train_main() -> None:
    run_hydra_tool("train", _train)


def predict_main() -> None:
    run_hydra_tool("predict", _predict)


def evaluate_main() -> None:
    run_hydra_tool("evaluate", _evaluate)


def distill_main() -> None:
    run_hydra_tool("distill", _distill)
