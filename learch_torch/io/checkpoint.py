"""Checkpoints: atomic writes and loads that say what is wrong with a bad file.

A checkpoint is a ``torch.save`` of plain containers and tensors (loadable with ``weights_only=True``): the
resolved config, the model, the iteration, the metric history, the selection state and what its family needs
to continue (:data:`FAMILIES`).

Format version 2 (one schema for every family) adds ``family`` (``learch``: a LEARCH cost function, with
``objective``, ``rng`` and the learner's state; ``task``: a model its task fitted, with ``fitted_by: task`` and
``fit_state``) and ``bad`` for both. Version 1 files are upgraded on load (:func:`upgrade`).
"""

from __future__ import annotations

import os
import signal
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch

FORMAT = "learch-torch-checkpoint"
VERSION = 2
READS = (1, 2)
REQUIRED = ("format", "version", "config", "model", "iteration")
FAMILIES = ("learch", "task")


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, corrupt, truncated or from an incompatible version."""


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block is done, then act on them as their handlers would have.

    An interrupt handler that raises (Ctrl-C's KeyboardInterrupt, the CLI's SIGTERM) inside ``torch.save`` can
    land in one of its write callbacks: the exception then unwinds through torch's C++ zip writer, whose
    destructor later writes to the closed file and aborts the process (``terminate called after throwing an
    instance of 'pybind11::error_already_set'``, exit -6 instead of a clean 130). Held here, the interrupt takes
    effect after the checkpoint is complete. Outside the main thread (where handlers cannot be set) the block
    runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    # a handler installed outside Python (getsignal: None) cannot be put back, so that signal is left alone
    held = [s for s in _DEFERRED if signal.getsignal(s) is not None]
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(pending):  # each held signal once, in the order they came
            handler = previous[s]
            if callable(handler):
                handler(s, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(s)  # the default action: the process ends


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Write ``payload`` to ``path`` atomically: a temporary file in the same folder, fsync, then rename.

    A run killed mid-write leaves the previous checkpoint intact; an interrupt (Ctrl-C, SIGTERM) that arrives
    during the write takes effect once it is complete (:func:`deferred_interrupts`).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"format": FORMAT, "version": VERSION, **payload}
    with deferred_interrupts():
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                torch.save(data, f)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    return path


def save_checkpoints(folder: str | os.PathLike, names: Sequence[str], payload: dict[str, Any]) -> list[Path]:
    """Write the one ``payload`` as ``folder/NAME`` for each of ``names`` (each atomic, in order)."""
    return [save_checkpoint(Path(folder) / name, payload) for name in names]


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Load and check a checkpoint written by :func:`save_checkpoint`.

    Raises:
        CheckpointError: the file is missing, not a checkpoint, truncated/corrupt, or of another version.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(
            f"checkpoint {path} does not exist (give the path to a .pt file under checkpoints/)"
        )
    if path.stat().st_size == 0:
        raise CheckpointError(f"checkpoint {path} is empty (0 bytes): the run that wrote it was interrupted")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for bad zip/pickle data
        # torch's own message runs over many lines of advice about weights_only, which is not the user's
        # problem here: the file is not a checkpoint we wrote. Keep the first line, shortened.
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        first = first if len(first) <= 120 else first[:117] + "..."
        raise CheckpointError(
            f"checkpoint {path} is corrupt or truncated and cannot be read ({type(exc).__name__}"
            f"{': ' + first if first and 'weights_only' not in first else ''}); "
            "use another checkpoint (e.g. checkpoints/best.pt or last.pt of the run)"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a learch-torch checkpoint (no '{FORMAT}' marker)")
    if data.get("version") not in READS:
        raise CheckpointError(
            f"checkpoint {path} has format version {data.get('version')!r}; this learch-torch reads versions "
            f"{list(READS)}"
        )
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise CheckpointError(f"checkpoint {path} lacks {missing}: it is incomplete")
    return upgrade(data)


def upgrade(data: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint of any readable version in the current schema (version 1: ``family`` from ``fitted_by``,
    ``bad`` 0 where a task-fitted run did not record it)."""
    if data["version"] == 1:
        data = dict(data)
        data["family"] = "task" if data.get("fitted_by") == "task" else "learch"
        data.setdefault("bad", 0)
        data["version"] = VERSION
    return data
