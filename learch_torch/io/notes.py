"""Notes on what was converted or left out while reading user data, as Python warnings of one category.

Readers call :func:`note` instead of printing: a library user sees ordinary ``UserWarning``s (filterable as
:class:`DataNote`), and the command-line tools print each as one ``note: ...`` line on stderr.
"""

from __future__ import annotations

import sys
import warnings


class DataNote(UserWarning):
    """Something in the user's data was converted (grayscale, RGBA, 16-bit images) or left out."""


def note(message: str) -> None:
    """Say ``message`` as a :class:`DataNote` warning (attributed to the reader's caller)."""
    warnings.warn(message, DataNote, stacklevel=3)


_default_showwarning = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    if issubclass(category, DataNote):
        print(f"note: {message}", file=sys.stderr, flush=True)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


def notes_on_stderr() -> None:
    """From now on print every :class:`DataNote` as one ``note: ...`` line on stderr, each time it is said
    (what the command-line tools do); other warnings as before."""
    warnings.simplefilter("always", DataNote)
    warnings.showwarning = _show_warning
