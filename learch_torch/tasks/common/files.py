"""What the tasks' folder formats share: reading one JSON file with one-line errors naming it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def read_json(path: str | Path, missing: str) -> Any:
    """The parsed JSON document at ``path``.

    Args:
        path: the file.
        missing: the whole one-line message when the file does not exist (what it should hold, where).

    Raises:
        FileNotFoundError: ``missing``, when ``path`` is not a file.
        ValueError: ``PATH: invalid JSON (line L column C: ...)``, or a file that is not UTF-8 text.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(missing)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"{path}: invalid JSON (line {exc.lineno} column {exc.colno}: {exc.msg}); fix the file there"
        ) from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text; a JSON file expected") from None
