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
        ValueError: ``PATH: invalid JSON (...)``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(missing)
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: invalid JSON ({exc})") from None
